"""`c2g check` end to end: a tray that holds a cube, one far below it, the npz and folder inputs, bad inputs."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
import trimesh

from c2g_core.scripts.check import CheckConfig, GraspInputError, read_grasps, run_check
from tests.core.metrics.conftest import box

pytest.importorskip("pybullet")

SHIFT = np.array([0.3, -0.1, 0.05])  # the object file is not centred: grasps live in the file's frame


def _scene(tmp_path):
    cube_v, cube_f = box((0.04, 0.04, 0.04), tuple(SHIFT))
    trimesh.Trimesh(cube_v, cube_f, process=False).export(tmp_path / "cube.obj")
    tray_v, tray_f = box((0.12, 0.12, 0.006), (0.0, 0.0, -0.0205 - 0.003), max_edge=0.01)
    hands = np.stack([tray_v + SHIFT, tray_v + SHIFT - [0.0, 0.0, 1.0]])  # under the cube, 1 m below it
    np.savez(tmp_path / "grasps.npz", hand_verts=hands.astype(np.float32), hand_faces=tray_f)
    return tmp_path / "cube.obj", tmp_path / "grasps.npz", hands, tray_f


def _cli(*args: str) -> subprocess.CompletedProcess:
    cmd = [sys.executable, "-m", "c2g_core.scripts.main", "check", *args]
    return subprocess.run(cmd, capture_output=True, text=True, check=False)


def test_check_cli_judges_a_grasp_file_and_writes_the_contract(tmp_path) -> None:
    obj, grasps, _, _ = _scene(tmp_path)
    out = tmp_path / "summary.json"
    proc = _cli("--object", str(obj), "--grasps", str(grasps), "--out", str(out), "--workers", "1", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "E-GSR" in proc.stdout and "hold_rate" in proc.stdout  # the per-grasp table and the set's line
    s = json.loads(out.read_text())
    assert len(s["grasps"]) == 2
    keys = {"vol_cm3", "depth_cm", "in_contact", "sd_cm", "hold_rate", "success", "success_robust"}
    assert all(keys <= set(g) for g in s["grasps"])
    held, fell = s["grasps"]
    assert held["success"] and held["success_robust"] and held["hold_rate"] == 1.0 and held["in_contact"]
    assert not fell["success"] and not fell["success_robust"] and fell["hold_rate"] == 0.0 and fell["sd_cm"] > 9
    assert s["gsr_pct"] == 50.0 and s["egsr_pct"] == 50.0 and s["rgsr_pct"] == 50.0


def test_check_reads_a_folder_of_hand_meshes_like_the_npz(tmp_path) -> None:
    obj, grasps, hands, faces = _scene(tmp_path)
    folder = tmp_path / "hands"
    folder.mkdir()
    for k, v in enumerate(hands):
        trimesh.Trimesh(v, faces, process=False).export(folder / f"grasp_{k:03d}.ply")
    read = read_grasps(folder)
    assert len(read) == 2 and np.allclose(read[1][0], hands[1], atol=1e-6)
    a = run_check(CheckConfig(object=obj, grasps=grasps, workers=1, progress=False, runs=2))
    b = run_check(CheckConfig(object=obj, grasps=folder, workers=1, progress=False, runs=2))
    assert [g["success"] for g in a["grasps"]] == [g["success"] for g in b["grasps"]] == [True, False]
    assert a["grasps"][1]["hold_rate"] == b["grasps"][1]["hold_rate"] == 0.0


@pytest.mark.parametrize(
    "case",
    ["missing_grasps", "missing_object", "junk_npz", "no_hand_faces", "bad_shape", "nan", "empty_folder", "runs",
     "out_is_folder"],
)  # fmt: skip
def test_bad_input_ends_in_one_line_and_exit_code_2(tmp_path, case) -> None:
    obj, grasps, hands, faces = _scene(tmp_path)
    args = ["--object", str(obj), "--grasps", str(grasps), "--no-progress"]
    if case == "missing_grasps":
        args[3] = str(tmp_path / "nope.npz")
    elif case == "missing_object":
        args[1] = str(tmp_path / "nope.obj")
    elif case == "junk_npz":
        grasps.write_bytes(b"not a zip file at all")
    elif case == "no_hand_faces":
        np.savez(grasps, hand_verts=hands)
    elif case == "bad_shape":
        np.savez(grasps, hand_verts=hands[..., :2], hand_faces=faces)
    elif case == "nan":
        bad = hands.copy()
        bad[0, 0] = np.nan
        np.savez(grasps, hand_verts=bad, hand_faces=faces)
    elif case == "empty_folder":
        (tmp_path / "empty").mkdir()
        args[3] = str(tmp_path / "empty")
    elif case == "runs":
        args += ["--runs", "0"]
    elif case == "out_is_folder":
        args += ["--out", str(tmp_path)]
    proc = _cli(*args)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("c2g check: error: "), proc.stderr
    assert "Traceback" not in proc.stderr


def test_read_grasps_refuses_out_of_range_faces(tmp_path) -> None:
    np.savez(tmp_path / "g.npz", hand_verts=np.zeros((1, 3, 3)), hand_faces=np.array([[0, 1, 5]]))
    with pytest.raises(GraspInputError, match="face indices"):
        read_grasps(tmp_path / "g.npz")


def test_check_without_pybullet_is_one_line_that_names_the_extra(tmp_path) -> None:
    obj, grasps, _, _ = _scene(tmp_path)
    # A run where pybullet cannot be imported: the simulation's first use must name the pip extra, in one line.
    code = ("import sys; sys.modules['pybullet'] = None; sys.argv = ['c2g', 'check', '--object', sys.argv[1], "
            "'--grasps', sys.argv[2], '--workers', '1', '--no-progress']; "
            "from c2g_core.scripts.main import entrypoint; entrypoint()")  # fmt: skip
    proc = subprocess.run([sys.executable, "-c", code, str(obj), str(grasps)], capture_output=True, text=True,
                          check=False)  # fmt: skip
    assert proc.returncode == 2, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("c2g check: error:") and "pybullet" in line and ".[sim]" in line
