"""Fit the learned conditional prior p(z | object) to the training codes beside a ContactCVAE.

    .venv/bin/python tools/fit_conditional_prior.py   # writes assets/checkpoints/contact_prior.safetensors

Reads ``contact_latent_codes.safetensors`` (the posterior codes of the train maps, with their objects and the
objects' features; ``tools/latent_directions.py --codes all``) from ``--checkpoint`` and fits
:class:`c2g_core.networks.conditional_prior.ConditionalPrior` to them, holding out a tenth of the training objects
to choose the step. Prints the held-out negative log-likelihood per latent dimension next to that of N(0, I) and
of the ``neighbours`` prior (as a mixture of the posteriors of the 8 most similar other objects), and writes the
log as CSV beside the weights. About a minute on two cores.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import torch

from c2g_core.networks.conditional_prior import (
    CONDITIONAL_PRIOR_FILE,
    ConditionalPriorConfig,
    FitConfig,
    diagonal_normal_log_density,
    fit_conditional_prior,
    held_out_objects,
    save_conditional_prior,
    unit,
)
from c2g_core.networks.latent_prior import NEIGHBOUR_OBJECTS, TRAINING_CODES_FILE, TrainingCodes, load_training_codes
from c2g_core.pipeline import DEFAULT_CHECKPOINT_DIR


def neighbours_nll(codes: TrainingCodes, objects: np.ndarray, rng: np.random.Generator,
                   n: int = NEIGHBOUR_OBJECTS) -> float:  # fmt: skip
    """Mean −log p(z) / d of a posterior sample of each map of ``objects`` under the ``neighbours`` prior drawn
    from the other objects (an equal mixture of the posteriors of the maps of the ``n`` most similar ones)."""
    mu, std, index = (torch.as_tensor(a, dtype=torch.float64) for a in (codes.mu, codes.std, codes.object_index))
    total, count, d = 0.0, 0, mu.shape[1]
    for o in objects:
        near = codes.nearest_objects(codes.object_feature[o], n + 1)
        pool = torch.as_tensor(np.isin(codes.object_index, near[near != o][:n]))
        rows = index == o
        z = mu[rows] + std[rows] * torch.as_tensor(rng.standard_normal((int(rows.sum()), d)))
        log_n = diagonal_normal_log_density(z[:, None], mu[pool][None], std[pool][None])
        lp = torch.logsumexp(log_n, dim=1) - math.log(log_n.shape[1])
        total += -lp.sum().item()
        count += len(z)
    return total / count / d


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT_DIR,
                    help="folder with the ContactCVAE and its training codes (default: the shipped weights)")
    ap.add_argument("--out", type=Path, default=None,
                    help=f"output file (default: CHECKPOINT/{CONDITIONAL_PRIOR_FILE})")
    ap.add_argument("--components", type=int, default=ConditionalPriorConfig.components)
    ap.add_argument("--hidden", type=int, default=ConditionalPriorConfig.hidden)
    ap.add_argument("--temperature", type=float, default=ConditionalPriorConfig.temperature,
                    help="scale of the components' standard deviations when sampling (stored with the weights)")
    ap.add_argument("--steps", type=int, default=FitConfig.steps)
    ap.add_argument("--feature-noise", type=float, default=FitConfig.feature_noise)
    ap.add_argument("--seed", type=int, default=FitConfig.seed)
    args = ap.parse_args()
    codes = load_training_codes(args.checkpoint / TRAINING_CODES_FILE)
    if codes is None or codes.object_index is None or codes.object_feature is None:
        raise SystemExit(f"{args.checkpoint / TRAINING_CODES_FILE} is missing or lacks the codes' objects: make it "
                         f"with `python tools/latent_directions.py --codes all --checkpoint {args.checkpoint}`")
    mu, std, index, feature = codes.mu, codes.std, codes.object_index, codes.object_feature
    config = ConditionalPriorConfig(feature_dim=feature.shape[1], latent_dim=mu.shape[1], hidden=args.hidden,
                                    components=args.components, temperature=args.temperature)  # fmt: skip
    fit = FitConfig(steps=args.steps, feature_noise=args.feature_noise, seed=args.seed)
    model, log = fit_conditional_prior(
        mu, std, index, feature, config, fit,
        on_eval=lambda s, tr, va: print(f"step {s:5d}  train nll {tr:.4f}  held-out nll {va:.4f}", flush=True),
    )  # fmt: skip
    held = held_out_objects(len(feature), fit)  # the baselines on the fit's own held-out objects
    rows = np.flatnonzero(np.isin(index, held))
    rng = np.random.default_rng(fit.seed)
    z = mu[rows] + std[rows] * rng.standard_normal(mu[rows].shape)
    standard = float((0.5 * z**2 + 0.5 * math.log(2 * math.pi)).mean())
    with torch.no_grad():
        learned = -model.log_prob(torch.as_tensor(z, dtype=torch.float32),
                                  torch.as_tensor(unit(feature[index[rows]]))).mean().item() / mu.shape[1]
    near = neighbours_nll(codes, held, rng)
    print(f"held-out objects: {len(held)} ({len(rows)} maps); nll per dimension: N(0, I) {standard:.4f}, "
          f"neighbours {near:.4f}, learned {learned:.4f}")
    out = args.out or args.checkpoint / CONDITIONAL_PRIOR_FILE
    extra = {"fit": str(dataclasses.asdict(fit)), "codes": str(len(mu)), "held_out_nll": f"{learned:.4f}",
             "held_out_nll_standard": f"{standard:.4f}", "held_out_nll_neighbours": f"{near:.4f}",
             "command": "tools/fit_conditional_prior.py"}  # fmt: skip
    save_conditional_prior(model, out, extra)
    with open(out.with_suffix(".csv"), "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(list(log))
        w.writerows(zip(*log.values()))
    print(f"wrote {out} and {out.with_suffix('.csv')}")


if __name__ == "__main__":
    main()
