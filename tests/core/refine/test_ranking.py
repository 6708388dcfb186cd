"""Ranking made grasps: under the volume bound first, then by grip loss; scores from the evaluation's metrics."""

from __future__ import annotations

import numpy as np
import torch

from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.refine.ranking import GraspScores, RankConfig, rank_grasps, score_grasps


def test_volume_bound_first_then_grip_then_index() -> None:
    scores = GraspScores(
        vol_cm3=np.array([6.0, 1.0, 4.9, 0.0, 5.0, 2.0]), grip=np.array([0.0, 0.5, 0.1, 0.5, 0.2, 0.9])
    )
    assert rank_grasps(scores).tolist() == [2, 1, 3, 5, 0, 4]
    assert rank_grasps(scores, RankConfig(vol_bound_cm3=100.0)).tolist() == [0, 2, 4, 1, 3, 5]


def test_scores_see_penetration_and_one_sided_contact() -> None:
    """A hand resting on top of the ball pushes one way (grip loss near 1); pushed 1.5 cm down it penetrates."""
    obj = load_object("sphere", num_points=1024)  # a solid 6 cm ball centred at the origin
    hand = default_hand()
    with torch.no_grad():
        rest = hand(torch.zeros(1, 3), torch.zeros(1, 45)).vertices[0]
    centre = rest.mean(0)
    base = rest - torch.tensor([float(centre[0]), float(centre[1]), float(rest[:, 2].min())])  # lowest vertex at 0
    on_top = base + torch.tensor([0.0, 0.0, 0.031])  # 1 mm above the ball
    pushed = base + torch.tensor([0.0, 0.0, 0.015])
    s = score_grasps(hand, obj, torch.stack([on_top, pushed]).numpy())
    assert s.vol_cm3.shape == (2,) and s.grip.shape == (2,)
    assert s.vol_cm3[0] == 0.0 and s.vol_cm3[1] > 1.0
    assert s.grip[0] > 0.7
