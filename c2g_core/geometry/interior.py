"""The paper's "object point inside the hand" test.

For each object point ``o`` take its nearest hand vertex ``v`` and that vertex's outward normal
``n``. The point is interior iff ``(v - o) · n > 0``. The signed distance is
``sign(n · (o - v)) * |o - v|``: negative inside the hand, positive outside. No winding numbers or
ray casting are involved, so the test is only meaningful near the hand surface.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from jaxtyping import Bool, Float, Int
from torch import Tensor

from c2g_core.geometry.neighbour_list import NeighbourList
from c2g_core.geometry.nn import DEFAULT_MAX_BLOCK, gather_points, nearest_points
from c2g_core.geometry.normals import vertex_normals


class InteriorResult(NamedTuple):
    """Per object point: signed distance to the hand, inside flag and nearest hand vertex."""

    signed_dists: Float[Tensor, "batch num_points"]
    """`sign(n · (o - v)) * |o - v|`, metres; negative inside the hand."""
    interior: Bool[Tensor, "batch num_points"]
    """True where `(v - o) · n > 0`."""
    idx: Int[Tensor, "batch num_points"]
    """Index of the nearest hand vertex."""


def compute_interior(
    points: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    hand_faces: Int[Tensor, "num_faces 3"] | None = None,
    hand_normals: Float[Tensor, "batch num_verts 3"] | None = None,
    max_block: int = DEFAULT_MAX_BLOCK,
    cutoff_m: float | None = None,
    search: NeighbourList | None = None,
) -> InteriorResult:
    """Classify object points as inside or outside the hand by the nearest-vertex normal test.

    Args:
        points: Object points in the object frame, metres.
        hand_verts: Hand vertices in the same frame.
        hand_faces: Hand faces (outward winding); used to compute area-weighted vertex normals
            when ``hand_normals`` is not given.
        hand_normals: Outward unit vertex normals; takes precedence over ``hand_faces``.
        max_block: Memory bound of the nearest-neighbour search (see ``nearest_points``).
        cutoff_m: Points farther than this from every hand vertex are outside (signed distance ``cutoff_m``, a
            lower bound) without a full search; it must exceed the hand's half-thickness (the default hand's
            deepest interior point is 2.0 cm from a vertex).
        search: A neighbour list over ``points`` (same answer, faster when called again for a hand that moved a
            little); its cut-off replaces ``cutoff_m``.

    Returns:
        Signed distances (differentiable w.r.t. points and hand vertices), the interior mask and
        the nearest vertex ids.

    Raises:
        ValueError: If neither ``hand_faces`` nor ``hand_normals`` is given.
    """
    if hand_normals is None:
        if hand_faces is None:
            raise ValueError("compute_interior needs hand_faces or hand_normals")
        with torch.no_grad():  # the normals only decide the sign
            hand_normals = vertex_normals(hand_verts, hand_faces)
    if search is not None:
        cutoff_m = search.cutoff_m
        nearest = search.nearest(hand_verts)
    else:
        nearest = nearest_points(points, hand_verts, max_block=max_block, max_distance=cutoff_m)
    with torch.no_grad():
        v_nn = gather_points(hand_verts, nearest.idx)  # (B, N, 3)
        side = ((points - v_nn) * gather_points(hand_normals.detach(), nearest.idx)).sum(-1)  # (B, N); < 0 inside
        near = torch.isfinite(nearest.dists)
    signed = torch.sign(side) * nearest.dists
    if cutoff_m is not None:
        signed = torch.where(near, signed, cutoff_m)
    return InteriorResult(signed_dists=signed, interior=(side < 0) & near, idx=nearest.idx)
