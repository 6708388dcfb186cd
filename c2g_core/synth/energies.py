"""Grasp energies of the synthesiser (DexGraspNet-style, adapted to a CPU and an SDF grid).

Every function is pure and returns one value per hand (``(batch,)``); ``total_energy`` weights and sums them.
Units: metres and radians. Object signed distances come from an :class:`~c2g_core.geometry.SdfGrid` (negative
inside). Nothing here depends on the number of hand vertices.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import torch
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.geometry.interior import compute_interior
from c2g_core.geometry.sdf import SdfGrid


@dataclasses.dataclass(frozen=True)
class EnergyWeights:
    """Weights of the energy terms (E = E_fc + Σ w·E)."""

    dis: float = 100.0
    """Contact distance Σ|sdf| of the chosen contacts (DexGraspNet's w_dis)."""
    pen: float = 100.0
    """Hand penetration Σ relu(−sdf) over hand vertices (w_pen)."""
    inside: float = 100.0
    """Object points inside the hand (nearest-vertex normal test)."""
    spen: float = 10.0
    """Self-penetration of keypoint pairs closer than the margin (w_spen)."""
    joints: float = 1.0
    """Squared joint-limit violation, rad²."""
    prior: float = 0.5
    """L2 distance of the anatomical angles to the hand's init template, rad²."""


class EnergyTerms(NamedTuple):
    """Per-hand energy terms, each ``(batch,)``, unweighted."""

    fc: Tensor
    dis: Tensor
    pen: Tensor
    inside: Tensor
    spen: Tensor
    joints: Tensor
    prior: Tensor


def sdf_normals(
    sdf: SdfGrid, points: Float[Tensor, "*batch 3"], step: float | None = None
) -> Float[Tensor, "*batch 3"]:
    """Outward unit normals from the SDF gradient by central differences (differentiable w.r.t. the points).

    Args:
        sdf: Object SDF grid.
        points: Query points, object frame, metres.
        step: Finite-difference step, metres; half the grid spacing when None.

    Returns:
        Unit vectors along the SDF gradient (outward).
    """
    h = float(sdf.spacing.min()) * 0.5 if step is None else step
    eye = torch.eye(3, dtype=points.dtype, device=points.device) * h
    offs = torch.cat([eye, -eye], dim=0)  # (6, 3)
    vals = sdf.query(points[..., None, :] + offs)  # (*batch, 6)
    grad = vals[..., :3] - vals[..., 3:]
    return torch.nn.functional.normalize(grad, dim=-1, eps=1e-9)


def force_closure_energy(
    points: Float[Tensor, "batch num_contacts 3"],
    normals: Float[Tensor, "batch num_contacts 3"],
    torque_length: float = 0.05,
) -> Float[Tensor, " batch"]:
    """Differentiable force-closure relaxation ‖Σ n_i‖² + ‖Σ (x_i / L) × n_i‖² (Liu et al. 2021).

    Zero when equal unit normal forces at the contacts balance in force and torque.

    Args:
        points: Contact positions relative to the object centre, metres.
        normals: Unit object normals at the contacts (either orientation; the sign flips both sums).
        torque_length: Length ``L`` that makes the torque term dimensionless, metres.
    """
    force = normals.sum(dim=1)
    torque = torch.linalg.cross(points / torque_length, normals, dim=-1).sum(dim=1)
    return (force * force).sum(-1) + (torque * torque).sum(-1)


def contact_distance_energy(contact_sdf: Float[Tensor, "batch num_contacts"]) -> Float[Tensor, " batch"]:
    """Σ_i |sdf(x_i)| of the chosen contact vertices, metres."""
    return contact_sdf.abs().sum(dim=1)


def hand_penetration_energy(vertex_sdf: Float[Tensor, "batch num_verts"]) -> Float[Tensor, " batch"]:
    """Σ_v relu(−sdf(v)) over hand vertices: how deep the hand is inside the object, metres."""
    return torch.relu(-vertex_sdf).sum(dim=1)


def object_inside_hand_energy(
    obj_points: Float[Tensor, "num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    hand_normals: Float[Tensor, "batch num_verts 3"],
    radius: float = 0.02,
) -> Float[Tensor, " batch"]:
    """Σ relu(−signed distance) of object points inside the hand (nearest-vertex normal test).

    Pass a vertex subsample (with the normals of the full mesh) to keep it cheap. Points farther than
    ``radius`` from the hand are ignored (the normal test means nothing there).
    """
    pts = obj_points[None].expand(hand_verts.shape[0], -1, -1)
    res = compute_interior(pts, hand_verts, hand_normals=hand_normals.detach())
    near = (res.signed_dists.abs() < radius).to(hand_verts.dtype)
    return (torch.relu(-res.signed_dists) * near).sum(dim=1)


def self_penetration_energy(
    keypoints: Float[Tensor, "batch num_keypoints 3"],
    pairs: Int[Tensor, "num_pairs 2"],
    margin: float = 0.016,
) -> Float[Tensor, " batch"]:
    """Σ relu(margin − ‖k_a − k_b‖) over keypoint pairs of different fingers (a collision proxy), metres."""
    d = torch.linalg.vector_norm(keypoints[:, pairs[:, 0]] - keypoints[:, pairs[:, 1]], dim=-1)
    return torch.relu(margin - d).sum(dim=1)


def prior_energy(
    angles: Float[Tensor, "batch 15 3"], template: Float[Tensor, "batch 15 3"]
) -> Float[Tensor, " batch"]:
    """‖angles − template‖² summed over the 45 anatomical angles, rad²."""
    return ((angles - template) ** 2).sum(dim=(1, 2))


def total_energy(terms: EnergyTerms, w: EnergyWeights) -> Float[Tensor, " batch"]:
    """Weighted sum per hand: E_fc + Σ_t w_t E_t over dis, pen, inside, spen, joints and prior."""
    return (
        terms.fc + w.dis * terms.dis + w.pen * terms.pen + w.inside * terms.inside
        + w.spen * terms.spen + w.joints * terms.joints + w.prior * terms.prior
    )  # fmt: skip


def keypoint_pairs(parts_of_keypoints: list[int]) -> Int[Tensor, "num_pairs 2"]:
    """Pairs of keypoints on different fingers (palm keypoints excluded) for the self-penetration proxy."""
    pairs = [
        (a, b)
        for a in range(len(parts_of_keypoints))
        for b in range(a + 1, len(parts_of_keypoints))
        if parts_of_keypoints[a] != parts_of_keypoints[b] and parts_of_keypoints[a] > 0 and parts_of_keypoints[b] > 0
    ]
    return torch.as_tensor(pairs, dtype=torch.int64).reshape(-1, 2)
