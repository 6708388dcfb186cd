"""Simulation displacement: resting on a tray, free fall, strict worst case, V-HACD cache, batching."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from c2g_core.metrics import (
    PreparedObject,
    SimConfig,
    prepare_object,
    simulation_displacement,
    simulation_displacements,
)
from tests.core.metrics.conftest import box

pybullet = pytest.importorskip("pybullet")

HALF = 0.02  # the object is a 4 cm cube centred at the origin
OBJ_V, OBJ_F = box((2 * HALF, 2 * HALF, 2 * HALF), (0.0, 0.0, 0.0))


def _tray(gap: float = 0.0005, z_offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """A static 12 × 12 × 0.6 cm slab whose top lies ``gap`` below the cube, fine enough to crop."""
    thick = 0.006
    return box((0.12, 0.12, thick), (0.0, 0.0, -HALF - gap - thick / 2 + z_offset), max_edge=0.01)


@pytest.fixture()
def cfg(tmp_path) -> SimConfig:
    return SimConfig(cache_dir=str(tmp_path / "vhacd"))


def test_free_fall_matches_half_g_t_squared(cfg):
    tray_v, tray_f = _tray(z_offset=-1.0)  # far below: cropped away entirely
    t = cfg.steps * cfg.dt
    expected_cm = 100 * 0.5 * cfg.gravity_m_s2 * t**2  # 10.4 cm
    sd = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, cfg)
    assert sd == pytest.approx(expected_cm, rel=0.05)
    uncropped = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, dataclasses.replace(cfg, crop_hand_faces_m=None))
    assert uncropped == pytest.approx(sd, abs=1e-6)


def test_object_resting_on_tray_moves_little(cfg):
    tray_v, tray_f = _tray()
    sd = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, cfg)
    assert sd < 0.5
    full = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, dataclasses.replace(cfg, crop_hand_faces_m=None))
    assert full < 0.5
    # Gravity pulling the cube off the tray (+z) makes it fly away as in free fall.
    up = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, dataclasses.replace(cfg, gravity_dir=(0.0, 0.0, 1.0)))
    assert up > 9.0


def test_strict_worst_case_is_at_least_single_direction(cfg):
    tray_v, tray_f = _tray()
    single = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, cfg)
    strict = simulation_displacement(OBJ_V, OBJ_F, tray_v, tray_f, dataclasses.replace(cfg, strict=True))
    assert strict >= single
    assert strict > 100.0  # +z for 1 s: the cube falls ~4.9 m away from the tray


def test_vhacd_cache_hit(cfg, monkeypatch):
    first = prepare_object((OBJ_V, OBJ_F), cfg)

    def _fail(*args, **kwargs):
        raise AssertionError("V-HACD ran again despite the cache")

    monkeypatch.setattr(pybullet, "vhacd", _fail)
    second = prepare_object((OBJ_V, OBJ_F), cfg)
    assert second.vhacd_path == first.vhacd_path
    assert second.vhacd_path.startswith(cfg.cache_dir)
    # A different mesh misses the cache (and would run V-HACD).
    with pytest.raises(AssertionError):
        prepare_object((OBJ_V * 1.1, OBJ_F), cfg)


def test_failure_reports_ten_cm(cfg, caplog):
    bogus = PreparedObject(vhacd_path="/nonexistent/x.obj", centre=(0.0, 0.0, 0.0), vertices=OBJ_V, faces=OBJ_F)
    tray_v, tray_f = _tray()
    with caplog.at_level("WARNING"):
        assert simulation_displacement(bogus, None, tray_v, tray_f, cfg) == 10.0
    assert "simulation failed" in caplog.text


def test_batched_matches_single_and_workers(cfg):
    tray_v, tray_f = _tray()
    far_v, _ = _tray(z_offset=-1.0)
    hands = np.stack([tray_v, far_v])
    single = [simulation_displacement(OBJ_V, OBJ_F, h, tray_f, cfg) for h in hands]
    batched = simulation_displacements((OBJ_V, OBJ_F), hands, tray_f, cfg)
    np.testing.assert_allclose(batched, single, atol=1e-9)
    parallel = simulation_displacements((OBJ_V, OBJ_F), hands, tray_f, cfg, workers=2)
    np.testing.assert_allclose(parallel, single, atol=1e-9)


def test_an_object_without_volume_is_refused_before_vhacd(cfg, caplog):
    """V-HACD never returns on a flat mesh: a triangle is refused at once, and a simulation of it reports failure."""
    tri_v = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.1, 0.05]])
    tri_f = np.array([[0, 1, 2]])
    with pytest.raises(ValueError, match="encloses no volume"):
        prepare_object((tri_v, tri_f), cfg)
    with pytest.raises(ValueError, match="encloses no volume"):  # four coplanar vertices are flat too
        prepare_object((np.array([[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]], float), tri_f), cfg)
    tray_v, tray_f = _tray()
    with caplog.at_level("WARNING"):
        assert simulation_displacement(tri_v, tri_f, tray_v, tray_f, cfg) == cfg.failure_cm
    assert prepare_object((OBJ_V, OBJ_F), cfg).vhacd_path  # a real volume still decomposes



def test_many_simulations_do_not_grow_the_process_and_repeat_exactly(cfg, monkeypatch):
    """pybullet keeps every vertex list it is given; the hand mesh goes into the same lists each time, so the runs
    of a synthesis worker (tens of thousands) do not pile up memory (fresh lists: about 140 MB over these 60 runs),
    and meshes of different sizes in turn still give each its own result."""
    from c2g_core.metrics.simulation import prepare_object, simulate_prepared

    def rss_mb() -> float:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[1]) * 4096 / 1e6

    fine = box((0.12, 0.12, 0.006), (0.0, 0.0, -HALF - 0.0035), max_edge=0.004)  # 5k vertices
    coarse = _tray()
    assert len(fine[0]) > 5000 > len(coarse[0])
    prepared = prepare_object((OBJ_V, OBJ_F), cfg)
    ref = [simulate_prepared(prepared, v, f, cfg) for v, f in (fine, coarse)]
    start = rss_mb()
    for _ in range(30):
        assert [simulate_prepared(prepared, v, f, cfg) for v, f in (fine, coarse)] == ref
    assert rss_mb() - start < 10.0

    class FreshLists:  # new lists every run, as pybullet was fed before: the same numbers
        def fill(self, vertices, faces):
            return vertices.tolist(), faces.reshape(-1).tolist()

    monkeypatch.setattr("c2g_core.metrics.simulation._mesh_lists", FreshLists())
    assert [simulate_prepared(prepared, v, f, cfg) for v, f in (fine, coarse)] == ref
