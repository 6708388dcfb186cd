"""Ranking made grasps: under the volume bound first, then (when simulated) by hold rate, then by grip loss."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch

from c2g_core.data import store as gs
from c2g_core.data.export import pose_hands
from c2g_core.geometry import load_object
from c2g_core.geometry.objects import make_object_mesh
from c2g_core.hand import default_hand
from c2g_core.metrics.robust import PerturbConfig, draw_perturbations
from c2g_core.objects import build_recipe_mesh
from c2g_core.objects.catalog import read_catalog
from c2g_core.refine.ranking import RANK_PERTURB, GraspScores, RankConfig, rank_grasps, score_grasps

ROOT = Path(__file__).resolve().parents[3] / "assets" / "data" / "grasps"


def test_volume_bound_first_then_grip_then_index() -> None:
    scores = GraspScores(
        vol_cm3=np.array([6.0, 1.0, 4.9, 0.0, 5.0, 2.0]), grip=np.array([0.0, 0.5, 0.1, 0.5, 0.2, 0.9])
    )
    assert rank_grasps(scores).tolist() == [2, 1, 3, 5, 0, 4]
    assert rank_grasps(scores, RankConfig(vol_bound_cm3=100.0)).tolist() == [0, 2, 4, 1, 3, 5]
    held = scores._replace(hold_rate=np.array([1.0, 0.5, 0.0, 1.0, 1.0, 0.5]))
    assert rank_grasps(held).tolist() == [3, 1, 5, 2, 0, 4]  # under the bound: held in both runs, then half, then none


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


def test_a_simulation_ranking_prefers_the_hand_that_holds_and_draws_its_own_runs() -> None:
    """A committed test grasp of the mug (held in all 16 runs of its re-judging) holds; 30 cm aside it does not."""
    cols = gs.load_split_grasps(ROOT, "test")
    row = np.flatnonzero((cols["object_id"] == "pb_mug") & (cols["hold_rate"] == 1) & (cols["hold_rate_palm"] == 1))
    recipe = next(r for r in read_catalog()["test"] if r.object_id == "pb_mug")
    obj = make_object_mesh(build_recipe_mesh(recipe), "pb_mug", num_points=1024, seed=0)
    hand = default_hand()
    held = pose_hands(hand, cols, row[:1]).numpy()[0] - obj.T_file_obj[:3, 3]  # shards: the file's frame
    verts = np.stack([held + [0.3, 0.0, 0.0], held]).astype(np.float32)
    s = score_grasps(hand, obj, verts, RankConfig(by="simulation"))
    assert s.vol_cm3[0] == 0.0 and s.vol_cm3[1] < 5.0 and s.hold_rate is not None
    assert s.hold_rate.tolist() == [0.0, 1.0]
    assert rank_grasps(s).tolist() == [1, 0]
    assert score_grasps(hand, obj, verts).hold_rate is None  # RankConfig's default never simulates
    # the ranking's runs are not the evaluation's: another seed, and only the canonical decomposition
    assert RANK_PERTURB.seed != PerturbConfig().seed and len(RANK_PERTURB.vhacd_variants) == 1
    # fewer runs are the first runs of the same seed (--rank-runs 2 is the ranking of before 2026-12-22)
    two = draw_perturbations(dataclasses.replace(RANK_PERTURB, runs=2))
    assert two == draw_perturbations(RANK_PERTURB)[:2] and {pt.crop_index for pt in two} == {0, 1}


def test_ranking_starts_a_pool_only_when_asked_and_worth_it() -> None:
    import os

    from c2g_core.refine.ranking import MAX_AUTO_WORKERS, MIN_POOL_HANDS, ranking_workers

    assert ranking_workers(RankConfig(), 1000) == 0  # the library default: in this process, safe in any script
    assert ranking_workers(RankConfig(workers=3), 2) == 3  # an explicit count is kept
    auto = RankConfig(workers=None)
    assert ranking_workers(auto, MIN_POOL_HANDS - 1) == 0  # too few hands to pay for starting a pool
    assert ranking_workers(auto, MIN_POOL_HANDS) == min(MAX_AUTO_WORKERS, os.cpu_count() or 1)
