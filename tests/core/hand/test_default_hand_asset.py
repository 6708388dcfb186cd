"""Checks on the committed default hand ``assets/hand/default_hand.npz`` (numpy + trimesh only).

The file is made by ``tools/convert_anny_hand.py`` from the CC0 MakeHuman hand in ``anny``; these
tests need neither anny nor the tool, only the committed asset.
"""

from __future__ import annotations

from collections import deque
from pathlib import Path

import numpy as np
import pytest
import trimesh

ASSET = Path(__file__).resolve().parents[3] / "assets" / "hand" / "default_hand.npz"
PARENTS = [-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]
# Part ids 1..5 (thumb, index, middle, ring, pinky) -> MANO joint chains.
CHAINS = {1: (13, 14, 15), 2: (1, 2, 3), 3: (4, 5, 6), 4: (10, 11, 12), 5: (7, 8, 9)}
EXPECTED = {
    "v_template": (np.float32, None, 3),
    "f": (np.int64, None, 3),
    "J_regressor": (np.float32, 16, None),
    "J": (np.float32, 16, 3),
    "weights": (np.float32, None, 16),
    "kintree_table": (np.int64, 2, 16),
    "shapedirs": (np.float32, None, 3, 10),
    "posedirs": (np.float32, None, 3, 135),
    "hands_components": (np.float32, 45, 45),
    "hands_mean": (np.float32, 45),
    "parts": (np.int8, None),
    "tip_vertex_ids": (np.int64, 5),
}
STRINGS = {"side", "units", "source", "licence"}


@pytest.fixture(scope="module")
def hand() -> dict[str, np.ndarray]:
    with np.load(ASSET, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


@pytest.fixture(scope="module")
def mesh(hand: dict[str, np.ndarray]) -> trimesh.Trimesh:
    return trimesh.Trimesh(hand["v_template"].astype(np.float64), hand["f"], process=False)


def _rodrigues(r: np.ndarray) -> np.ndarray:
    angle = np.linalg.norm(r)
    if angle == 0.0:
        return np.eye(3)
    k = r / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def _lbs(hand: dict[str, np.ndarray], pose: np.ndarray) -> np.ndarray:
    """Plain MANO LBS (no shape or pose blend shapes): pose (16, 3) axis-angle -> (V, 3)."""
    v = hand["v_template"].astype(np.float64)
    J = hand["J_regressor"].astype(np.float64) @ v
    parents = hand["kintree_table"][0]
    G = np.zeros((16, 4, 4))
    for j in range(16):
        T = np.eye(4)
        T[:3, :3] = _rodrigues(pose[j])
        T[:3, 3] = J[j] - (J[parents[j]] if parents[j] >= 0 else 0.0)
        G[j] = T if parents[j] < 0 else G[parents[j]] @ T
    A = G.copy()
    A[:, :3, 3] -= np.einsum("jab,jb->ja", G[:, :3, :3], J)  # remove the rest joint
    T_v = np.einsum("vj,jab->vab", hand["weights"].astype(np.float64), A)
    return np.einsum("vab,vb->va", T_v[:, :3, :3], v) + T_v[:, :3, 3]


def _components(mask: np.ndarray, faces: np.ndarray) -> int:
    """Number of connected components of the vertices in mask (edges of faces inside mask)."""
    edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edges = edges[mask[edges].all(1)]
    nbrs: dict[int, list[int]] = {int(v): [] for v in np.flatnonzero(mask)}
    for a, b in edges.tolist():
        nbrs[a].append(b)
        nbrs[b].append(a)
    seen: set[int] = set()
    count = 0
    for start in nbrs:
        if start in seen:
            continue
        count += 1
        seen.add(start)
        queue = deque([start])
        while queue:
            for n in nbrs[queue.popleft()]:
                if n not in seen:
                    seen.add(n)
                    queue.append(n)
    return count


def test_file_is_small_and_pickle_free() -> None:
    assert ASSET.stat().st_size < 2 * 1024 * 1024
    with np.load(ASSET, allow_pickle=False) as data:
        assert set(data.files) == set(EXPECTED) | STRINGS
        for key in data.files:
            assert data[key].dtype != object


def test_shapes_and_dtypes(hand: dict[str, np.ndarray]) -> None:
    num_verts = hand["v_template"].shape[0]
    for key, (dtype, *shape) in EXPECTED.items():
        want = tuple(num_verts if s is None and key != "f" else s for s in shape)
        got = hand[key].shape
        assert hand[key].dtype == dtype, key
        assert len(got) == len(want), key
        assert all(w is None or g == w for g, w in zip(got, want)), (key, got, want)
    assert hand["f"].min() >= 0 and hand["f"].max() < num_verts


def test_metadata_strings(hand: dict[str, np.ndarray]) -> None:
    for key in STRINGS:
        assert hand[key].dtype.kind == "U" and hand[key].shape == ()
    assert str(hand["side"]) == "right"
    assert str(hand["units"]) == "m"
    assert str(hand["licence"]) == "CC0-1.0"
    assert "MakeHuman" in str(hand["source"]) and "convert_anny_hand.py" in str(hand["source"])


def test_mano_placeholders(hand: dict[str, np.ndarray]) -> None:
    assert not hand["shapedirs"].any() and not hand["posedirs"].any()
    np.testing.assert_array_equal(hand["hands_components"], np.eye(45))
    assert not hand["hands_mean"].any()
    np.testing.assert_array_equal(hand["kintree_table"][0], PARENTS)
    np.testing.assert_array_equal(hand["kintree_table"][1], np.arange(16))


def test_mesh_is_closed_and_outward(mesh: trimesh.Trimesh) -> None:
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.euler_number == 2
    assert mesh.volume > 0  # outward normals
    assert 150e-6 < mesh.volume < 500e-6  # a hand is a few hundred cm^3


def test_weights(hand: dict[str, np.ndarray]) -> None:
    w = hand["weights"]
    assert (w >= 0).all()
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-5)
    assert (w.argmax(0) >= 0).all() and (w.max(0) > 0.5).all()  # every joint drives some skin


