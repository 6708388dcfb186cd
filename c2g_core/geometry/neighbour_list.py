"""Exact nearest neighbours of fixed query points among reference points that move a little at a time.

Refinement asks the same question at every step: for each object point (fixed), which hand vertex (moving) is
nearest, if any is within a cut-off? Searching from scratch costs a KD-tree per grasp per step. A neighbour list
(Verlet list, the molecular-dynamics device) answers it exactly at a fraction of the cost: when the lists are built
it keeps, for each query point ``q`` whose nearest reference is at ``d0 <= cutoff + skin``, every reference point
within ``d0 + 2 * skin`` of it. While no reference point has moved more than ``skin`` since, the nearest one is
among them (a point nearer now than the old nearest was at most ``d0 + skin`` away now, so at most ``d0 + 2 skin``
then), and a query point without a list is still farther than the cut-off. A batch element whose references moved
farther gets its lists rebuilt at that call; the others keep theirs. An element that outruns its lists within
``FAST_MOVER_CALLS`` calls of building them is answered by a plain search for the next ``FRESH_CALLS`` calls, since
a rebuild costs about three plain searches.

Every call returns what :func:`~c2g_core.geometry.nn.nearest_points` with ``max_distance=cutoff`` returns for the
same positions: the candidates are ranked in float64, as the KD-tree ranks them (ranking them in float32 once picked
another of two vertices at nearly the same distance, and 200 refinement steps amplified that to millimetres).
Among candidates at exactly the same float64 distance the lowest index wins (the tree may pick another of vertices
at exactly the same distance; a hand's vertices are distinct, and no such tie has come up).

Since the fresh search became pykdtree's tree (2026-12-25) the lists no longer pay for refinement
(``RefineConfig.neighbour_lists`` is off by default; docs/performance.md, "One thread, a faster tree"); they stay
for a slower search.
"""

from __future__ import annotations

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry._pykdtree import KDTree
from c2g_core.geometry.nn import NearestResult, gather_points, nearest_points

DEFAULT_SKIN_M = 0.002
"""How far (metres) references may move before a batch element's lists are rebuilt. Larger skins rebuild less often
but keep more candidates to compare at every call."""
FAST_MOVER_CALLS = 3
"""An element whose lists go stale within this many calls of being built is a fast mover ..."""
FRESH_CALLS = 10
"""... and is searched afresh for this many calls before its lists are built again."""
CANDIDATES = 32
"""Candidates a rebuild asks the tree for at first; rows with more within their radius ask again for twice as many."""


def _within(tree: KDTree, query: np.ndarray, radius: np.ndarray, num_ref: int) -> tuple[np.ndarray, np.ndarray]:
    """Every reference point of ``tree`` within ``radius[i]`` of ``query[i]``: their indices, row after row, and the
    count per row (what scipy's ``query_ball_point`` returns, as two flat arrays instead of Python lists)."""
    refs = np.zeros((len(query), 0), dtype=np.int64)
    keep = np.zeros((len(query), 0), dtype=bool)
    rows = np.arange(len(query))
    k = min(CANDIDATES, num_ref)
    while len(rows):
        dist, ids = tree.query(query[rows], k=k, distance_upper_bound=float(radius[rows].max()) * (1 + 1e-9))
        dist, ids = dist.reshape(len(rows), k), ids.reshape(len(rows), k).astype(np.int64)
        inside = dist <= radius[rows, None] * (1 + 1e-9)  # a hair wider: extra candidates are harmless
        if refs.shape[1] < k:
            pad = k - refs.shape[1]
            refs = np.pad(refs, ((0, 0), (0, pad)))
            keep = np.pad(keep, ((0, 0), (0, pad)))
        refs[rows, :k], keep[rows, :k] = ids, inside
        full = inside[:, -1] & (k < num_ref)  # all k inside: there may be more
        rows, k = rows[full], min(2 * k, num_ref)
    return refs[keep], keep.sum(1)


