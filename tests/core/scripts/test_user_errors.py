"""Wrong inputs a user makes end in one line naming the file or option and the fix, exit status 2, before slow work."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh

from c2g_core.errors import DEBUG_ENV

GENERATE = [sys.executable, "-m", "c2g_core.scripts.main", "generate", "--no-progress", "--num-points", "128"]


def _run(args: list[str], **env) -> subprocess.CompletedProcess:
    import os

    return subprocess.run(args, capture_output=True, text=True, timeout=300, check=False,
                          env={**os.environ, **env})  # fmt: skip


def _one_line(proc: subprocess.CompletedProcess, *words: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.startswith("c2g")]
    assert len(lines) == 1 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    for w in words:
        assert w in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def mug_mm(tmp_path_factory):
    """The bundled mug written in millimetres."""
    from c2g_core.geometry import load_object

    mug = load_object("mug")
    path = tmp_path_factory.mktemp("objects") / "mug_mm.obj"
    trimesh.Trimesh(mug.vertices * 1000.0, mug.faces, process=False).export(path)
    return path


def test_a_millimetre_file_is_refused_with_the_flag_that_fixes_it(mug_mm, tmp_path) -> None:
    line = _one_line(_run([*GENERATE, "--object", str(mug_mm), "--out", str(tmp_path / "o")]),
                     "c2g generate: error:", str(mug_mm), "looks like millimetres: pass --units mm")  # fmt: skip
    assert "units='mm'" not in line
    assert not (tmp_path / "o").exists()  # nothing was written


def test_c2g_viz_takes_units_and_refuses_the_same_file(mug_mm, tmp_path) -> None:
    proc = _run([sys.executable, "-m", "c2g_viz.cli", "--object", str(mug_mm), "--export-gif", str(tmp_path / "a.gif")])
    _one_line(proc, "c2g-viz: error:", "--units mm")


@pytest.mark.parametrize(("args", "words"), [
    (["--num-grasps", "0"], ["--num-grasps must be at least 1, got 0"]),
    (["--num-grasps", "-1"], ["--num-grasps must be at least 1"]),
    (["--candidates", "0"], ["--candidates must be at least 1"]),
    (["--rank-runs", "0"], ["--rank-runs must be at least 1, got 0"]),
    (["--refine.steps", "-5"], ["--refine.steps must be at least 0"]),
    (["--object", "nope.obj"], ["nope.obj"]),
    (["--hand", "nope.pkl"], ["nope.pkl", "does not exist"]),
])  # fmt: skip
def test_bad_arguments_end_in_one_line(args, words, tmp_path) -> None:
    _one_line(_run([*GENERATE, "--out", str(tmp_path / "o"), *args]), "c2g generate: error:", *words)


def test_out_that_is_a_file_is_refused_before_any_work(tmp_path) -> None:
    out = tmp_path / "taken"
    out.write_text("mine")
    _one_line(_run([*GENERATE, "--out", str(out)]), "--out", "is a file")
    assert out.read_text() == "mine"


def test_a_junk_or_truncated_pickle_is_not_a_mano_pickle(tmp_path) -> None:
    junk = tmp_path / "MANO_RIGHT.pkl"
    junk.write_bytes(b"\x80\x02" + np.random.default_rng(0).bytes(4000))
    _one_line(_run([*GENERATE, "--out", str(tmp_path / "o"), "--hand", str(junk)]), "not a MANO pickle", str(junk))
    import pickle

    from c2g_core.hand import default_hand  # a real pickle cut short

    cut = tmp_path / "cut.pkl"
    cut.write_bytes(pickle.dumps({k: np.asarray(v) for k, v in {"f": default_hand().faces.numpy()}.items()})[:200])
    _one_line(_run([*GENERATE, "--out", str(tmp_path / "o"), "--hand", str(cut)]), "not a MANO pickle", str(cut))


def test_debug_shows_the_traceback(tmp_path) -> None:
    proc = _run([*GENERATE, "--num-grasps", "0", "--out", str(tmp_path / "o")], **{DEBUG_ENV: "1"})
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "ArgumentError" in proc.stderr


def test_an_earlier_output_is_replaced_not_mixed(tmp_path) -> None:
    """A folder that held 2 grasps holds 1 after a 1-grasp run: no stale grasp_001.ply stays beside it."""
    from c2g_core.scripts.generate import clear_previous_outputs

    out = tmp_path / "o"
    out.mkdir()
    for name in ("grasps.npz", "grasp_000.ply", "grasp_001.ply", "scene.glb", "summary.json", "object.obj"):
        (out / name).write_text("old")
    (out / "notes.txt").write_text("the user's")
    removed = clear_previous_outputs(out)
    assert sorted(p.name for p in removed) == sorted(["grasps.npz", "grasp_000.ply", "grasp_001.ply", "scene.glb",
                                                      "summary.json", "object.obj"])  # fmt: skip
    assert [p.name for p in out.iterdir()] == ["notes.txt"]


@pytest.mark.parametrize("args", [["data", "catalog"], ["data", "synth", "smoke", "--split", "test"],
                                  ["data", "rejudge", "--splits", "test"]])  # fmt: skip
def test_commands_that_write_into_assets_need_an_explicit_destination(args) -> None:
    proc = _run([sys.executable, "-m", "c2g_core.scripts.main", *args])
    assert proc.returncode == 2 and "Traceback" not in proc.stderr, proc.stderr[-2000:]
    assert "--out" in proc.stderr or "--root" in proc.stderr


@pytest.mark.parametrize("sub", [["verify"], ["rejudge", "--shards"]])
def test_a_missing_shard_file_is_one_line_before_any_work(sub, tmp_path) -> None:
    missing = tmp_path / "shard_000_of_001.npz"
    proc = _run([sys.executable, "-m", "c2g_core.scripts.main", "data", *sub, str(missing)])
    _one_line(proc, str(missing), "no such shard file")


def test_a_damaged_checkpoint_is_one_line_that_names_the_file(tmp_path) -> None:
    """A weights folder whose graspnet.safetensors was cut short: one line naming that file, no traceback."""
    import shutil

    from c2g_core.pipeline import CHECKPOINT_FILES, DEFAULT_CHECKPOINT_DIR

    weights = tmp_path / "weights"
    weights.mkdir()
    for name in (CHECKPOINT_FILES["contact"], CHECKPOINT_FILES["grasp"]):
        shutil.copy(DEFAULT_CHECKPOINT_DIR / name, weights / name)
    grasp = weights / CHECKPOINT_FILES["grasp"]
    grasp.write_bytes(grasp.read_bytes()[:5000])
    proc = _run([*GENERATE, "--checkpoint", str(weights), "--out", str(tmp_path / "o")])
    _one_line(proc, "c2g generate: error:", str(grasp), "not a readable safetensors file")


def test_a_hand_the_weights_were_not_trained_for_is_refused(tmp_path) -> None:
    from c2g_core.hand.mano import DEFAULT_HAND_PATH, read_mano_dict, write_mano_npz

    data = read_mano_dict(DEFAULT_HAND_PATH)
    data["v_template"] = data["v_template"] * 1.05
    other = write_mano_npz(data, tmp_path / "other_hand.npz")
    _one_line(_run([*GENERATE, "--hand", str(other), "--out", str(tmp_path / "o")]), "was trained for the hand with",
              "the given hand has")  # fmt: skip


def test_a_rerun_into_the_same_folder_leaves_no_stale_grasp_and_one_nan_warning(tmp_path) -> None:
    """2 grasps, then 1 grasp of a mug with NaN vertices into the same folder: one PLY left, one warning line."""
    from c2g_core.geometry import load_object

    mug = load_object("mug")
    v = mug.vertices.copy()
    v[:3] = np.nan
    nan_mug = tmp_path / "nan_mug.obj"
    trimesh.Trimesh(v, mug.faces, process=False).export(nan_mug)
    out = tmp_path / "o"
    fast = ["--refine.steps", "2", "--no-metrics"]
    assert _run([*GENERATE, *fast, "--num-grasps", "2", "--out", str(out)]).returncode == 0
    assert sorted(p.name for p in out.glob("grasp_*.ply")) == ["grasp_000.ply", "grasp_001.ply"]
    proc = _run([*GENERATE, *fast, "--num-grasps", "1", "--object", str(nan_mug), "--out", str(out)])
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert sorted(p.name for p in out.glob("grasp_*.ply")) == ["grasp_000.ply"]
    warned = [ln for ln in proc.stderr.splitlines() if "NaN" in ln]
    assert len(warned) == 1 and warned[0].startswith("c2g generate: warning:") and "dropped 3 vertices" in warned[0]
