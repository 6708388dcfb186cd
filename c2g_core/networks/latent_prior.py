"""Where the ContactCVAE's latent codes are drawn from at inference.

The paper samples z ~ N(0, I) (``standard``). Its decoder, trained with that prior, still decodes many such codes to
near-empty maps, because the posterior codes of training maps do not fill the prior (docs/model_card.md, "Sparse
prior samples"). ``training-codes`` draws from the aggregate posterior instead: the posterior q(z | object, map) of
a random training map, z = μ_i + σ_i ε, over a fixed set of training maps shipped beside the weights
(:data:`TRAINING_CODES_FILE`, written by ``tools/latent_directions.py``). Its maps are fuller (median size 163
points against 90, near-empty 13 % against 25 %), but with the shipped GraspNet it lowers val E-GSR
(docs/results.md, "A prior that covers more of the data, tried"), so it is an option, not the default.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from jaxtyping import Float

LatentPrior = Literal["standard", "training-codes"]
"""``standard``: z ~ N(0, I) (the paper); ``training-codes``: the posterior of a random training map."""

TRAINING_CODES_FILE = "contact_latent_codes.safetensors"
"""Posterior means and standard deviations of training maps (``tools/latent_directions.py --codes N``)."""


@dataclasses.dataclass(frozen=True)
class TrainingCodes:
    """Posterior means ``mu`` and standard deviations ``std`` (both (N, D)) of N training contact maps."""

    mu: Float[np.ndarray, "num_codes latent_dim"]
    std: Float[np.ndarray, "num_codes latent_dim"]

    def sample(self, k: int, generator: torch.Generator) -> Float[np.ndarray, "k latent_dim"]:
        """``k`` codes z = μ_i + σ_i ε, with i uniform over the maps and ε ~ N(0, I), drawn from ``generator``."""
        i = torch.randint(len(self.mu), (k,), generator=generator).numpy()
        eps = torch.randn(k, self.mu.shape[1], generator=generator).numpy()
        return (self.mu[i] + self.std[i] * eps).astype(np.float32)


def load_training_codes(path: Path) -> TrainingCodes | None:
    """The codes in ``path``, or None when the file is absent."""
    if not path.is_file():
        return None
    from safetensors.numpy import load_file

    t = load_file(str(path))
    return TrainingCodes(mu=t["mu"].astype(np.float32), std=t["std"].astype(np.float32))


def sample_codes(
    prior: LatentPrior, k: int, seed: int, latent_dim: int, codes: TrainingCodes | None
) -> Float[np.ndarray, "k latent_dim"]:
    """``k`` latent codes from ``prior``, deterministic for ``seed``.

    Raises:
        ValueError: ``training-codes`` without codes, or an unknown prior.
    """
    g = torch.Generator().manual_seed(int(seed))
    if prior == "standard":
        return torch.randn(k, latent_dim, generator=g).numpy()
    if prior == "training-codes":
        if codes is None:
            raise ValueError(
                f"the 'training-codes' prior needs {TRAINING_CODES_FILE} beside the weights: make it with "
                "`python tools/latent_directions.py --codes 1024 --checkpoint DIR`, or use --prior standard"
            )
        return codes.sample(k, g)
    raise ValueError(f"unknown latent prior {prior!r}; use 'standard' or 'training-codes'")
