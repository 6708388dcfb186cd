"""CLI fuzz: bad files and bad arguments through `c2g generate` (PAP and the metrics) under a 6 GB memory limit.

Every case ends either in a valid output (grasps.npz, object.obj, summary.json, one PLY per grasp) or in exit
status 2 with one line naming the problem, never a traceback, a hang or files left behind. docs/reliability.md lists
the cases and what each gets.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

MEMORY_LIMIT_BYTES = 6 * 1024**3
FORMATS = (".obj", ".ply", ".stl", ".glb", ".off")
FAST = ["--num-grasps", "1", "--refine.steps", "5", "--num-points", "256", "--no-progress"]


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (MEMORY_LIMIT_BYTES, MEMORY_LIMIT_BYTES))


def _mug() -> trimesh.Trimesh:
    from c2g_core.geometry import load_object

    m = load_object("mug")
    return trimesh.Trimesh(m.vertices, m.faces, process=False)


def _write(folder: Path, name: str, data: bytes) -> Path:
    path = folder / name
    path.write_bytes(data)
    return path


def _export(mesh: trimesh.Trimesh, ext: str) -> bytes:
    data = mesh.export(file_type=ext[1:])
    return data.encode() if isinstance(data, str) else data


def _cases(folder: Path) -> list[tuple[str, list[str]]]:
    """(case name, extra arguments of c2g generate)."""
    rng = np.random.default_rng(0)
    mug = _mug()
    cases: list[tuple[str, list[str]]] = []
    for ext in FORMATS:
        for seed in (1, 2):
            data = np.random.default_rng(seed).bytes(int(rng.integers(50, 5000)))
            cases.append((f"random bytes {ext} #{seed}", ["--object", str(_write(folder, f"rand{seed}{ext}", data))]))
        whole = _export(mug, ext)
        for frac in (0.5, 0.05):
            cut = _write(folder, f"cut{int(100 * frac)}{ext}", whole[: max(1, int(len(whole) * frac))])
            cases.append((f"{ext} truncated to {int(100 * frac)} %", ["--object", str(cut)]))
    scaled = {"mm": 1000.0, "cm": 100.0, "tiny": 1e-3, "huge": 1e6}
    for name, s in scaled.items():
        path = _write(folder, f"mug_{name}.obj", _export(trimesh.Trimesh(mug.vertices * s, mug.faces), ".obj"))
        cases.append((f"mug ×{s:g}, no --units", ["--object", str(path)]))
    cases.append(("mug ×1e6 with --units m", ["--object", str(folder / "mug_huge.obj"), "--units", "m"]))
    cases.append(("mug in mm with --units mm", ["--object", str(folder / "mug_mm.obj"), "--units", "mm"]))
    for name, bad in (("NaN", np.nan), ("infinite", np.inf)):
        v = mug.vertices.copy()
        v[:5] = bad
        path = _write(folder, f"{name}.obj", _export(trimesh.Trimesh(v, mug.faces, process=False), ".obj"))
        cases.append((f"{name} vertices", ["--object", str(path)]))
    flat = "v 0 0 0\nv 0.1 0 0\nv 0.2 0 0\nf 1 2 3\nf 1 3 2\n".encode()
    cases.append(("zero-area faces only", ["--object", str(_write(folder, "flat.obj", flat))]))
    tri = _write(folder, "tri.obj", b"v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nf 1 2 3\n")
    cases.append(("one triangle", ["--object", str(tri)]))
    cases.append(("empty file", ["--object", str(_write(folder, "empty.obj", b""))]))
    cases.append(("no such file", ["--object", str(folder / "missing.obj")]))
    taken = _write(folder, "taken", b"mine")
    junk = _write(folder, "MANO_RIGHT.pkl", b"\x80\x02" + rng.bytes(3000))
    (folder / "no_weights").mkdir()
    cases += [
        ("--num-grasps 0", ["--num-grasps", "0"]), ("--num-grasps -3", ["--num-grasps", "-3"]),
        ("--candidates 0", ["--candidates", "0"]), ("--refine.steps -1", ["--refine.steps", "-1"]),
        ("--num-points 0", ["--num-points", "0"]), ("--out is a file", ["--out", str(taken)]),
        ("--hand junk pickle", ["--hand", str(junk)]), ("--hand missing", ["--hand", str(folder / "nope.pkl")]),
        ("--checkpoint without weights", ["--checkpoint", str(folder / "no_weights")]),
        ("--units furlongs", ["--units", "furlongs"]), ("--refine.mode bogus", ["--refine.mode", "bogus"]),
    ]  # fmt: skip
    return cases


def test_cli_fuzz_every_case_ends_in_output_or_one_line(tmp_path) -> None:
    if sys.platform != "linux":
        pytest.skip("the memory limit uses Linux's RLIMIT_AS")
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    cases = _cases(inputs)
    assert len(cases) >= 40
    outcomes = {}
    for i, (name, extra) in enumerate(cases):
        out = tmp_path / f"out{i}"
        args = [*FAST, "--out", str(out), *extra]
        cmd = [sys.executable, "-m", "c2g_core.scripts.main", "generate", *args]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False, preexec_fn=_limit_memory,
                              env={**os.environ, "OMP_NUM_THREADS": "1"})  # fmt: skip
        assert "Traceback" not in proc.stderr, f"{name}: {proc.stderr[-3000:]}"
        if proc.returncode == 0:
            summary = json.loads((out / "summary.json").read_text())
            assert len(summary["grasps"]) == 1 and (out / "grasps.npz").is_file() and (out / "object.obj").is_file()
            assert sorted(p.name for p in out.glob("grasp_*.ply")) == ["grasp_000.ply"]
            outcomes[name] = "output"
        else:
            assert proc.returncode == 2, f"{name}: exit {proc.returncode}: {proc.stderr[-3000:]}"
            if "╭" in proc.stderr:  # tyro's own usage error: the option, the allowed values, --help
                assert extra[0] in proc.stderr and "--help" in proc.stderr, f"{name}: {proc.stderr[-3000:]}"
                outcomes[name] = "usage error naming " + extra[0]
                continue
            errors = [ln for ln in proc.stderr.strip().splitlines() if "error" in ln]
            assert len(errors) == 1, f"{name}: {proc.stderr[-3000:]}"
            assert not out.exists() or not any(out.iterdir()), f"{name}: left {list(out.iterdir())}"
            outcomes[name] = errors[0].split("error:", 1)[-1].strip().replace(str(tmp_path), "TMP")[:300]
    assert outcomes["mug in mm with --units mm"] == "output"
    assert "--units mm" in outcomes["mug ×1000, no --units"]
    assert "not a MANO pickle" in outcomes["--hand junk pickle"]
    report = Path(os.environ.get("C2G_FUZZ_REPORT", tmp_path / "fuzz.json"))
    report.write_text(json.dumps(outcomes, indent=1, ensure_ascii=False))
