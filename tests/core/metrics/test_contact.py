"""Contact rate vs a per-vertex trimesh loop (closest point + contains), GraspTTA's definition."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from c2g_core.metrics import contact_rate, grasps_in_contact, min_signed_distance
from tests.core.metrics.conftest import sphere


def test_contact_rate_vs_loop():
    obj_v, obj_f = sphere(0.03)
    mesh = trimesh.Trimesh(obj_v, obj_f, process=False)
    rng = np.random.default_rng(0)
    # Eight "hands" of 40 points whose closest approach is -2, 1, 4, 4.9, 5.2, 6, 10, 30 mm.
    gaps = np.array([-0.002, 0.001, 0.004, 0.0049, 0.0052, 0.006, 0.01, 0.03])
    hands = []
    for g in gaps:
        d = rng.normal(size=(40, 3))
        d /= np.linalg.norm(d, axis=1, keepdims=True)
        r = 0.03 + g + rng.uniform(0.0, 0.02, size=40)
        r[0] = 0.03 + g
        d[0] = [0.0, 0.0, 1.0]  # a vertex of the icosphere: exact radial distance
        hands.append(d * r[:, None])
    hands = np.stack(hands)
    flags = grasps_in_contact((obj_v, obj_f), hands)
    ref = []
    for h in hands:
        _, dist, _ = trimesh.proximity.closest_point(mesh, h)
        exterior = (~mesh.contains(h)) & (dist > 0.005)
        ref.append(not exterior.all())
    np.testing.assert_array_equal(flags, ref)
    np.testing.assert_array_equal(flags, gaps <= 0.005)
    assert contact_rate((obj_v, obj_f), hands) == pytest.approx(100 * 4 / 8)
    msd = min_signed_distance((obj_v, obj_f), hands[:3])
    np.testing.assert_allclose(msd[1:], gaps[1:3], atol=1e-9)  # outside: the vertex is the closest point
    assert -0.002 <= msd[0] < -0.0019  # inside: a facet is closer than the vertex
    assert contact_rate((obj_v, obj_f), np.zeros((0, 4, 3))) == 0.0
