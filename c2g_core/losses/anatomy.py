"""Anatomical joint-limit penalty, through the hand model."""

from __future__ import annotations

from jaxtyping import Float
from torch import Tensor

from c2g_core.hand.model import HandModel


def joint_limit_loss(hand: HandModel, full_hand_pose: Float[Tensor, "batch 45"]) -> Float[Tensor, " batch"]:
    """Squared hinge penalty (rad²) of an absolute 45-D articulation outside the hand's anatomical limits.

    Args:
        hand: The hand model (carries the anatomical frames and limits).
        full_hand_pose: Absolute articulation (``hands_mean`` included), MANO order.

    Returns:
        Per-sample penalty, 0 inside the limits.
    """
    return hand.joint_limit_penalty(full_hand_pose.float())
