"""A learned conditional prior p(z | object) over the ContactCVAE's latent codes.

The paper draws z ~ N(0, I). The shipped decoder maps a quarter of such codes to near-empty maps, because the
posterior codes of training maps do not fill N(0, I) (docs/model_card.md, "Sparse prior samples"). This prior is a
mixture of diagonal Gaussians whose weights, means and standard deviations a small MLP predicts from the object's
ContactCVAE feature (the condition encoder's global feature, as a unit row). It is fitted after the ContactCVAE,
which stays frozen, by maximum likelihood of the posterior codes of the training maps:
z = μ_i + σ_i ε from q(z | object_i, map_i), a fresh ε at every step (:func:`fit_conditional_prior`,
``tools/fit_conditional_prior.py``). It is the trained counterpart of the ``neighbours`` prior of
:mod:`c2g_core.networks.latent_prior`, which draws the codes of the most similar training objects themselves.

The weights live in :data:`CONDITIONAL_PRIOR_FILE` beside the ContactCVAE's, with their config as JSON metadata.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
from jaxtyping import Float, Int
from torch import Tensor, nn

from c2g_core.device import torch_threads

CONDITIONAL_PRIOR_FILE = "contact_prior.safetensors"
"""The learned prior's weights, beside ``contact_cvae.safetensors``."""

FORMAT = "c2g-conditional-prior-1"


@dataclasses.dataclass(frozen=True)
class ConditionalPriorConfig:
    """Shape of the prior network."""

    feature_dim: int = 512
    """Length of the ContactCVAE object feature it is conditioned on."""
    latent_dim: int = 64
    """Length of a latent code z."""
    hidden: int = 256
    """Width of the MLP's two hidden layers."""
    components: int = 32
    """Gaussians in the mixture. On val, with `tools/measure_models.py --prior learned` at temperature 1, mixtures
    of 8, 32 and 128 components gave near-empty samples in 15, 9 and 12 % of the draws."""
    min_std: float = 0.05
    """Smallest standard deviation of a component, per latent dimension."""
    temperature: float = 0.7
    """Scale of the components' standard deviations when sampling (1: the fitted density). With 32 components 0.7
    gave 5 % near-empty val samples against 9 % at 1 (docs/model_card.md, "A learned conditional prior")."""


@dataclasses.dataclass(frozen=True)
class FitConfig:
    """How the prior is fitted to the training codes."""

    steps: int = 1500
    """Adam steps (the held-out likelihood levels off after about 1000)."""
    batch_size: int = 256
    """Codes per step."""
    lr: float = 1e-3
    """Adam learning rate (cosine decay to a twentieth)."""
    weight_decay: float = 1e-4
    """AdamW weight decay."""
    feature_noise: float = 0.02
    """Standard deviation of the Gaussian noise added to the unit object features during fitting, so that objects
    between the training ones get a prior too."""
    val_objects: float = 0.1
    """Share of the training objects held out to choose the step (the weights of the best held-out likelihood are
    kept)."""
    val_every: int = 100
    """Steps between held-out evaluations."""
    seed: int = 0
    """Seed of the held-out objects, the initial weights and the noise."""


