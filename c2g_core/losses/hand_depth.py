"""Hand depth loss: how deep the hand's vertices sit inside the object (not in the paper), per sample.

The paper's L_ptr averages, over the object points inside the hand, their distance to the nearest hand vertex.
Its gradient pulls each such vertex towards its point. Where an object surface cuts through a finger, the points
inside lie between vertices on both sides of the finger, and their pulls on a rigid finger cancel: L_ptr stops
moving a finger that sits deep in the object. This loss pushes from the other side. Each hand vertex ``v`` takes
its nearest object point ``p`` and that point's outward normal ``n``; its depth is ``relu(-(v - p) · n)``, and the
loss is the sum of the depths over the vertices (metres). Every inside vertex is pushed out along the normal of
the surface it passed, so the pushes on a finger add up instead of cancelling.

The normal test is only meaningful near the surface, so vertices farther than ``cutoff_m`` from every object point
count as outside.
"""

from __future__ import annotations

import torch
from jaxtyping import Bool, Float
from torch import Tensor

from c2g_core.geometry.nn import gather_points, nearest_points

DEFAULT_CUTOFF_M = 0.03
"""Vertices farther than this from every object point count as outside: so far from the surface the nearest point's
normal says little about the side, and a hand 3 cm inside an object is not a near miss to correct."""



def vertex_signed_distance(
    points: Float[Tensor, "batch num_points 3"],
    normals: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    cutoff_m: float = DEFAULT_CUTOFF_M,
) -> tuple[Float[Tensor, "batch num_verts"], Bool[Tensor, "batch num_verts"]]:
    """Each vertex's signed distance ``(v - p) · n`` to its nearest object point ``p`` and that point's outward
    normal ``n`` (metres, negative inside; differentiable w.r.t. the vertices), and whether ``p`` is within
    ``cutoff_m`` (where it is not, the signed value says nothing)."""
    verts, pts = hand_verts.float(), points.float().detach()
    nearest = nearest_points(verts, pts, max_distance=cutoff_m)
    p, n = gather_points(pts, nearest.idx), gather_points(normals.float().detach(), nearest.idx)
    return ((verts - p) * n).sum(-1), torch.isfinite(nearest.dists)

def hand_depth_loss(
    points: Float[Tensor, "batch num_points 3"],
    normals: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    cutoff_m: float = DEFAULT_CUTOFF_M,
) -> Float[Tensor, " batch"]:
    """Sum over the hand's vertices of their depth inside the object, metres.

    Args:
        points: Object points, object frame, metres.
        normals: Their outward unit normals.
        hand_verts: Hand vertices, same frame.
        cutoff_m: Vertices with no object point this close count as outside.

    Returns:
        Per-sample loss, differentiable w.r.t. the hand vertices.
    """
    signed, near = vertex_signed_distance(points, normals, hand_verts, cutoff_m)
    depth = torch.relu(-signed)
    return torch.where(near, depth, torch.zeros_like(depth)).sum(-1)
