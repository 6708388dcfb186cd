"""Files from anywhere never run code: pickles go through the restricted unpicklers, checkpoints are safetensors only,
YAML is read with the safe loader, and no module in c2g calls an unsafe loader."""

from __future__ import annotations

import ast
import io
import os
import pickle
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
import yaml
from safetensors.torch import save_file

from c2g_core import checkpoint as ckpt
from c2g_core.data.readers.obman import UnsafeDatasetPickleError, load_shapenet_mesh, read_data_pickle, read_obman_meta
from c2g_core.hand.mano import UnsafePickleError, load_mano, read_mano_dict, read_mano_pickle
from c2g_core.networks import ContactCVAE, ContactCVAEConfig, PointNetEncoderConfig
from c2g_core.pipeline import GraspEngine

REPO = Path(__file__).resolve().parents[2]


class _Payload:
    """Unpickling this runs ``func(*args)``, which creates the marker file if it ever runs."""

    def __init__(self, func, args) -> None:
        self.func, self.args = func, args

    def __reduce__(self):
        return (self.func, self.args)


def payloads(marker: Path) -> dict[str, _Payload]:
    """Different ways a pickle can ask to run a command (all would create ``marker``)."""
    import subprocess as sp

    return {
        "os.system": _Payload(os.system, (f"touch {marker}",)),
        "subprocess.call": _Payload(sp.call, (["touch", str(marker)],)),
        "builtins.eval": _Payload(eval, (f"open({str(marker)!r}, 'w').close()",)),
        "builtins.exec": _Payload(exec, (f"open({str(marker)!r}, 'w').close()",)),
        "os.replace": _Payload(os.replace, (str(marker) + ".src", str(marker))),
    }


def _evil_pickles(tmp_path: Path):
    """(name, marker, bytes) for every payload x protocol, the payload nested inside a MANO-looking dict."""
    out = []
    for proto in range(pickle.HIGHEST_PROTOCOL + 1):
        marker = tmp_path / f"pwned_{proto}"
        (tmp_path / f"pwned_{proto}.src").write_text("x")  # what os.replace would move
        for name, p in payloads(marker).items():
            doc = {"v_template": np.zeros((3, 3)), "f": [1, 2, (p,)], "posedirs": np.ones(2)}
            out.append((f"{name}/p{proto}", marker, pickle.dumps(doc, protocol=proto)))
    return out


def test_the_payloads_do_run_under_plain_pickle(tmp_path) -> None:
    """Control: the hostile pickles are real (plain ``pickle.loads`` runs them), so the refusals mean something."""
    ran = 0
    for name, marker, data in _evil_pickles(tmp_path):
        if name.endswith("/p2"):
            marker.unlink(missing_ok=True)
            (tmp_path / "pwned_2.src").write_text("x")
            pickle.loads(data)  # noqa: S301 - deliberately unsafe, on our own payload
            assert marker.exists(), name
            ran += 1
    assert ran == 5


ENTRY_POINTS = {
    "read_mano_pickle(bytes)": (lambda path: read_mano_pickle(path.read_bytes()), UnsafePickleError),
    "read_mano_pickle(path)": (read_mano_pickle, UnsafePickleError),
    "read_mano_dict": (read_mano_dict, UnsafePickleError),
    "load_mano": (lambda path: load_mano(path, flat_hand_mean=True), UnsafePickleError),
    "read_data_pickle": (read_data_pickle, UnsafeDatasetPickleError),
    "read_obman_meta": (read_obman_meta, UnsafeDatasetPickleError),
    "load_shapenet_mesh(.pkl)": (load_shapenet_mesh, UnsafeDatasetPickleError),
}


@pytest.mark.parametrize("entry", list(ENTRY_POINTS))
def test_command_pickles_are_refused_by_every_pickle_reader(tmp_path, entry) -> None:
    read, error = ENTRY_POINTS[entry]
    cases = _evil_pickles(tmp_path)
    for name, marker, data in cases:
        path = tmp_path / "MANO_RIGHT.pkl"
        path.write_bytes(data)
        with pytest.raises(error, match="refusing to load global") as info:
            read(path)
        assert isinstance(info.value, pickle.UnpicklingError), f"{entry}/{name}: {type(info.value)}"
        assert not marker.exists(), f"{entry}/{name}: the payload ran"
    assert len(cases) == 5 * (pickle.HIGHEST_PROTOCOL + 1)


def test_convert_mano_cli_refuses_a_command_pickle(tmp_path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "MANO_RIGHT.pkl"
    path.write_bytes(pickle.dumps({"v_template": payloads(marker)["os.system"]}, protocol=2))
    cmd = [sys.executable, "-m", "c2g_core.scripts.main", "convert-mano", str(path), str(tmp_path / "out.npz")]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, cwd=REPO, check=False)
    assert proc.returncode != 0
    assert "refusing to load global" in proc.stderr and "system" in proc.stderr
    assert not marker.exists() and not (tmp_path / "out.npz").exists()


