"""PAP / global refinement: masking, trajectory, batching, NaN safety."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from c2g_core.geometry import build_sdf_grid, compute_contact_map, load_object
from c2g_core.geometry.neighbour_list import NeighbourList
from c2g_core.hand import default_hand
from c2g_core.hand.topology import INDEX, PART_NAMES, finger_pose_slice
from c2g_core.losses.grip import grip_loss
from c2g_core.losses.touch import DEFAULT_TOUCH_M, part_gaps
from c2g_core.refine import RefineConfig, part_penetration, refine_grasp
from c2g_core.structs import HandParams

INDEX_PART = PART_NAMES.index("index")


@pytest.fixture(scope="module")
def scene():
    obj = load_object("sphere")  # a solid 6 cm ball centred at the origin
    sdf = build_sdf_grid(obj)
    hand = default_hand()
    points = torch.tensor(obj.points)[None]
    hp = torch.zeros(1, 45)
    hp[0, finger_pose_slice(INDEX)] = torch.tensor([0, 0, 0.5] * 3)
    with torch.no_grad():
        tip = hand(torch.zeros(1, 3), hp).vertices[0, hand.tip_ids[1]]
    # Index tip 6 mm deep into the ball's top; nothing else touches it.
    params = HandParams(torch.zeros(1, 3), hp, (torch.tensor([0.0, 0.024, 0.0]) - tip)[None])
    with torch.no_grad():
        verts = hand(params.global_orient, params.hand_pose, transl=params.transl).vertices
    contact = compute_contact_map(points, verts)
    return hand, sdf, points, params, contact


def test_pap_frees_only_the_penetrating_finger_and_freezes_the_rest_exactly(scene) -> None:
    hand, sdf, points, params, contact = scene
    pen = part_penetration(hand(params.global_orient, params.hand_pose, transl=params.transl).vertices, hand.parts, sdf)
    assert pen.counts[0, 2] > 0 and pen.counts[0].sum() == pen.counts[0, 2]  # only the index penetrates
    res = refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=200))
    assert res.active_blocks[0].tolist() == [False, False, False, True, False, False, False]
    sl = finger_pose_slice(INDEX)
    frozen = torch.ones(45, dtype=torch.bool)
    frozen[sl] = False
    assert torch.equal(res.params.global_orient, params.global_orient)
    assert torch.equal(res.params.transl, params.transl)
    assert torch.equal(res.params.hand_pose[:, frozen], params.hand_pose[:, frozen])
    assert not torch.equal(res.params.hand_pose[:, sl], params.hand_pose[:, sl])


def test_trajectory_record(scene) -> None:
    hand, sdf, points, params, contact = scene
    cfg = RefineConfig(steps=12, mode="global", w_hand_sdf=1.0)
    seen: list[int] = []
    res = refine_grasp(hand, params, points, contact, sdf, cfg, record=True, on_step=lambda s, p, t: seen.append(s))
    tr = res.trajectory
    assert tr is not None and tr.num_steps == 12 and seen == list(range(1, 13))
    assert tr.hand_pose.shape == (13, 1, 45) and tr.part_counts.shape == (13, 1, 6)
    assert tr.active_blocks.shape == (13, 1, 7) and tr.active_blocks.all()
    assert set(tr.losses) >= {"consistency", "penetration", "regulariser", "total"}
    torch.testing.assert_close(torch.tensor(tr.hand_pose[-1]), res.params.hand_pose)
    assert tr.losses["regulariser"][0, 0] < 1e-5 < tr.losses["regulariser"][-1, 0]
    # the hand leaves the object: fewer penetrating vertices than at the start
    assert tr.part_counts[-1].sum() < tr.part_counts[0].sum()


def test_batched_equals_one_by_one(scene) -> None:
    hand, sdf, points, params, contact = scene
    shifted = HandParams(params.global_orient, params.hand_pose, params.transl + torch.tensor([[0.0, 0.003, 0.0]]))
    batch = HandParams(*(torch.cat([getattr(params, k), getattr(shifted, k)]) for k in
                         ("global_orient", "hand_pose", "transl")))  # fmt: skip
    cfg = RefineConfig(steps=15, mode="global")
    both = refine_grasp(hand, batch, points.expand(2, -1, -1), contact.expand(2, -1), sdf, cfg)
    one = refine_grasp(hand, shifted, points, contact, sdf, cfg)
    torch.testing.assert_close(both.params.hand_pose[1:], one.params.hand_pose, atol=1e-6, rtol=0)
    torch.testing.assert_close(both.params.transl[1:], one.params.transl, atol=1e-7, rtol=0)


def test_refinement_runs_torch_on_one_thread_and_restores_it(scene, monkeypatch) -> None:
    """``cpu_threads`` (default 1) is torch's thread count while the losses run; torch's own setting comes back
    afterwards, and the hands are those refined on torch's threads (to float rounding)."""
    import c2g_core.refine.partial as partial

    hand, sdf, points, params, contact = scene
    before = torch.get_num_threads()
    torch.set_num_threads(2)
    seen: list[int] = []
    terms = partial._loss_terms
    monkeypatch.setattr(partial, "_loss_terms", lambda *a: seen.append(torch.get_num_threads()) or terms(*a))
    try:
        cfg = RefineConfig(steps=10, mode="global")
        one = refine_grasp(hand, params, points, contact, sdf, cfg)
        assert set(seen) == {1} and torch.get_num_threads() == 2
        seen.clear()
        own = refine_grasp(hand, params, points, contact, sdf, dataclasses.replace(cfg, cpu_threads=None))
        assert set(seen) == {2}
    finally:
        torch.set_num_threads(before)
    for name in ("global_orient", "hand_pose", "transl"):
        torch.testing.assert_close(getattr(one.params, name), getattr(own.params, name), rtol=0, atol=1e-6)
    with pytest.raises((ValueError, TypeError), match="cpu_threads"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=1, cpu_threads=0))


