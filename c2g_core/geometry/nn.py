"""Memory-bounded nearest neighbours between batched point sets (torch).

The search runs without autograd: on the CPU with a KD-tree per batch element (pykdtree, in float64), otherwise
in chunks of query points so that no distance block has more than ``max_block`` entries. The distances are then
recomputed from the gathered neighbours, so gradients flow to both point sets (the neighbour choice itself is
piecewise constant).
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np
import torch
from jaxtyping import Bool, Float, Int
from torch import Tensor

from c2g_core.geometry._pykdtree import KDTree

DEFAULT_MAX_BLOCK = 1 << 24
"""Default largest number of entries in one ``batch x chunk x num_ref`` distance block (64 MB at float32)."""
KDTREE_MIN_PAIRS = 1 << 16
"""On the CPU, searches with at least this many query x reference pairs per batch element use a KD-tree."""


class NearestResult(NamedTuple):
    """Nearest reference point of every query point."""

    dists: Float[Tensor, "batch num_query"]
    """Unsigned Euclidean distances, in the points' units (metres)."""
    idx: Int[Tensor, "batch num_query"]
    """Index of the nearest point in `ref`."""


class KnnResult(NamedTuple):
    """The ``k`` nearest reference points of every query point, nearest first."""

    dists: Float[Tensor, "batch num_query k"]
    """Unsigned Euclidean distances, ascending."""
    idx: Int[Tensor, "batch num_query k"]
    """Indices into `ref`."""


