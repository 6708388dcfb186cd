"""Penetration-aware partial (PAP) and global refinement of predicted grasps (paper §3.3).

``refine_grasp`` minimises ``w_cst·L_cst + w_ptr·L_ptr + w_reg·‖θ − θ0‖`` (plus the grip, hand-in-object and touch
terms, not in the paper and off by default)
with Adam over the blocks chosen by :func:`~c2g_core.refine.selection.select_blocks` (PAP), over all blocks (global),
or over none. Frozen blocks keep their values exactly: their gradients are masked and their values restored after
every step.

Batching: the loss is summed over grasps and Adam is element-wise, so refining a batch gives the same result as
refining each grasp alone. With ``settle_stop`` a grasp whose hand has stopped moving leaves the batch; the grasps
that stay keep their Adam moments and neighbour lists, so they refine exactly as they would in the full batch.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Callable
from typing import Literal

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.device import torch_threads
from c2g_core.geometry.contact import contact_cutoff
from c2g_core.geometry.interior import compute_interior
from c2g_core.geometry.neighbour_list import DEFAULT_SKIN_M, NeighbourList
from c2g_core.geometry.sdf import SdfGrid
from c2g_core.hand.model import HandModel
from c2g_core.hand.topology import PART_NAMES
from c2g_core.losses.consistency import contact_consistency_loss
from c2g_core.losses.grip import grip_loss
from c2g_core.losses.penetration import penetration_loss_from_interior
from c2g_core.losses.touch import part_touch_loss
from c2g_core.refine.selection import (
    NUM_BLOCKS,
    SELECTION_PRESETS,
    SelectionConfig,
    parameter_masks,
    select_blocks,
)
from c2g_core.structs import HandParams

log = logging.getLogger(__name__)

RefineMode = Literal["pap", "global", "none"]


@dataclasses.dataclass(frozen=True)
class RefineConfig:
    """Refinement settings (defaults: the paper's, except ``lr``, the official code's, and the mean reduction)."""

    mode: RefineMode = "pap"
    """'pap' (penetration-aware partial), 'global' (all parameters) or 'none'."""
    steps: int = 200
    """Adam steps."""
    lr: float = 2e-3
    """Adam learning rate: the official code's 2e-3 (the paper says 2e-4, which removes less penetration in 200 steps;
    docs/results.md, "Refinement settings")."""
    lr_schedule: Literal["constant", "cosine"] = "constant"
    """'constant' (the paper's and the official code's) or 'cosine': decay the learning rate to zero over `steps`,
    so the hands settle instead of wandering at a constant step size (val E-GSR −1.6 points, −3.6 … +0.3;
    docs/performance.md, "Stopping the grasps that have settled")."""
    w_cst: float = 0.1
    """Weight of the contact-consistency loss ‖C′ − C″‖² (reduced over points by `consistency_reduction`)."""
    w_ptr: float = 2.0
    """Weight of the penetration loss (object points inside the hand)."""
    w_reg: float = 0.2
    """Weight of ‖θ − θ0‖, the pull towards GraspNet's pose (L2 norm over the free parameters)."""
    w_hand_sdf: float = 0.0
    """Extra weight on Σ relu(−sdf) of hand vertices inside the object (not in the paper; 0 keeps it out)."""
    w_grip: float = 0.0
    """Weight of the grip loss (`c2g_core.losses.grip`: how far the hand's contacts are from balancing; not in the
    paper; 0 keeps it out). Needs the object normals."""
    w_touch: float = 0.0
    """Weight of the touch term (`c2g_core.losses.touch`, against GraspNet's hand): every part that touches the
    object in GraspNet's hand is pulled back onto the surface when refinement moves it away, so a hand that leaves
    the object keeps its contacts (not in the paper; 0 keeps it out; docs/results.md, "Refinement that keeps the
    contacts, tried"). Needs the object normals."""
    penetration_form: Literal["paper", "code"] = "paper"
    """'paper': mean distance over interior points; 'code': sum of squared distances."""
    consistency_reduction: Literal["mean", "sum"] = "mean"
    """Reduce the consistency loss over the object points by their mean (default) or sum. The paper writes the
    squared norm (a sum), but with its weights a sum over 2048 points makes the consistency term dwarf the
    penetration term, and PAP barely moves the hand out of the object; the per-point mean restores the balance the
    paper's PAP results imply (docs/results.md, "Refinement settings")."""
    consistency_on_prior: bool = True
    """Measure C″ against the hand's contact-prone prior vertices (paper) instead of all vertices (code)."""
    selection: SelectionConfig = SelectionConfig()
    """Part-selection thresholds (PAP only)."""
    inside_margin_m: float = 0.0
    """A hand vertex counts as penetrating when its SDF is below −margin (metres)."""
    interior_cutoff_m: float | None = 0.03
    """Object points farther than this from every hand vertex are outside the hand, without a full search (must
    exceed the hand's half-thickness: the default hand's deepest interior point is 2.0 cm from a vertex). None
    searches every point."""
    neighbour_lists: bool = False
    """Answer the losses' nearest-vertex searches from neighbour lists that are rebuilt only when a grasp's hand has
    moved more than the skin (exactly the answer of a fresh search at every step). Off by default: since the fresh
    search is pykdtree's KD-tree the lists no longer beat it (docs/performance.md, "One thread, a faster tree")."""
    skin_m: float = DEFAULT_SKIN_M
    """How far (metres) the hand may move before a grasp's neighbour lists are rebuilt."""
    cpu_threads: int | None = 1
    """torch threads while refining on the CPU (torch's setting is restored afterwards). A step's operators are too
    small to share: on 2 threads 16 grasps refine 1.1–1.3× slower than on 1, at 2.5× the CPU time, in
    docs/performance.md ("One thread, a faster tree"). None: torch's setting."""
    processes: int | None = 1
    """Processes that refine one batch on the CPU, each a share of its grasps (c2g_core.refine.pool). The grasps
    are independent, so the hands are those of one process; 16 grasps refine about 1.5× faster in 2 processes
    than in 1, as docs/performance.md ("Two processes") measures. Above 1 the engine starts helper processes once
    and keeps them; they are spawned, so a script that asks for them needs the `if __name__ == "__main__":` guard.
    The default, 1, refines in the calling process, which is safe in any script (`c2g eval` runs its objects in
    parallel instead); None uses one process per CPU core, at most 4 (c2g generate and the viewer)."""
    settle_stop: bool = True
    """Stop refining a grasp once it has settled: when no vertex of its hand moved more than `settle_m` over the
    last `settle_window` steps, its parameters are final and it leaves the batch, so the steps left cost less. The
    val pipeline's figures do not move (docs/performance.md, "Stopping the grasps that have settled"); False runs
    every grasp for all `steps`, as the paper does."""
    settle_window: int = 10
    """Steps between two settle checks, the span the hands' movement is measured over."""
    settle_m: float = 1e-4
    """Largest vertex movement (metres) over `settle_window` steps that counts as settled."""
    clear_stop: bool = False
    """With `settle_stop`, also stop a grasp once no object point was inside its hand (L_ptr = 0) at any step of
    the last `settle_window`: the penetration it was refined for is gone. Without it, a hand PAP frees whole keeps
    wandering at the constant learning rate until the last step. A quarter faster, but that wander brings the hands
    back onto the object: val E-GSR −3.3 points (−5.3 … −1.5), so off by default (docs/performance.md, "Stopping the
    grasps that are clear, tried")."""


