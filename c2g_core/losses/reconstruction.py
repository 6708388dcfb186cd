"""Hand reconstruction losses of GraspNet (paper §3.2, L_R), per sample."""

from __future__ import annotations

from typing import Literal

import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry.rotations import geodesic_angle


def vertex_loss(
    pred: Float[Tensor, "batch num_verts 3"],
    target: Float[Tensor, "batch num_verts 3"],
    form: Literal["l2", "mse"] = "l2",
) -> Float[Tensor, " batch"]:
    """Vertex reconstruction error per sample.

    Args:
        pred: Predicted hand vertices, metres.
        target: GT hand vertices, metres.
        form: ``"l2"``: mean per-vertex Euclidean distance (the paper's "L2 distance", metres);
            ``"mse"``: mean squared coordinate error (m²).

    Returns:
        Per-sample loss.
    """
    diff = pred.float() - target.float()
    if form == "l2":
        return torch.linalg.vector_norm(diff, dim=-1).mean(-1)
    if form == "mse":
        return (diff * diff).mean((-1, -2))
    raise ValueError(f"unknown vertex loss form {form!r}")


def translation_loss(pred: Float[Tensor, "batch 3"], target: Float[Tensor, "batch 3"]) -> Float[Tensor, " batch"]:
    """L1 translation error, mean over the three coordinates (``torch.nn.L1Loss`` convention), metres."""
    return (pred.float() - target.float()).abs().mean(-1)


def geodesic_rotation_loss(
    pred: Float[Tensor, "batch num_joints 3 3"], target: Float[Tensor, "batch num_joints 3 3"]
) -> Float[Tensor, " batch"]:
    """Geodesic angle (radians) between predicted and GT joint rotations, mean over the joints (16 for MANO)."""
    return geodesic_angle(target.float(), pred.float()).mean(-1)
