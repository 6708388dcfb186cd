"""Part touch loss: every part of the hand that touches the object in the GT grasp touches it in the prediction
(not in the paper), per sample.

Refined hands that sit shallow in the object touch it with one or two parts and rarely with the thumb, while the
GT grasps touch with four and always with the thumb (`tools/finger_contacts.py`, docs/results.md). The vertex loss
pulls the whole hand towards the GT hand, on average; this term asks for the contacts themselves. A part's *gap*
is the least signed distance of its vertices to the object, each vertex measured against its nearest object point
``p`` and that point's outward normal ``n`` as ``(v - p) · n`` (negative inside). A part touches when its gap is
below ``touch_m``. The loss sums, over the parts that touch in the GT hand, how much farther the predicted hand's
part is than the GT's, ``relu(gap − max(gap_GT, 0))``: it pulls each such part's nearest vertex as close as the
GT's, onto the surface at most (the hand depth loss, `c2g_core.losses.hand_depth`, keeps it from going in).

Vertices farther than ``cutoff_m`` from every object point count as ``cutoff_m`` away (no gradient), so a part
more than ``cutoff_m`` from the object is not pulled.
"""

from __future__ import annotations

import torch
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.losses.hand_depth import vertex_signed_distance

DEFAULT_TOUCH_M = 0.002
"""A part touches when one of its vertices is closer to the surface than this (or inside)."""
DEFAULT_CUTOFF_M = 0.03
"""Vertices farther than this from every object point count as this far (and are not pulled)."""


def part_gaps(
    points: Float[Tensor, "batch num_points 3"],
    normals: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    parts: Int[Tensor, " num_verts"],
    num_parts: int,
    cutoff_m: float = DEFAULT_CUTOFF_M,
) -> Float[Tensor, "batch num_parts"]:
    """Least signed distance (metres, negative inside) of each part's vertices to the object; ``cutoff_m`` for a
    part with no vertex within ``cutoff_m`` of an object point. Differentiable w.r.t. the hand vertices."""
    signed, near = vertex_signed_distance(points, normals, hand_verts, cutoff_m)
    far = torch.full_like(signed, cutoff_m)
    signed = torch.where(near, signed, far)
    return torch.stack([torch.where(parts == k, signed, far).amin(-1) for k in range(num_parts)], dim=-1)


def part_touch_loss(
    points: Float[Tensor, "batch num_points 3"],
    normals: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    target_verts: Float[Tensor, "batch num_verts 3"],
    parts: Int[Tensor, " num_verts"],
    num_parts: int,
    touch_m: float = DEFAULT_TOUCH_M,
    cutoff_m: float = DEFAULT_CUTOFF_M,
) -> Float[Tensor, " batch"]:
    """Sum over the parts that touch the object in the target hand of how much farther (metres) the predicted
    hand's part is, ``relu(gap − max(gap_target, 0))``.

    Args:
        points: Object points, object frame, metres.
        normals: Their outward unit normals.
        hand_verts: Predicted hand vertices, same frame.
        target_verts: The GT hand's vertices (no gradient flows to them).
        parts: Part index of every vertex (``HandModel.parts``).
        num_parts: Number of parts.
        touch_m: A part touches when its gap is below this.
        cutoff_m: See :data:`DEFAULT_CUTOFF_M`.

    Returns:
        Per-sample loss, differentiable w.r.t. ``hand_verts``.
    """
    with torch.no_grad():
        target = part_gaps(points, normals, target_verts, parts, num_parts, cutoff_m)
    gaps = part_gaps(points, normals, hand_verts, parts, num_parts, cutoff_m)
    return (torch.relu(gaps - target.clamp(min=0)) * (target < touch_m)).sum(-1)