def refine_preset(name: str) -> RefineConfig:
    """``paper`` or ``official`` (the official code's PAP selection thresholds)."""
    return RefineConfig(selection=SELECTION_PRESETS[name][1])


@dataclasses.dataclass(frozen=True)
class RefineTrajectory:
    """Everything recorded per step (index 0 = before the first step); arrays are numpy, step-major."""

    global_orient: np.ndarray  # (T+1, B, 3)
    hand_pose: np.ndarray  # (T+1, B, 45)
    transl: np.ndarray  # (T+1, B, 3)
    part_counts: np.ndarray  # (T+1, B, 6) penetrating hand vertices per part (palm, thumb, ..., pinky)
    part_depth_m: np.ndarray  # (T+1, B, 6) deepest penetration per part, metres
    part_points_inside: np.ndarray  # (T+1, B, 6) object points inside the hand per part (what L_ptr sees)
    active_blocks: np.ndarray  # (T+1, B, 7) blocks being optimised (see selection.BLOCK_NAMES)
    losses: dict[str, np.ndarray]  # name -> (T+1, B)

    @property
    def num_steps(self) -> int:
        return self.global_orient.shape[0] - 1


@dataclasses.dataclass(frozen=True)
class RefineResult:
    """Refined parameters, the blocks that were optimised and, when recorded, the trajectory."""

    params: HandParams
    active_blocks: Tensor  # (B, 7) bool
    diverged: Tensor  # (B,) bool: the grasp hit a non-finite value and was reset to its last finite state
    trajectory: RefineTrajectory | None


