"""Grasp synthesis for C2G-Synth: batched energy optimisation with annealing, then close-until-contact.

The recipe follows DexGraspNet, tuned for a CPU (docs/dataset_card.md): per object, ``batch`` hands start
around the inflated convex hull (:mod:`c2g_core.synth.init`); the state (translation, global axis-angle,
anatomical joint angles box-clamped to the hand's limits) follows an RMSProp-like gradient step on the energy
of :mod:`c2g_core.synth.energies`, and each proposal is accepted per hand by the Metropolis rule at a
temperature that cools over the run. Contact vertices are drawn from the hand's palmar pads, contact 0 always
on the thumb pad, the others from pools that depend on the hand's template, and are redrawn with a low
probability per step. A GraspIt-like post-process then bends each finger until it touches the surface
(reverting penetration) and squeezes by at most ``squeeze`` metres. Grasp types are labelled from which parts
touch. Everything is seeded: the same object, config and seed give bit-identical hands (fixed torch threads).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import torch
import trimesh
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.geometry.normals import vertex_normals
from c2g_core.geometry.sampling import sample_surface_points
from c2g_core.geometry.sdf import SdfGrid, build_sdf_grid
from c2g_core.hand.anatomy import palm_axes
from c2g_core.hand.lbs import MeanShapeSkinning
from c2g_core.hand.model import HandModel
from c2g_core.hand.topology import FINGER_PARTS, INDEX, MIDDLE, PALM, PART_JOINTS, RING, THUMB
from c2g_core.synth import energies as en
from c2g_core.synth.init import TEMPLATE_NAMES, InitConfig, angles_to_pose, initial_hands, template_angles

GRASP_TYPES: tuple[str, ...] = ("power", "pinch", "tripod", "precision", "side", "other")
"""Grasp-type labels, assigned from the touching parts by :func:`label_grasp_types`."""


@dataclasses.dataclass(frozen=True)
class OptimConfig:
    """Annealed gradient optimisation of the grasp energy."""

    iterations: int = 800
    """Optimisation steps per batch (`c2g data synth` sets it from `--iterations`)."""
    step_size: float = 0.005
    """Initial step of the normalised gradient update (metres for translation, radians for angles)."""
    step_final_ratio: float = 0.05
    """Step size at the last iteration relative to the first (exponential decay over the run)."""
    temperature: float = 5.0
    """Initial Metropolis temperature T0."""
    temperature_final_ratio: float = 1e-3
    """Temperature at the last iteration relative to T0 (exponential decay compressed to the run)."""
    rms_weight: float = 0.98
    """Weight of the new squared gradient in the running mean (DexGraspNet's 0.98)."""
    contact_redraw: float = 0.05
    """Probability per step and contact of redrawing the contact vertex."""
    num_contacts: int = 4
    """Contact vertices per hand (the first on the thumb pad)."""
    torque_length: float = 0.05
    """Length that makes the force-closure torque term dimensionless, metres."""
    inside_points: int = 96
    """Object surface points of the object-inside-hand term."""
    inside_vertex_stride: int = 4
    """Every n-th hand vertex is used by the object-inside-hand term."""
    spen_margin: float = 0.016
    """Keypoints of different fingers closer than this are penalised, metres."""
    sdf_spacing: float = 0.0025
    """Target SDF grid spacing, metres (resolution is derived from the object size)."""
    sdf_resolution_max: int = 128
    """Upper bound on the SDF grid resolution per axis."""
    weights: en.EnergyWeights = en.EnergyWeights()
    """Weights of the energy terms."""


@dataclasses.dataclass(frozen=True)
class CloseConfig:
    """GraspIt-like close-until-contact post-process."""

    coarse_step: float = 0.03
    """Bend increment per step of every joint of a closing finger, radians."""
    fine_step: float = 0.006
    """Bend increment once a finger is within `contact_dist`, radians."""
    max_steps: int = 60
    """Upper bound on closing steps."""
    contact_dist: float = 0.0015
    """A finger is in contact when one of its vertices is this close to the surface, metres."""
    max_penetration: float = 0.002
    """A coarse step that pushes a finger deeper than this is reverted, metres."""
    squeeze: float = 0.0005
    """Fine steps continue until a finger is this deep inside the surface (then the last one is reverted)."""
    open_step: float = 0.03
    """Opening increment for fingers that start deeper than `max_penetration`, radians."""
    thumb_twist_ratio: float = 0.5
    """CMC twist increment of the closing thumb per unit bend increment."""
    thumb_spread_ratio: float = 0.5
    """CMC palmar spread increment (negative spread) of the closing thumb per unit bend increment."""
    touch_dist: float = 0.002
    """A part touches the object when a vertex is within this distance (grasp-type labels), metres."""


class SynthBatch(NamedTuple):
    """Result of synthesising one batch of hands on one object (all CPU tensors)."""

    global_orient: Float[Tensor, "batch 3"]
    hand_pose: Float[Tensor, "batch 45"]
    """Absolute articulation."""
    transl: Float[Tensor, "batch 3"]
    vertices: Float[Tensor, "batch num_verts 3"]
    template: Int[Tensor, " batch"]
    touching: Tensor
    """(batch, 6) bool: part touches the object (palm, thumb, index, middle, ring, pinky)."""
    grasp_type: list[str]
    energy: Float[Tensor, " batch"]
    terms: en.EnergyTerms
    acceptance: float
    """Mean Metropolis acceptance over the run."""


@dataclasses.dataclass(frozen=True)
class HandContext:
    """Per-hand-model constants of the synthesiser (built once per hand)."""

    candidates: Tensor  # (C,) vertex ids of contact candidates
    thumb_pool: Tensor  # (C,) bool
    pools: Tensor  # (num_templates, C) bool, non-thumb contact pools per template
    templates: Tensor  # (num_templates, 15, 3) template angles
    spen_keypoints: Tensor  # (K,) keypoint ids used by the self-penetration proxy
    spen_pairs: Tensor  # (P, 2) pairs into spen_keypoints
    part_masks: Tensor  # (6, V) bool
    index_side: Tensor  # (V,) bool, radial side of the index finger's distal segments
    palmar: Tensor  # (3,) rest palm normal


def hand_context(hand: HandModel) -> HandContext:
    """Derive contact pools, templates and keypoint pairs from ``hand`` (no model-specific constants)."""
    z = torch.zeros(1, 3)
    rest = hand(z, torch.zeros(1, 45), transl=z)
    verts, joints = rest.vertices[0], rest.joints[0].double().numpy()
    _, radial, palmar = palm_axes(joints)
    normals = vertex_normals(rest.vertices, hand.faces)[0].double().numpy()
    parts = hand.parts
    chain = PART_JOINTS[INDEX]
    axis = joints[chain[2]] - joints[chain[1]]
    beyond = torch.as_tensor((verts.double().numpy() - joints[chain[1]]) @ axis > 0)
    index_side = (parts == INDEX) & beyond & torch.as_tensor(normals @ radial > 0.6)
    prior = hand.prior_ids
    cand = torch.unique(torch.cat([prior, torch.nonzero(index_side)[:, 0]]))
    cparts = parts[cand]
    in_prior = torch.isin(cand, prior)
    side = index_side[cand]
    thumb_pool = (cparts == THUMB) & in_prior
    pad = in_prior & (cparts != THUMB)
    pool_of = {
        "power": pad,
        "pinch": pad & (cparts == INDEX),
        "tripod": pad & ((cparts == INDEX) | (cparts == MIDDLE)),
        "side": side,
    }
    pools = torch.stack([pool_of[t] for t in TEMPLATE_NAMES])
    templates = torch.as_tensor(np.stack([template_angles(hand, t) for t in TEMPLATE_NAMES]), dtype=torch.float32)
    # Keypoints beyond the MCP row (PIP/DIP/tips of the fingers, MCP/IP/tip of the thumb).
    kp_parts: list[int] = []
    kp_ids: list[int] = []
    for k, part in enumerate(FINGER_PARTS):
        for j in PART_JOINTS[part][1:]:
            kp_ids.append(j)
            kp_parts.append(part)
        kp_ids.append(16 + k)
        kp_parts.append(part)
    part_masks = torch.stack([parts == p for p in range(6)])
    return HandContext(
        candidates=cand, thumb_pool=thumb_pool, pools=pools, templates=templates,
        spen_keypoints=torch.as_tensor(kp_ids), spen_pairs=en.keypoint_pairs(kp_parts),
        part_masks=part_masks, index_side=index_side, palmar=torch.as_tensor(palmar, dtype=torch.float32),
    )  # fmt: skip


def object_sdf(mesh: trimesh.Trimesh, cfg: OptimConfig) -> SdfGrid:
    """SDF grid of the object at about ``cfg.sdf_spacing`` (padding 3 cm)."""
    extent = float(np.max(mesh.extents)) + 0.06
    res = int(np.clip(np.ceil(extent / cfg.sdf_spacing) + 1, 32, cfg.sdf_resolution_max))
    return build_sdf_grid((np.asarray(mesh.vertices), np.asarray(mesh.faces)), resolution=res, padding=0.03)


class GraspEnergy:
    """Energy (and its gradient) of a batch of hand states on one object.

    A state is a (B, 51) tensor: translation (3), global axis-angle (3) and the 15 joints' anatomical angles
    (twist, spread, bend); :meth:`pose` turns it into hand parameters.
    """

    def __init__(self, hand: HandModel, ctx: HandContext, sdf: SdfGrid, obj_points: Tensor, cfg: OptimConfig):
        self.hand, self.ctx, self.sdf, self.obj_points, self.cfg = hand, ctx, sdf, obj_points, cfg
        self.sub = torch.arange(0, hand.num_verts, cfg.inside_vertex_stride)
        self.skin = MeanShapeSkinning(hand, self.sub)
        lim = hand.joint_limits
        self.lo, self.hi = lim[..., 0], lim[..., 1]

    def pose(self, x: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Split the state (B, 51) into global_orient, absolute hand_pose and transl."""
        angles = x[:, 6:].reshape(-1, 15, 3)
        return x[:, 3:6], angles_to_pose(self.hand, angles), x[:, :3]

    def clamp(self, x: Tensor) -> Tensor:
        angles = torch.minimum(torch.maximum(x[:, 6:].reshape(-1, 15, 3), self.lo), self.hi)
        return torch.cat([x[:, :6], angles.reshape(-1, 45)], dim=1)

    def __call__(self, x: Tensor, contacts: Tensor, template: Tensor, grad: bool = True):
        x = x.detach().requires_grad_(grad)
        with torch.set_grad_enabled(grad):
            orient, pose, transl = self.pose(x)
            out = self.skin(orient, pose, transl)
            verts = out.vertices
            vsdf = self.sdf.query(verts)  # (B, V)
            cidx = self.ctx.candidates[contacts]  # (B, n) vertex ids
            cpos = torch.gather(verts, 1, cidx[..., None].expand(-1, -1, 3))  # (B, n, 3)
            csdf = torch.gather(vsdf, 1, cidx)
            cnorm = en.sdf_normals(self.sdf, cpos)
            terms = en.EnergyTerms(
                fc=en.force_closure_energy(cpos, cnorm, self.cfg.torque_length),
                dis=en.contact_distance_energy(csdf),
                pen=en.hand_penetration_energy(vsdf),
                inside=en.object_inside_hand_energy(self.obj_points, verts[:, self.sub], out.sub_normals),
                spen=en.self_penetration_energy(out.keypoints[:, self.ctx.spen_keypoints], self.ctx.spen_pairs,
                                                self.cfg.spen_margin),
                joints=self.hand.joint_limit_penalty(pose),
                prior=en.prior_energy(x[:, 6:].reshape(-1, 15, 3), self.ctx.templates[template]),
            )
            energy = en.total_energy(terms, self.cfg.weights)
        g = torch.autograd.grad(energy.sum(), x)[0] if grad else None
        detached = en.EnergyTerms(*(t.detach() for t in terms))
        return energy.detach(), detached, g, vsdf.detach(), verts.detach()


def _draw_contacts(ctx: HandContext, template: Tensor, n: int, gen: torch.Generator) -> Tensor:
    b = template.shape[0]
    thumb = torch.multinomial(ctx.thumb_pool.float().expand(b, -1), 1, generator=gen)
    others = torch.multinomial(ctx.pools[template].float(), n - 1, replacement=True, generator=gen)
    return torch.cat([thumb, others], dim=1)


def optimise_hands(
    hand: HandModel, ctx: HandContext, mesh: trimesh.Trimesh, sdf: SdfGrid, batch: int,
    init_cfg: InitConfig, cfg: OptimConfig, seed: int, on_step=None,
) -> tuple[GraspEnergy, Tensor, Tensor, Tensor, float]:
    """Run the annealed optimisation; returns the evaluator, states (B, 51), contacts, templates, acceptance."""
    rng = np.random.default_rng(seed)
    gen = torch.Generator().manual_seed(int(rng.integers(2**62)))
    init = initial_hands(hand, mesh, batch, init_cfg, rng)
    pts = sample_surface_points(np.asarray(mesh.vertices), np.asarray(mesh.faces), cfg.inside_points,
                                seed=int(rng.integers(2**31 - 1))).points
    ev = GraspEnergy(hand, ctx, sdf, torch.as_tensor(pts, dtype=torch.float32), cfg)
    x = ev.clamp(torch.cat([init.transl, init.global_orient, init.angles.reshape(batch, 45)], dim=1))
    template = init.template
    contacts = _draw_contacts(ctx, template, cfg.num_contacts, gen)
    energy, _, g, _, _ = ev(x, contacts, template)
    v = torch.zeros(x.shape[1])
    accepted = 0.0
    n = max(cfg.iterations, 1)
    for k in range(cfg.iterations):
        frac = k / n
        step = cfg.step_size * cfg.step_final_ratio**frac
        temp = cfg.temperature * cfg.temperature_final_ratio**frac
        v = cfg.rms_weight * (g * g).mean(dim=0) + (1 - cfg.rms_weight) * v
        x_new = ev.clamp(x - step * g / (v.sqrt() + 1e-6))
        redraw = torch.rand(contacts.shape, generator=gen) < cfg.contact_redraw
        fresh = _draw_contacts(ctx, template, cfg.num_contacts, gen)
        c_new = torch.where(redraw, fresh, contacts)
        e_new, _, g_new, _, _ = ev(x_new, c_new, template)
        u = torch.rand(batch, generator=gen)
        accept = u < torch.exp(((energy - e_new) / temp).clamp(max=0.0))
        accepted += float(accept.float().mean())
        x = torch.where(accept[:, None], x_new, x)
        contacts = torch.where(accept[:, None], c_new, contacts)
        energy = torch.where(accept, e_new, energy)
        g = torch.where(accept[:, None], g_new, g)
        if on_step is not None:
            on_step(k, float(accept.float().mean()))
    return ev, x, contacts, template, accepted / n


def _part_min_sdf(vsdf: Tensor, masks: Tensor) -> Tensor:
    """(B, P) smallest vertex SDF of each part mask (P, V)."""
    big = torch.full_like(vsdf, 1e3)
    return torch.stack([torch.where(m, vsdf, big).min(dim=1).values for m in masks], dim=1)


def touching_parts(vsdf: Tensor, ctx: HandContext, touch_dist: float) -> Tensor:
    """(B, 6) bool: which parts (palm, thumb, index, middle, ring, pinky) have a vertex within ``touch_dist``."""
    return _part_min_sdf(vsdf, ctx.part_masks) < touch_dist


def close_fingers(ev: GraspEnergy, x: Tensor, cfg: CloseConfig) -> Tensor:
    """Bend each finger until it touches the surface, revert penetration, squeeze by at most ``cfg.squeeze``."""
    masks = ev.ctx.part_masks[list(FINGER_PARTS)]  # (5, V)
    bend_idx = torch.zeros(5, 45)
    for f, part in enumerate(FINGER_PARTS):
        for j in PART_JOINTS[part]:
            bend_idx[f, 3 * (j - 1) + 2] = 1.0
    # The thumb closes by opposition: CMC twist up and spread down (palmar) besides the bends.
    cmc = PART_JOINTS[THUMB][0]
    bend_idx[FINGER_PARTS.index(THUMB), 3 * (cmc - 1)] = cfg.thumb_twist_ratio
    bend_idx[FINGER_PARTS.index(THUMB), 3 * (cmc - 1) + 1] = -cfg.thumb_spread_ratio
    b = x.shape[0]
    dummy_c = torch.zeros(b, ev.cfg.num_contacts, dtype=torch.int64)
    dummy_t = torch.zeros(b, dtype=torch.int64)

    def finger_sdf(state: Tensor) -> Tensor:
        return _part_min_sdf(ev(state, dummy_c, dummy_t, grad=False)[3], masks)

    def apply(state: Tensor, delta: Tensor) -> Tensor:  # delta (B, 5) radians per finger
        d = (delta[:, :, None] * bend_idx[None]).sum(dim=1)  # (B, 45)
        return ev.clamp(torch.cat([state[:, :6], state[:, 6:] + d], dim=1))

    cur = finger_sdf(x)
    for _ in range(cfg.max_steps):  # open fingers that start inside the object
        deep = cur < -cfg.max_penetration
        if not bool(deep.any()):
            break
        x = apply(x, -cfg.open_step * deep.float())
        cur = finger_sdf(x)
    phase = torch.where(cur < cfg.contact_dist, 1, 0)  # 0 coarse, 1 fine, 2 done
    for _ in range(cfg.max_steps):
        if bool((phase == 2).all()):
            break
        delta = torch.where(phase == 0, cfg.coarse_step, torch.where(phase == 1, cfg.fine_step, 0.0))
        x_new = apply(x, delta)
        new = finger_sdf(x_new)
        coarse_bad = (phase == 0) & (new < -cfg.max_penetration)
        fine_bad = (phase == 1) & (new < -cfg.squeeze)
        keep = (phase < 2) & ~coarse_bad & ~fine_bad
        # Per-finger accept: rebuild the state from accepted finger deltas only.
        x = apply(x, delta * keep.float())
        cur = torch.where(keep, new, cur)
        phase = torch.where(coarse_bad | ((phase == 0) & (new < cfg.contact_dist)), 1, phase)
        phase = torch.where(fine_bad, 2, phase)
    return x


def label_grasp_types(touching: Tensor, index_side_touch: Tensor) -> list[str]:
    """Label grasps from touching parts (B, 6 bools: palm, thumb, index, middle, ring, pinky).

    power: palm and ≥ 2 fingers; side: thumb with the index's radial side (no palm); pinch / tripod / precision:
    thumb with 1 / 2 / ≥ 3 other fingers, no palm; other: anything else (e.g. no thumb).
    """
    out = []
    for row, side in zip(touching.tolist(), index_side_touch.tolist()):
        palm, thumb = row[PALM], row[THUMB]
        others = sum(row[p] for p in (INDEX, MIDDLE, RING, 5))
        if palm and thumb + others >= 2:
            out.append("power")
        elif thumb and side and not palm:
            out.append("side")
        elif thumb and others >= 1 and not palm:
            out.append(("pinch", "tripod", "precision")[min(others, 3) - 1])
        else:
            out.append("other")
    return out


def synthesize_batch(
    hand: HandModel, ctx: HandContext, mesh: trimesh.Trimesh, sdf: SdfGrid, batch: int, seed: int,
    init_cfg: InitConfig | None = None, cfg: OptimConfig | None = None, close_cfg: CloseConfig | None = None,
    on_step=None,
) -> SynthBatch:
    """Optimise ``batch`` hands on ``mesh`` and close their fingers; deterministic in ``seed`` (None: defaults)."""
    init_cfg = InitConfig() if init_cfg is None else init_cfg
    cfg = OptimConfig() if cfg is None else cfg
    close_cfg = CloseConfig() if close_cfg is None else close_cfg
    ev, x, contacts, template, acc = optimise_hands(hand, ctx, mesh, sdf, batch, init_cfg, cfg, seed, on_step)
    with torch.no_grad():
        x = close_fingers(ev, x, close_cfg)
    energy, terms, _, vsdf, verts = ev(x, contacts, template, grad=False)
    touching = touching_parts(vsdf, ctx, close_cfg.touch_dist)
    side_touch = (torch.where(ctx.index_side[None], vsdf, torch.full_like(vsdf, 1e3)).min(dim=1).values
                  < close_cfg.touch_dist)  # fmt: skip
    orient, pose, transl = ev.pose(x)
    return SynthBatch(
        global_orient=orient.detach().clone(), hand_pose=pose.detach().clone(), transl=transl.detach().clone(),
        vertices=verts, template=template, touching=touching, grasp_type=label_grasp_types(touching, side_touch),
        energy=energy, terms=terms, acceptance=acc,
    )  # fmt: skip
