import dataclasses
import subprocess
import sys

import pytest
import torch

from c2g_core import checkpoint as ckpt
from c2g_core.networks.contact_cvae import ContactCVAE
from c2g_core.train.config import TrainerConfig
from c2g_core.train.presets import CONTACT_PRESETS, GRASP_PRESETS, PARAM2MESH_PRESETS
from c2g_core.train.run import train
from c2g_core.train.synthetic import SyntheticGraspDataset
from c2g_core.train.trainer import Trainer, kl_factor, learning_rate, scaled_weights
from tests.core.shared_hand import cached_default_hand


@pytest.fixture(scope="module")
def data():
    hand = cached_default_hand()
    return SyntheticGraspDataset(hand, 8, 192, ("mug", "duck"), 0), SyntheticGraspDataset(hand, 4, 192, ("mug",), 1)


def _cfg(presets, out, **trainer):
    cfg = presets["smoke"][1]
    return dataclasses.replace(cfg, out=out, trainer=dataclasses.replace(cfg.trainer, **trainer))


def _params(path):
    return ckpt.load_checkpoint(path).model_state


ALL_PRESETS = [CONTACT_PRESETS, GRASP_PRESETS, PARAM2MESH_PRESETS]


@pytest.mark.parametrize("presets", ALL_PRESETS, ids=["contact", "grasp", "p2m"])
def test_smoke_run_writes_everything(tmp_path, data, presets):
    res = train(_cfg(presets, tmp_path / "run"), *data)
    out = tmp_path / "run"
    assert res.step == 2 and res.skipped_steps == 0
    assert res.checkpoint == out / "checkpoints" / "step_00000002.safetensors"
    for name in ("config.yaml", "train_log.csv", "val_log.csv", "curves.png", "model.safetensors", "model.yaml"):
        assert (out / name).is_file(), name
    rows = (out / "train_log.csv").read_text().splitlines()
    assert len(rows) == 3 and "samples_per_s" in rows[0] and "total" in rows[0]
    model = ckpt.load_model(res.model_path, hand=cached_default_hand())
    assert type(model).__name__ == ckpt.load_checkpoint(res.model_path).metadata["model_class"]


def test_kill_and_resume_equals_a_straight_run(tmp_path, data):
    fast = {"batch_size": 2, "val_every": 100, "checkpoint_every": 100}
    straight = train(_cfg(CONTACT_PRESETS, tmp_path / "a", max_steps=4, **fast), *data)
    train(_cfg(CONTACT_PRESETS, tmp_path / "b", max_steps=2, **fast), *data)
    resumed = train(dataclasses.replace(_cfg(CONTACT_PRESETS, tmp_path / "b", max_steps=4, **fast), resume=True), *data)
    assert straight.step == resumed.step == 4
    a, b = _params(straight.checkpoint), _params(resumed.checkpoint)
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    oa, ob = ckpt.load_checkpoint(straight.checkpoint), ckpt.load_checkpoint(resumed.checkpoint)
    assert oa.optimizer_state["state"].keys() == ob.optimizer_state["state"].keys()
    steps = [r.split(",")[0] for r in (tmp_path / "b" / "train_log.csv").read_text().splitlines()[1:]]
    assert steps == ["1", "2", "3", "4"]


def test_time_budget_stops_a_run_that_resume_continues(tmp_path, data, monkeypatch):
    import c2g_core.train.trainer as trainer_mod

    clock = {"t": 1000.0}
    monkeypatch.setattr(trainer_mod.time, "monotonic", lambda: clock["t"])
    real_step = Trainer.train_step

    def step_taking_30_s(self, *args, **kwargs):
        clock["t"] += 30.0
        return real_step(self, *args, **kwargs)

    monkeypatch.setattr(Trainer, "train_step", step_taking_30_s)
    fast = {"batch_size": 2, "val_every": 100, "checkpoint_every": 100, "max_steps": 6, "epochs": 10}
    timed = train(_cfg(CONTACT_PRESETS, tmp_path / "t", max_minutes=1.0, **fast), *data)
    assert timed.step == 2  # two 30 s steps spend the minute
    assert timed.checkpoint == tmp_path / "t" / "checkpoints" / "step_00000002.safetensors"
    assert (tmp_path / "t" / "model.safetensors").is_file()
    resumed = train(dataclasses.replace(_cfg(CONTACT_PRESETS, tmp_path / "t", **fast), resume=True), *data)
    straight = train(_cfg(CONTACT_PRESETS, tmp_path / "s", **fast), *data)
    assert resumed.step == straight.step == 6
    a, b = _params(straight.checkpoint), _params(resumed.checkpoint)
    assert all(torch.equal(a[k], b[k]) for k in a)
    with pytest.raises(ValueError, match="max-minutes"):
        TrainerConfig(max_minutes=0.0)


