"""Initial hand poses for grasp synthesis: approach directions on the inflated convex hull and pose templates.

DexGraspNet-style initialisation, for any MANO-layout :class:`HandModel`:

* approach points: area-weighted samples on the object's convex hull, spread by farthest-point sampling; the palm
  centre is placed ``distance`` outside the hull along the hull's outward normal;
* orientation: the hand's palmar axis (palm normal, out of the palm) is aligned with the inward hull normal plus
  Gaussian jitter, then rolled about it by a uniform random angle;
* articulation: one of several flexion templates (power, pinch, tripod, side), written as anatomical
  (twist, spread, bend) angles so that it means the same thing for every hand model, plus small noise.

Everything is drawn from a ``numpy.random.Generator`` passed in, so the same seed gives the same poses.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import torch
import trimesh
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.geometry.rotations import matrix_to_axis_angle
from c2g_core.geometry.sampling import sample_surface_points
from c2g_core.hand.anatomy import palm_axes
from c2g_core.hand.model import HandModel
from c2g_core.hand.topology import INDEX, MIDDLE, PALM, PART_JOINTS, PINKY, RING, THUMB

FINGERS4: tuple[int, ...] = (INDEX, MIDDLE, RING, PINKY)

# Templates: per finger part, (MCP, PIP, DIP) bend in degrees, plus the thumb's (CMC twist, spread, bend, MCP
# bend, IP bend). Positive CMC twist with negative spread turns the thumb pad towards the fingers (opposition).
_TEMPLATES_DEG: dict[str, dict[str, tuple[float, ...]]] = {
    "power": {
        "index": (35, 40, 20), "middle": (38, 42, 22), "ring": (40, 45, 22), "pinky": (42, 45, 22),
        "thumb": (30, -12, 30, 15, 15),
    },
    "pinch": {
        "index": (30, 30, 15), "middle": (55, 70, 35), "ring": (60, 75, 40), "pinky": (65, 75, 40),
        "thumb": (30, -15, 25, 10, 10),
    },
    "tripod": {
        "index": (28, 30, 15), "middle": (30, 32, 15), "ring": (60, 75, 40), "pinky": (65, 75, 40),
        "thumb": (30, -15, 28, 10, 10),
    },
    "side": {
        "index": (45, 60, 30), "middle": (55, 70, 35), "ring": (60, 75, 40), "pinky": (65, 75, 40),
        "thumb": (5, 0, 10, 10, 10),
    },
}  # fmt: skip
TEMPLATE_NAMES: tuple[str, ...] = tuple(_TEMPLATES_DEG)
"""Names of the init templates, in the order their index is stored."""

_PART_KEYS = {INDEX: "index", MIDDLE: "middle", RING: "ring", PINKY: "pinky"}


@dataclasses.dataclass(frozen=True)
class InitConfig:
    """How the initial hands are placed around the object."""

    distance_min: float = 0.02
    """Smallest palm-centre distance outside the convex hull, metres."""
    distance_max: float = 0.04
    """Largest palm-centre distance outside the convex hull, metres."""
    normal_jitter: float = 0.2
    """Std of the Gaussian added to the unit inward normal before aligning the palm with it."""
    pose_noise_deg: float = 4.0
    """Std of the Gaussian added to every template angle, degrees."""
    templates: tuple[str, ...] = TEMPLATE_NAMES
    """Templates to draw from (cycled over the batch)."""
    template_weights: tuple[float, ...] = (0.4, 0.2, 0.25, 0.15)
    """Share of the batch given to each template (same order as `templates`)."""
    candidates_per_hand: int = 50
    """Hull samples per hand before farthest-point sampling."""
    wrap_fraction: float = 0.7
    """Share of hands rolled so the fingers wrap around the object's long axis (the rest get a uniform roll)."""
    wrap_roll_jitter_deg: float = 25.0
    """Std of the roll jitter of the wrapping hands, degrees."""
    min_normal_z: float = -0.5
    """Hull samples whose outward normal has a z component below this are not used as approach points: a hand
    under the object ends up as a cradle, which the physics filter rejects anyway (-1 keeps every direction)."""


class InitState(NamedTuple):
    """Initial hands of one batch."""

    global_orient: Float[Tensor, "batch 3"]
    transl: Float[Tensor, "batch 3"]
    angles: Float[Tensor, "batch 15 3"]
    """Anatomical (twist, spread, bend) angles, radians."""
    template: Int[Tensor, " batch"]
    """Index into `TEMPLATE_NAMES`."""


class HandFrame(NamedTuple):
    """Rest-pose palm frame of a hand model."""

    palm_centre: np.ndarray  # (3,) rest-pose palm centre (on the palm surface), metres
    palmar: np.ndarray  # (3,) unit palm normal, out of the palm
    distal: np.ndarray  # (3,) unit wrist → middle MCP direction
    wrist: np.ndarray  # (3,) rest position of joint 0


def hand_frame(hand: HandModel) -> HandFrame:
    """Palm centre and axes of ``hand`` at rest (no articulation, no global transform)."""
    z = torch.zeros(1, 3)
    out = hand(z, torch.zeros(1, 45), transl=z)
    joints = out.joints[0].double().numpy()
    verts = out.vertices[0].double().numpy()
    distal, _, palmar = palm_axes(joints)
    prior = hand.prior_ids.numpy()
    palm_pad = prior[hand.parts.numpy()[prior] == PALM]
    centre = verts[palm_pad].mean(axis=0) if len(palm_pad) else 0.5 * (joints[0] + joints[4])
    return HandFrame(centre, palmar, distal, joints[0])