@dataclasses.dataclass(frozen=True)
class PartPenetration:
    counts: Tensor  # (B, 6) int
    depth_m: Tensor  # (B, 6)


def part_penetration(
    hand_verts: Float[Tensor, "batch num_verts 3"], parts: Tensor, sdf: SdfGrid, margin_m: float = 0.0
) -> PartPenetration:
    """Count the hand vertices inside the object (SDF grid) and their deepest penetration, per part."""
    with torch.no_grad():
        d = sdf.query(hand_verts)  # (B, V), negative inside
        inside = d < -margin_m
        onehot = torch.nn.functional.one_hot(parts.long(), len(PART_NAMES)).to(d.dtype)  # (V, 6)
        counts = (inside.to(d.dtype) @ onehot).round().long()
        depth = torch.relu(-d)[..., None] * onehot * inside[..., None]
        return PartPenetration(counts=counts, depth_m=depth.amax(dim=1))


@dataclasses.dataclass(frozen=True)
class _Searches:
    """The neighbour lists of the two searches of the loss (None: search afresh)."""

    interior: NeighbourList | None = None
    contact: NeighbourList | None = None


def points_inside_per_part(
    points: Float[Tensor, "batch num_points 3"], hand_verts: Float[Tensor, "batch num_verts 3"], hand: HandModel,
    cutoff_m: float | None,
) -> Tensor:
    """(B, 6) object points inside the hand, each counted for the part of its nearest hand vertex: the penetration
    the loss L_ptr sees (the selection counts hand vertices inside the object instead)."""
    with torch.no_grad():
        res = compute_interior(points.float(), hand_verts.float(), hand_faces=hand.faces, cutoff_m=cutoff_m)
        part = hand.parts.long()[res.idx]  # (B, N)
        onehot = torch.nn.functional.one_hot(part, len(PART_NAMES)) * res.interior[..., None]
        return onehot.sum(1)


def _loss_terms(
    hand: HandModel, params: list[Tensor], init: list[Tensor], points: Tensor, contact: Tensor, sdf: SdfGrid,
    cfg: RefineConfig, record: bool, normals: Tensor | None, searches: _Searches, init_verts: Tensor,
) -> tuple[dict[str, Tensor], Tensor]:
    go, hp, tr = params
    verts = hand(go, hp, transl=tr).vertices
    ids = hand.prior_ids if cfg.consistency_on_prior else None
    inside = compute_interior(points.float(), verts.float(), hand_faces=hand.faces, cutoff_m=cfg.interior_cutoff_m,
                              search=searches.interior)  # fmt: skip
    # C'' needs the nearest prior vertex within its cut-off; a point whose nearest vertex of all is farther has none
    # (the prior vertices are some of them), so only the others are searched: the same map, fewer queries.
    maybe_near = None
    if ids is not None and searches.contact is None:
        maybe_near = inside.signed_dists.detach().abs() <= contact_cutoff()
    terms = {
        "consistency": contact_consistency_loss(
            contact, points, verts, ids, reduction=cfg.consistency_reduction, fast_search=True,
            search=searches.contact, maybe_near=maybe_near,
        ),
        "penetration": penetration_loss_from_interior(inside.signed_dists.abs(), inside.interior,
                                                      cfg.penetration_form),
        "regulariser": torch.cat([p - p0 for p, p0 in zip(params, init)], dim=1).square().sum(1).add(1e-12).sqrt(),
    }  # fmt: skip
    if cfg.w_hand_sdf > 0 or record:  # not in the paper's loss: computed only when weighted or recorded
        with torch.set_grad_enabled(cfg.w_hand_sdf > 0 and torch.is_grad_enabled()):
            terms["hand_in_object"] = torch.relu(-sdf.query(verts)).sum(1)
    if cfg.w_grip > 0:
        assert normals is not None
        terms["grip"] = grip_loss(points, normals, verts, ids, fast_search=True)
    if cfg.w_touch > 0:
        assert normals is not None
        terms["touch"] = part_touch_loss(points, normals, verts, init_verts, hand.parts, len(PART_NAMES))
    return terms, verts