def test_a_run_fine_tunes_from_init_weights(tmp_path, data):
    from c2g_core.errors import UserInputError

    fast = {"batch_size": 2, "val_every": 100, "checkpoint_every": 100}
    first = train(_cfg(CONTACT_PRESETS, tmp_path / "a", max_steps=2, **fast), *data)
    tuned = _cfg(CONTACT_PRESETS, tmp_path / "b", max_steps=1, lr=0.0, warmup_steps=0, **fast)
    res = train(dataclasses.replace(tuned, init_weights=first.checkpoint), *data)
    weights = [k for k in _params(first.checkpoint) if "running_" not in k and "num_batches" not in k]  # not BN stats
    a, b = _params(first.checkpoint), _params(res.checkpoint)
    assert res.step == 1 and all(torch.equal(a[k], b[k]) for k in weights)  # lr 0: the loaded weights, unchanged
    fresh = _params(train(dataclasses.replace(tuned, out=tmp_path / "c"), *data).checkpoint)
    assert not all(torch.equal(a[k], fresh[k]) for k in weights)  # without it, the seed's initial weights
    with pytest.raises(UserInputError, match="holds a ContactCVAE, but this run trains a GraspNet"):
        grasp = _cfg(GRASP_PRESETS, tmp_path / "g", max_steps=1)
        train(dataclasses.replace(grasp, init_weights=first.model_path), *data)
    with pytest.raises(UserInputError, match="--init-weights '.*nope.safetensors': no such file"):
        train(dataclasses.replace(tuned, init_weights=tmp_path / "nope.safetensors"), *data)
    wider = dataclasses.replace(tuned.model, latent_dim=tuned.model.latent_dim + 1)
    wide = dataclasses.replace(tuned, out=tmp_path / "w", model=wider)
    with pytest.raises(UserInputError, match="another ContactCVAE architecture"):
        train(dataclasses.replace(wide, init_weights=first.model_path), *data)


def test_fine_tuning_names_the_settings_it_changes():
    from c2g_core.train.run import _changed_fields

    theirs = {"frame": "contact", "weights": {"consistency": 0.05, "vertex": 35.0}, "width": 512}
    ours = {"frame": "object", "weights": {"consistency": 0.005, "vertex": 35.0, "grip": 0.0}, "width": 512}
    assert _changed_fields(theirs, ours) == ["frame contact -> object", "weights.consistency 0.05 -> 0.005"]


def test_existing_run_needs_resume(tmp_path, data):
    (tmp_path / "r" / "checkpoints").mkdir(parents=True)
    (tmp_path / "r" / "checkpoints" / "step_00000001.safetensors").write_bytes(b"")
    with pytest.raises(FileExistsError):
        train(_cfg(CONTACT_PRESETS, tmp_path / "r", max_steps=1), *data)


def test_non_finite_steps_are_skipped_and_logged(tmp_path, data):
    cfg = _cfg(CONTACT_PRESETS, tmp_path / "nan", max_steps=2)
    model = ContactCVAE(cfg.model)
    real = model.loss_dict
    calls = {"n": 0}

    def poisoned(batch):
        terms = real(batch)
        calls["n"] += 1
        if calls["n"] == 1:
            terms["dice"] = terms["dice"] * float("nan")
        return terms

    model.loss_dict = poisoned
    before = {k: v.clone() for k, v in model.state_dict().items()}
    trainer = Trainer(cfg, model, *data)
    trainer.out.mkdir(parents=True)
    logs, reason = trainer.train_step(next(iter(trainer._loader(data[0], [[0, 1, 2, 3]]))))
    assert reason is not None and "dice" in reason
    for k, v in model.state_dict().items():
        assert torch.equal(before[k], v), k
    res = trainer.train()
    assert res.skipped_steps == 0 and res.step == 2
    assert all(bool(torch.isfinite(v).all()) for v in model.state_dict().values() if v.is_floating_point())