def test_npz_with_a_pickled_object_array_is_refused(tmp_path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "hand.npz"
    # An .npz whose entry is an object array (stored as a pickle inside the .npy).
    buf = io.BytesIO()
    np.lib.format.write_array(buf, np.array([payloads(marker)["os.system"]], dtype=object), allow_pickle=True)
    with zipfile.ZipFile(path, "w") as zf:
        zf.writestr("v_template.npy", buf.getvalue())
    with pytest.raises(ValueError, match="allow_pickle"):
        load_mano(path, flat_hand_mean=True)
    assert not marker.exists()


# ---------------------------------------------------------------------- checkpoints
def _torch_pickle(path: Path, marker: Path) -> None:
    torch.save({"model": payloads(marker)["os.system"]}, path)


@pytest.mark.parametrize("suffix", [".pt", ".pth", ".ckpt", ".bin"])
def test_pickle_checkpoints_are_refused_with_the_conversion_hint(tmp_path, suffix) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / f"contact_cvae{suffix}"
    _torch_pickle(path, marker)
    for load in (ckpt.load_model, ckpt.load_checkpoint):
        with pytest.raises(ckpt.UnsafeCheckpointError, match=r"never unpickles.*safetensors.*save_file"):
            load(path)
    assert not marker.exists()


def test_pickle_renamed_to_safetensors_is_refused(tmp_path) -> None:
    marker = tmp_path / "pwned"
    path = tmp_path / "contact_cvae.safetensors"
    _torch_pickle(path, marker)
    with pytest.raises(ValueError, match="not a readable safetensors file"):
        ckpt.load_model(path)
    assert not marker.exists()


def test_engine_from_a_folder_of_pt_files_is_refused(tmp_path) -> None:
    marker = tmp_path / "pwned"
    for name in ("contact_cvae.pt", "graspnet.pt"):
        _torch_pickle(tmp_path / name, marker)
    with pytest.raises(FileNotFoundError, match="contact_cvae.safetensors") as err:
        GraspEngine.from_pretrained(tmp_path)
    assert "never loads" in str(err.value) and "convert" in str(err.value)
    with pytest.raises((FileNotFoundError, ckpt.UnsafeCheckpointError)):
        GraspEngine.from_pretrained(tmp_path / "contact_cvae.pt")  # a file instead of the folder
    assert not marker.exists()


def _tiny_checkpoint(tmp_path: Path) -> Path:
    enc = lambda c: PointNetEncoderConfig(in_channels=c, widths=(4, 8), input_transform=False)  # noqa: E731
    cfg = ContactCVAEConfig(latent_dim=2, condition_encoder=enc(3), posterior_encoder=enc(4), decoder_widths=(4,))
    return ckpt.save_checkpoint(tmp_path / "tiny.safetensors", ContactCVAE(cfg), {"model": cfg})


def test_yaml_with_python_tags_is_refused(tmp_path) -> None:
    marker = tmp_path / "pwned"
    evil = f"model: !!python/object/apply:os.system ['touch {marker}']\n"
    good = _tiny_checkpoint(tmp_path)
    # Same tensors, but the config in the metadata carries a python tag.
    from safetensors import safe_open
    from safetensors.torch import load_file

    with safe_open(str(good), framework="pt") as f:
        meta = dict(f.metadata())
    bad = tmp_path / "evil.safetensors"
    save_file(load_file(str(good)), str(bad), metadata={**meta, "config_yaml": evil})
    with pytest.raises(yaml.YAMLError, match="python/object/apply"):
        ckpt.load_checkpoint(bad)
    with pytest.raises(yaml.YAMLError):
        ckpt.load_model(bad)
    assert not marker.exists()
    # the loader c2g uses for its configs refuses the tag as well
    with pytest.raises(yaml.YAMLError):
        yaml.safe_load(evil)
    assert not marker.exists()


# ---------------------------------------------------------------------- no unsafe loader anywhere
_UNSAFE_CALLS = {
    ("yaml", "load"), ("yaml", "unsafe_load"), ("yaml", "full_load"), ("yaml", "load_all"), ("yaml", "unsafe_load_all"),
    ("pickle", "load"), ("pickle", "loads"), ("torch", "load"), ("dill", "load"), ("joblib", "load"),
    ("marshal", "loads"), ("shelve", "open"),
}  # fmt: skip


def _unsafe_calls(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if not isinstance(node, ast.Call):
            continue
        f = node.func
        if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and (f.value.id, f.attr) in _UNSAFE_CALLS:
            found.append(f"{path.name}:{node.lineno} {f.value.id}.{f.attr}")
        for kw in node.keywords:  # np.load(..., allow_pickle=True)
            if kw.arg == "allow_pickle" and not (isinstance(kw.value, ast.Constant) and kw.value.value is False):
                found.append(f"{path.name}:{node.lineno} allow_pickle={ast.unparse(kw.value)}")
    return found


def test_no_module_calls_an_unsafe_loader() -> None:
    files = sorted((REPO / "c2g_core").rglob("*.py")) + sorted((REPO / "c2g_viz").rglob("*.py"))
    assert len(files) > 20
    found = [hit for path in files for hit in _unsafe_calls(path)]
    assert not found, f"unsafe deserialisation calls: {found}"
