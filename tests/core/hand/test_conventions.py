"""Convention pins for the hand layer: template, joint order, flexion sign, parts, loaders, security."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest
import torch

from c2g_core.hand import HandModel, UnsafePickleError, default_hand, load_mano, read_mano_dict, write_mano_npz
from c2g_core.hand.topology import FINGER_PARTS, PALM, PARENTS, PART_JOINTS, finger_pose_slice
from tests.mano_fixtures import dense, make_synthetic_mano, write_chumpy_style_pickle


@pytest.fixture(scope="module")
def hand() -> HandModel:
    return default_hand()


def _zeros(b: int = 1) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.zeros(b, 3), torch.zeros(b, 45)


def test_zero_pose_gives_template(hand: HandModel) -> None:
    out = hand(*_zeros(2))
    torch.testing.assert_close(out.vertices[1], hand.v_template, atol=1e-6, rtol=0)
    torch.testing.assert_close(out.joints[0], hand.j_regressor @ hand.v_template, atol=1e-6, rtol=0)
    assert out.keypoints.shape == (2, 21, 3)
    torch.testing.assert_close(out.keypoints[0, 16:], hand.v_template[hand.tip_ids])


def test_joint_order_follows_fingers(hand: HandModel) -> None:
    j = hand(*_zeros()).joints[0]
    # Fingers point to −x and the thumb side is +z: index (1) is radial of middle (4), ring (10), pinky (7).
    assert j[1, 2] > j[4, 2] > j[10, 2] > j[7, 2]
    for chain in PART_JOINTS.values():
        assert j[chain[0], 0] > j[chain[1], 0] > j[chain[2], 0]  # proximal to distal along −x
    assert tuple(hand.parents) == PARENTS


@pytest.mark.parametrize("part", FINGER_PARTS)
def test_positive_z_flexion_curls_toward_palm(hand: HandModel, part: int) -> None:
    pose = torch.zeros(1, 45)
    tip = hand.tip_ids[FINGER_PARTS.index(part)]
    if part == FINGER_PARTS[0]:  # the thumb flexes about the palm normal (−y)
        pose[0, finger_pose_slice(part)] = torch.tensor([0, -0.5, 0] * 3)
    else:
        pose[0, finger_pose_slice(part)] = torch.tensor([0, 0, 0.6] * 3)
    v0 = hand(*_zeros()).vertices[0, tip]
    v1 = hand(torch.zeros(1, 3), pose).vertices[0, tip]
    palm_centre = hand.v_template[hand.parts == PALM].mean(0)
    assert (v1 - palm_centre).norm() < (v0 - palm_centre).norm() - 0.01
    if part != FINGER_PARTS[0]:
        assert v1[1] < v0[1] - 0.02  # tips move toward −y (palmar)


def test_global_rotation_pivots_about_wrist(hand: HandModel) -> None:
    go = torch.tensor([[0.3, -1.1, 0.7]])
    out = hand(go, torch.zeros(1, 45))
    torch.testing.assert_close(out.joints[0, 0], hand(*_zeros()).joints[0, 0], atol=1e-6, rtol=0)


def test_default_hand_data(hand: HandModel) -> None:
    assert hand.num_verts == hand.v_template.shape[0] != 778
    assert set(hand.parts.unique().tolist()) == set(range(6))
    for k, part in enumerate(FINGER_PARTS):
        assert hand.parts[hand.tip_ids[k]] == part
    assert len(hand.prior_ids) > 50 and (hand.parts[hand.prior_ids] != PALM).sum() > 40
    frames = hand.joint_frames
    torch.testing.assert_close(frames @ frames.transpose(1, 2), torch.eye(3).expand(16, 3, 3), atol=1e-5, rtol=0)


def test_joint_limit_penalty(hand: HandModel) -> None:
    pose = torch.zeros(3, 45)
    pose[1, finger_pose_slice(FINGER_PARTS[1])] = torch.tensor([0, 0, 1.0] * 3)  # natural flexion
    pose[2, finger_pose_slice(FINGER_PARTS[1])] = torch.tensor([0, 0, -1.0] * 3)  # hyper-extension
    pen = hand.joint_limit_penalty(pose)
    assert pen[0] == 0 and pen[1] == 0 and pen[2] > 0.1
    pose.requires_grad_(True)
    hand.joint_limit_penalty(pose).sum().backward()
    assert torch.isfinite(pose.grad).all()


def test_gradients_are_finite_at_zero_pose(hand: HandModel) -> None:
    go = torch.zeros(2, 3, requires_grad=True)
    hp = torch.zeros(2, 45, requires_grad=True)
    hand(go, hp).vertices.square().sum().backward()
    assert torch.isfinite(go.grad).all() and torch.isfinite(hp.grad).all()


def test_pickle_to_npz_round_trip(tmp_path) -> None:
    d = make_synthetic_mano(seed=5)
    pkl = tmp_path / "MANO_RIGHT.pkl"
    write_chumpy_style_pickle(d, pkl)
    loaded = read_mano_dict(pkl)
    for k, v in dense(d).items():
        if isinstance(v, np.ndarray):
            np.testing.assert_array_equal(loaded[k], v)
    npz = write_mano_npz(loaded, tmp_path / "mano.npz")
    a = load_mano(pkl, flat_hand_mean=False)
    b = load_mano(npz, flat_hand_mean=False)
    go, hp = torch.randn(2, 3), torch.randn(2, 45)
    torch.testing.assert_close(a(go, hp).vertices, b(go, hp).vertices)
    assert "chumpy" not in sys.modules



def test_malicious_pickle_is_refused(tmp_path) -> None:
    marker = tmp_path / "pwned"

    class Evil:
        def __reduce__(self):
            return (os.system, (f"touch {marker}",))

    path = tmp_path / "MANO_RIGHT.pkl"
    path.write_bytes(pickle.dumps({"v_template": Evil()}, protocol=2))
    with pytest.raises(UnsafePickleError, match="posix.system|os.system"):
        load_mano(path, flat_hand_mean=True)
    assert not marker.exists()


def test_convert_mano_cli(tmp_path) -> None:
    d = make_synthetic_mano(seed=6)
    pkl = tmp_path / "MANO_RIGHT.pkl"
    write_chumpy_style_pickle(d, pkl)
    out = tmp_path / "mano_right.npz"
    subprocess.run([sys.executable, "-m", "c2g_core.scripts.main", "convert-mano", str(pkl), str(out)], check=True)
    with np.load(out, allow_pickle=False) as z:
        np.testing.assert_array_equal(z["v_template"], d["v_template"])