def test_grasp_training_mixes_reconstructed_maps(tmp_path, data):
    contact = train(_cfg(CONTACT_PRESETS, tmp_path / "c", max_steps=1, val_every=100), *data)
    cfg = dataclasses.replace(_cfg(GRASP_PRESETS, tmp_path / "g"), contact_checkpoint=contact.model_path,
                              recon_prob=1.0)  # fmt: skip
    from c2g_core.networks.graspnet import GraspNet

    model = GraspNet(cfg.model, cached_default_hand())
    trainer = Trainer(cfg, model, *data, contact_model=ckpt.load_model(contact.model_path))
    seen = []
    real = model.loss_dict
    model.loss_dict = lambda batch: (seen.append(batch.contact.clone()), real(batch))[1]
    trainer.train_step(next(iter(trainer._loader(data[0], [[0, 1, 2, 3]]))))
    gt = torch.stack([torch.as_tensor(data[0][i].contact) for i in range(4)])
    assert seen and seen[0].shape[0] == 4 and not torch.allclose(seen[0], gt[:, : seen[0].shape[1]])


def test_only_the_picked_rows_are_reconstructed(tmp_path, data):
    contact = train(_cfg(CONTACT_PRESETS, tmp_path / "c", max_steps=1, val_every=100), *data)
    cfg = dataclasses.replace(_cfg(GRASP_PRESETS, tmp_path / "g"), contact_checkpoint=contact.model_path,
                              recon_prob=0.5, recon_use_mean=True)  # fmt: skip
    from c2g_core.networks.graspnet import GraspNet

    contact_model = ckpt.load_model(contact.model_path)
    trainer = Trainer(cfg, GraspNet(cfg.model, cached_default_hand()), *data, contact_model=contact_model)
    batch = next(iter(trainer._loader(data[0], [[0, 1, 2, 3]])))
    draw = lambda s: torch.rand(4, generator=torch.Generator().manual_seed(s)) < 0.5  # noqa: E731  # _mix_contact's
    seed = next(s for s in range(100) if 0 < int(draw(s).sum()) < 4)  # some rows picked, some not
    picked = draw(seed)
    mixed = trainer._mix_contact(batch, torch.Generator().manual_seed(seed))
    for i in range(4):
        if picked[i]:  # the row's own reconstruction, as if it were alone
            with torch.no_grad():
                want = contact_model.reconstruct(batch.points[i : i + 1], batch.contact[i : i + 1], use_mean=True)[0]
            torch.testing.assert_close(mixed.contact[i], want.float(), atol=1e-5, rtol=1e-5)
            assert not torch.allclose(mixed.contact[i], batch.contact[i])
        else:
            assert torch.equal(mixed.contact[i], batch.contact[i])
    none = dataclasses.replace(cfg, recon_prob=1e-9)
    trainer.cfg = none
    assert trainer._mix_contact(batch, torch.Generator().manual_seed(0)) is batch


def test_thinning_picks_rows_and_leaves_the_rest(tmp_path, data):
    from c2g_core.networks.graspnet import GraspNet
    from c2g_core.train.augment import thin_contact

    cfg = dataclasses.replace(_cfg(GRASP_PRESETS, tmp_path / "g"), thin_prob=0.5, thin_share=(0.3, 0.3))
    trainer = Trainer(cfg, GraspNet(cfg.model, cached_default_hand()), *data)
    batch = next(iter(trainer._loader(data[0], [[0, 1, 2, 3]])))
    batch = batch._replace(contact=torch.rand_like(batch.contact))
    draw = lambda s: torch.rand(4, generator=torch.Generator().manual_seed(s)) < 0.5  # noqa: E731  # _thin_contact's
    seed = next(s for s in range(100) if 0 < int(draw(s).sum()) < 4)
    picked = draw(seed)
    out = trainer._thin_contact(batch, torch.Generator().manual_seed(seed))
    want = thin_contact(batch.contact, torch.full((4,), 0.3))
    for i in range(4):
        assert torch.equal(out.contact[i], want[i] if picked[i] else batch.contact[i])
    trainer.cfg = dataclasses.replace(cfg, thin_prob=0.0)
    assert trainer._thin_contact(batch, torch.Generator().manual_seed(0)) is batch
    with pytest.raises(ValueError, match="thin-share"):
        dataclasses.replace(cfg, thin_share=(0.5, 0.2))


