"""The paper's training augmentation: one random rigid motion applied consistently to object and hand.

A rotation ``R`` about the object-frame origin and a translation ``t`` map points as ``p' = R p + t``. The hand's
global rotation pivots about its wrist joint ``J0`` (MANO: ``v = R_g (v_rest - J0) + J0 + transl`` for the root), so
the parameters become ``R_g' = R R_g`` and ``transl' = R (transl + J0) - J0 + t``.
"""

from __future__ import annotations

import dataclasses
import math

import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from c2g_core.hand.model import HandModel
from c2g_core.structs import GraspSample


@dataclasses.dataclass(frozen=True)
class AugmentConfig:
    """Random rigid augmentation of training batches (paper: ±1 cm and a rotation about XYZ)."""

    enabled: bool = True
    """Apply the augmentation to training batches."""
    rotation_deg: float = 180.0
    """Largest rotation angle; 180 samples uniformly over SO(3) (the official loader)."""
    translation: float = 0.01
    """Uniform translation in [-translation, +translation] per axis, metres (paper: 1 cm)."""


def wrist_position(hand: HandModel) -> Float[Tensor, "3"]:
    """Rest position of the root joint J0 (mean shape), the pivot of ``global_orient``."""
    return hand.rest_wrist.float()


def random_rotations(
    num: int, max_deg: float, generator: torch.Generator | None = None, device: torch.device | str = "cpu"
) -> Float[Tensor, "num 3 3"]:
    """Random rotations: uniform on SO(3) for ``max_deg >= 180``, else a uniform axis and angle in [0, max_deg]."""
    if max_deg >= 180.0:
        q = torch.randn(num, 4, generator=generator, device=device)
        q = q / q.norm(dim=-1, keepdim=True).clamp_min(1e-12)
        q = torch.where(q[:, :1] < 0, -q, q)
        half = torch.acos(q[:, :1].clamp(-1.0, 1.0))
        axis = torch.nn.functional.normalize(q[:, 1:], dim=-1, eps=1e-12)
        return axis_angle_to_matrix(axis * 2.0 * half)
    axis = torch.nn.functional.normalize(torch.randn(num, 3, generator=generator, device=device), dim=-1)
    angle = torch.rand(num, 1, generator=generator, device=device) * math.radians(max_deg)
    return axis_angle_to_matrix(axis * angle)


def transform_grasps(
    batch: GraspSample,
    rot: Float[Tensor, "batch 3 3"],
    shift: Float[Tensor, "batch 3"],
    wrist: Float[Tensor, "3"],
) -> GraspSample:
    """Apply ``p' = R p + t`` to a collated batch: points, normals, hand vertices and hand parameters.

    Args:
        batch: Collated torch batch (leading batch axis).
        rot: Rotation per sample, about the object-frame origin.
        shift: Translation per sample, metres.
        wrist: The hand model's rest wrist joint J0 (see :func:`wrist_position`).

    Returns:
        The moved batch; ``hand_pose`` (local articulation) is unchanged.
    """
    rt = rot.transpose(1, 2)
    j0 = wrist.to(batch.transl)
    r_glob = rot @ axis_angle_to_matrix(batch.global_orient.float())
    transl = torch.einsum("bij,bj->bi", rot, batch.transl + j0) - j0 + shift
    return GraspSample(
        points=batch.points @ rt + shift[:, None],
        normals=batch.normals @ rt,
        contact=batch.contact,
        global_orient=matrix_to_axis_angle(r_glob),
        hand_pose=batch.hand_pose,
        transl=transl,
        hand_verts=batch.hand_verts @ rt + shift[:, None],
    )


def augment_batch(
    batch: GraspSample, wrist: Float[Tensor, "3"], cfg: AugmentConfig, generator: torch.Generator | None = None
) -> GraspSample:
    """Draw one random rigid motion per sample and apply it with :func:`transform_grasps`."""
    if not cfg.enabled:
        return batch
    b = batch.points.shape[0]
    dev = batch.points.device
    rot = random_rotations(b, cfg.rotation_deg, generator, "cpu").to(dev)
    shift = ((torch.rand(b, 3, generator=generator) * 2.0 - 1.0) * cfg.translation).to(dev)
    return transform_grasps(batch, rot, shift, wrist)


def thin_contact(
    contact: Float[Tensor, "batch num_points"], share: Float[Tensor, " batch"]
) -> Float[Tensor, "batch num_points"]:
    """Each map with only the ``share`` of its points ≥ 0.5 that have the highest contact kept (at least one; ties
    at the cut are kept too), every other point set to 0; maps without a point ≥ 0.5 are returned unchanged.

    GraspNet training uses it to show the network maps as sparse as the ContactCVAE's prior samples, with the GT
    hand still the target (``GraspTrainConfig.thin_prob``)."""
    n = (contact >= 0.5).sum(-1)
    keep = (share.to(contact.dtype) * n).round().long().clamp(min=1, max=contact.shape[-1])
    cut = contact.sort(dim=-1, descending=True).values.gather(-1, (keep - 1)[:, None])
    cut = torch.where(n[:, None] > 0, cut, torch.full_like(cut, -math.inf))
    return torch.where(contact >= cut, contact, torch.zeros_like(contact))
