"""Posing stored grasps: shards hold the absolute articulation, whatever the hand's mean pose."""

from __future__ import annotations

import numpy as np
import torch

from c2g_core.data.export import pose_hands
from c2g_core.hand import load_mano
from tests.mano_fixtures import make_synthetic_mano, write_chumpy_style_pickle


def test_pose_hands_reads_absolute_poses_of_a_hand_with_a_mean(tmp_path) -> None:
    pkl = tmp_path / "MANO_RIGHT.pkl"
    write_chumpy_style_pickle(make_synthetic_mano(seed=3), pkl)
    hand = load_mano(pkl, flat_hand_mean=False)
    assert hand.hands_mean.abs().max() > 0.1  # the case a flat-mean hand would not catch
    gen = torch.Generator().manual_seed(0)
    go, rel, tr = torch.randn(3, 3, generator=gen), torch.randn(3, 45, generator=gen) * 0.3, torch.randn(3, 3) * 0.01
    cols = {"global_orient": go.numpy(), "hand_pose": hand.full_hand_pose(rel).numpy(), "transl": tr.numpy()}
    idx = np.array([2, 0])
    expected = hand(go[idx], rel[idx], transl=tr[idx]).vertices
    torch.testing.assert_close(pose_hands(hand, cols, idx), expected, atol=1e-6, rtol=0)
