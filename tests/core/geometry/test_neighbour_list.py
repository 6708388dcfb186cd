"""NeighbourList answers exactly what a fresh nearest_points search answers, while rebuilding rarely."""

from __future__ import annotations

import pytest
import torch

from c2g_core.geometry import nearest_points
from c2g_core.geometry.neighbour_list import NeighbourList
from c2g_core.geometry.nn import KDTREE_MIN_PAIRS


def _walk(steps: int, step_m: float, seed: int = 0) -> list[torch.Tensor]:
    """Reference clouds (B=3, M=200) drifting and jittering by about ``step_m`` per step around fixed queries."""
    gen = torch.Generator().manual_seed(seed)
    ref = 0.05 * torch.randn(3, 200, 3, generator=gen)
    drift = torch.randn(3, 1, 3, generator=gen)
    out = []
    for _ in range(steps):
        ref = ref + step_m * (drift + torch.randn(3, 200, 3, generator=gen)) / 2
        out.append(ref.clone())
    return out


@pytest.mark.parametrize(("cutoff", "step_m"), [(0.02, 0.0001), (None, 0.0001), (0.02, 0.003)])
def test_same_answer_as_a_fresh_search_at_every_step(cutoff: float | None, step_m: float) -> None:
    query = 0.06 * torch.randn(3, 300, 3, generator=torch.Generator().manual_seed(1))
    lists = NeighbourList(query, cutoff, skin_m=0.002)
    refs = _walk(60, step_m)
    for ref in refs:
        ref = ref.requires_grad_(True)
        got = lists.nearest(ref)
        want = nearest_points(query, ref, max_distance=cutoff)
        assert torch.equal(got.idx, want.idx)
        assert torch.equal(torch.isinf(got.dists), torch.isinf(want.dists))
        finite = torch.isfinite(want.dists)
        torch.testing.assert_close(got.dists[finite], want.dists[finite], rtol=0, atol=1e-7)
        g_got = torch.autograd.grad(got.dists[finite].sum(), ref)[0]
        g_want = torch.autograd.grad(want.dists[finite].sum(), ref)[0]
        torch.testing.assert_close(g_got, g_want)
    if step_m < 0.002:  # slow steps against a 2 mm skin: every element is rebuilt a few times, far fewer than
        assert 3 <= lists.rebuilds < 3 * 60 / 2 and lists.fresh_answers == 0  # once per step
    else:  # 3 mm steps outrun any list: mostly plain searches, with a rebuild after each stretch of them
        assert lists.fresh_answers > 3 * 60 / 2 and lists.rebuilds < 3 * 60 / 4


def test_only_the_elements_that_moved_are_rebuilt() -> None:
    query = 0.05 * torch.randn(2, 100, 3, generator=torch.Generator().manual_seed(2))
    ref = 0.05 * torch.randn(2, 80, 3, generator=torch.Generator().manual_seed(3))
    lists = NeighbourList(query, 0.03, skin_m=0.002)
    for _ in range(5):  # built, then still for a while (a fast mover would be searched afresh instead)
        lists.nearest(ref)
    assert lists.rebuilds == 2
    moved = ref.clone()
    moved[1] += torch.tensor([0.003, 0.0, 0.0])  # past the skin: element 1 only
    moved[0, 0] += torch.tensor([0.0015, 0.0, 0.0])  # within the skin
    got = lists.nearest(moved)
    assert lists.rebuilds == 3
    assert torch.equal(got.idx, nearest_points(query, moved, max_distance=0.03).idx)


def test_a_subset_keeps_its_lists_and_answers_exactly() -> None:
    """Dropping batch elements (refinement's settled grasps) keeps the others' lists: no rebuild, same answers,
    including for an element being searched afresh as a fast mover."""
    query = 0.06 * torch.randn(3, 300, 3, generator=torch.Generator().manual_seed(1))
    refs = _walk(12, 0.003)
    lists = NeighbourList(query, 0.02, skin_m=0.002)
    for ref in refs[:6]:
        lists.nearest(ref)
    rows = torch.tensor([2, 0])
    sub = lists.subset(rows)
    assert sub.rebuilds == lists.rebuilds and torch.equal(sub.query, query[rows])
    for ref in refs[6:]:
        before = sub.rebuilds
        got = sub.nearest(ref[rows])
        want = nearest_points(query[rows], ref[rows], max_distance=0.02)
        assert torch.equal(got.idx, want.idx) and torch.equal(torch.isinf(got.dists), torch.isinf(want.dists))
        assert sub.rebuilds - before <= 2
    still = NeighbourList(query, 0.02, skin_m=0.002)
    ref = refs[0]
    still.nearest(ref)
    sub = still.subset(torch.tensor([1]))
    sub.nearest(ref[1:2])
    assert sub.rebuilds == still.rebuilds  # the kept element's lists were not rebuilt


def test_rejects_a_non_positive_skin() -> None:
    with pytest.raises(ValueError, match="skin_m"):
        NeighbourList(torch.zeros(1, 4, 3), 0.01, skin_m=0.0)


def test_near_ties_are_ranked_in_float64_as_the_tree_ranks_them() -> None:
    """Around each query point, references on a sphere of 1 cm: their float64 distances differ, but float32
    arithmetic ranks some of them wrongly (the lists once ranked in float32 and so picked other vertices than the
    KD-tree that searches of this size use)."""
    g = torch.Generator().manual_seed(3)
    grid = torch.stack(torch.meshgrid(*[torch.arange(4.0)] * 3, indexing="ij"), -1).reshape(-1, 3) * 0.05
    query = (grid + torch.rand(3, 64, 3, generator=g) * 1e-3).float()  # 64 points 5 cm apart, 3 batch elements
    sphere = 0.01 * torch.nn.functional.normalize(torch.randn(3, 64, 500, 3, generator=g), dim=-1)
    ref = (query[:, :, None, :] + sphere).reshape(3, -1, 3)  # each point's nearest references are its own 500
    assert query.shape[1] * ref.shape[1] >= KDTREE_MIN_PAIRS  # the fresh search is a KD-tree (float64)
    d64 = ((query[:, :, None].double() - ref[:, None].double()) ** 2).sum(-1)
    d32 = ((query[:, :, None] - ref[:, None]) ** 2).sum(-1)  # float32, as the lists once ranked them
    assert (d32.argmin(-1) != d64.argmin(-1)).any(), "the case must hold float32 misrankings to test anything"
    got = NeighbourList(query, cutoff_m=0.02).nearest(ref)
    want = nearest_points(query, ref, max_distance=0.02)
    assert torch.equal(want.idx, d64.argmin(-1)) and torch.equal(got.idx, want.idx)
    torch.testing.assert_close(got.dists, want.dists, rtol=0, atol=0)
