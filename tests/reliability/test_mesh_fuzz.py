"""Fuzz ``load_object`` with ≥ 1,000 generated hostile files, and load a 10^6-face mesh within bounded time and memory.

Every input must end in a usable ``ObjectMesh`` (finite samples and normals; watertight, or marked ``repaired`` with a
warning) or in one ``ObjectLoadError`` with a message: never another exception, never a hang (5 s per input, enforced
with a timer signal), never a NaN. The hypothesis run is derandomized (the same inputs on every run).
"""

from __future__ import annotations

import collections
import itertools
import json
import signal
import subprocess
import sys
import textwrap
import time
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings

from c2g_core.geometry.objects import MAX_FACES, ObjectLoadError, ObjectMesh, load_object
from tests.reliability.mesh_inputs import STRATEGIES, MeshInput, bad_mesh_inputs

NUM_EXAMPLES = 1100
"""Inputs the property test draws (the issue asks for at least 1,000)."""
PER_INPUT_S = 5.0
NUM_POINTS = 64


class _Timeout(BaseException):
    """Raised by the timer signal; a BaseException so that no ``except Exception`` in the loader swallows it."""


def _on_alarm(signum, frame):
    raise _Timeout


def check_one(case: MeshInput, path: Path) -> str:
    """Load one input and check the contract; returns 'mesh' or 'error'."""
    path.write_bytes(case.data)
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, PER_INPUT_S)
    t0 = time.perf_counter()
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            try:
                obj = load_object(path, units=case.units, num_points=NUM_POINTS)
            except ObjectLoadError as err:
                assert str(err).strip(), "an ObjectLoadError needs a message"
                return "error"
    except _Timeout:
        pytest.fail(f"{case.kind}: load_object took more than {PER_INPUT_S} s on {path}")
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert time.perf_counter() - t0 < PER_INPUT_S
    assert isinstance(obj, ObjectMesh)
    assert obj.points.shape == (NUM_POINTS, 3) and obj.normals.shape == (NUM_POINTS, 3)
    for name in ("points", "normals", "vertices", "T_file_obj"):
        assert np.isfinite(getattr(obj, name)).all(), f"{case.kind}: non-finite {name}"
    np.testing.assert_allclose(np.linalg.norm(obj.normals, axis=1), 1.0, atol=1e-4)
    assert len(obj.faces) > 0 and obj.faces.min() >= 0 and obj.faces.max() < len(obj.vertices)
    assert np.isfinite(obj.extents).all() and obj.extents.max() > 0
    assert obj.watertight or obj.repaired, f"{case.kind}: an open mesh was returned without being marked repaired"
    if obj.repaired:
        user = [w for w in caught if issubclass(w.category, UserWarning)]
        assert user, f"{case.kind}: the mesh was repaired without a warning"
    return "mesh"


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # numpy overflow chatter while building NaN/1e30 inputs
def test_fuzzed_inputs_end_in_a_mesh_or_one_clear_error(tmp_path) -> None:
    counter = itertools.count()
    tally: collections.Counter[tuple[str, str]] = collections.Counter()

    @settings(max_examples=NUM_EXAMPLES, deadline=None, derandomize=True, database=None,
              suppress_health_check=list(HealthCheck))  # fmt: skip
    @given(case=bad_mesh_inputs)
    def check(case: MeshInput) -> None:
        suffix = f".{case.suffix}" if case.suffix else ""
        tally[case.kind, check_one(case, tmp_path / f"in_{next(counter):05d}{suffix}")] += 1

    check()
    total = sum(tally.values())
    print("fuzzed inputs:", total, json.dumps({f"{k}/{r}": n for (k, r), n in sorted(tally.items())}))
    assert total >= 1000
    kinds = {k for k, _ in tally}
    assert kinds == set(STRATEGIES), f"strategies never drawn: {set(STRATEGIES) - kinds}"


def test_wrong_and_missing_paths_are_clear_errors(tmp_path) -> None:
    for bad in (tmp_path / "missing.obj", tmp_path, "no-such-bundled-object", ""):
        with pytest.raises(ObjectLoadError):
            load_object(bad)


# ---------------------------------------------------------------------- one very large mesh
def write_sphere_stl(path: Path, n_lat: int = 500, n_lon: int = 1000, r: float = 0.05) -> int:
    """Write a closed UV sphere of ``2 n_lat n_lon`` triangles as binary STL (10^6 by default); returns the count."""
    th = np.linspace(0, np.pi, n_lat + 1)
    ph = np.linspace(0, 2 * np.pi, n_lon + 1)[:-1]
    T, P = np.meshgrid(th, ph, indexing="ij")
    V = np.stack([r * np.sin(T) * np.cos(P), r * np.sin(T) * np.sin(P), r * np.cos(T)], -1)
    i, j = np.arange(n_lat)[:, None], np.arange(n_lon)[None, :]
    j1 = (j + 1) % n_lon
    a, b, c, d = V[i, j], V[i + 1, j], V[i + 1, j1], V[i, j1]
    tris = np.concatenate([np.stack([a, b, c], -2).reshape(-1, 3, 3), np.stack([a, c, d], -2).reshape(-1, 3, 3)])
    rec = np.zeros(len(tris), np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("attr", "<u2")]))
    rec["v"] = tris
    with open(path, "wb") as f:
        f.write(b"\0" * 80 + np.uint32(len(tris)).tobytes() + rec.tobytes())
    return len(tris)


_LOAD_SCRIPT = textwrap.dedent("""
    import json, resource, sys, time, warnings
    import numpy as np
    from c2g_core.geometry.objects import load_object

    before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        obj = load_object(sys.argv[1], num_points=2048)
    print(json.dumps({
        "faces": len(obj.faces), "seconds": time.perf_counter() - t0,
        "rss_before_mb": before / 1024, "rss_peak_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "watertight": obj.watertight, "repaired": obj.repaired, "finite": bool(np.isfinite(obj.points).all()),
        "warnings": [str(w.message) for w in caught],
    }))
""")


def test_million_face_mesh_is_decimated_in_bounded_time_and_memory(tmp_path) -> None:
    path = tmp_path / "sphere_1M.stl"
    assert write_sphere_stl(path) == 1_000_000
    repo = Path(__file__).resolve().parents[2]
    cmd = [sys.executable, "-c", _LOAD_SCRIPT, str(path)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180, cwd=repo, check=False)
    assert proc.returncode == 0, proc.stderr[-3000:]
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    print("10^6-face load:", {k: v for k, v in res.items() if k != "warnings"})
    assert 0 < res["faces"] <= MAX_FACES and res["repaired"] and res["watertight"] and res["finite"]
    assert any("decimated" in w for w in res["warnings"])
    assert res["seconds"] < 90, "10^6 faces should load in well under a minute"
    assert res["rss_peak_mb"] - res["rss_before_mb"] < 1500, "the load itself should stay within 1.5 GB"