def _numpy(t: Tensor) -> np.ndarray:
    """A detached CPU copy of ``t`` as numpy (for the recorded trajectory)."""
    return t.detach().cpu().numpy().copy()


def _weighted(terms: dict[str, Tensor], cfg: RefineConfig) -> Tensor:
    total = cfg.w_cst * terms["consistency"] + cfg.w_ptr * terms["penetration"] + cfg.w_reg * terms["regulariser"]
    if cfg.w_hand_sdf > 0:
        total = total + cfg.w_hand_sdf * terms["hand_in_object"]
    if cfg.w_touch > 0:
        total = total + cfg.w_touch * terms["touch"]
    return total + cfg.w_grip * terms["grip"] if cfg.w_grip > 0 else total


@dataclasses.dataclass
class _Active:
    """The grasps still being refined: their global indices ``ids`` and every per-grasp tensor the steps need."""

    ids: Tensor  # (A,) long, indices into the caller's batch
    init: list[Tensor]  # θ0: global_orient, hand_pose, transl
    masks: list[Tensor]  # the optimised entries of each
    free: list[Tensor]  # the optimised parameters (leaves)
    last_good: list[Tensor]  # the last finite values
    diverged: Tensor  # (A,) bool
    points: Tensor
    contact: Tensor
    normals: Tensor | None
    v0: Tensor  # GraspNet's hand vertices (the touch term's reference)
    searches: _Searches
    opt: torch.optim.Adam

    @classmethod
    def start(cls, init: list[Tensor], masks: list[Tensor], points: Tensor, contact: Tensor, normals: Tensor | None,
              v0: Tensor, cfg: RefineConfig, steps: int) -> _Active:  # fmt: skip
        free = [p.clone().requires_grad_(True) for p in init]
        searches = _Searches()
        if cfg.neighbour_lists and steps:
            pts = points.float()
            searches = _Searches(NeighbourList(pts, cfg.interior_cutoff_m, cfg.skin_m),
                                 NeighbourList(pts, contact_cutoff(), cfg.skin_m))  # fmt: skip
        b = init[0].shape[0]
        return cls(torch.arange(b, device=init[0].device), init, masks, free, [p.detach().clone() for p in init],
                   torch.zeros(b, dtype=torch.bool, device=init[0].device), points, contact, normals, v0, searches,
                   torch.optim.Adam(free, lr=cfg.lr))  # fmt: skip

    def loss_terms(self, hand: HandModel, sdf: SdfGrid, cfg: RefineConfig, record: bool
                   ) -> tuple[dict[str, Tensor], Tensor]:  # fmt: skip
        return _loss_terms(hand, self.free, self.init, self.points, self.contact, sdf, cfg, record, self.normals,
                           self.searches, self.v0)  # fmt: skip

    def set_lr(self, lr: float) -> None:
        for group in self.opt.param_groups:
            group["lr"] = lr

    def step(self, loss: Tensor, step: int) -> None:
        """One Adam step on the free entries; frozen entries and diverged grasps keep their values exactly."""
        self.opt.zero_grad(set_to_none=False)
        finite = torch.isfinite(loss)
        torch.where(finite & ~self.diverged, loss, torch.zeros_like(loss)).sum().backward()
        with torch.no_grad():
            for p, m in zip(self.free, self.masks):
                p.grad.mul_(m & ~self.diverged[:, None])
                p.grad.nan_to_num_(0.0, 0.0, 0.0)
        self.opt.step()
        with torch.no_grad():
            bad = ~finite.clone()
            for p, p0, m in zip(self.free, self.init, self.masks):
                p.copy_(torch.where(m, p, p0))  # frozen blocks keep their exact values
                bad |= ~torch.isfinite(p).all(1)
            if bad.any():
                log.warning("refinement diverged for %d grasp(s) at step %d: reset", int(bad.sum()), step)
                self.diverged |= bad
            for p, good in zip(self.free, self.last_good):
                p.copy_(torch.where(self.diverged[:, None], good, p))
                good.copy_(p)

    def write_back(self, final: list[Tensor], diverged: Tensor, rows: Tensor) -> None:
        """Copy the parameters and divergence flags of the active ``rows`` (a mask) into the caller's batch."""
        ids = self.ids[rows]
        for f, p in zip(final, self.free):
            f[ids] = p.detach()[rows]
        diverged[ids] = self.diverged[rows]

    def without(self, leaving: Tensor) -> _Active:
        """The grasps that stay (``leaving`` is a mask), with their Adam moments and neighbour lists as they are."""
        keep = torch.nonzero(~leaving).squeeze(1)
        free = [p.detach()[keep].clone().requires_grad_(True) for p in self.free]
        opt = torch.optim.Adam(free, lr=self.opt.param_groups[0]["lr"])
        for old, new in zip(self.free, free):
            state = self.opt.state.get(old)
            if state:
                opt.state[new] = {k: v if k == "step" else v[keep].clone() for k, v in state.items()}
        searches = _Searches(*(None if s is None else s.subset(keep) for s in (self.searches.interior,
                                                                                self.searches.contact)))  # fmt: skip
        return _Active(self.ids[keep], [p[keep] for p in self.init], [m[keep] for m in self.masks], free,
                       [g[keep].clone() for g in self.last_good], self.diverged[keep], self.points[keep],
                       self.contact[keep], None if self.normals is None else self.normals[keep], self.v0[keep],
                       searches, opt)  # fmt: skip


