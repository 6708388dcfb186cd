"""nearest_points / knn vs a naive loop, forward and backward, and the memory bound."""

from __future__ import annotations

import pytest
import torch

from c2g_core.geometry import gather_points, knn, nearest_points


def _naive_nearest(q: torch.Tensor, r: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    dists, idx = [], []
    for b in range(q.shape[0]):
        db, ib = [], []
        for i in range(q.shape[1]):
            d = torch.stack([torch.linalg.vector_norm(q[b, i] - r[b, j]) for j in range(r.shape[1])])
            j = int(torch.argmin(d.detach()))
            db.append(d[j])
            ib.append(j)
        dists.append(torch.stack(db))
        idx.append(torch.tensor(ib))
    return torch.stack(dists), torch.stack(idx)


@pytest.mark.parametrize("max_block", [7, 1 << 24])  # tiny block forces one query per chunk
def test_nearest_points_matches_naive_loop(max_block: int) -> None:
    gen = torch.Generator().manual_seed(1)
    q = torch.randn(2, 9, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    r = torch.randn(2, 13, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    w = torch.randn(2, 9, generator=gen, dtype=torch.float64)

    fast = nearest_points(q, r, max_block=max_block)
    gq_fast, gr_fast = torch.autograd.grad((fast.dists * w).sum(), (q, r))
    slow_d, slow_i = _naive_nearest(q, r)
    gq_slow, gr_slow = torch.autograd.grad((slow_d * w).sum(), (q, r))

    assert torch.equal(fast.idx, slow_i)
    torch.testing.assert_close(fast.dists, slow_d)
    torch.testing.assert_close(gq_fast, gq_slow)
    torch.testing.assert_close(gr_fast, gr_slow)


def test_knn_matches_sorted_distances() -> None:
    gen = torch.Generator().manual_seed(2)
    q = torch.randn(3, 20, 3, generator=gen, dtype=torch.float64)
    r = torch.randn(3, 31, 3, generator=gen, dtype=torch.float64)
    res = knn(q, r, k=4, max_block=50)
    full = torch.cdist(q, r, compute_mode="donot_use_mm_for_euclid_dist")
    ref_d, ref_i = full.sort(dim=-1)
    torch.testing.assert_close(res.dists, ref_d[..., :4])
    assert torch.equal(res.idx, ref_i[..., :4])
    torch.testing.assert_close(gather_points(r, res.idx[..., 0]), r[torch.arange(3)[:, None], ref_i[..., 0]])


def test_nearest_zero_distance_has_finite_gradient() -> None:
    r = torch.randn(1, 5, 3, dtype=torch.float64, requires_grad=True)
    q = r.detach().clone().requires_grad_()
    res = nearest_points(q, r)
    assert torch.allclose(res.dists, torch.zeros(1, 5, dtype=torch.float64))
    gq, gr = torch.autograd.grad(res.dists.sum(), (q, r))
    assert torch.isfinite(gq).all() and torch.isfinite(gr).all()


def test_bad_shapes_raise() -> None:
    # A batch mismatch is a ValueError, or a TypeError from jaxtyping's runtime shape check.
    with pytest.raises((ValueError, TypeError)):
        nearest_points(torch.zeros(2, 3, 3), torch.zeros(1, 4, 3))
    with pytest.raises(ValueError):
        knn(torch.zeros(1, 3, 3), torch.zeros(1, 4, 3), k=5)


def test_kdtree_path_matches_blocked_search() -> None:
    from c2g_core.geometry import nn as nn_mod

    g = torch.Generator().manual_seed(3)
    q = torch.randn(2, 700, 3, generator=g, dtype=torch.float64, requires_grad=True)
    r = torch.randn(2, 300, 3, generator=g, dtype=torch.float64, requires_grad=True)
    assert q.shape[1] * r.shape[1] >= nn_mod.KDTREE_MIN_PAIRS  # the KD-tree path
    fast = nn_mod.knn(q, r, 3)
    old, nn_mod.KDTREE_MIN_PAIRS = nn_mod.KDTREE_MIN_PAIRS, 1 << 62
    try:
        slow = nn_mod.knn(q, r, 3)
    finally:
        nn_mod.KDTREE_MIN_PAIRS = old
    assert torch.equal(fast.idx, slow.idx)
    torch.testing.assert_close(fast.dists, slow.dists)
    (gq,) = torch.autograd.grad(fast.dists.sum(), q)
    assert torch.isfinite(gq).all()


@pytest.mark.parametrize("num_query", [40, 3000])  # brute-force and KD-tree paths
def test_bounded_search_is_exact_inside_the_bound(num_query: int) -> None:
    gen = torch.Generator().manual_seed(4)
    q = torch.rand(2, num_query, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    r = torch.rand(2, 50, 3, generator=gen, dtype=torch.float64, requires_grad=True)
    exact = nearest_points(q, r)
    bound = nearest_points(q, r, max_distance=0.1)
    near = exact.dists.detach() <= 0.1
    assert 0 < int(near.sum()) < near.numel()
    assert torch.equal(bound.idx[near], exact.idx[near])
    torch.testing.assert_close(bound.dists[near], exact.dists[near])
    assert torch.isinf(bound.dists[~near]).all()
    g_exact = torch.autograd.grad(exact.dists[near].sum(), (q, r))
    g_bound = torch.autograd.grad(torch.where(near, bound.dists, 0.0).sum(), (q, r))
    for a, b in zip(g_exact, g_bound, strict=True):
        torch.testing.assert_close(a, b)


def test_tree_search_on_a_hand_is_the_float64_brute_force_answer() -> None:
    """The refinement's case: object points against a posed hand's vertices, bounded at 3 cm. The KD-tree gives the
    float64 brute force's nearest vertex. (At an exact float64 tie it may pick either vertex: a duplicated vertex
    below; the hands' vertices are distinct.)"""
    from c2g_core.geometry import load_object
    from c2g_core.hand import default_hand

    hand = default_hand()
    g = torch.Generator().manual_seed(5)
    with torch.no_grad():
        verts = hand(0.3 * torch.randn(2, 3, generator=g), 0.3 * torch.randn(2, 45, generator=g)).vertices
    verts = torch.cat([verts, verts[:, :1]], dim=1)  # the last vertex repeats the first
    points = torch.as_tensor(load_object("sphere").points, dtype=torch.float32)[None].expand(2, -1, -1)
    points = 2.5 * points + verts.mean(1, keepdim=True)  # a 15 cm ball round the hand
    points = torch.cat([verts[:, :1] + 0.001, points], dim=1)  # a point nearest the duplicated vertex
    got = nearest_points(points, verts, max_distance=0.03)
    d2 = ((points.double()[:, :, None] - verts.double()[:, None]) ** 2).sum(-1)
    least = d2.min(-1).values
    first = torch.where(d2 == least[..., None], torch.arange(d2.shape[-1]), d2.shape[-1]).min(-1).values
    near = least <= 0.03**2
    assert 0 < int(near.sum()) < near.numel()
    tie = torch.zeros_like(near)
    tie[:, 0] = True
    assert torch.equal(got.idx[near & ~tie], first[near & ~tie])
    assert set(got.idx[:, 0].tolist()) <= {0, verts.shape[1] - 1}  # the tie: either copy of the vertex
    assert torch.isinf(got.dists[~near]).all()
    torch.testing.assert_close(got.dists[near].double(), least[near].sqrt(), rtol=0, atol=1e-7)


@pytest.mark.parametrize("num_query", [40, 3000])  # brute-force and KD-tree paths
def test_a_query_mask_answers_the_masked_out_points_as_far_and_the_rest_as_before(num_query: int) -> None:
    gen = torch.Generator().manual_seed(6)
    q = torch.rand(2, num_query, 3, generator=gen, dtype=torch.float64)
    r = torch.rand(2, 50, 3, generator=gen, dtype=torch.float64)
    mask = torch.rand(2, num_query, generator=gen) < 0.5
    full = nearest_points(q, r, max_distance=0.1)
    part = nearest_points(q, r, max_distance=0.1, query_mask=mask)
    assert torch.equal(part.idx[mask], full.idx[mask]) and torch.equal(part.dists[mask], full.dists[mask])
    assert torch.isinf(part.dists[~mask]).all() and (part.idx[~mask] == 0).all()
    with pytest.raises(ValueError, match="max_distance"):
        nearest_points(q, r, query_mask=mask)