def test_none_mode_and_nan_safety(scene) -> None:
    hand, sdf, points, params, contact = scene
    res = refine_grasp(hand, params, points, contact, sdf, RefineConfig(mode="none"))
    assert torch.equal(res.params.hand_pose, params.hand_pose)
    bad = HandParams(params.global_orient, params.hand_pose, params.transl)
    nan_contact = contact.clone()
    nan_contact[0, 0] = float("nan")
    res = refine_grasp(hand, bad, points, nan_contact, sdf, dataclasses.replace(RefineConfig(), mode="global",
                                                                                steps=5))
    assert res.diverged.all()
    assert torch.isfinite(res.params.hand_pose).all() and torch.isfinite(res.params.transl).all()


def test_consistency_reduction_scales_the_recorded_term(scene) -> None:
    """'mean' records the per-point mean of the same squared differences that 'sum' adds up."""
    hand, sdf, points, params, contact = scene
    target = contact.roll(7, dims=1)  # a map the hand does not already match, so the term is non-zero
    runs = {red: refine_grasp(hand, params, points, target, sdf, RefineConfig(steps=1, consistency_reduction=red),
                              record=True).trajectory for red in ("sum", "mean")}  # fmt: skip
    s, m = runs["sum"].losses["consistency"][0, 0], runs["mean"].losses["consistency"][0, 0]
    assert s > 1.0
    assert m == pytest.approx(s / points.shape[1], rel=1e-5)


def test_grip_term_needs_normals_and_balances_the_contacts(scene) -> None:
    """One fingertip on the ball pushes one way; with the grip loss the refinement spreads the contacts."""
    hand, sdf, points, params, contact = scene
    normals = torch.nn.functional.normalize(points, dim=-1)  # the ball is centred at the origin
    with pytest.raises(ValueError, match="normals"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(w_grip=1.0, steps=1))
    runs = {w: refine_grasp(hand, params, points, contact, sdf, RefineConfig(mode="global", steps=40, w_grip=w),
                            record=True, normals=normals) for w in (0.0, 1.0)}  # fmt: skip

    def grip(res) -> float:
        verts = hand(res.params.global_orient, res.params.hand_pose, transl=res.params.transl).vertices
        return float(grip_loss(points, normals, verts, hand.prior_ids)[0])

    assert "grip" not in runs[0.0].trajectory.losses  # computed only when weighted
    recorded = runs[1.0].trajectory.losses["grip"][:, 0]
    assert recorded[-1] < recorded[0]
    assert grip(runs[1.0]) < grip(runs[0.0]) - 0.05