class _Recorder:
    """The per-step trajectory of every grasp of the batch; a grasp that left the batch repeats its last values."""

    def __init__(self, hand: HandModel, sdf: SdfGrid, cfg: RefineConfig, blocks: Tensor, points: Tensor) -> None:
        self.hand, self.sdf, self.cfg, self.blocks, self.points = hand, sdf, cfg, blocks, points
        b = blocks.shape[0]
        self._last = {k: np.zeros((b, len(PART_NAMES)), dtype=np.int64) for k in ("counts", "inside")}
        self._last["depth"] = np.zeros((b, len(PART_NAMES)), dtype=np.float32)
        self._last["total"] = np.zeros(b, dtype=np.float32)
        self.rows: dict[str, list[np.ndarray]] = {k: [] for k in ("go", "hp", "tr", "counts", "depth", "inside")}
        self.losses: dict[str, list[np.ndarray]] = {}

    def add(self, ids: Tensor, params: list[Tensor], verts: Tensor, terms: dict[str, Tensor], total: Tensor) -> None:
        pen = part_penetration(verts, self.hand.parts, self.sdf, self.cfg.inside_margin_m)
        rows = ids.cpu().numpy()
        inside = points_inside_per_part(self.points[ids], verts, self.hand, self.cfg.interior_cutoff_m)
        for key, value in (("counts", pen.counts), ("depth", pen.depth_m), ("inside", inside), ("total", total)):
            self._last[key] = self._last[key].copy()
            self._last[key][rows] = _numpy(value)
        for key, value in zip(("go", "hp", "tr"), params):
            self.rows[key].append(_numpy(value))
        for key in ("counts", "depth", "inside"):
            self.rows[key].append(self._last[key])
        for name, value in terms.items():
            self.losses.setdefault(name, []).append(_numpy(value))
        self.losses.setdefault("total", []).append(self._last["total"])

    def trajectory(self, steps: int) -> RefineTrajectory:
        """The recorded steps, the last repeated up to ``steps`` where every grasp settled before."""

        def stacked(values: list[np.ndarray]) -> np.ndarray:
            return np.stack(values + [values[-1]] * (steps + 1 - len(values)))

        return RefineTrajectory(
            global_orient=stacked(self.rows["go"]), hand_pose=stacked(self.rows["hp"]),
            transl=stacked(self.rows["tr"]), part_counts=stacked(self.rows["counts"]),
            part_depth_m=stacked(self.rows["depth"]), part_points_inside=stacked(self.rows["inside"]),
            active_blocks=np.repeat(_numpy(self.blocks)[None], steps + 1, axis=0),
            losses={k: stacked(v) for k, v in self.losses.items()},
        )  # fmt: skip


