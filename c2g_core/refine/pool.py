"""One batch of grasps refined in several processes: the caller refines one share, helper processes the others.

A step of refinement is a few hundred small operators and two KD-tree searches per grasp; torch cannot share them
between cores (``RefineConfig.cpu_threads``), so one process uses one core whatever the batch. The grasps of a batch
are independent (every loss term is a sum over grasps, Adam is elementwise, each grasp settles on its own), so
splitting the batch gives each grasp the hand it gets in one process: the tests hold the two equal.

:class:`RefinePool` starts its ``processes − 1`` helpers once (spawned, so they share nothing with the caller's
threads) and keeps them, with the hand model, for every later batch; :meth:`GraspEngine.refine
<c2g_core.pipeline.GraspEngine.refine>` uses one when ``RefineConfig.processes`` > 1. Shares travel as numpy
arrays. The calling script needs the ``if __name__ == "__main__":`` guard (``c2g_core.workers``).
"""

from __future__ import annotations

import dataclasses
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry.sdf import SdfGrid
from c2g_core.hand.model import HandModel
from c2g_core.refine.partial import RefineConfig, RefineResult, refine_grasp
from c2g_core.structs import HandParams
from c2g_core.workers import WorkerDiedError

_HELPER: dict[str, HandModel] = {}
"""What a helper process keeps between shares: its ``"hand"`` (set once by :func:`_start_helper`)."""


def _start_helper(hand: HandModel) -> None:
    torch.set_num_threads(1)
    _HELPER["hand"] = hand.eval()


def _ready() -> bool:
    return "hand" in _HELPER


def _refine_share(arrays: dict[str, np.ndarray], cfg: RefineConfig) -> dict[str, np.ndarray]:
    """Refine one share in a helper: numpy in, numpy out (the share's params, active blocks, divergence flags)."""
    hand = _HELPER["hand"]
    t = {k: torch.from_numpy(v) for k, v in arrays.items()}
    sdf = SdfGrid(values=t["sdf_values"], bbox_min=t["sdf_min"], bbox_max=t["sdf_max"])
    res = refine_grasp(hand, HandParams(t["global_orient"], t["hand_pose"], t["transl"]), t["points"], t["contact"],
                       sdf, cfg, normals=t.get("normals"))  # fmt: skip
    return {**res.params.to_numpy(), "active_blocks": res.active_blocks.numpy(), "diverged": res.diverged.numpy()}


MAX_AUTO_PROCESSES = 4
"""``RefineConfig.processes = None`` uses one process per CPU core, at most this many (each holds torch's memory)."""


def resolve_processes(processes: int | None) -> int:
    """The number of processes ``RefineConfig.processes`` asks for (None: one per CPU core, at most 4)."""
    if processes is None:
        return max(1, min(os.cpu_count() or 1, MAX_AUTO_PROCESSES))
    if processes < 1:
        raise ValueError(f"RefineConfig.processes must be >= 1 or None, got {processes}")
    return int(processes)


def share_bounds(batch: int, shares: int) -> list[tuple[int, int]]:
    """Contiguous ``[lo, hi)`` ranges that split ``batch`` grasps into at most ``shares`` nearly equal non-empty
    shares, the first the largest."""
    if batch < 1 or shares < 1:
        raise ValueError(f"need batch >= 1 and shares >= 1, got {batch} and {shares}")
    n = min(batch, shares)
    q, r = divmod(batch, n)
    edges = np.cumsum([0] + [q + (i < r) for i in range(n)])
    return [(int(a), int(b)) for a, b in zip(edges[:-1], edges[1:])]


class RefinePool:
    """Helper processes that refine shares of a batch beside the caller (see the module docstring).

    Args:
        hand: The hand model every batch is refined with (sent to each helper once).
        processes: The caller plus helpers (at least 2).
    """

    def __init__(self, hand: HandModel, processes: int) -> None:
        if processes < 2:
            raise ValueError(f"a RefinePool needs at least 2 processes (the caller and a helper), got {processes}")
        self.hand, self.processes = hand, int(processes)
        self._pool = ProcessPoolExecutor(
            max_workers=self.processes - 1, mp_context=multiprocessing.get_context("spawn"),
            initializer=_start_helper, initargs=(hand,),
        )  # fmt: skip
        for _ in range(self.processes - 1):  # start the helpers now: they load torch while the caller works
            self._pool.submit(_ready)

    def refine(
        self,
        params: HandParams,
        points: Float[Tensor, "batch num_points 3"],
        contact: Float[Tensor, "batch num_points"],
        sdf: SdfGrid,
        cfg: RefineConfig,
        *,
        on_step: Callable[[int, HandParams, dict[str, Tensor]], None] | None = None,
        normals: Float[Tensor, "batch num_points 3"] | None = None,
    ) -> RefineResult:
        """:func:`~c2g_core.refine.partial.refine_grasp` of the batch, its shares in parallel (CPU tensors, no
        trajectory). ``on_step`` sees the caller's share (the first grasps), which is enough for progress.

        Raises:
            WorkerDiedError: A helper died (the pool is then closed; a new one starts on the next call).
        """
        bounds = share_bounds(len(params), self.processes)
        cpu = dataclasses.replace(cfg, processes=1)

        def share(lo: int, hi: int) -> dict[str, np.ndarray]:
            arrays = {"global_orient": params.global_orient[lo:hi], "hand_pose": params.hand_pose[lo:hi],
                      "transl": params.transl[lo:hi], "points": points[lo:hi], "contact": contact[lo:hi],
                      "sdf_values": sdf.values, "sdf_min": sdf.bbox_min, "sdf_max": sdf.bbox_max}  # fmt: skip
            if normals is not None:
                arrays["normals"] = normals[lo:hi]
            return {k: v.detach().cpu().contiguous().numpy() for k, v in arrays.items()}

        try:
            futures = [self._pool.submit(_refine_share, share(lo, hi), cpu) for lo, hi in bounds[1:]]
            lo, hi = bounds[0]
            first = refine_grasp(self.hand, HandParams(params.global_orient[lo:hi], params.hand_pose[lo:hi],
                                                       params.transl[lo:hi]),
                                 points[lo:hi], contact[lo:hi], sdf, cpu, on_step=on_step,
                                 normals=None if normals is None else normals[lo:hi])  # fmt: skip
            rest = [f.result() for f in futures]
        except BrokenProcessPool as err:
            self.close()
            raise WorkerDiedError(f"a refinement helper process died before finishing its share ({err}); the "
                                  "kernel kills a process that runs out of memory (see `dmesg`). Rerun with "
                                  "RefineConfig.processes=1 (--refine.processes 1)") from err  # fmt: skip
        cat = {k: torch.cat([getattr(first.params, k)] + [torch.from_numpy(r[k]) for r in rest])
               for k in ("global_orient", "hand_pose", "transl")}  # fmt: skip
        return RefineResult(
            params=HandParams(**cat),
            active_blocks=torch.cat([first.active_blocks] + [torch.from_numpy(r["active_blocks"]) for r in rest]),
            diverged=torch.cat([first.diverged] + [torch.from_numpy(r["diverged"]) for r in rest]),
            trajectory=None,
        )

    def close(self) -> None:
        """Stop the helpers (the pool cannot be used afterwards)."""
        self._pool.shutdown(wait=True, cancel_futures=True)