def test_touch_term_keeps_the_touching_part_on_the_surface(scene) -> None:
    """The index tip starts 6 mm deep; refinement pushes it out, and the touch term stops it at the surface."""
    hand, sdf, points, params, contact = scene
    normals = torch.nn.functional.normalize(points, dim=-1)  # the ball is centred at the origin
    with pytest.raises(ValueError, match="normals"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(w_touch=1.0, steps=1))
    cfg = RefineConfig(mode="global", steps=60, w_hand_sdf=1.0)
    runs = {w: refine_grasp(hand, params, points, contact, sdf, dataclasses.replace(cfg, w_touch=w), record=True,
                            normals=normals) for w in (0.0, 5.0)}  # fmt: skip

    def index_gap(res) -> float:
        verts = hand(res.params.global_orient, res.params.hand_pose, transl=res.params.transl).vertices
        return float(part_gaps(points, normals, verts, hand.parts, 6)[0, INDEX_PART])

    assert "touch" not in runs[0.0].trajectory.losses  # computed only when weighted
    assert index_gap(runs[5.0]) < DEFAULT_TOUCH_M < index_gap(runs[0.0])
    assert index_gap(runs[5.0]) > -0.003  # and out of the ball: not held in where it started, 6 mm deep

@pytest.mark.parametrize("mode", ["pap", "global"])
def test_neighbour_lists_give_the_fresh_search_result(scene, mode: str, monkeypatch) -> None:
    hand, sdf, points, params, contact = scene
    cfg = RefineConfig(steps=40, mode=mode, neighbour_lists=True, settle_stop=False)  # every step, both ways
    calls: list[int] = []
    answer = NeighbourList.nearest
    monkeypatch.setattr(NeighbourList, "nearest", lambda self, ref: calls.append(1) or answer(self, ref))
    fast = refine_grasp(hand, params, points, contact, sdf, cfg, record=True)
    assert len(calls) == 2 * 41  # both searches of every evaluation came from the lists
    exact = refine_grasp(hand, params, points, contact, sdf, dataclasses.replace(cfg, neighbour_lists=False),
                         record=True)  # fmt: skip
    for name in ("global_orient", "hand_pose", "transl"):
        assert torch.equal(getattr(fast.params, name), getattr(exact.params, name))
    assert fast.trajectory is not None and exact.trajectory is not None
    for name, values in exact.trajectory.losses.items():
        assert (fast.trajectory.losses[name] == values).all(), name


def test_cosine_schedule_settles_the_hand_and_constant_does_not(scene) -> None:
    hand, sdf, points, params, contact = scene
    steps, lr = 20, 2e-3
    runs = {s: refine_grasp(hand, params, points, contact, sdf,
                            RefineConfig(steps=steps, mode="global", lr=lr, lr_schedule=s), record=True)
            for s in ("constant", "cosine")}  # fmt: skip
    last_step = {}
    for name, res in runs.items():
        tr = res.trajectory
        assert tr is not None
        last_step[name] = max(abs(tr.transl[-1] - tr.transl[-2]).max(), abs(tr.hand_pose[-1] - tr.hand_pose[-2]).max())
    # the last cosine step runs at lr · (1 + cos(19π/20)) / 2 ≈ 0.006 lr; the constant one at lr
    assert last_step["cosine"] < 0.05 * lr < last_step["constant"]
    # the first step is the same: the schedule starts at lr
    first = [r.trajectory.transl[1] for r in runs.values()]  # type: ignore[union-attr]
    assert abs(first[0] - first[1]).max() < 1e-9
    # an unknown schedule is refused (by the ValueError, or first by the test run's runtime type checks)
    with pytest.raises((ValueError, TypeError), match="lr_schedule|linear"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=1, lr_schedule="linear"))  # type: ignore[arg-type]


