"""Contact-map losses of the ContactCVAE (paper Eq. 1–2), per sample."""

from __future__ import annotations

from typing import Literal

import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry.contact import BINARY_THRESHOLD

PAPER_DICE_EPS = 1e-6
"""Smoothing of the paper-form Dice, added to numerator and denominator so two empty maps give loss 0."""
CODE_DICE_SMOOTH = 1e-3
"""Smoothing of the official code's ``BinaryDiceLoss(smooth=0.001, p=2)``."""


def binarize_target(target: Float[Tensor, "*batch num_points"], threshold: float | None) -> Tensor:
    """Binarise a soft GT map at ``threshold`` (``>=``); return it unchanged when ``threshold`` is None."""
    if threshold is None:
        return target
    return (target >= threshold).to(target.dtype)


def contact_bce_loss(
    logits: Float[Tensor, "batch num_points"],
    target: Float[Tensor, "batch num_points"],
    threshold: float | None = BINARY_THRESHOLD,
) -> Float[Tensor, " batch"]:
    """Binary cross-entropy of the predicted contact (given as logits), mean over points.

    Args:
        logits: Pre-sigmoid contact scores.
        target: GT contact in ``[0, 1]``; binarised at ``threshold`` (0.4, the paper's trainer).
        threshold: Binarisation threshold, or None to use the soft target.

    Returns:
        Per-sample BCE (the paper sums over points; the code, and this, average, so the weight is N-independent).
    """
    y = binarize_target(target.float(), threshold)
    bce = torch.nn.functional.binary_cross_entropy_with_logits(logits.float(), y, reduction="none")
    return bce.mean(-1)


def contact_dice_loss(
    pred: Float[Tensor, "batch num_points"],
    target: Float[Tensor, "batch num_points"],
    threshold: float | None = BINARY_THRESHOLD,
    form: Literal["paper", "code"] = "paper",
) -> Float[Tensor, " batch"]:
    """Soft Dice loss per sample.

    ``form="paper"``: ``1 - (2 Σ y ŷ + ε) / (Σ y + Σ ŷ + ε)`` with ε = 1e-6 (paper Eq. 2; 0 for a perfect map).
    ``form="code"``: ``1 - (Σ y ŷ + s) / (Σ ŷ² + Σ y² + s)`` with s = 1e-3 (the official trainer; no factor 2, so a
    perfect binary prediction gives ≈ 0.5, not 0).

    Args:
        pred: Predicted contact probabilities in ``[0, 1]``.
        target: GT contact; binarised at ``threshold`` unless it is None.
        threshold: Binarisation threshold of the target.
        form: Which Dice formula.

    Returns:
        Per-sample Dice loss.
    """
    p = pred.float()
    y = binarize_target(target.float(), threshold)
    inter = (p * y).sum(-1)
    if form == "paper":
        return 1.0 - (2.0 * inter + PAPER_DICE_EPS) / (y.sum(-1) + p.sum(-1) + PAPER_DICE_EPS)
    if form == "code":
        return 1.0 - (inter + CODE_DICE_SMOOTH) / ((p * p).sum(-1) + (y * y).sum(-1) + CODE_DICE_SMOOTH)
    raise ValueError(f"unknown Dice form {form!r}")