def test_cli_help_and_smoke(tmp_path):
    run = lambda *a: subprocess.run([sys.executable, "-m", "c2g_core.scripts.train", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    r = run("--help")
    assert r.returncode == 0 and "contact" in r.stdout and "param2mesh" in r.stdout
    r = run("grasp", "cpu", "--help")
    assert r.returncode == 0 and "--contact-checkpoint" in r.stdout and "--trainer.batch-size" in r.stdout
    r = run("contact", "smoke", "--out", str(tmp_path / "cli"), "--trainer.max-steps", "1", "--trainer.val-every", "9")
    assert r.returncode == 0, r.stderr
    assert ckpt.load_checkpoint(tmp_path / "cli" / "model.safetensors").step == 1


def test_learning_rate_schedules():
    assert learning_rate(0, 100, TrainerConfig(lr=3e-4)) == learning_rate(99, 100, TrainerConfig(lr=3e-4)) == 3e-4
    cos = TrainerConfig(lr=1e-3, lr_schedule="cosine", warmup_steps=10, min_lr_ratio=0.1)
    lrs = [learning_rate(s, 111, cos) for s in range(111)]
    assert lrs[0] == pytest.approx(1e-4) and lrs[9] == pytest.approx(1e-3)  # linear warm-up to the peak
    assert all(a >= b for a, b in zip(lrs[9:], lrs[10:]))  # then never increases
    assert lrs[-1] == pytest.approx(1e-4)  # and ends at min_lr_ratio * lr
    assert lrs[60] == pytest.approx(1e-4 + 0.5 * 9e-4)  # half way down the cosine


def test_logged_lr_follows_the_schedule(tmp_path, data):
    cfg = _cfg(CONTACT_PRESETS, tmp_path / "c", max_steps=4, batch_size=2, lr=1e-3, lr_schedule="cosine",
               warmup_steps=1, min_lr_ratio=0.0)
    train(cfg, *data)
    rows = (tmp_path / "c" / "train_log.csv").read_text().splitlines()
    col = rows[0].split(",").index("lr")
    logged = [float(r.split(",")[col]) for r in rows[1:]]
    assert logged == pytest.approx([learning_rate(s, 4, cfg.trainer) for s in range(4)])
    assert logged[0] == pytest.approx(1e-3) and logged[-1] == pytest.approx(0.0, abs=1e-12)


def test_kl_factor_schedule():
    assert kl_factor(0, 100, TrainerConfig()) == kl_factor(99, 100, TrainerConfig()) == 1.0
    warm = TrainerConfig(kl_factor_start=0.0, kl_factor_end=1.0, kl_ramp=(0.0, 0.5))
    f = [kl_factor(s, 101, warm) for s in range(101)]
    assert f[0] == 0.0 and f[25] == pytest.approx(0.5) and f[50:] == [1.0] * 51
    late = TrainerConfig(kl_factor_start=1.0, kl_factor_end=10.0, kl_ramp=(0.5, 0.5))  # a step at half way
    assert [kl_factor(s, 101, late) for s in (0, 49, 50, 100)] == [1.0, 1.0, 10.0, 10.0]
    with pytest.raises(ValueError, match="kl-ramp"):
        TrainerConfig(kl_ramp=(0.8, 0.2))
    assert scaled_weights({"bce": 0.5, "kl": 1e-3}, 4.0) == {"bce": 0.5, "kl": 4e-3}


def test_kl_factor_is_logged_and_trains_on_the_scaled_weight(tmp_path, data):
    base = _cfg(CONTACT_PRESETS, tmp_path / "k0", max_steps=3, batch_size=2, val_every=100)
    zero = _cfg(CONTACT_PRESETS, tmp_path / "k1", max_steps=3, batch_size=2, val_every=100, kl_factor_start=0.0,
                kl_factor_end=2.0)  # fmt: skip
    rows = {}
    for cfg in (base, zero):
        train(cfg, *data)
        lines = (cfg.out / "train_log.csv").read_text().splitlines()
        head = lines[0].split(",")
        rows[cfg.out.name] = [dict(zip(head, r.split(","))) for r in lines[1:]]
    assert [float(r["kl_factor"]) for r in rows["k1"]] == [0.0, 1.0, 2.0]
    assert [float(r["kl_factor"]) for r in rows["k0"]] == [1.0, 1.0, 1.0]
    # Step 0 sees the same batch and parameters in both runs; its total differs by exactly the KL part.
    r0, r1 = rows["k0"][0], rows["k1"][0]
    w = CONTACT_PRESETS["smoke"][1].model.weights
    assert float(r0["kl"]) == pytest.approx(float(r1["kl"]))
    assert float(r0["total"]) - float(r1["total"]) == pytest.approx(w.kl * float(r0["kl"]), rel=1e-4)
