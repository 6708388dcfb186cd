"""Anatomy derived from a hand model's rest shape: parts, tips, contact-prone vertices, joint frames and limits.

Every quantity is computed from the model data (template, weights, joints), so MANO and the default hand get
them the same way and nothing depends on MANO's 778 vertices.

Joint frames have columns (twist, spread, bend): twist along the bone (joint → child), bend the flexion axis
(≈ +z for the fingers, ≈ the palm normal −y for the thumb, as MANO's conventions), spread = bend × twist, which
is also the direction a segment's pad faces (where a flexing segment moves).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.hand.topology import (
    FINGER_PARTS,
    JOINT_PART,
    NUM_JOINTS,
    PALM,
    PARENTS,
    PART_JOINTS,
    THUMB,
    TIP_ORDER,
)

# Default limits (degrees), per joint kind (twist, spread, bend) as (lo, hi). Twist and spread of
# the hinge joints allow ±8° (the document suggests ±3°) so MANO-convention flexion about +z, a few degrees off the
# anatomical bend axis of a splayed finger, is not penalised.
_FINGER_MCP_SPREAD = {1: 20.0, 4: 15.0, 10: 15.0, 7: 25.0}
_LIMITS_DEG: dict[str, tuple[tuple[float, float], tuple[float, float], tuple[float, float]]] = {
    "finger_pip": ((-8, 8), (-8, 8), (0, 105)),
    "finger_dip": ((-8, 8), (-8, 8), (-5, 85)),
    "thumb_cmc": ((-30, 30), (-15, 50), (-15, 50)),
    "thumb_mcp": ((-5, 5), (-10, 10), (-10, 60)),
    "thumb_ip": ((-8, 8), (-8, 8), (-15, 85)),
}


@dataclasses.dataclass(frozen=True)
class HandExtras:
    """Model data derived from the rest shape."""

    parts: np.ndarray  # (V,) int64, topology part labels
    tip_ids: np.ndarray  # (5,) thumb..pinky
    joint_frames: np.ndarray  # (16, 3, 3), columns twist, spread, bend


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True).clip(1e-12)


def palm_axes(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Return (distal, radial, palmar) unit axes of the hand from its rest joints."""
    distal = _unit(joints[4] - joints[0])
    radial = joints[1] - joints[7]
    radial = _unit(radial - radial.dot(distal) * distal)
    palmar = _unit(np.cross(radial, distal))
    return distal, radial, palmar


def joint_frames_from_rest(joints: np.ndarray, tips: np.ndarray | None = None) -> np.ndarray:
    """Anatomical frames (16, 3, 3) with columns (twist, spread, bend); the wrist gets the identity.

    ``tips`` is accepted for API symmetry but unused: the distal joint continues its parent bone.
    """
    del tips
    _, radial, palmar = palm_axes(joints)
    frames = np.tile(np.eye(3), (NUM_JOINTS, 1, 1))
    for part, chain in PART_JOINTS.items():
        ends = [*chain[1:], None]
        for j, child in zip(chain, ends):
            # The distal joint continues its parent bone (a tip vertex sits off-axis, on the pad or nail).
            twist = _unit(joints[j] - joints[PARENTS[j]]) if child is None else _unit(joints[child] - joints[j])
            b0 = palmar if part == THUMB else radial
            bend = _unit(b0 - b0.dot(twist) * twist)
            spread = np.cross(bend, twist)
            frames[j] = np.stack([twist, spread, bend], axis=1)
    return frames


def default_joint_limits() -> np.ndarray:
    """(15, 3, 2) limits in radians for (twist, spread, bend) of joints 1..15."""
    lim = np.zeros((15, 3, 2))
    for j in range(1, NUM_JOINTS):
        part = JOINT_PART[j]
        k = PART_JOINTS[part].index(j)
        if part == THUMB:
            spec = _LIMITS_DEG[("thumb_cmc", "thumb_mcp", "thumb_ip")[k]]
        elif k == 0:
            s = _FINGER_MCP_SPREAD[j]
            spec = ((-8, 8), (-s, s), (-15, 90))
        else:
            spec = _LIMITS_DEG[("finger_pip", "finger_dip")[k - 1]]
        lim[j - 1] = np.deg2rad(np.asarray(spec, dtype=np.float64))
    return lim


