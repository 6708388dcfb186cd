"""check_grasps: the evaluation's per-grasp figures and the paper's success rule, on a cube held by a tray."""

from __future__ import annotations

import numpy as np
import pytest

from c2g_core.metrics import SimConfig, check_grasps, measure_penetration
from tests.core.metrics.conftest import box

pytest.importorskip("pybullet")

CUBE_V, CUBE_F = box((0.04, 0.04, 0.04), (0.0, 0.0, 0.0))


def _slab(top_z: float) -> np.ndarray:
    """Vertices of a 12 × 12 × 0.6 cm slab whose top face is at ``top_z`` (faces: ``_SLAB_F``)."""
    v, _ = box((0.12, 0.12, 0.006), (0.0, 0.0, top_z - 0.003), max_edge=0.01)
    return v


_SLAB_F = box((0.12, 0.12, 0.006), (0.0, 0.0, 0.0), max_edge=0.01)[1]


def test_a_tray_under_the_cube_holds_one_far_below_lets_it_fall_one_inside_fails_on_volume(tmp_path) -> None:
    hands = np.stack([_slab(-0.0205), _slab(-1.0), _slab(0.0215)])  # just under, 1 m under, through the top
    checks = check_grasps((CUBE_V, CUBE_F), hands, _SLAB_F, sim=SimConfig(cache_dir=str(tmp_path)))
    assert len(checks) == 3 and checks.sd_cm is not None and checks.success is not None
    assert checks.in_contact.tolist() == [True, False, True]
    pen = measure_penetration((CUBE_V, CUBE_F), hands, _SLAB_F)
    np.testing.assert_allclose(checks.vol_cm3, pen.vol_cm3)
    np.testing.assert_allclose(checks.depth_cm, pen.depth_cm)
    assert checks.vol_cm3[0] == 0.0 and checks.vol_cm3[2] > 5.0
    assert checks.sd_cm[0] < 0.5 and checks.sd_cm[1] > 9.0  # resting vs free fall over 35 steps
    assert checks.success.tolist() == [True, False, False]
    assert checks.hold_rate is not None and checks.runs == 8
    assert checks.hold_rate[0] == 1.0 and checks.hold_rate[1] == 0.0  # every perturbed run agrees on these two
    assert checks.success_robust.tolist()[:2] == [True, False] and not checks.success_robust[2]  # 2: volume
    assert "→ holds · holds in 8 of 8 perturbed simulations" in checks.describe(0)
    assert "fails (SD ≥ 2 cm) · holds in 0 of 8" in checks.describe(1)
    assert "Vol ≥ 5 cm³" in checks.describe(2)
    assert checks.gsr_pct == pytest.approx(100 / 3) and checks.rgsr_pct == pytest.approx(100 / 3)
    assert checks.egsr_pct == pytest.approx(100 / 3)
    rec = checks.record(0)
    assert rec["success"] and rec["success_robust"] and rec["hold_rate"] == 1.0 and rec["sd_cm"] < 0.5
    assert checks.summary()["perturbed_runs"] == 8


def test_robust_off_keeps_the_single_run_only(tmp_path) -> None:
    checks = check_grasps((CUBE_V, CUBE_F), _slab(-0.0205)[None], _SLAB_F, sim=SimConfig(cache_dir=str(tmp_path)),
                          robust=None)  # fmt: skip
    assert checks.sd_cm is not None and checks.hold_rate is None and checks.success_robust is None
    assert checks.describe(0).endswith("→ holds") and "hold_rate" not in checks.record(0)


def test_without_simulation_there_is_no_verdict() -> None:
    checks = check_grasps((CUBE_V, CUBE_F), _slab(-0.0205)[None], _SLAB_F, simulate=False)
    assert checks.sd_cm is None and checks.success is None and checks.hold_rate is None
    assert checks.describe(0) == "Vol 0.00 cm³ · depth 0.00 cm · touches"
    assert checks.summary() == {"num_grasps": 1}
