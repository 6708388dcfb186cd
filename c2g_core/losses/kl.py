"""KL divergence of a diagonal Gaussian posterior to the standard normal prior."""

from __future__ import annotations

import torch
from jaxtyping import Float
from torch import Tensor


def kl_to_standard_normal(
    mu: Float[Tensor, "batch latent_dim"], std: Float[Tensor, "batch latent_dim"]
) -> Float[Tensor, " batch"]:
    """KL(N(μ, σ²) ‖ N(0, I)) per sample, summed over latent dimensions.

    Args:
        mu: Posterior means.
        std: Posterior standard deviations (> 0).

    Returns:
        ``0.5 Σ (μ² + σ² - 1 - 2 log σ)`` per sample.
    """
    mu, std = mu.float(), std.float()
    var = std * std
    return 0.5 * (mu * mu + var - 1.0 - torch.log(var.clamp_min(1e-20))).sum(-1)
