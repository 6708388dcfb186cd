import dataclasses
from pathlib import Path

import pytest
import torch
import yaml

from c2g_core import checkpoint as ckpt
from c2g_core.networks.contact_cvae import ContactCVAE
from c2g_core.train.presets import CONTACT_PRESETS, GRASP_PRESETS
from tests.core.shared_hand import cached_default_hand

CFG = CONTACT_PRESETS["smoke"][1]


def _model_and_optimizer():
    torch.manual_seed(0)
    model = ContactCVAE(CFG.model)
    opt = torch.optim.Adam(model.param_groups(), lr=1e-3)
    loss = sum(p.square().sum() for p in model.parameters())
    loss.backward()
    opt.step()
    return model, opt


def test_round_trip_is_exact(tmp_path):
    model, opt = _model_and_optimizer()
    path = ckpt.save_checkpoint(tmp_path / "step_00000007.safetensors", model, CFG, opt, step=7, epoch=2)
    assert ckpt.yaml_path(path).is_file()
    assert yaml.safe_load(ckpt.yaml_path(path).read_text())["model"]["latent_dim"] == CFG.model.latent_dim
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary files left
    loaded = ckpt.load_checkpoint(path)
    assert loaded.step == 7 and loaded.epoch == 2 and loaded.metadata["model_class"] == "ContactCVAE"
    for k, v in model.state_dict().items():
        assert torch.equal(loaded.model_state[k], v)
    model2 = ContactCVAE(CFG.model)
    opt2 = torch.optim.Adam(model2.param_groups(), lr=1e-3)
    model2.load_state_dict(loaded.model_state)
    opt2.load_state_dict(loaded.optimizer_state)
    s1, s2 = opt.state_dict(), opt2.state_dict()
    assert s1["param_groups"] == s2["param_groups"]
    for i, st in s1["state"].items():
        for key, val in st.items():
            assert torch.equal(torch.as_tensor(val), torch.as_tensor(s2["state"][i][key]))
    assert ckpt.latest_checkpoint(tmp_path) == path


def test_config_round_trips_through_yaml():
    for _, cfg in (CONTACT_PRESETS["paper"], GRASP_PRESETS["cpu"]):
        plain = yaml.safe_load(ckpt.config_to_yaml(cfg))
        assert ckpt.dataclass_from_dict(type(cfg), plain) == cfg


def test_fp16_export_and_load_model(tmp_path):
    model, _ = _model_and_optimizer()
    p16 = ckpt.save_checkpoint(tmp_path / "m16.safetensors", model, CFG, dtype=torch.float16)
    p32 = ckpt.save_checkpoint(tmp_path / "m32.safetensors", model, CFG)
    assert p16.stat().st_size < p32.stat().st_size
    stored = ckpt.load_checkpoint(p16).model_state
    assert all(v.dtype == torch.float16 for v in stored.values() if v.is_floating_point())
    m = ckpt.load_model(p16)
    assert isinstance(m, ContactCVAE) and not m.training
    w = dict(m.named_parameters())
    for k, v in model.named_parameters():
        assert w[k].dtype == torch.float32
        assert torch.allclose(w[k], v, rtol=1e-3, atol=1e-4)
    grasp = GRASP_PRESETS["smoke"][1]
    from c2g_core.networks.graspnet import GraspNet

    g = GraspNet(grasp.model, cached_default_hand())
    pg = ckpt.save_checkpoint(tmp_path / "g.safetensors", g, grasp)
    loaded = ckpt.load_model(pg, hand=cached_default_hand())
    assert loaded.hand is cached_default_hand()
    assert not any("v_template" in k for k in ckpt.load_checkpoint(pg).model_state)


def test_refuses_non_finite_values(tmp_path):
    model, _ = _model_and_optimizer()
    with torch.no_grad():
        next(model.parameters())[0] = float("nan")
    with pytest.raises(ckpt.NonFiniteCheckpointError):
        ckpt.save_checkpoint(tmp_path / "bad.safetensors", model, CFG)
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("name", ["model.pt", "model.pth", "weights.ckpt", "x.pkl"])
def test_refuses_pickle_files_with_a_conversion_hint(tmp_path, name):
    p = tmp_path / name
    p.write_bytes(b"\x80\x04not really")
    with pytest.raises(ckpt.UnsafeCheckpointError, match="safetensors"):
        ckpt.load_checkpoint(p)


def test_rejects_garbage_and_foreign_safetensors(tmp_path):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"garbage")
    with pytest.raises(ValueError):
        ckpt.load_checkpoint(bad)
    from safetensors.torch import save_file

    save_file({"x": torch.zeros(2)}, str(tmp_path / "foreign.safetensors"))
    with pytest.raises(ValueError, match="not a c2g checkpoint"):
        ckpt.load_checkpoint(tmp_path / "foreign.safetensors")


def test_unknown_config_keys_are_errors():
    with pytest.raises(ValueError):
        ckpt.dataclass_from_dict(type(CFG.model), {"no_such_field": 1})
    assert dataclasses.is_dataclass(ckpt.dataclass_from_dict(type(CFG.model), {}))
    assert isinstance(ckpt.dataclass_from_dict(type(CFG), {"out": "x"}).out, Path)


def test_weights_remember_their_hand_and_refuse_another(tmp_path) -> None:
    """A GraspNet checkpoint records its hand (vertex count, content hash); another hand is refused clearly."""
    import dataclasses as dc

    from c2g_core.errors import UserInputError
    from c2g_core.hand import default_hand, load_mano
    from c2g_core.hand.mano import DEFAULT_HAND_PATH, read_mano_dict, write_mano_npz
    from c2g_core.networks import GraspNet, GraspNetConfig, PointNetEncoderConfig

    hand = default_hand()
    cfg = GraspNetConfig(encoder=PointNetEncoderConfig(in_channels=4, widths=(8, 16), input_transform=False),
                         hidden_widths=(16, 16))  # fmt: skip
    path = ckpt.save_checkpoint(tmp_path / "graspnet.safetensors", GraspNet(cfg, hand), {"model": dc.asdict(cfg)})
    assert ckpt.load_checkpoint(path).metadata["hand"] == ckpt.hand_identity(hand)
    assert ckpt.load_model(path, hand=hand) is not None and ckpt.load_model(path) is not None
    data = read_mano_dict(DEFAULT_HAND_PATH)
    data["v_template"] = data["v_template"] * 1.1
    other = load_mano(write_mano_npz(data, tmp_path / "other.npz"), flat_hand_mean=True)
    with pytest.raises(ckpt.HandMismatchError, match="trained for the hand with 1610 vertices") as err:
        ckpt.load_model(path, hand=other)
    assert isinstance(err.value, UserInputError) and ckpt.hand_identity(other) in str(err.value)
