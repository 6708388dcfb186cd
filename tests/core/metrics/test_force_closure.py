"""Ferrari–Canny ε on hand-made contact sets, the hull distance vs known polytopes, contact extraction."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
import trimesh

from c2g_core.metrics import (
    ForceClosureConfig,
    contact_wrenches,
    ferrari_canny_epsilon,
    grasp_contacts,
    grasp_epsilons,
    wrench_hull_epsilon,
)
from tests.core.metrics.conftest import sphere


def _support_upper_bound(w: np.ndarray, num_dirs: int = 20000, seed: int = 0) -> float:
    """Slow bound: ε = min over unit u of max_i u·w_i, so sampled directions bound it from above."""
    u = np.random.default_rng(seed).normal(size=(num_dirs, w.shape[1]))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    return float((u @ w.T).max(axis=1).min())


def test_hull_distance_of_known_polytopes():
    cube = np.array(list(itertools.product((-1.0, 1.0), repeat=6)))
    assert wrench_hull_epsilon(cube) == pytest.approx(1.0, abs=1e-6)
    cross = np.concatenate([np.eye(6), -np.eye(6)])
    assert wrench_hull_epsilon(cross) == pytest.approx(1 / np.sqrt(6), abs=1e-6)
    assert wrench_hull_epsilon(cube + 1.5) == 0.0  # origin outside
    assert wrench_hull_epsilon(cube[:, :5]) == pytest.approx(1.0, abs=1e-6)  # any dimension
    flat = cube.copy()
    flat[:, 5] = 0.0
    assert wrench_hull_epsilon(flat) == 0.0  # no 6-D interior


def _opposing(mu: float, torsion: float = 0.0) -> float:
    pts = np.array([[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]])
    normals = -pts / 0.03  # inward
    return ferrari_canny_epsilon(pts, normals, friction=mu, torsion_m=torsion)


def test_two_opposing_contacts():
    # Hard point contacts cannot resist torque about the line through them: no 6-D closure.
    assert _opposing(0.5) == 0.0
    assert _opposing(0.0) == 0.0
    # Soft fingers (torsional friction) close it, and only with tangential friction.
    assert _opposing(0.5, torsion=0.005) > 0.0
    assert _opposing(0.0, torsion=0.005) == 0.0


def test_single_contact_is_zero():
    assert ferrari_canny_epsilon(np.array([[0.0, 0.0, 0.03]]), np.array([[0.0, 0.0, -1.0]]), friction=0.8) == 0.0
    assert ferrari_canny_epsilon(np.zeros((0, 3)), np.zeros((0, 3))) == 0.0


def _disc(mu: float, n: int = 3) -> tuple[float, np.ndarray]:
    ang = 2 * np.pi * np.arange(n) / n
    pts = 0.03 * np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], axis=1)
    normals = -pts / 0.03
    return ferrari_canny_epsilon(pts, normals, friction=mu), contact_wrenches(pts, normals, friction=mu)


def test_three_contacts_on_equator():
    eps, w = _disc(0.5)
    assert eps > 0.0
    assert eps <= _support_upper_bound(w) + 1e-9
    assert _disc(0.0)[0] == 0.0
    # More friction, more contacts: a larger resisted wrench.
    assert _disc(1.0)[0] > eps
    assert _disc(0.5, n=6)[0] > eps


def test_invariance_to_torque_scale_choice():
    eps_default, _ = _disc(0.5)
    pts = 0.03 * np.array([[1.0, 0, 0], [-0.5, np.sqrt(3) / 2, 0], [-0.5, -np.sqrt(3) / 2, 0]])
    # The default torque length is the largest contact distance from the centre (0.03 here).
    assert ferrari_canny_epsilon(pts, -pts / 0.03, 0.5, torque_length_m=0.03) == pytest.approx(eps_default)
    shifted = ferrari_canny_epsilon(pts + 0.1, -pts / 0.03, 0.5, centre=np.full(3, 0.1))
    assert shifted == pytest.approx(eps_default, abs=1e-9)


def _brute_contacts(obj_v, obj_f, hand_v, labels, threshold):
    """Loop reference: per label, the vertex with the smallest |sdf| among sdf <= threshold."""
    mesh = trimesh.Trimesh(obj_v, obj_f, process=False)
    inside = mesh.contains(hand_v)
    tris = obj_v[obj_f]
    out = {}
    for i, p in enumerate(hand_v):
        c = trimesh.triangles.closest_point(tris, np.repeat(p[None], len(tris), axis=0))
        d = np.linalg.norm(c - p, axis=1)
        j = int(np.argmin(d))
        sdf = -d[j] if inside[i] else d[j]
        if sdf <= threshold and (labels[i] not in out or abs(sdf) < abs(out[labels[i]][1])):
            out[labels[i]] = (i, sdf, c[j])
    return out


def test_grasp_contacts_vs_loop_and_epsilon():
    obj_v, obj_f = sphere(0.03)
    rng = np.random.default_rng(3)
    dirs = rng.normal(size=(60, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    radii = 0.03 + rng.uniform(-0.003, 0.008, size=60)
    hand_v = dirs * radii[:, None]
    labels = np.arange(60) % 6
    c = grasp_contacts((obj_v, obj_f), hand_v, labels, threshold_m=0.004)
    ref = _brute_contacts(obj_v, obj_f, hand_v, labels, 0.004)
    assert sorted(ref) == c.labels.tolist()
    for k, lab in enumerate(c.labels):
        i, sdf, point = ref[int(lab)]
        assert c.vertex_ids[k] == i
        assert c.distances[k] == pytest.approx(sdf, abs=1e-9)
        np.testing.assert_allclose(c.points[k], point, atol=1e-9)
    # Inward normals of the facetted sphere point roughly to the centre.
    assert np.all((c.normals * -c.points / np.linalg.norm(c.points, axis=1, keepdims=True)).sum(1) > 0.99)
    assert np.linalg.norm(c.centre) < 1e-3 and c.radius == pytest.approx(0.03, rel=1e-3)
    eps = grasp_epsilons((obj_v, obj_f), hand_v[None], labels, ForceClosureConfig())
    direct = ferrari_canny_epsilon(c.points, c.normals, 0.5, 8, c.centre, c.radius)
    assert eps.shape == (1,) and eps[0] == pytest.approx(direct)


def test_no_contacts_far_hand():
    obj_v, obj_f = sphere(0.03)
    c = grasp_contacts((obj_v, obj_f), np.full((5, 3), 0.2), np.zeros(5, np.int64))
    assert c.points.shape == (0, 3) and c.normals.shape == (0, 3)
    assert ferrari_canny_epsilon(c.points, c.normals) == 0.0