class NeighbourList:
    """Nearest reference point within ``cutoff_m`` of each fixed query point, for references that move.

    Args:
        query: The fixed query points (e.g. object points), metres.
        cutoff_m: Query points with no reference within it are "far" (distance ``inf``, index 0); None: no cut-off.
        skin_m: See :data:`DEFAULT_SKIN_M`.

    On a non-CPU device every call is a plain (blocked brute-force) :func:`nearest_points` search.
    """

    def __init__(
        self, query: Float[Tensor, "batch num_query 3"], cutoff_m: float | None, skin_m: float = DEFAULT_SKIN_M
    ) -> None:
        if skin_m <= 0:
            raise ValueError(f"skin_m must be positive, got {skin_m}")
        self.query = query
        self.cutoff_m = cutoff_m
        self.skin_m = skin_m
        self.rebuilds = 0
        """Batch elements whose lists were (re)built so far (each costs about three plain searches)."""
        self._cpu = query.device.type == "cpu"
        self._query64 = query.detach().to(torch.float64).numpy() if self._cpu else None
        self._query_flat64 = torch.from_numpy(self._query64).reshape(-1, 3) if self._query64 is not None else None
        self._ref0: Tensor | None = None  # (B, M, 3) reference positions when each element's lists were built
        empty = torch.zeros(0, dtype=torch.long)
        # per batch element: candidate pairs as (query xyz (3, P), global query index (P,), global reference index
        # (P,)) and the global indices of its queries that have candidates (A,)
        self._lists: list[tuple[Tensor, Tensor, Tensor, Tensor]] = [
            (torch.zeros(3, 0, dtype=torch.float64), empty, empty, empty)
        ] * query.shape[0]
        self._flat: tuple[Tensor, Tensor, Tensor, Tensor] | None = None
        self._built_at = np.zeros(query.shape[0], dtype=np.int64)  # call of each element's last build
        self._fresh_until = np.zeros(query.shape[0], dtype=np.int64)  # searched afresh before this call
        self._calls = 0
        self.fresh_answers = 0
        """Batch elements answered by a plain search so far (fast movers)."""

    def nearest(self, ref: Float[Tensor, "batch num_ref 3"]) -> NearestResult:
        """The nearest point of ``ref`` (the references' current positions) for every query point."""
        if not self._cpu:
            return nearest_points(self.query, ref, max_distance=self.cutoff_m)
        ref_d = ref.detach()
        self._calls += 1
        if self._ref0 is None or self._ref0.shape != ref_d.shape:
            stale = list(range(ref.shape[0]))
            self._ref0 = ref_d.clone()
        else:
            moved = torch.linalg.vector_norm(ref_d - self._ref0, dim=-1).amax(dim=-1).numpy()
            listed = self._fresh_until <= self._calls
            stale = np.flatnonzero(listed & (moved > self.skin_m)).tolist()
        fast = [b for b in stale if self._calls - self._built_at[b] <= FAST_MOVER_CALLS and self._built_at[b] > 0]
        if fast:  # answered afresh for a while; their lists are dropped and rebuilt when that ends
            self._fresh_until[fast] = self._calls + FRESH_CALLS
            empty = torch.zeros(0, dtype=torch.long)
            for b in fast:
                self._lists[b] = (torch.zeros(3, 0, dtype=torch.float64), empty, empty, empty)
                self._ref0[b] = np.inf
            self._flat = None
        rebuild = [b for b in stale if b not in fast]
        if rebuild:
            self._rebuild(rebuild, ref_d)
            self._built_at[rebuild] = self._calls
        return self._answer(ref)

    def subset(self, rows: Tensor) -> NeighbourList:
        """These lists for the batch elements ``rows`` only, in that order, kept as they are (no rebuild)."""
        keep = rows.tolist()
        out = NeighbourList(self.query[rows], self.cutoff_m, self.skin_m)
        out.rebuilds, out.fresh_answers, out._calls = self.rebuilds, self.fresh_answers, self._calls
        if self._ref0 is None:
            return out
        n, m = self._ref0.shape[1], self.query.shape[1]
        out._ref0 = self._ref0[rows].clone()
        for new, old in enumerate(keep):  # the pairs' flat indices move with their element
            q_xyz, q_global, r_global, active = self._lists[old]
            shift = new - old
            out._lists[new] = (q_xyz, q_global + shift * m, r_global + shift * n, active + shift * m)
        out._built_at, out._fresh_until = self._built_at[keep].copy(), self._fresh_until[keep].copy()
        return out

    # ---------------------------------------------------------------------------------------------- internals
    def _rebuild(self, stale: list[int], ref_d: Tensor) -> None:
        assert self._ref0 is not None and self._query64 is not None and self._query_flat64 is not None
        ref64 = ref_d.to(torch.float64).numpy()
        cut = np.inf if self.cutoff_m is None else self.cutoff_m
        skin = self.skin_m
        n, m = ref_d.shape[1], self.query.shape[1]

        def build(b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
            q, r = self._query64[b], ref64[b]
            tree = KDTree(r)
            d0, _ = tree.query(q, k=1, distance_upper_bound=cut + skin)
            active = np.flatnonzero(np.isfinite(d0))
            refs, counts = _within(tree, q[active], d0[active] + 2 * skin, n)
            return active, np.repeat(active, counts), refs

        built = [build(b) for b in stale]
        for b, (active, q_of_pair, r_of_pair) in zip(stale, built):
            q_global = torch.from_numpy(q_of_pair + b * m)
            q_xyz = self._query_flat64.index_select(0, q_global).T.contiguous()
            self._lists[b] = (q_xyz, q_global, torch.from_numpy(r_of_pair + b * n), torch.from_numpy(active + b * m))
            self._ref0[b] = ref_d[b]
        self.rebuilds += len(stale)
        self._flat = None

    def _answer(self, ref: Tensor) -> NearestResult:
        b, n = self.query.shape[:2]
        m = ref.shape[1]
        if self._flat is None:
            self._flat = tuple(torch.cat(x, dim=-1) for x in zip(*self._lists))  # type: ignore[assignment]
        assert self._flat is not None
        q_xyz, q_of_pair, r_of_pair, active = self._flat
        idx_flat = torch.zeros(b * n, dtype=torch.long)
        far_flat = torch.ones(b * n, dtype=torch.bool)
        if len(active):
            with torch.no_grad():
                ref64 = ref.detach().reshape(-1, 3).T.double()
                diff = q_xyz - ref64.index_select(1, r_of_pair)  # (3, P), float64 as in the tree
                d2 = diff[0] * diff[0] + diff[1] * diff[1] + diff[2] * diff[2]
                # Each query's least distance, then the lowest reference index among the candidates at it.
                least = torch.full((b * n,), np.inf, dtype=torch.float64).scatter_reduce(0, q_of_pair, d2, "amin")
                local_ref = r_of_pair % m
                tied = torch.where(d2 == least.index_select(0, q_of_pair), local_ref, m)
                nearest_ref = torch.full((b * n,), m, dtype=torch.long).scatter_reduce(0, q_of_pair, tied, "amin")
                nearest_ref = nearest_ref.index_select(0, active)
                near = torch.ones(len(active), dtype=torch.bool)
                if self.cutoff_m is not None:  # decided in float64, as the tree decides it
                    near = least.index_select(0, active) <= self.cutoff_m**2
            idx_flat[active] = torch.where(near, nearest_ref, 0)
            far_flat[active] = ~near
        idx, far = idx_flat.reshape(b, n), far_flat.reshape(b, n)
        fresh = np.flatnonzero(self._fresh_until > self._calls)
        if len(fresh):
            rows = torch.from_numpy(fresh)
            plain = nearest_points(self.query[rows].detach(), ref[rows].detach(), max_distance=self.cutoff_m)
            idx[rows], far[rows] = plain.idx, torch.isinf(plain.dists)
            self.fresh_answers += len(fresh)
        dists = torch.linalg.vector_norm(self.query - gather_points(ref, idx), dim=-1)
        return NearestResult(dists=torch.where(far, torch.full_like(dists, np.inf), dists), idx=idx)
