"""Measure the model-card figures of trained networks on a C2G-Synth split.

    .venv/bin/python tools/measure_models.py --split val --out docs/model_card_metrics.json

ContactCVAE: hard Dice / IoU of the posterior-mean reconstruction against the GT map (prediction ≥ 0.5, GT ≥ 0.4),
overall and per object, the mean pairwise Dice between samples z ~ N(0, I) of one object (lower = more diverse),
the share of sampled contact that lies within 1 cm of a GT contact of any grasp of that object ("graspable
regions"), and the size of the sampled maps (median points ≥ 0.5, share of near-empty samples) beside the GT's.
GraspNet fed the GT contact map, before refinement: mean vertex error (cm), penetration volume (cm³, shell voxels)
and the share of hands touching the object (a vertex inside or within 5 mm).

``--prior`` says where the sampled codes come from: ``standard`` z ~ N(0, τ² I) (the networks' prior), or the
aggregate posterior over training maps (every ``--prior-shard-stride``-th train shard, posterior encoder): ``gaussian``
(a normal fit: the mean of the codes and their covariance plus the mean posterior variance) or ``mixture`` (the
posterior of a random training map, μ_i + τ σ_i ε); or ``neighbours``, the pipeline's prior of that name (the
posterior of a training map of one of the training objects most like the object, from the codes file beside the
weights, `c2g_core.networks.latent_prior`); or ``learned``, the fitted conditional prior p(z | object) beside the
weights (`c2g_core.networks.conditional_prior`, `tools/fit_conditional_prior.py`).
"""

from __future__ import annotations

import dataclasses
import json
from collections import defaultdict
from pathlib import Path
from typing import Literal

import numpy as np
import torch
import tyro

from c2g_core.checkpoint import load_model
from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.data.store import is_top_up_shard
from c2g_core.hand import default_hand
from c2g_core.metrics import grasps_in_contact, measure_penetration
from c2g_core.networks.conditional_prior import CONDITIONAL_PRIOR_FILE, load_conditional_prior
from c2g_core.networks.latent_prior import OBJECT_PRIORS, TRAINING_CODES_FILE, load_training_codes, sample_codes
from c2g_core.objects.catalog import read_catalog
from c2g_core.objects.recipes import build_recipe_mesh
from c2g_core.pipeline import CHECKPOINT_FILES, DEFAULT_CHECKPOINT_DIR


@dataclasses.dataclass(frozen=True)
class Args:
    split: str = "val"
    """C2G-Synth split to measure on."""
    data: Path = Path("assets/data/grasps")
    """Root of the C2G-Synth shards."""
    checkpoint: Path = DEFAULT_CHECKPOINT_DIR
    """Folder of the networks."""
    num_points: int = 2048
    """Object points per sample."""
    samples: int = 8
    """Prior samples per object for the diversity figure."""
    temperature: float = 1.0
    """Scale of the prior samples, z ~ N(0, τ² I) (1: the prior the networks use)."""
    prior: Literal["standard", "gaussian", "mixture", "neighbours", "learned"] = "standard"
    """Where the sampled codes come from (module docstring)."""
    prior_shard_stride: int = 8
    """For the aggregate-posterior priors: encode the maps of every this-many-th train shard of the main synthesis
    pass (top-up shards left out)."""
    max_grasps: int = 400
    """Measure at most this many grasps."""
    empty_points: int = 10
    """A prior sample with fewer points in contact (≥ 0.5) than this counts as empty."""
    out: Path | None = None
    """Write the figures as JSON here."""


def _dice(a: np.ndarray, b: np.ndarray) -> float:
    inter = float((a & b).sum())
    return (2 * inter + 1e-4) / (float(a.sum() + b.sum()) + 1e-4)


def training_codes(cvae, args: Args, hand) -> tuple[np.ndarray, np.ndarray]:
    """Posterior means and standard deviations of the maps of every ``prior_shard_stride``-th train shard."""
    ds = C2GSynthDataset("train", root=args.data, hand=hand, num_points=args.num_points, min_grasps_per_object=1)
    shards = [i for i, p in enumerate(ds.shard_paths) if not is_top_up_shard(p)][:: args.prior_shard_stride]
    rows = np.flatnonzero(np.isin(ds.shard_of_item, shards)).tolist()
    mus, sds = [], []
    with torch.no_grad():
        for start in range(0, len(rows), 64):
            items = [ds[i] for i in rows[start : start + 64]]
            mu, sd = cvae.encode(torch.as_tensor(np.stack([it.points for it in items])),
                                 torch.as_tensor(np.stack([it.contact for it in items])))  # fmt: skip
            mus.append(mu.numpy())
            sds.append(sd.numpy())
    return np.concatenate(mus).astype(np.float64), np.concatenate(sds).astype(np.float64)


def code_sampler(cvae, args: Args, hand):
    """``draw(n, rng) -> (n, latent_dim)`` codes of an aggregate-posterior ``args.prior`` at ``args.temperature``."""
    t = args.temperature
    mu, sd = training_codes(cvae, args, hand)
    if args.prior == "gaussian":
        chol = np.linalg.cholesky(np.cov(mu.T) + np.diag((sd**2).mean(0)))
        mean = mu.mean(0)
        return lambda n, rng: mean + t * rng.standard_normal((n, mu.shape[1])) @ chol.T

    def mixture(n: int, rng: np.random.Generator) -> np.ndarray:
        j = rng.integers(0, len(mu), n)
        return mu[j] + t * sd[j] * rng.standard_normal((n, mu.shape[1]))

    return mixture