class ConditionalPrior(nn.Module):
    """p(z | f) = Σ_m π_m(f) N(z; μ_m(f), diag σ_m(f)²), for a unit object feature f."""

    def __init__(self, config: ConditionalPriorConfig = ConditionalPriorConfig()) -> None:
        super().__init__()
        self.config = config
        c = config
        self.trunk = nn.Sequential(
            nn.Linear(c.feature_dim, c.hidden), nn.SiLU(), nn.Linear(c.hidden, c.hidden), nn.SiLU()
        )
        self.head = nn.Linear(c.hidden, c.components * (1 + 2 * c.latent_dim))

    def forward(
        self, feature: Float[Tensor, "batch feature_dim"]
    ) -> tuple[Float[Tensor, "batch m"], Float[Tensor, "batch m d"], Float[Tensor, "batch m d"]]:
        """Log mixture weights, means and standard deviations for unit features ``feature``."""
        c = self.config
        out = self.head(self.trunk(feature))
        logits, rest = out[:, : c.components], out[:, c.components :]
        mean, raw_std = rest.reshape(-1, c.components, 2, c.latent_dim).unbind(2)
        std = c.min_std + nn.functional.softplus(raw_std)
        return torch.log_softmax(logits, dim=-1), mean, std

    def log_prob(
        self, z: Float[Tensor, "batch d"], feature: Float[Tensor, "batch feature_dim"]
    ) -> Float[Tensor, " batch"]:
        """log p(z | feature), per row."""
        log_w, mean, std = self(feature)
        return torch.logsumexp(log_w + diagonal_normal_log_density(z[:, None], mean, std), dim=-1)

    @torch.no_grad()
    def sample(
        self, feature: Float[Tensor, " feature_dim"], k: int, generator: torch.Generator
    ) -> Float[Tensor, "k d"]:
        """``k`` codes for one object: a component by its weight, then z = μ_m + σ_m ε."""
        log_w, mean, std = self(feature.reshape(1, -1).float())
        m = torch.multinomial(log_w[0].exp(), k, replacement=True, generator=generator)
        eps = torch.randn(k, self.config.latent_dim, generator=generator)
        return mean[0, m] + self.config.temperature * std[0, m] * eps


def diagonal_normal_log_density(
    z: Float[Tensor, "... d"], mean: Float[Tensor, "... d"], std: Float[Tensor, "... d"]
) -> Float[Tensor, "..."]:
    """log N(z; mean, diag std²), summed over the last dimension (broadcast over the others)."""
    zs = (z - mean) / std
    return -0.5 * (zs**2).sum(-1) - std.log().sum(-1) - 0.5 * z.shape[-1] * math.log(2 * math.pi)


def held_out_objects(
    num_objects: int, fit: FitConfig, generator: torch.Generator | None = None
) -> Int[np.ndarray, " held"]:
    """The training objects a fit with ``fit`` holds out: the first ``fit.val_objects`` share of a permutation
    drawn from ``generator`` (default: a new one seeded with ``fit.seed``, the draw the fit itself makes first)."""
    g = generator if generator is not None else torch.Generator().manual_seed(fit.seed)
    perm = torch.randperm(num_objects, generator=g).numpy()
    return perm[: int(round(fit.val_objects * num_objects))]


def unit(feature: Float[np.ndarray, "... f"]) -> Float[np.ndarray, "... f"]:
    """``feature`` scaled to unit rows, as the prior takes it."""
    f = np.asarray(feature, dtype=np.float32)
    return f / np.maximum(np.linalg.norm(f, axis=-1, keepdims=True), 1e-12)


def fit_conditional_prior(
    mu: Float[np.ndarray, "n d"], std: Float[np.ndarray, "n d"], object_index: Int[np.ndarray, " n"],
    object_feature: Float[np.ndarray, "m f"], config: ConditionalPriorConfig | None = None,
    fit: FitConfig = FitConfig(), on_eval: Callable[[int, float, float], None] | None = None,
) -> tuple[ConditionalPrior, dict[str, list[float]]]:  # fmt: skip
    """Fit the prior to posterior codes ``mu``, ``std`` of training maps whose objects are ``object_index`` into
    ``object_feature``; returns the weights of the best held-out mean log-likelihood per dimension and the log
    (``step``, ``train_nll``, ``val_nll``, in nats per latent dimension). ``on_eval(step, train, val)`` is called at
    every held-out evaluation. Runs on one CPU thread: the network is small, and more threads only wait on each
    other."""
    with torch_threads(1):
        return _fit(mu, std, object_index, object_feature, config, fit, on_eval)