def joint_limit_penalty(
    full_hand_pose: Float[Tensor, "batch 45"],
    joint_frames: Float[Tensor, "16 3 3"],
    joint_limits: Float[Tensor, "15 3 2"],
) -> Float[Tensor, " batch"]:
    """Sum of squared hinge violations of (twist, spread, bend) angles, each the axis-angle in the joint frame."""
    aa = full_hand_pose.reshape(-1, 15, 3)
    local = torch.einsum("jck,bjc->bjk", joint_frames[1:].to(aa.dtype), aa)  # (B, 15, 3)
    lo, hi = joint_limits[..., 0].to(aa.dtype), joint_limits[..., 1].to(aa.dtype)
    return (torch.relu(lo - local) ** 2 + torch.relu(local - hi) ** 2).sum(dim=(1, 2))


def anatomical_angles(full_hand_pose: Tensor, joint_frames: Tensor) -> Tensor:
    """(B, 15, 3) twist, spread, bend angles (radians) of each joint's axis-angle in its anatomical frame."""
    return torch.einsum("jck,bjc->bjk", joint_frames[1:].to(full_hand_pose.dtype), full_hand_pose.reshape(-1, 15, 3))


def parts_from_weights(v_template: np.ndarray, weights: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Label vertices by the finger of their dominant joint; the thenar side of the thumb CMC stays palm."""
    dom = weights.argmax(axis=1)
    parts = np.asarray(JOINT_PART, dtype=np.int64)[dom]
    cmc = dom == 13
    axis = joints[14] - joints[13]
    t = (v_template[cmc] - joints[13]) @ axis / (axis @ axis)
    idx = np.nonzero(cmc)[0]
    parts[idx[t < 0.35]] = PALM
    return parts


def tips_from_parts(v_template: np.ndarray, parts: np.ndarray, joints: np.ndarray) -> np.ndarray:
    """Distal-most vertex of each finger along its last bone (thumb, index, middle, ring, pinky)."""
    tips = []
    for part in TIP_ORDER:
        j_mid, j_dist = PART_JOINTS[part][1], PART_JOINTS[part][2]
        axis = _unit(joints[j_dist] - joints[j_mid])
        ids = np.nonzero(parts == part)[0]
        tips.append(ids[np.argmax((v_template[ids] - joints[j_dist]) @ axis)])
    return np.asarray(tips, dtype=np.int64)


def _vertex_normals(v: np.ndarray, f: np.ndarray) -> np.ndarray:
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    return _unit(n)


def derive_prior_vertices(
    v_template: np.ndarray, faces: np.ndarray, parts: np.ndarray, joints: np.ndarray, min_cos: float = 0.4
) -> np.ndarray:
    """Contact-prone vertices: pads of the two distal segments of every finger plus the palm's centre.

    A finger vertex qualifies when its normal points where its segment moves under flexion (the segment's
    spread axis); a palm vertex when its normal faces palmar and it lies between the MCP row and the wrist.
    """
    tips = tips_from_parts(v_template, parts, joints)
    frames = joint_frames_from_rest(joints, v_template[tips])
    normals = _vertex_normals(v_template, faces)
    keep = np.zeros(len(v_template), dtype=bool)
    for part in FINGER_PARTS:
        chain = PART_JOINTS[part]
        ids = np.nonzero(parts == part)[0]
        mid = chain[1]
        axis = joints[chain[2]] - joints[mid]
        # Vertices beyond the middle joint (the two distal segments), facing the segment's pad direction.
        beyond = (v_template[ids] - joints[mid]) @ axis > 0
        pad = frames[chain[2]][:, 1]
        keep[ids[beyond & (normals[ids] @ pad > min_cos)]] = True
    distal, _, palmar = palm_axes(joints)
    ids = np.nonzero(parts == PALM)[0]
    along = (v_template[ids] - joints[0]) @ distal
    mcp_row = np.mean([(joints[j] - joints[0]) @ distal for j in (1, 4, 7, 10)])
    keep[ids[(normals[ids] @ palmar > 0.6) & (along > 0.35 * mcp_row) & (along < 0.95 * mcp_row)]] = True
    return np.nonzero(keep)[0].astype(np.int64)


def derive_hand_extras(
    v_template: np.ndarray, faces: np.ndarray, weights: np.ndarray, joints: np.ndarray
) -> HandExtras:
    """Derive parts, tips and joint frames from a MANO-layout model's rest shape."""
    del faces
    parts = parts_from_weights(v_template, weights, joints)
    tips = tips_from_parts(v_template, parts, joints)
    frames = joint_frames_from_rest(joints, v_template[tips])
    return HandExtras(parts=parts, tip_ids=tips, joint_frames=frames)


assert len(PARENTS) == NUM_JOINTS