def _chunk_size(batch: int, num_ref: int, max_block: int) -> int:
    return max(1, max_block // max(1, batch * num_ref))


def _sq_dists(q: Tensor, r: Tensor, r2: Tensor) -> Tensor:
    """Squared distances (B, n, M) by the expansion |q|^2 - 2 q.r + |r|^2 (used only to rank)."""
    q2 = (q * q).sum(-1, keepdim=True)  # (B, n, 1)
    return torch.baddbmm(q2 + r2, q, r.transpose(1, 2), alpha=-2.0)


def gather_points(ref: Tensor, idx: Tensor) -> Tensor:
    """Gather ``ref[b, idx[b, ...]]``: ref (B, M, D), idx (B, ...) of ints -> (B, ..., D)."""
    b, m, d = ref.shape
    # One flat index_select: much faster on the CPU than torch.gather or advanced indexing, forward and backward.
    offsets = torch.arange(b, device=idx.device).reshape(b, *([1] * (idx.ndim - 1))) * m
    out = ref.reshape(b * m, d).index_select(0, (idx + offsets).reshape(-1))
    return out.reshape(*idx.shape, d)


def knn(
    query: Float[Tensor, "batch num_query 3"],
    ref: Float[Tensor, "batch num_ref 3"],
    k: int,
    max_block: int = DEFAULT_MAX_BLOCK,
) -> KnnResult:
    """Find the ``k`` nearest points of ``ref`` for every point of ``query``.

    Args:
        query: Query points (any frame shared with ``ref``; metres).
        ref: Reference points.
        k: Number of neighbours, ``1 <= k <= num_ref``.
        max_block: Largest number of entries of one temporary distance block.

    Returns:
        Distances (differentiable w.r.t. both inputs) and indices, nearest first.
    """
    if query.shape[0] != ref.shape[0] or query.shape[-1] != ref.shape[-1]:
        raise ValueError(f"batch/dim mismatch: query {tuple(query.shape)} vs ref {tuple(ref.shape)}")
    if not 1 <= k <= ref.shape[1]:
        raise ValueError(f"k must be in [1, {ref.shape[1]}], got {k}")
    batch, num_query = query.shape[:2]
    chunk = _chunk_size(batch, ref.shape[1], max_block)
    if query.device.type == "cpu" and num_query * ref.shape[1] >= KDTREE_MIN_PAIRS:
        idx = _kdtree_indices(query.detach(), ref.detach(), k)
        return _refine_distances(query, ref, idx, k)
    with torch.no_grad():
        q_d, r_d = query.detach(), ref.detach()
        r2 = (r_d * r_d).sum(-1)[:, None, :]  # (B, 1, M)
        parts = []
        for start in range(0, num_query, chunk):
            d2 = _sq_dists(q_d[:, start : start + chunk], r_d, r2)  # (B, n, M)
            if k == 1:
                parts.append(d2.argmin(dim=-1, keepdim=True))
            else:
                parts.append(d2.topk(k, dim=-1, largest=False, sorted=True).indices)
        idx = torch.cat(parts, dim=1) if parts else torch.zeros(batch, 0, k, dtype=torch.long, device=query.device)
    return _refine_distances(query, ref, idx, k)


def tree_query(ref: np.ndarray, query: np.ndarray, k: int, max_distance: float = np.inf) -> np.ndarray:
    """Indices (N, k) of the ``k`` nearest rows of ``ref`` (M, 3) for each row of ``query`` (N, 3), nearest first,
    from a KD-tree built for this call; ``M`` where fewer than ``k`` lie within ``max_distance``.

    Both arrays are float64, so the tree ranks in float64: the answer is the brute force's (up to which of exactly
    tied points it picks; ``tests/core/geometry/test_nn.py``). Over a hand's vertices pykdtree builds and answers in
    under half the time of scipy's ``cKDTree`` (``benchmarks/search_costs.py``; docs/performance.md)."""
    bound = None if not np.isfinite(max_distance) else float(max_distance)
    _, ids = KDTree(ref).query(query, k=k, distance_upper_bound=bound)
    ids = np.asarray(ids, dtype=np.int64).reshape(query.shape[0], k)
    return np.minimum(ids, ref.shape[0])


def _kdtree_indices(query: Tensor, ref: Tensor, k: int, max_distance: float = np.inf,
                    query_mask: Tensor | None = None) -> Tensor:  # fmt: skip
    """Indices (B, N, k) of the ``k`` nearest reference points, one KD-tree per batch element.

    Points with no reference point within ``max_distance``, and points outside ``query_mask`` (not searched), get
    the index ``num_ref``.
    """
    q = np.ascontiguousarray(query.to(torch.float64).numpy())
    r = np.ascontiguousarray(ref.to(torch.float64).numpy())
    mask = None if query_mask is None else query_mask.numpy()
    out = np.empty((q.shape[0], q.shape[1], k), dtype=np.int64)

    def search(b: int) -> None:
        if mask is None:
            out[b] = tree_query(r[b], q[b], k, max_distance)
        else:
            rows = np.flatnonzero(mask[b])
            out[b] = r.shape[1]
            out[b, rows] = tree_query(r[b], q[b, rows], k, max_distance)

    threads = min(q.shape[0], torch.get_num_threads())
    if threads > 1:  # the tree releases the GIL while it searches: one batch element per thread
        with ThreadPoolExecutor(threads) as pool:
            list(pool.map(search, range(q.shape[0])))
    else:
        for b in range(q.shape[0]):
            search(b)
    return torch.from_numpy(out)


def _refine_distances(query: Tensor, ref: Tensor, idx: Tensor, k: int) -> KnnResult:
    """Differentiable distances to the chosen neighbours, sorted ascending."""
    nn_pts = gather_points(ref, idx)  # (B, N, k, 3)
    dists = torch.linalg.vector_norm(query[:, :, None, :] - nn_pts, dim=-1)  # (B, N, k)
    if k > 1:  # the search may misorder near-ties; sort by the exact distances
        order = dists.detach().argsort(dim=-1)
        dists, idx = dists.gather(-1, order), idx.gather(-1, order)
    return KnnResult(dists=dists, idx=idx)


def nearest_points(
    query: Float[Tensor, "batch num_query 3"],
    ref: Float[Tensor, "batch num_ref 3"],
    max_block: int = DEFAULT_MAX_BLOCK,
    max_distance: float | None = None,
    query_mask: Bool[Tensor, "batch num_query"] | None = None,
) -> NearestResult:
    """Find the nearest point of ``ref`` for every point of ``query`` (unsigned Euclidean).

    Args:
        query: Query points, e.g. object points in the object frame, metres.
        ref: Reference points in the same frame, e.g. hand vertices.
        max_block: Largest number of entries of one temporary ``batch x chunk x num_ref`` block.
        max_distance: Stop looking this far out: query points with no reference point within it get distance
            ``inf`` and index 0. A KD-tree search with a bound is several times faster when most points are far.
        query_mask: With ``max_distance``: only these query points are searched; the others are answered as far
            (``inf``, index 0) without a search. For callers that know those points are beyond the bound.

    Returns:
        Distances (differentiable w.r.t. both inputs; zero distance has zero gradient) and indices.
    """
    if max_distance is None:
        if query_mask is not None:
            raise ValueError("nearest_points: query_mask needs max_distance (the masked-out points count as far)")
        res = knn(query, ref, 1, max_block=max_block)
        return NearestResult(dists=res.dists[..., 0], idx=res.idx[..., 0])
    if query.device.type == "cpu" and query.shape[1] * ref.shape[1] >= KDTREE_MIN_PAIRS:
        idx = _kdtree_indices(query.detach(), ref.detach(), 1, max_distance, query_mask)[..., 0]
        far = idx >= ref.shape[1]  # the tree found nothing within the bound (or was not asked)
        idx = torch.where(far, 0, idx)
        dists = torch.linalg.vector_norm(query - gather_points(ref, idx), dim=-1)
    else:
        dists, idx = nearest_points(query, ref, max_block=max_block)
        far = dists.detach() > max_distance
        if query_mask is not None:
            far |= ~query_mask
        idx = torch.where(far, 0, idx)
    return NearestResult(dists=torch.where(far, torch.full_like(dists, np.inf), dists), idx=idx)
