"""Penetration volume and depth vs the slow trimesh reference (voxelize + contains + closest_point)."""

from __future__ import annotations

import time

import numpy as np
import pytest
import torch
import trimesh

from c2g_core.metrics import (
    PenetrationConfig,
    measure_penetration,
    penetration_depth,
    voxelize_object,
)
from tests.core.metrics.conftest import box, sphere

PITCH = 0.005


def _reference_counts(obj_v, obj_f, hand_v, hand_f, pitch=PITCH) -> tuple[int, int]:
    """The peer code: trimesh shell voxels (and filled) tested with ``hand_mesh.contains``."""
    vox = trimesh.Trimesh(obj_v, obj_f, process=False).voxelized(pitch)
    hand = trimesh.Trimesh(hand_v, hand_f, process=False)
    shell = int(hand.contains(vox.points).sum())
    filled = int(hand.contains(vox.copy().fill().points).sum())
    return shell, filled


def _reference_depth_cm(obj_v, obj_f, hand_v) -> float:
    """GraspTTA: ray-parity inside test of hand vertices, then the max closest-point distance.

    The distance is brute force over every triangle (``trimesh.proximity.closest_point`` prunes
    candidates and can miss the closest triangle by tens of micrometres).
    """
    obj = trimesh.Trimesh(obj_v, obj_f, process=False)
    inside = obj.ray.contains_points(hand_v)
    if not inside.any():
        return 0.0
    tris = obj_v[obj_f]
    best = 0.0
    for p in hand_v[inside]:
        c = trimesh.triangles.closest_point(tris, np.repeat(p[None], len(tris), axis=0))
        best = max(best, float(np.linalg.norm(c - p, axis=1).min()))
    return 100.0 * best


def _cm3(count: int) -> float:
    return count * (PITCH * 100) ** 3


def test_box_into_sphere_matches_reference_and_geometry():
    obj_v, obj_f = sphere(0.03)
    depth = 0.0101  # the box face nearest the sphere centre lies ~1 cm inside it
    # Offsets keep the box faces off the voxel-centre grid (points on the surface are ties).
    hand_v, hand_f = box((0.04, 0.04, 0.04), (0.03 - depth + 0.02, 0.0013, -0.0007), max_edge=0.002)
    res = measure_penetration((obj_v, obj_f), hand_v[None], hand_f)
    shell, filled = _reference_counts(obj_v, obj_f, hand_v, hand_f)
    assert abs(res.vol_cm3[0] - _cm3(shell)) <= _cm3(1) + 1e-9
    assert abs(res.vol_filled_cm3[0] - _cm3(filled)) <= _cm3(1) + 1e-9
    assert res.vol_filled_cm3[0] > res.vol_cm3[0] > 0

    # Filled voxels cover the spherical cap π h² (3r − h) / 3 of the sphere, and their centres lie
    # within half a voxel diagonal of it, so the cap of the inflated sphere bounds them.
    def cap_cm3(r: float, h: float) -> float:
        return np.pi * h**2 * (3 * r - h) / 3

    grow = 100 * PITCH * np.sqrt(3) / 2
    assert cap_cm3(3.0, 1.01) < res.vol_filled_cm3[0] < cap_cm3(3.0 + grow, 1.01 + grow)
    assert res.depth_cm[0] == pytest.approx(_reference_depth_cm(obj_v, obj_f, hand_v), abs=1e-6)
    assert res.depth_cm[0] == pytest.approx(100 * depth, abs=0.05)  # faceted sphere


def test_no_overlap_is_zero():
    obj_v, obj_f = sphere(0.03)
    hand_v, hand_f = box((0.04, 0.04, 0.04), (0.08, 0.0, 0.0), max_edge=0.004)
    res = measure_penetration((obj_v, obj_f), hand_v[None], hand_f)
    assert res.vol_cm3[0] == 0 and res.vol_filled_cm3[0] == 0 and res.depth_cm[0] == 0


