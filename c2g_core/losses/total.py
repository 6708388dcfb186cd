"""Weighted sum of named loss terms."""

from __future__ import annotations

from collections.abc import Mapping

import torch
from torch import Tensor


def total_loss(terms: Mapping[str, Tensor], weights: Mapping[str, float]) -> tuple[Tensor, dict[str, Tensor]]:
    """Combine loss terms into one scalar.

    Args:
        terms: Name → loss, either a scalar or per-sample values (averaged over the batch here).
        weights: Name → weight. Every term needs a weight (0 logs a term without training on it); weights
            without a term are an error, so a misspelt name cannot silently drop a loss.

    Returns:
        The weighted sum, and a dict of the detached batch-mean terms plus ``"total"`` for logging.

    Raises:
        KeyError: If a term has no weight or a weight has no term.
    """
    missing = sorted(set(terms) - set(weights))
    extra = sorted(set(weights) - set(terms))
    if missing or extra:
        raise KeyError(f"loss terms without weight: {missing}; weights without term: {extra}")
    total: Tensor | None = None
    logs: dict[str, Tensor] = {}
    for name, value in terms.items():
        v = value.float().mean() if value.ndim else value.float()
        logs[name] = v.detach()
        w = float(weights[name])
        if w != 0.0:
            total = w * v if total is None else total + w * v
    if total is None:
        ref = next(iter(terms.values()), torch.zeros(()))
        total = ref.new_zeros(()).float()
    logs["total"] = total.detach()
    return total, logs
