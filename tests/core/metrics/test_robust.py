"""The robust simulation test: verdicts on fixtures whose answer is known, determinism, seeds, early stop."""

from __future__ import annotations

import numpy as np
import pytest

from c2g_core.metrics import SimConfig
from c2g_core.metrics.robust import PerturbConfig, draw_perturbations, robust_displacements
from c2g_core.metrics.success import expected_success_rate, robust_success, robust_success_rate
from tests.core.metrics.conftest import box

pybullet = pytest.importorskip("pybullet")

HALF = 0.02  # a 4 cm cube centred at the origin
OBJ = box((2 * HALF, 2 * HALF, 2 * HALF), (0.0, 0.0, 0.0))
# The borderline tray sits 2.2 cm under the cube: the cube falls onto it and bounces back to about 2 cm below its
# start, so whether SD ends under the 2 cm bar depends on the perturbation. A 5 cm crop keeps the tray in the
# cropped runs too, so every run sees it.
BORDER_GAP_M = 0.022
BORDER = PerturbConfig(crop_variants=(0.05, None))


def _tray(gap: float) -> tuple[np.ndarray, np.ndarray]:
    """A static 12 × 12 × 0.6 cm slab whose top lies ``gap`` below the cube."""
    return box((0.12, 0.12, 0.006), (0.0, 0.0, -HALF - gap - 0.003), max_edge=0.01)


@pytest.fixture()
def sim(tmp_path) -> SimConfig:
    return SimConfig(cache_dir=str(tmp_path / "vhacd"))


def test_cube_on_tray_holds_in_every_perturbation(sim):
    tv, tf = _tray(0.0005)
    res = robust_displacements(OBJ, tv[None], tf, sim)
    assert res.hold_rate.tolist() == [1.0]
    assert res.runs_made.tolist() == [8]
    assert np.all(res.sd_runs_cm < 0.5)


def test_tray_far_below_drops_in_every_perturbation_and_stops_early(sim):
    tv, tf = _tray(1.0)
    res = robust_displacements(OBJ, tv[None], tf, sim)
    assert res.hold_rate.tolist() == [0.0]
    assert res.runs_made.tolist() == [3]  # three clear drops end the test
    assert np.all(res.sd_runs_cm[0, :3] > 10.0) and np.isnan(res.sd_runs_cm[0, 3:]).all()
    full = robust_displacements(OBJ, tv[None], tf, sim, PerturbConfig(early_stop_runs=0))
    assert full.runs_made.tolist() == [8] and full.hold_rate.tolist() == [0.0]


def test_borderline_case_lands_strictly_between(sim):
    tv, tf = _tray(BORDER_GAP_M)
    res = robust_displacements(OBJ, tv[None], tf, sim, BORDER)
    assert 0.0 < res.hold_rate[0] < 1.0
    assert np.all(np.abs(res.sd_runs_cm - 2.0) < 0.2)  # every run lands near the bar


def test_stopping_when_decided_keeps_every_verdict_and_a_holding_grasps_numbers(sim):
    import dataclasses

    tv, tf = _tray(BORDER_GAP_M)
    full = robust_displacements(OBJ, tv[None], tf, sim, BORDER)
    held = int(np.sum(full.sd_runs_cm < 2.0))
    assert 0 < held < 8  # the borderline grasp: some bars hold it and some drop it
    stopped_early = False
    for bar in (held / 8, (held + 1) / 8, 1.0, 0.0):  # just reached, just missed, the strictest, every grasp
        cfg = dataclasses.replace(BORDER, min_hold_rate=bar, stop_when_decided=True)
        res = robust_displacements(OBJ, tv[None], tf, sim, cfg)
        assert (res.hold_rate[0] >= bar) == (full.hold_rate[0] >= bar), bar
        if full.hold_rate[0] >= bar:
            np.testing.assert_array_equal(res.sd_runs_cm, full.sd_runs_cm)
        else:
            made = res.runs_made[0]
            dropped = ~(res.sd_runs_cm[0, :made] < 2.0)
            assert dropped[-1] and dropped.sum() == cfg.max_drops + 1  # it stopped at the first drop too many
            np.testing.assert_array_equal(res.sd_runs_cm[0, :made], full.sd_runs_cm[0, :made])
            stopped_early |= made < 8
    assert stopped_early
    assert [PerturbConfig(min_hold_rate=r).max_drops for r in (0.0, 0.5, 0.75, 0.8, 1.0)] == [8, 4, 2, 1, 0]


def test_same_seed_same_numbers_other_seed_other_draws(sim):
    tv, tf = _tray(BORDER_GAP_M)
    a = robust_displacements(OBJ, tv[None], tf, sim, BORDER)
    b = robust_displacements(OBJ, tv[None], tf, sim, BORDER)
    np.testing.assert_array_equal(a.sd_runs_cm, b.sd_runs_cm)
    assert draw_perturbations(PerturbConfig(seed=0)) == draw_perturbations(PerturbConfig(seed=0))
    other = draw_perturbations(PerturbConfig(seed=1))
    assert all(p.shift_m != q.shift_m for p, q in zip(draw_perturbations(PerturbConfig(seed=0)), other))


def test_perturbations_respect_their_bounds_and_balance_variants():
    cfg = PerturbConfig(runs=8)
    perts = draw_perturbations(cfg)
    assert max(np.linalg.norm(p.shift_m) for p in perts) <= cfg.max_shift_m + 1e-12
    angles = [2 * np.arccos(min(1.0, abs(p.quat_xyzw[3]))) for p in perts]
    assert max(angles) <= cfg.max_tilt_rad + 1e-9 and min(angles) >= 0.0
    combos = [(p.vhacd_index, p.crop_index) for p in perts]
    assert sorted(combos) == sorted([(0, 0), (1, 0), (0, 1), (1, 1)] * 2)
    assert {p.solver_iterations for p in perts} <= set(cfg.solver_iterations)


def test_workers_give_the_same_result(sim):
    hands = np.stack([_tray(0.0005)[0], _tray(BORDER_GAP_M)[0]])
    tf = _tray(0.0)[1]
    one = robust_displacements(OBJ, hands, tf, sim, BORDER)
    two = robust_displacements(OBJ, hands, tf, sim, BORDER, workers=2)
    np.testing.assert_array_equal(one.sd_runs_cm, two.sd_runs_cm)


def test_set_rates():
    vol = np.array([1.0, 1.0, 6.0, 2.0])
    rate = np.array([1.0, 0.5, 1.0, 0.25])
    assert expected_success_rate(vol, rate) == pytest.approx(100 * (1.0 + 0.5 + 0.0 + 0.25) / 4)
    assert robust_success(vol, rate).tolist() == [True, True, False, False]
    assert robust_success_rate(vol, rate, min_hold_rate=0.75) == pytest.approx(25.0)
    assert expected_success_rate(np.zeros(0), np.zeros(0)) == 0.0


def test_bad_config_is_refused():
    with pytest.raises(ValueError, match="runs"):
        PerturbConfig(runs=0)
    with pytest.raises(ValueError, match="min_hold_rate"):
        PerturbConfig(min_hold_rate=1.5)
