"""Where the ContactCVAE's latent codes are drawn from at inference.

The paper samples z ~ N(0, I) (``standard``). Its decoder, trained with that prior, still decodes many such codes to
near-empty maps, because the posterior codes of training maps do not fill the prior (docs/model_card.md, "Sparse
prior samples"). ``training-codes`` draws from the aggregate posterior instead: the posterior q(z | object, map) of
a random training map, z = μ_i + σ_i ε, over a fixed set of training maps shipped beside the weights
(:data:`TRAINING_CODES_FILE`, written by ``tools/latent_directions.py``). Its maps are fuller (median size 163
points against 90, near-empty 13 % against 25 %), but with the shipped GraspNet it lowers val E-GSR
(docs/results.md, "A prior that covers more of the data, tried"), so it is an option, not the default.

``neighbours`` draws the posterior of a training map of one of the training objects most like the one grasped:
the ``NEIGHBOUR_OBJECTS`` training objects whose ContactCVAE object feature (the condition encoder's global
feature) has the largest cosine similarity with this object's, then one of their maps uniformly. It needs the codes
file to carry each code's object and the objects' features (``tools/latent_directions.py --codes all``).

``learned`` draws from a mixture of Gaussians that a small network predicts from the object's feature, fitted to
those codes (:mod:`c2g_core.networks.conditional_prior`; its weights beside the ContactCVAE's).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from jaxtyping import Float, Int

from c2g_core.errors import UserInputError
from c2g_core.networks.conditional_prior import CONDITIONAL_PRIOR_FILE, ConditionalPrior

LatentPrior = Literal["standard", "training-codes", "neighbours", "learned"]
"""``standard``: z ~ N(0, I) (the paper); ``training-codes``: the posterior of a random training map;
``neighbours``: the posterior of a training map of one of the most similar training objects; ``learned``: the
fitted conditional prior p(z | object)."""

OBJECT_PRIORS = ("neighbours", "learned")
"""The priors that draw codes for one object, from its ContactCVAE feature."""

LatentPriorChoice = Literal["auto", "standard", "training-codes", "neighbours", "learned"]
"""A :data:`LatentPrior`, or ``auto``: ``neighbours`` where the codes beside the weights carry their objects, else
``standard`` (:func:`resolve_prior`)."""

NEIGHBOUR_OBJECTS = 8
"""Training objects the ``neighbours`` prior draws its maps from. Chosen on val with the touch terms: 16 objects
give E-GSR −2.8 points (−6.6 … +0.4, two draws pooled) and diversity +0.1 cm, 32 objects −5.3 points (one draw)
(docs/results.md, "Keeping the contacts and drawing the codes of similar objects")."""


class MissingPriorFileError(UserInputError):
    """A prior that needs a file beside the weights (the training codes, or the learned prior's weights) was asked
    for with weights that lack it."""


TRAINING_CODES_FILE = "contact_latent_codes.safetensors"
"""Posterior means and standard deviations of training maps (``tools/latent_directions.py --codes N``)."""


@dataclasses.dataclass(frozen=True)
class TrainingCodes:
    """Posterior means ``mu`` and standard deviations ``std`` (both (N, D)) of N training contact maps; optionally
    the training object of each (``object_index`` into ``object_feature``, the M objects' ContactCVAE features as
    unit rows), which the ``neighbours`` prior needs."""

    mu: Float[np.ndarray, "num_codes latent_dim"]
    std: Float[np.ndarray, "num_codes latent_dim"]
    object_index: Int[np.ndarray, " num_codes"] | None = None
    object_feature: Float[np.ndarray, "num_objects feature_dim"] | None = None

    def sample(self, k: int, generator: torch.Generator) -> Float[np.ndarray, "k latent_dim"]:
        """``k`` codes z = μ_i + σ_i ε, with i uniform over the maps and ε ~ N(0, I), drawn from ``generator``."""
        return self._draw(np.arange(len(self.mu)), k, generator)

    def _draw(self, pool: Int[np.ndarray, " n"], k: int, generator: torch.Generator) -> Float[np.ndarray, "k d"]:
        """``k`` codes z = μ_i + σ_i ε, with i uniform over the code indices ``pool``."""
        i = pool[torch.randint(len(pool), (k,), generator=generator).numpy()]
        eps = torch.randn(k, self.mu.shape[1], generator=generator).numpy()
        return (self.mu[i] + self.std[i] * eps).astype(np.float32)

    def nearest_objects(self, feature: Float[np.ndarray, " feature_dim"], n: int) -> Int[np.ndarray, " n"]:
        """The ``n`` training objects whose features are most similar (cosine) to ``feature``, most similar first."""
        if self.object_feature is None or self.object_index is None:
            raise MissingPriorFileError(
                f"the 'neighbours' prior needs the codes' objects in {TRAINING_CODES_FILE}: remake it with "
                "`python tools/latent_directions.py --codes all --checkpoint DIR`, or use --prior standard"
            )
        f = np.asarray(feature, dtype=np.float64).reshape(-1)
        sim = self.object_feature.astype(np.float64) @ (f / max(np.linalg.norm(f), 1e-12))
        return np.argsort(-sim, kind="stable")[: min(n, len(sim))]

    def sample_near(
        self, feature: Float[np.ndarray, " feature_dim"], k: int, generator: torch.Generator,
        neighbours: int | None = None,
    ) -> Float[np.ndarray, "k latent_dim"]:  # fmt: skip
        """``k`` codes z = μ_i + σ_i ε, with i uniform over the maps of the ``neighbours`` (default
        :data:`NEIGHBOUR_OBJECTS`) training objects most like the object of ``feature`` (:meth:`nearest_objects`)."""
        neighbours = NEIGHBOUR_OBJECTS if neighbours is None else neighbours
        if neighbours < 1:
            raise ValueError(f"the 'neighbours' prior draws from at least 1 training object, got {neighbours}")
        pool = np.flatnonzero(np.isin(self.object_index, self.nearest_objects(feature, neighbours)))
        return self._draw(pool, k, generator)


def resolve_prior(prior: LatentPriorChoice, codes: TrainingCodes | None) -> LatentPrior:
    """The prior ``prior`` names: ``auto`` is ``neighbours`` when ``codes`` carry their objects, else ``standard``
    (weights trained by ``c2g train`` come without codes until ``tools/latent_directions.py --codes all`` is run)."""
    if prior != "auto":
        return prior
    return "neighbours" if codes is not None and codes.object_feature is not None else "standard"


def load_training_codes(path: Path) -> TrainingCodes | None:
    """The codes in ``path``, or None when the file is absent."""
    if not path.is_file():
        return None
    from safetensors.numpy import load_file

    t = load_file(str(path))
    index, feature = t.get("object_index"), t.get("object_feature")
    return TrainingCodes(
        mu=t["mu"].astype(np.float32), std=t["std"].astype(np.float32),
        object_index=None if index is None else index.astype(np.int64),
        object_feature=None if feature is None else feature.astype(np.float32),
    )  # fmt: skip


def sample_codes(
    prior: LatentPrior, k: int, seed: int, latent_dim: int, codes: TrainingCodes | None,
    object_feature: Float[np.ndarray, " feature_dim"] | None = None, neighbours: int | None = None,
    learned: ConditionalPrior | None = None,
) -> Float[np.ndarray, "k latent_dim"]:  # fmt: skip
    """``k`` latent codes from ``prior``, deterministic for ``seed``; ``neighbours`` and ``learned`` also need the
    ContactCVAE feature of the object grasped (``object_feature``); ``neighbours`` draws from its ``neighbours``
    (default :data:`NEIGHBOUR_OBJECTS`) most similar training objects, ``learned`` from the fitted prior ``learned``.

    Raises:
        ValueError: a training-code prior without codes (or, for ``neighbours``, without their objects), a
            ``learned`` prior without its weights, an object prior without the object's feature, or an unknown
            prior.
    """
    g = torch.Generator().manual_seed(int(seed))
    if prior == "standard":
        return torch.randn(k, latent_dim, generator=g).numpy()
    if prior in OBJECT_PRIORS and object_feature is None:
        raise ValueError(f"the '{prior}' prior draws codes for one object: pass its feature")
    if prior == "learned":
        if learned is None:
            raise MissingPriorFileError(
                f"the 'learned' prior needs {CONDITIONAL_PRIOR_FILE} beside the weights: fit it with "
                "`python tools/fit_conditional_prior.py --checkpoint DIR`, or use --prior standard"
            )
        f = torch.as_tensor(np.asarray(object_feature, dtype=np.float32)).reshape(-1)
        return learned.sample(torch.nn.functional.normalize(f, dim=0), k, g).numpy().astype(np.float32)
    if prior in ("training-codes", "neighbours"):
        if codes is None:
            raise MissingPriorFileError(
                f"the '{prior}' prior needs {TRAINING_CODES_FILE} beside the weights: make it with "
                "`python tools/latent_directions.py --codes all --checkpoint DIR`, or use --prior standard"
            )
        if prior == "training-codes":
            return codes.sample(k, g)
        return codes.sample_near(object_feature, k, g, neighbours)
    raise ValueError(f"unknown latent prior {prior!r}; use 'standard', 'training-codes', 'neighbours' or 'learned'")
