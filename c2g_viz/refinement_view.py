"""A recorded refinement ready to scrub in the viewer: per-iteration hands, part states and the panel's text."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from c2g_core.hand.topology import FINGER_PARTS, PALM, PART_NAMES
from c2g_core.pipeline import GraspEngine
from c2g_core.refine import RefineConfig
from c2g_core.refine.selection import SelectionConfig
from c2g_core.structs import HandParams

VIEWER_REFINE = RefineConfig(w_hand_sdf=10.0)
"""The explorer's refinement defaults: the paper's, plus hand vertices inside the object weighted 10. The paper's
L_ptr counts object points inside the hand, so a fingertip poking into the object between sampled points gives it no
gradient and PAP frees the finger without moving it (the default demo: index and middle stay at 21 and 35 vertices
in). With the extra term the index leaves and the count falls to 35 (tests/viz/test_browser_demo.py). The middle
finger stays in: 200 steps of its own joints do not pull it out (the panel's table shows it). `c2g generate` keeps
the paper's loss (0); set the "Hand-in-object weight" to 0 in the panel, or --refine.w-hand-sdf 0, for the paper's."""

BLOCK_NAMES: tuple[str, ...] = ("global_orient", "transl", *(PART_NAMES[p] for p in FINGER_PARTS))
"""Refinement parameter blocks, in the order of ``RefineTrajectory.active_blocks``."""


@dataclasses.dataclass(frozen=True)
class RefinementView:
    """A recorded refinement, ready to scrub."""

    mode: str
    vertices: np.ndarray  # (T+1, V, 3)
    params: dict[str, np.ndarray]  # each (T+1, ·), absolute hand pose
    part_counts: np.ndarray  # (T+1, 6) hand vertices inside the object (what the selection counts)
    part_points_inside: np.ndarray  # (T+1, 6) object points inside each part (what L_ptr sees)
    active_blocks: np.ndarray  # (T+1, 7)
    losses: dict[str, np.ndarray]  # name -> (T+1,)
    selection: SelectionConfig = SelectionConfig()

    @property
    def num_steps(self) -> int:
        return len(self.vertices) - 1


def refinement_view(
    engine: GraspEngine, mode: str, res: Any, selection: SelectionConfig | None = None
) -> RefinementView:
    """The view of a recorded single-hand :class:`~c2g_core.refine.RefineResult` (its trajectory must be recorded)."""
    traj = res.trajectory
    assert traj is not None
    go, hp, tr = traj.global_orient[:, 0], traj.hand_pose[:, 0], traj.transl[:, 0]  # absolute parameters
    verts = engine.hand_vertices(HandParams.from_numpy(go, hp, tr))
    return RefinementView(
        mode=mode, vertices=verts, params={"global_orient": go, "hand_pose": hp, "transl": tr},
        part_counts=traj.part_counts[:, 0], part_points_inside=traj.part_points_inside[:, 0],
        active_blocks=traj.active_blocks[:, 0], losses={k: v[:, 0] for k, v in traj.losses.items()},
        selection=selection if selection is not None else SelectionConfig(),
    )  # fmt: skip


def selection_reasons(view: RefinementView) -> list[str]:
    """Why each part is free or frozen: its penetrating-vertex count before the first step against the rule."""
    if view.mode != "pap":
        return [{"global": "global: every block is free", "none": "no refinement"}[view.mode]] * len(PART_NAMES)
    sel, n0 = view.selection, view.part_counts[0].astype(int)
    total, palm = int(n0.sum()), int(n0[PALM])
    if sel.skip_min < total < sel.skip_max:
        return [f"skipped: {sel.skip_min} < {total} in all < {sel.skip_max}"] * len(PART_NAMES)
    palm_frees = palm >= sel.palm_min or (sel.all_when_palm_clear and palm == 0)
    palm_why = (f"{palm} ≥ palm_min {sel.palm_min}: frees every block" if palm >= sel.palm_min else
                "no palm vertex inside: frees every block (official rule)" if palm_frees else
                f"{palm} < palm_min {sel.palm_min}")  # fmt: skip
    out = [palm_why]
    for p in FINGER_PARTS:
        n = int(n0[p])
        out.append("freed with the palm" if palm_frees else f"{n} ≥ finger_min {sel.finger_min}" if
                   n >= sel.finger_min else f"{n} < finger_min {sel.finger_min}")  # fmt: skip
    return out


def parts_text(view: RefinementView, t: int, states: list[str]) -> str:
    """The panel's text for iteration ``t``: per part, its penetration as the selection counts it (hand vertices in
    the object) and as the loss sees it (object points in the part), its state, and why."""
    mode = {"pap": "PAP", "global": "global", "none": "none"}[view.mode]
    rows = [
        f"| {name} | {int(view.part_counts[t, p])} | {int(view.part_points_inside[t, p])} | {state} | {why} |"
        for p, (name, state, why) in enumerate(zip(PART_NAMES, states, selection_reasons(view)))
    ]
    blind = [PART_NAMES[p] for p in range(len(PART_NAMES))
             if view.part_counts[t, p] > 0 and view.part_points_inside[t, p] == 0 and states[p] != "frozen"]
    note = (f"  \n*{', '.join(blind)}: inside the object, but no object point lies inside it, so L_ptr has no "
            "gradient there (raise the hand-in-object weight).*" if blind else "")  # fmt: skip
    return (f"**Iteration {t} / {view.num_steps}** · {mode} · vertices in the object: "
            f"{int(view.part_counts[t].sum())} (start {int(view.part_counts[0].sum())})\n\n"
            "| part | vertices in object | object points in it | state | why |\n|---|---|---|---|---|\n"
            + "\n".join(rows) + note)  # fmt: skip
