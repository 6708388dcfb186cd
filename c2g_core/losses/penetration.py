"""Penetration loss: object points inside the hand (the paper's L_ptr), per sample."""

from __future__ import annotations

from typing import Literal

from jaxtyping import Bool, Float, Int
from torch import Tensor

from c2g_core.geometry.interior import compute_interior
from c2g_core.geometry.neighbour_list import NeighbourList


def penetration_loss_from_interior(
    dists: Float[Tensor, "batch num_points"],
    interior: Bool[Tensor, "batch num_points"],
    form: Literal["paper", "code"] = "paper",
) -> Float[Tensor, " batch"]:
    """Reduce nearest-vertex distances of interior object points to a per-sample penetration loss.

    Args:
        dists: Unsigned distance of each object point to its nearest hand vertex, metres.
        interior: Whether each object point lies inside the hand.
        form: ``"paper"``: mean distance over the interior points (0 when there are none);
            ``"code"``: sum of squared distances over the interior points (the batch mean of this is the
            official ``Σ d² / B``).

    Returns:
        Per-sample loss (metres for "paper", m² for "code").
    """
    mask = interior.to(dists.dtype)
    if form == "paper":
        return (dists * mask).sum(-1) / mask.sum(-1).clamp_min(1.0)
    if form == "code":
        return (dists * dists * mask).sum(-1)
    raise ValueError(f"unknown penetration form {form!r}")


def penetration_loss(
    points: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    hand_faces: Int[Tensor, "num_faces 3"],
    form: Literal["paper", "code"] = "paper",
    cutoff_m: float | None = None,
    search: NeighbourList | None = None,
) -> Float[Tensor, " batch"]:
    """Penetration of the object into the hand, by the nearest-normal interior test.

    Args:
        points: Object points, object frame, metres.
        hand_verts: Hand vertices, same frame.
        hand_faces: Closed, outward-wound hand faces (for the vertex normals).
        form: See :func:`penetration_loss_from_interior`.
        cutoff_m: Object points farther than this from every hand vertex count as outside without a full search
            (see :func:`~c2g_core.geometry.interior.compute_interior`).
        search: A neighbour list over ``points`` (the same answer, faster for a hand that moved a little since the
            last call); its cut-off replaces ``cutoff_m``.

    Returns:
        Per-sample loss, differentiable w.r.t. the hand vertices.
    """
    res = compute_interior(points.float(), hand_verts.float(), hand_faces=hand_faces, cutoff_m=cutoff_m, search=search)
    return penetration_loss_from_interior(res.signed_dists.abs(), res.interior, form)