def template_angles(hand: HandModel, name: str) -> np.ndarray:
    """(15, 3) anatomical angles (radians) of template ``name``, clipped to the hand's limits."""
    spec = _TEMPLATES_DEG[name]
    ang = np.zeros((15, 3))
    for part, key in _PART_KEYS.items():
        for j, bend in zip(PART_JOINTS[part], spec[key]):
            ang[j - 1, 2] = bend
    tw, sp, bd, mcp, ip = spec["thumb"]
    c, m, i = PART_JOINTS[THUMB]
    ang[c - 1] = (tw, sp, bd)
    ang[m - 1, 2] = mcp
    ang[i - 1, 2] = ip
    lim = hand.joint_limits.double().numpy()
    return np.clip(np.deg2rad(ang), lim[..., 0], lim[..., 1])


def angles_to_pose(hand: HandModel, angles: Float[Tensor, "batch 15 3"]) -> Float[Tensor, "batch 45"]:
    """Absolute 45-D axis-angle articulation from anatomical angles (inverse of ``anatomical_angles``)."""
    frames = hand.joint_frames[1:].to(angles)  # (15, 3, 3) columns twist, spread, bend
    return torch.einsum("jck,bjk->bjc", frames, angles).reshape(angles.shape[0], 45)


def _farthest_points(points: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """Indices of ``k`` points chosen by farthest-point sampling from a random start."""
    chosen = [int(rng.integers(len(points)))]
    d = np.linalg.norm(points - points[chosen[0]], axis=1)
    for _ in range(1, k):
        nxt = int(np.argmax(d))
        chosen.append(nxt)
        d = np.minimum(d, np.linalg.norm(points - points[nxt], axis=1))
    return np.asarray(chosen)


def _rotation_aligning(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation matrix taking unit vector ``a`` to unit vector ``b``."""
    v = np.cross(a, b)
    c = float(a @ b)
    if c < -1 + 1e-9:  # opposite: rotate by pi about any axis orthogonal to a
        axis = np.cross(a, [1.0, 0.0, 0.0])
        if np.linalg.norm(axis) < 1e-6:
            axis = np.cross(a, [0.0, 1.0, 0.0])
        axis /= np.linalg.norm(axis)
        return 2 * np.outer(axis, axis) - np.eye(3)
    vx = np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])
    return np.eye(3) + vx + vx @ vx / (1 + c)


def _axis_rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k


def initial_hands(
    hand: HandModel, mesh: trimesh.Trimesh, batch: int, cfg: InitConfig, rng: np.random.Generator
) -> InitState:
    """Draw ``batch`` initial hands around ``mesh`` (object frame, metres), palms facing the object."""
    frame = hand_frame(hand)
    hull = mesh.convex_hull
    seed = int(rng.integers(2**31 - 1))
    samples = sample_surface_points(np.asarray(hull.vertices), np.asarray(hull.faces),
                                    batch * cfg.candidates_per_hand, seed=seed)
    allowed = samples.normals[:, 2] >= cfg.min_normal_z
    if allowed.sum() < batch:  # a degenerate hull: fall back to every direction
        allowed[:] = True
    cand_pts, cand_normals = samples.points[allowed], samples.normals[allowed]
    pick = _farthest_points(cand_pts, batch, rng)
    pts, normals = cand_pts[pick], cand_normals[pick]
    weights = np.asarray(cfg.template_weights[: len(cfg.templates)], dtype=np.float64)
    counts = np.floor(weights / weights.sum() * batch).astype(int)
    counts[0] += batch - counts.sum()
    template_ids = np.concatenate([np.full(c, TEMPLATE_NAMES.index(t)) for c, t in zip(counts, cfg.templates)])
    template_ids = template_ids[rng.permutation(batch)]
    rots, trans, angles = [], [], []
    lim = hand.joint_limits.double().numpy()
    verts = np.asarray(mesh.vertices, dtype=np.float64)
    _, _, vt = np.linalg.svd(verts - verts.mean(axis=0), full_matrices=False)
    long_axis = vt[0]
    for b in range(batch):
        inward = -normals[b] + rng.normal(0.0, cfg.normal_jitter, 3)
        inward /= np.linalg.norm(inward)
        r_align = _rotation_aligning(frame.palmar, inward)
        roll = float(rng.uniform(0, 2 * np.pi))
        across = np.cross(long_axis, inward)
        if rng.random() < cfg.wrap_fraction and np.linalg.norm(across) > 0.3:
            # Roll the distal axis onto ±(long axis × palm normal): the fingers curl around the long axis.
            target = across / np.linalg.norm(across) * (1.0 if rng.random() < 0.5 else -1.0)
            d = r_align @ frame.distal
            roll = float(np.arctan2(np.cross(d, target) @ inward, d @ target))
            roll += float(np.deg2rad(cfg.wrap_roll_jitter_deg) * rng.normal())
        r = _axis_rotation(inward, roll) @ r_align
        dist = float(rng.uniform(cfg.distance_min, cfg.distance_max))
        target = pts[b] - inward * dist  # palm centre outside the hull
        # Posed point: R (x - J0) + J0 + t, so t places the palm centre at the target.
        t = target - frame.wrist - r @ (frame.palm_centre - frame.wrist)
        base = template_angles(hand, TEMPLATE_NAMES[template_ids[b]])
        noisy = base + np.deg2rad(cfg.pose_noise_deg) * rng.normal(size=base.shape)
        rots.append(r)
        trans.append(t)
        angles.append(np.clip(noisy, lim[..., 0], lim[..., 1]))
    rot_t = torch.as_tensor(np.stack(rots), dtype=torch.float32)
    return InitState(
        global_orient=matrix_to_axis_angle(rot_t),
        transl=torch.as_tensor(np.stack(trans), dtype=torch.float32),
        angles=torch.as_tensor(np.stack(angles), dtype=torch.float32),
        template=torch.as_tensor(template_ids, dtype=torch.int64),
    )
