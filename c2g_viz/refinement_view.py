"""A recorded refinement ready to scrub in the viewer: per-iteration hands, part states and the panel's text."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from c2g_core.hand.topology import FINGER_PARTS, PART_NAMES
from c2g_core.pipeline import GraspEngine
from c2g_core.structs import HandParams

BLOCK_NAMES: tuple[str, ...] = ("global_orient", "transl", *(PART_NAMES[p] for p in FINGER_PARTS))
"""Refinement parameter blocks, in the order of ``RefineTrajectory.active_blocks``."""


@dataclasses.dataclass(frozen=True)
class RefinementView:
    """A recorded refinement, ready to scrub."""

    mode: str
    vertices: np.ndarray  # (T+1, V, 3)
    params: dict[str, np.ndarray]  # each (T+1, ·), absolute hand pose
    part_counts: np.ndarray  # (T+1, 6)
    active_blocks: np.ndarray  # (T+1, 7)
    losses: dict[str, np.ndarray]  # name -> (T+1,)

    @property
    def num_steps(self) -> int:
        return len(self.vertices) - 1


def refinement_view(engine: GraspEngine, mode: str, res: Any) -> RefinementView:
    """The view of a recorded single-hand :class:`~c2g_core.refine.RefineResult` (its trajectory must be recorded)."""
    traj = res.trajectory
    assert traj is not None
    go, hp, tr = traj.global_orient[:, 0], traj.hand_pose[:, 0], traj.transl[:, 0]  # absolute parameters
    verts = engine.hand_vertices(HandParams.from_numpy(go, hp, tr))
    return RefinementView(
        mode=mode, vertices=verts, params={"global_orient": go, "hand_pose": hp, "transl": tr},
        part_counts=traj.part_counts[:, 0], active_blocks=traj.active_blocks[:, 0],
        losses={k: v[:, 0] for k, v in traj.losses.items()},
    )  # fmt: skip


def parts_text(view: RefinementView, t: int, states: list[str]) -> str:
    """The panel's text for iteration ``t``: what is optimised, what penetrates, what is frozen."""
    active = [n for n, on in zip(BLOCK_NAMES, view.active_blocks[t].tolist()) if on]
    pen = [f"{n} ({int(c)})" for n, c in zip(PART_NAMES, view.part_counts[t]) if c > 0]
    frozen = [n for n, s in zip(PART_NAMES, states) if s == "frozen"]
    mode = {"pap": "PAP", "global": "global", "none": "none"}[view.mode]
    return (f"**Iteration {t} / {view.num_steps}** · {mode}  \n"
            f"**Optimising:** {', '.join(active) or 'nothing'}  \n"
            f"**Penetrating (vertices):** {', '.join(pen) or 'none'}  \n"
            f"**Frozen parts:** {', '.join(frozen) or 'none'}")  # fmt: skip