def _fit(
    mu: np.ndarray, std: np.ndarray, object_index: np.ndarray, object_feature: np.ndarray,
    config: ConditionalPriorConfig | None, fit: FitConfig, on_eval: Callable[[int, float, float], None] | None,
) -> tuple[ConditionalPrior, dict[str, list[float]]]:  # fmt: skip
    g = torch.Generator().manual_seed(fit.seed)
    torch.manual_seed(fit.seed)
    config = config or ConditionalPriorConfig(feature_dim=object_feature.shape[1], latent_dim=mu.shape[1])
    model = ConditionalPrior(config)
    is_val = np.isin(object_index, held_out_objects(len(object_feature), fit, g))
    mu_t, std_t = torch.as_tensor(mu, dtype=torch.float32), torch.as_tensor(std, dtype=torch.float32)
    feat_t = torch.as_tensor(unit(object_feature))
    index_t = torch.as_tensor(object_index, dtype=torch.long)
    train_rows, val_rows = np.flatnonzero(~is_val), np.flatnonzero(is_val)
    if len(train_rows) == 0:
        raise ValueError("no training codes left after holding out objects; lower FitConfig.val_objects")
    opt = torch.optim.AdamW(model.parameters(), lr=fit.lr, weight_decay=fit.weight_decay)
    sched = torch.optim.lr_scheduler.LambdaLR(
        opt, lambda s: 0.05 + 0.95 * 0.5 * (1 + math.cos(math.pi * min(s, fit.steps) / fit.steps))
    )
    d = mu.shape[1]
    val_eps = torch.randn(len(val_rows), d, generator=g)

    def held_out_nll() -> float:
        if len(val_rows) == 0:
            return float("nan")
        model.eval()
        with torch.no_grad():
            rows = torch.as_tensor(val_rows)
            z = mu_t[rows] + std_t[rows] * val_eps
            nll = -model.log_prob(z, feat_t[index_t[rows]]).mean().item() / d
        model.train()
        return nll

    log: dict[str, list[float]] = {"step": [], "train_nll": [], "val_nll": []}
    best, best_state, running = math.inf, None, []
    for step in range(1, fit.steps + 1):
        rows = torch.as_tensor(train_rows[torch.randint(len(train_rows), (fit.batch_size,), generator=g).numpy()])
        z = mu_t[rows] + std_t[rows] * torch.randn(len(rows), d, generator=g)
        f = feat_t[index_t[rows]]
        f = nn.functional.normalize(f + fit.feature_noise * torch.randn(f.shape, generator=g), dim=-1)
        loss = -model.log_prob(z, f).mean() / d
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        sched.step()
        running.append(loss.item())
        if step % fit.val_every == 0 or step == fit.steps:
            val = held_out_nll()
            train = float(np.mean(running))
            running = []
            for key, v in zip(log, (step, train, val)):
                log[key].append(float(v))
            if on_eval is not None:
                on_eval(step, train, val)
            score = val if len(val_rows) else train
            if score < best:
                best, best_state = score, {k: v.clone() for k, v in model.state_dict().items()}
    if best_state is not None:
        model.load_state_dict(best_state)
    model.eval()
    return model, log


def save_conditional_prior(model: ConditionalPrior, path: Path, extra: dict[str, str] | None = None) -> None:
    """Write the prior's weights with its config (JSON) in the safetensors metadata."""
    from safetensors.torch import save_file

    meta = {"format": FORMAT, "config": json.dumps(dataclasses.asdict(model.config)), **(extra or {})}
    save_file({k: v.contiguous() for k, v in model.state_dict().items()}, str(path), metadata=meta)


def load_conditional_prior(path: Path) -> ConditionalPrior | None:
    """The prior in ``path``, or None when the file is absent.

    Raises:
        ValueError: the file is not a conditional prior written by :func:`save_conditional_prior`.
    """
    if not path.is_file():
        return None
    from safetensors import safe_open
    from safetensors.torch import load_file

    with safe_open(str(path), "pt") as f:
        meta = f.metadata() or {}
    if meta.get("format") != FORMAT:
        raise ValueError(f"'{path}' is not a c2g conditional prior (format {meta.get('format')!r}, want {FORMAT!r}); "
                         "refit it with `python tools/fit_conditional_prior.py`")  # fmt: skip
    model = ConditionalPrior(ConditionalPriorConfig(**json.loads(meta["config"])))
    model.load_state_dict(load_file(str(path)))
    return model.eval()