def test_hand_enclosing_object_counts_every_voxel():
    obj_v, obj_f = sphere(0.02)
    hand_v, hand_f = box((0.1, 0.1, 0.1), (0.0, 0.0, 0.0))
    vox = voxelize_object((obj_v, obj_f), PITCH)
    res = measure_penetration((obj_v, obj_f), hand_v[None], hand_f)
    assert res.vol_cm3[0] == pytest.approx(_cm3(len(vox.shell_points)))
    assert res.vol_filled_cm3[0] == pytest.approx(_cm3(len(vox.filled_points)))
    assert res.depth_cm[0] == 0  # box vertices (corners) are all outside the sphere


def test_posed_hand_into_mug_matches_reference(mug, mug_hands, hand):
    faces = hand.faces.numpy()
    res = measure_penetration(mug, mug_hands, hand.faces)
    assert res.vol_cm3[0] == 0 and res.depth_cm[0] == 0  # 3 mm away
    assert res.vol_cm3[-1] > 0 and res.depth_cm[-1] > 0
    for k in range(len(mug_hands)):
        shell, filled = _reference_counts(mug.vertices, mug.faces, mug_hands[k], faces)
        assert abs(res.vol_cm3[k] - _cm3(shell)) <= _cm3(1) + 1e-9, k
        assert abs(res.vol_filled_cm3[k] - _cm3(filled)) <= _cm3(1) + 1e-9, k
        assert res.depth_cm[k] == pytest.approx(_reference_depth_cm(mug.vertices, mug.faces, mug_hands[k]), abs=1e-6)


def test_depth_batch_shape_and_torch_input(mug, mug_hands, hand):
    d = penetration_depth(mug, mug_hands.reshape(2, 2, -1, 3))
    assert d.shape == (2, 2)
    res = measure_penetration(mug, torch.from_numpy(mug_hands).float(), hand.faces)
    np.testing.assert_allclose(res.depth_cm, d.reshape(-1), atol=1e-4)


def test_voxel_cache_and_pitch(mug):
    a = voxelize_object(mug, PITCH)
    assert voxelize_object(mug, PITCH) is a
    assert voxelize_object(a, PITCH) is a
    coarse = voxelize_object(a, 0.01)
    assert len(coarse.shell_points) < len(a.shell_points)
    assert measure_penetration(mug, np.zeros((0, 3, 3)), np.zeros((0, 3), np.int64)).vol_cm3.shape == (0,)


def test_faster_than_trimesh_reference(mug, mug_hands, hand):
    faces = hand.faces.numpy()
    measure_penetration(mug, mug_hands[:1], faces, PenetrationConfig())  # warm the voxel cache
    pts = voxelize_object(mug, PITCH).shell_points
    t0 = time.perf_counter()
    measure_penetration(mug, mug_hands, faces)
    fast = time.perf_counter() - t0
    t0 = time.perf_counter()
    for k in range(len(mug_hands)):
        trimesh.Trimesh(mug_hands[k], faces, process=False).contains(pts)
    slow = time.perf_counter() - t0
    assert fast < slow / 2, (fast, slow)  # measured ~10x on 2 cores; loose against machine load


def test_an_object_in_the_wrong_units_is_refused_before_any_grid_is_allocated() -> None:
    from c2g_core.errors import UserInputError
    from c2g_core.metrics.penetration import ObjectTooLargeError

    big_v, big_f = box((100.0, 100.0, 100.0), (0.0, 0.0, 0.0))  # a 10 cm cube read from a file in millimetres
    hand_v, hand_f = box((0.02, 0.02, 0.02), (0.0, 0.0, 0.0))
    with pytest.raises(ObjectTooLargeError, match="100 m across.*--units") as err:
        measure_penetration((big_v, big_f), hand_v[None], hand_f)
    assert isinstance(err.value, UserInputError)