def main(args: Args) -> None:
    hand = default_hand()
    cvae = load_model(args.checkpoint / CHECKPOINT_FILES["contact"])
    grasp = load_model(args.checkpoint / CHECKPOINT_FILES["grasp"], hand=hand)
    # every stored grasp, as when the model card's figures were measured (not only the split's grasp set)
    ds = C2GSynthDataset(args.split, root=args.data, hand=hand, num_points=args.num_points, min_grasps_per_object=1)
    n = min(len(ds), args.max_grasps)
    idx = np.linspace(0, len(ds) - 1, n).astype(int)
    by_object: dict[str, list[int]] = defaultdict(list)
    for i in idx:
        by_object[ds.object_id(int(i))].append(int(i))
    recipes = {r.object_id: r for rs in read_catalog("assets/data/objects.json").values() for r in rs}
    rec_dice, rec_iou, pair_dice, on_gt, vert_err, vols, touch = [], [], [], [], [], [], []
    sample_size, gt_size = [], []
    per_object: dict[str, list[float]] = defaultdict(list)
    g = torch.Generator().manual_seed(0)
    draw = None if args.prior in ("standard", *OBJECT_PRIORS) else code_sampler(cvae, args, hand)
    codes = load_training_codes(args.checkpoint / TRAINING_CODES_FILE) if args.prior == "neighbours" else None
    learned = load_conditional_prior(args.checkpoint / CONDITIONAL_PRIOR_FILE) if args.prior == "learned" else None
    rng = np.random.default_rng(0)
    for oid, ids in by_object.items():
        samples = [ds[i] for i in ids]
        pts = torch.as_tensor(np.stack([s.points for s in samples]))
        gt = torch.as_tensor(np.stack([s.contact for s in samples]))
        with torch.no_grad():
            mu, _ = cvae.encode(pts, gt)
            rec = (cvae.decode(pts, mu) >= 0.5).numpy()
            if args.prior in OBJECT_PRIORS:
                feature = cvae.condition(pts[:1]).global_feat[0].float().numpy()
                z = torch.as_tensor(sample_codes(args.prior, args.samples, int(rng.integers(2**31)),
                                                 cvae.latent_dim, codes, feature, learned=learned))  # fmt: skip
                smp = cvae.decode(pts[:1].expand(args.samples, -1, -1), z) >= 0.5
            elif draw is None:
                smp = cvae.sample(pts[:1], args.samples, generator=g, temperature=args.temperature)[0] >= 0.5
            else:
                z = torch.as_tensor(draw(args.samples, rng), dtype=torch.float32)
                smp = cvae.decode(pts[:1].expand(args.samples, -1, -1), z) >= 0.5
            smp = smp.numpy()
            pred = grasp(pts, gt)
        gtb = (gt >= 0.4).numpy()
        for r, t in zip(rec, gtb):
            rec_dice.append(_dice(r, t))
            per_object[oid].append(rec_dice[-1])
            rec_iou.append((float((r & t).sum()) + 1e-4) / (float((r | t).sum()) + 1e-4))
        sample_size += smp.sum(1).tolist()
        gt_size += gtb.sum(1).tolist()
        pair_dice += [_dice(smp[a], smp[b]) for a in range(len(smp)) for b in range(a + 1, len(smp))]
        any_gt = gtb.any(0)
        p0 = pts[0].numpy()
        near_gt = np.linalg.norm(p0[:, None] - p0[any_gt][None], axis=-1).min(1) < 0.01 if any_gt.any() else None
        if near_gt is not None and smp.any():
            on_gt.append(float(near_gt[smp.any(0)].mean()))
        gt_verts = torch.as_tensor(np.stack([s.hand_verts for s in samples]))
        vert_err += (100 * (pred.vertices - gt_verts).norm(dim=-1).mean(-1)).tolist()
        mesh = build_recipe_mesh(recipes[oid])
        obj = (np.asarray(mesh.vertices), np.asarray(mesh.faces))
        vols += measure_penetration(obj, pred.vertices.numpy(), hand.faces.numpy()).vol_cm3.tolist()
        touch += grasps_in_contact(obj, pred.vertices.numpy()).tolist()
    figures = {
        "split": args.split, "grasps": int(n), "objects": len(by_object), "prior": args.prior,
        "prior_temperature": args.temperature,
        "contact_rec_dice": float(np.mean(rec_dice)), "contact_rec_iou": float(np.mean(rec_iou)),
        "contact_sample_pairwise_dice": float(np.mean(pair_dice)) if pair_dice else None,
        "contact_samples_near_gt_contact": float(np.mean(on_gt)) if on_gt else None,
        "contact_sample_points_median": float(np.median(sample_size)),
        "contact_sample_empty_share": float(np.mean(np.asarray(sample_size) < args.empty_points)),
        "contact_gt_points_median": float(np.median(gt_size)),
        "graspnet_gt_contact_vertex_err_cm": float(np.mean(vert_err)),
        "graspnet_gt_contact_vol_cm3": float(np.mean(vols)),
        "graspnet_gt_contact_touch_pct": 100.0 * float(np.mean(touch)),
        "contact_rec_dice_per_object": {k: float(np.mean(v)) for k, v in sorted(per_object.items())},
    }  # fmt: skip
    print(json.dumps(figures, indent=2))
    if args.out is not None:
        args.out.write_text(json.dumps(figures, indent=2))


if __name__ == "__main__":
    main(tyro.cli(Args))
