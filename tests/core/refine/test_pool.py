"""Refining one batch in several processes gives each grasp the hand one process gives it."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from c2g_core.geometry import build_sdf_grid, compute_contact_map, load_object
from c2g_core.hand import default_hand
from c2g_core.hand.topology import INDEX, finger_pose_slice
from c2g_core.refine import RefineConfig, refine_grasp
from c2g_core.refine.pool import RefinePool, share_bounds
from c2g_core.structs import HandParams


def test_share_bounds_split_the_batch_into_contiguous_nearly_equal_shares() -> None:
    assert share_bounds(16, 2) == [(0, 8), (8, 16)]
    assert share_bounds(5, 2) == [(0, 3), (3, 5)]
    assert share_bounds(1, 4) == [(0, 1)]
    assert share_bounds(7, 3) == [(0, 3), (3, 5), (5, 7)]
    with pytest.raises(ValueError):
        share_bounds(0, 2)


@pytest.fixture(scope="module")
def batch():
    obj = load_object("sphere")
    sdf = build_sdf_grid(obj)
    hand = default_hand()
    points = torch.tensor(obj.points)[None]
    normals = torch.tensor(obj.normals)[None]
    hp = torch.zeros(1, 45)
    hp[0, finger_pose_slice(INDEX)] = torch.tensor([0, 0, 0.5] * 3)
    with torch.no_grad():
        tip = hand(torch.zeros(1, 3), hp).vertices[0, hand.tip_ids[1]]
    rng = np.random.default_rng(0)
    b = 5  # index tips 3–9 mm deep into the ball, a little turned
    go = torch.tensor(rng.normal(0, 0.05, (b, 3)), dtype=torch.float32)
    depth = torch.tensor(rng.uniform(0.021, 0.027, b), dtype=torch.float32)
    transl = torch.stack([torch.tensor([0.0, float(d), 0.0]) - tip for d in depth])
    params = HandParams(go, hp.expand(b, -1).clone(), transl)
    with torch.no_grad():
        verts = hand(params.global_orient, params.hand_pose, transl=params.transl).vertices
    contact = compute_contact_map(points.expand(b, -1, -1), verts)
    return hand, sdf, points.expand(b, -1, -1), normals.expand(b, -1, -1), params, contact


@pytest.mark.parametrize("mode", ["pap", "global"])
def test_two_processes_give_the_hands_of_one(batch, mode: str) -> None:
    hand, sdf, points, normals, params, contact = batch
    cfg = RefineConfig(steps=30, mode=mode, w_touch=2.0, w_hand_sdf=0.4)
    one = refine_grasp(hand, params, points, contact, sdf, cfg, normals=normals)
    pool = RefinePool(hand, 2)
    try:
        seen: list[tuple[int, int]] = []
        two = pool.refine(params, points, contact, sdf, dataclasses.replace(cfg, processes=2), normals=normals,
                          on_step=lambda s, p, t: seen.append((s, len(p))))  # fmt: skip
        again = pool.refine(params, points, contact, sdf, cfg, normals=normals)  # the helper is kept
    finally:
        pool.close()
    assert not torch.equal(one.params.hand_pose, params.hand_pose)  # the index finger was refined
    for res in (two, again):
        for k in ("global_orient", "hand_pose", "transl"):
            torch.testing.assert_close(getattr(res.params, k), getattr(one.params, k), atol=1e-7, rtol=0)
        assert torch.equal(res.active_blocks, one.active_blocks) and torch.equal(res.diverged, one.diverged)
        assert res.trajectory is None
    assert seen and {n for _, n in seen} == {3}  # progress from the caller's share, the first 3 of 5 grasps


def test_a_pool_needs_a_helper() -> None:
    with pytest.raises(ValueError, match="at least 2"):
        RefinePool(default_hand(), 1)