def test_regressor_reproduces_joints(hand: dict[str, np.ndarray]) -> None:
    reg = hand["J_regressor"].astype(np.float64)
    np.testing.assert_allclose(reg.sum(1), 1.0, atol=1e-5)
    J = reg @ hand["v_template"].astype(np.float64)
    np.testing.assert_allclose(J, hand["J"], atol=1e-6)


def test_hand_length(hand: dict[str, np.ndarray]) -> None:
    middle_tip = hand["v_template"][hand["tip_vertex_ids"][2]]
    length = np.linalg.norm(middle_tip - hand["J"][0])
    assert 0.170 <= length <= 0.200


def test_mano_frame(hand: dict[str, np.ndarray]) -> None:
    J, v = hand["J"], hand["v_template"]
    tips = v[hand["tip_vertex_ids"]]  # thumb, index, middle, ring, pinky
    assert (tips[1:, 0] < J[0, 0] - 0.12).all()  # fingers point to -x
    assert (tips[:, 2][:-1] > tips[:, 2][1:]).all()  # thumb +z ... pinky -z
    assert J[13, 1] < J[0, 1] + 1e-3 and tips[0, 1] < J[0, 1]  # thumb sits palmar (-y)
    # Flat hand: the long fingers' joints lie in one plane with the wrist (|y| of a few mm).
    assert np.abs(J[:13, 1]).max() < 0.005


def test_parts(hand: dict[str, np.ndarray]) -> None:
    parts, f = hand["parts"], hand["f"]
    assert set(np.unique(parts)) == set(range(6))
    for p in range(6):
        assert _components(parts == p, f) == 1, f"part {p} is not connected"
        assert (parts == p).sum() > 100
    for i, tip in enumerate(hand["tip_vertex_ids"]):
        assert parts[tip] == i + 1


def test_tips_are_distal(hand: dict[str, np.ndarray]) -> None:
    v, J = hand["v_template"], hand["J"]
    for i, tip in enumerate(hand["tip_vertex_ids"]):
        _, pip, dip = CHAINS[i + 1]
        axis = (J[dip] - J[pip]) / np.linalg.norm(J[dip] - J[pip])
        own = v[hand["parts"] == i + 1]
        assert (v[tip] - J[dip]) @ axis >= ((own - J[dip]) @ axis).max() - 1e-3


def test_zero_pose_is_template(hand: dict[str, np.ndarray]) -> None:
    np.testing.assert_allclose(_lbs(hand, np.zeros((16, 3))), hand["v_template"], atol=1e-6)


def test_positive_z_flexion_curls_fingers_to_palm(
    hand: dict[str, np.ndarray], mesh: trimesh.Trimesh
) -> None:
    tips = hand["tip_vertex_ids"]
    rest = hand["v_template"].astype(np.float64)
    pose = np.zeros((16, 3))
    pose[[1, 2, 3]] = (0.0, 0.0, 0.5)  # index MCP/PIP/DIP
    posed = _lbs(hand, pose)
    assert posed[tips[1], 1] < rest[tips[1], 1] - 0.04  # index tip moves toward the palm (-y)
    np.testing.assert_allclose(posed[tips[2:]], rest[tips[2:]], atol=1e-9)  # others stay
    pose[[1, 2, 3]] = (0.0, 0.0, 1.2)  # a fist-like index: the tip ends below the palm
    assert _lbs(hand, pose)[tips[1], 1] < rest[tips[1], 1] - 0.01
    # All long fingers curled: the mesh keeps most of its volume (no collapse).
    pose[1:13] = (0.0, 0.0, 1.2)
    posed = _lbs(hand, pose)
    assert (posed[tips[1:], 1] < rest[tips[1:], 1] - 0.01).all()
    curled = trimesh.Trimesh(posed, hand["f"], process=False)
    assert curled.volume > 0.8 * mesh.volume


def test_thumb_flexion_about_negative_y(hand: dict[str, np.ndarray]) -> None:
    tip = hand["tip_vertex_ids"][0]
    rest = hand["v_template"].astype(np.float64)
    pose = np.zeros((16, 3))
    pose[[13, 14, 15]] = (0.0, -0.5, 0.0)
    posed = _lbs(hand, pose)
    assert posed[tip, 2] < rest[tip, 2] - 0.02  # the thumb swings across toward the fingers