def _refine_steps(run: _Active, steps: int, hand: HandModel, sdf: SdfGrid, cfg: RefineConfig, record: bool,
                  final: list[Tensor], diverged: Tensor,
                  observe: Callable[[_Active, int, dict[str, Tensor], Tensor], None]) -> None:  # fmt: skip
    """The Adam steps, with the settle checks; every grasp's parameters end in ``final``."""
    terms, verts = run.loss_terms(hand, sdf, cfg, record)
    observe(run, 0, terms, verts)
    settled_at = verts.detach()
    clear = terms["penetration"].detach() == 0  # no object point inside the hand at any step since the last check
    for step in range(steps):
        if cfg.lr_schedule == "cosine":  # from lr down to 0 over `steps`
            run.set_lr(cfg.lr * 0.5 * (1.0 + math.cos(math.pi * step / steps)))
        run.step(_weighted(terms, cfg), step)
        terms, verts = run.loss_terms(hand, sdf, cfg, record)
        observe(run, step + 1, terms, verts)
        clear &= terms["penetration"].detach() == 0
        if cfg.settle_stop and (step + 1) % cfg.settle_window == 0 and step + 1 < steps:
            settled = (verts.detach() - settled_at).norm(dim=-1).amax(dim=1) <= cfg.settle_m
            if cfg.clear_stop:
                settled |= clear
            if bool(settled.all()):
                break
            if bool(settled.any()):
                run.write_back(final, diverged, settled)
                run = run.without(settled)
                # the next step's loss must hang off the new leaves, so it is evaluated again on the grasps left
                terms, verts = run.loss_terms(hand, sdf, cfg, record)
            settled_at = verts.detach()
            clear = terms["penetration"].detach() == 0
    run.write_back(final, diverged, torch.ones(len(run.ids), dtype=torch.bool, device=run.ids.device))