def test_settled_grasps_leave_the_batch_and_the_others_refine_as_before(scene, monkeypatch) -> None:
    """With settle_stop, a grasp whose hand stopped moving leaves the batch (the losses run on fewer grasps from
    then on), and the others refine exactly as without the stop (a bound of 0: only a hand that did not move at all
    leaves, here the far one, which has nothing to refine)."""
    import c2g_core.refine.partial as partial

    hand, sdf, points, params, contact = scene
    far = HandParams(params.global_orient, params.hand_pose, params.transl + torch.tensor([0.2, 0.0, 0.0]))
    both = HandParams(*(torch.cat([getattr(params, n), getattr(far, n)]) for n in ("global_orient", "hand_pose",
                                                                                  "transl")))  # fmt: skip
    cfg = RefineConfig(steps=30, settle_window=5, settle_m=0.0)
    sizes: list[int] = []
    terms = partial._loss_terms
    monkeypatch.setattr(partial, "_loss_terms", lambda *a: sizes.append(a[1][0].shape[0]) or terms(*a))
    runs = {stop: refine_grasp(hand, both, points.expand(2, -1, -1), contact.expand(2, -1), sdf,
                               dataclasses.replace(cfg, settle_stop=stop), record=True) for stop in (False, True)}
    assert sizes[:31] == [2] * 31  # without the stop: 31 evaluations of both grasps
    stopped = sizes[31:]
    assert stopped[:6] == [2] * 6 and set(stopped[6:]) == {1}  # the far hand (nothing to refine) left at step 5
    for name in ("global_orient", "hand_pose", "transl"):
        torch.testing.assert_close(getattr(runs[True].params, name), getattr(runs[False].params, name), rtol=0,
                                   atol=1e-6)  # fmt: skip
        assert torch.equal(getattr(runs[True].params, name)[1], getattr(far, name)[0])
    a, b = runs[True].trajectory, runs[False].trajectory
    assert a is not None and b is not None and a.num_steps == b.num_steps == 30
    np.testing.assert_allclose(a.transl, b.transl, atol=1e-6)
    np.testing.assert_array_equal(a.part_counts, b.part_counts)
    np.testing.assert_allclose(a.losses["total"], b.losses["total"], rtol=1e-5, atol=1e-7)


def test_when_every_grasp_settles_the_refinement_ends_early(scene) -> None:
    hand, sdf, points, params, contact = scene
    steps: list[int] = []
    res = refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=40, settle_stop=True, settle_window=4,
                       settle_m=1.0), record=True, on_step=lambda i, p, t: steps.append(i))  # fmt: skip
    assert steps == [1, 2, 3, 4]  # a 1 m bound: settled at the first check
    assert res.trajectory is not None and res.trajectory.num_steps == 40  # the last state repeated
    np.testing.assert_array_equal(res.trajectory.transl[4], res.trajectory.transl[-1])
    torch.testing.assert_close(res.params.transl, torch.as_tensor(res.trajectory.transl[4]))
    with pytest.raises((ValueError, TypeError), match="settle_window"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=1, settle_window=0))


def test_clear_stop_ends_a_grasp_once_no_object_point_was_inside_its_hand_for_a_window(scene) -> None:
    """With clear_stop, the grasp stops at the first check after `settle_window` steps in a row with L_ptr = 0,
    where its parameters are the ones the run without a stop had at that step; without clear_stop it keeps going."""
    hand, sdf, points, params, contact = scene
    cfg = RefineConfig(steps=60, mode="global", settle_window=5, settle_m=0.0, clear_stop=True)
    every_step = dataclasses.replace(cfg, settle_stop=False, clear_stop=False)
    ref = refine_grasp(hand, params, points, contact, sdf, every_step, record=True)
    assert ref.trajectory is not None
    pen = ref.trajectory.losses["penetration"][:, 0]
    assert pen[0] > 0  # the index tip starts inside the ball
    checks = [c for c in range(5, 60, 5) if (pen[c - 5 : c + 1] == 0).all()]
    assert checks, "the penetration should resolve within the run"
    for clear_stop, last in ((True, checks[0]), (False, 60)):
        steps: list[int] = []
        res = refine_grasp(hand, params, points, contact, sdf, dataclasses.replace(cfg, clear_stop=clear_stop),
                           on_step=lambda i, p, t, steps=steps: steps.append(i))  # fmt: skip
        assert steps[-1] == last
        for name, traj in (("global_orient", ref.trajectory.global_orient), ("transl", ref.trajectory.transl)):
            torch.testing.assert_close(getattr(res.params, name), torch.as_tensor(traj[last]), rtol=0, atol=1e-6)
    with pytest.raises(ValueError, match="settle_stop"):
        refine_grasp(hand, params, points, contact, sdf, RefineConfig(steps=1, clear_stop=True, settle_stop=False))