def refine_grasp(
    hand: HandModel,
    params: HandParams,
    points: Float[Tensor, "batch num_points 3"],
    contact: Float[Tensor, "batch num_points"],
    sdf: SdfGrid,
    cfg: RefineConfig = RefineConfig(),
    *,
    record: bool = False,
    on_step: Callable[[int, HandParams, dict[str, Tensor]], None] | None = None,
    normals: Float[Tensor, "batch num_points 3"] | None = None,
) -> RefineResult:
    """Refine a batch of grasps of one object.

    Args:
        hand: the hand model (any vertex count).
        params: GraspNet's prediction (θ0), object frame.
        points: object points (B, N, 3) (the same cloud repeated is fine).
        contact: the target contact map C′ per grasp.
        sdf: the object's SDF grid (negative inside), used to find penetrating hand vertices.
        cfg: weights, steps and the selection rule.
        record: keep the full per-step trajectory.
        on_step: called after every step with (step, params, per-grasp loss terms) — e.g. to animate a viewer.
        normals: outward unit normals of ``points``; needed only when ``cfg.w_grip`` or ``cfg.w_touch`` > 0.

    Returns:
        A :class:`RefineResult`; never contains NaN (diverging grasps are reset to their last finite state).
    """
    for name in ("w_grip", "w_touch"):
        if getattr(cfg, name) > 0 and normals is None:
            raise ValueError(f"RefineConfig.{name} > 0 needs the object normals: pass normals= to refine_grasp")
    init = [params.global_orient.detach().float(), params.hand_pose.detach().float(), params.transl.detach().float()]
    b, device = init[0].shape[0], init[0].device
    parts = hand.parts
    with torch.no_grad():
        v0 = hand(init[0], init[1], transl=init[2]).vertices
    pen0 = part_penetration(v0, parts, sdf, cfg.inside_margin_m)
    if cfg.mode == "pap":
        blocks = select_blocks(pen0.counts, cfg.selection)
    elif cfg.mode == "global":
        blocks = torch.ones(b, NUM_BLOCKS, dtype=torch.bool, device=device)
    elif cfg.mode == "none":
        blocks = torch.zeros(b, NUM_BLOCKS, dtype=torch.bool, device=device)
    else:
        raise ValueError(f"unknown refinement mode {cfg.mode!r}; use 'pap', 'global' or 'none'")
    m_go, m_tr, m_hp = parameter_masks(blocks)
    steps = cfg.steps if cfg.mode != "none" and bool(blocks.any()) else 0
    if cfg.lr_schedule not in ("constant", "cosine"):
        raise ValueError(f"unknown lr_schedule {cfg.lr_schedule!r}; use 'constant' or 'cosine'")
    if cfg.settle_window < 1:
        raise ValueError(f"settle_window must be >= 1, got {cfg.settle_window}")
    if cfg.processes is not None and cfg.processes < 1:
        raise ValueError(f"RefineConfig.processes must be >= 1 or None, got {cfg.processes}")
    if cfg.cpu_threads is not None and cfg.cpu_threads < 1:
        raise ValueError(f"RefineConfig.cpu_threads must be >= 1 or None, got {cfg.cpu_threads}")
    if cfg.clear_stop and not cfg.settle_stop:
        raise ValueError("RefineConfig.clear_stop works through the settle checks: it needs settle_stop=True "
                         "(drop --refine.no-settle-stop)")
    # The grasps still being refined (all of them unless cfg.settle_stop) and everything per grasp they need.
    run = _Active.start(init, [m_go, m_hp, m_tr], points, contact, normals, v0, cfg, steps)
    final = [p.detach().clone() for p in init]  # every grasp's parameters, written back as grasps leave the batch
    diverged = torch.zeros(b, dtype=torch.bool, device=device)
    recorder = _Recorder(hand, sdf, cfg, blocks, points) if record else None
    shown: dict[str, Tensor] = {}  # every grasp's latest loss terms (a grasp that left keeps its last ones)

    def _observe(run: _Active, step: int, terms: dict[str, Tensor], verts: Tensor) -> None:
        if recorder is None and on_step is None:
            return
        for name, value in terms.items():
            full = shown.get(name, torch.zeros(b, dtype=value.dtype, device=device))
            shown[name] = full.index_copy(0, run.ids, value.detach())
        params_now = [f.index_copy(0, run.ids, p.detach()) for f, p in zip(final, run.free)]
        if recorder is not None:
            recorder.add(run.ids, params_now, verts.detach(), shown, _weighted(terms, cfg).detach())
        if on_step is not None and step > 0:
            on_step(step, HandParams(*params_now), dict(shown))

    with torch_threads(cfg.cpu_threads if device.type == "cpu" else None):
        _refine_steps(run, steps, hand, sdf, cfg, record, final, diverged, _observe)
    out = HandParams(global_orient=final[0], hand_pose=final[1], transl=final[2])
    traj = recorder.trajectory(steps) if recorder is not None else None
    return RefineResult(params=out, active_blocks=blocks, diverged=diverged, trajectory=traj)
