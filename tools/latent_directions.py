"""The principal directions of the ContactCVAE's posterior means over C2G-Synth training maps, for the explorer.

    .venv/bin/python tools/latent_directions.py   # writes assets/checkpoints/contact_latent_directions.safetensors

Encodes the GT contact maps of every ``--shard-stride``-th train shard of the main synthesis pass (top-up shards,
``c2g_core.data.store.is_top_up_shard``, are left out; all their grasps) with the shipped ContactCVAE's posterior
encoder, takes the means mu, and stores their mean, the ``--directions`` leading principal directions (unit rows)
and the standard deviation of mu along each. `c2g-viz` shows one slider per direction, in units of that standard
deviation. Deterministic: same shards, same points (dataset seed 0), no
sampling.

With ``--codes N`` it also writes ``contact_latent_codes.safetensors``: the posterior means and standard deviations
of N of those maps (a seeded choice), the codes of the ``training-codes`` prior (`c2g_core.networks.latent_prior`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from safetensors.torch import save_file
from tqdm import tqdm

from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.data.store import is_top_up_shard
from c2g_core.networks.latent_prior import TRAINING_CODES_FILE
from c2g_core.pipeline import DEFAULT_CHECKPOINT_DIR, LATENT_DIRECTIONS_FILE, GraspEngine


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", type=Path, default=DEFAULT_CHECKPOINT_DIR)
    ap.add_argument("--shard-stride", type=int, default=4, help="use every n-th train shard (default: 4)")
    ap.add_argument("--directions", type=int, default=4, help="principal directions to keep (default: 4)")
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--codes", type=int, default=0, help="also write this many training codes (default: 0, none)")
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained(args.checkpoint)
    ds = C2GSynthDataset("train", min_grasps_per_object=1)
    shards = [i for i, p in enumerate(ds.shard_paths) if not is_top_up_shard(p)][:: args.shard_stride]
    rows = np.flatnonzero(np.isin(ds.shard_of_item, shards)).tolist()
    mus, stds = [], []
    with torch.no_grad():
        for start in tqdm(range(0, len(rows), args.batch), desc="encoding train maps", unit="batch"):
            items = [ds[i] for i in rows[start : start + args.batch]]
            pts = torch.as_tensor(np.stack([it.points for it in items]))
            contact = torch.as_tensor(np.stack([it.contact for it in items]))
            mu_b, std_b = engine.cvae.encode(pts, contact)
            mus.append(mu_b.numpy())
            stds.append(std_b.numpy())
    mu = np.concatenate(mus).astype(np.float64)
    mean = mu.mean(0)
    _, s, vt = np.linalg.svd(mu - mean, full_matrices=False)
    k = min(args.directions, len(vt))
    std = s[:k] / np.sqrt(max(1, len(mu) - 1))
    explained = (s[:k] ** 2 / (s**2).sum()).round(4).tolist()
    out = args.checkpoint / LATENT_DIRECTIONS_FILE
    meta = {"maps": str(len(mu)), "shards": json.dumps([ds.shard_paths[i].name for i in shards]),
            "explained_variance": json.dumps(explained), "command": "tools/latent_directions.py"}  # fmt: skip
    tensors = {"mean": mean, "directions": vt[:k], "std": std}
    save_file({k: torch.as_tensor(v, dtype=torch.float32) for k, v in tensors.items()}, str(out), metadata=meta)
    print(f"wrote {out}: {len(mu)} maps, std along the directions {np.round(std, 3).tolist()}, "
          f"explained variance {explained}")
    if args.codes > 0:
        pick = np.sort(np.random.default_rng(0).choice(len(mu), min(args.codes, len(mu)), replace=False))
        codes_out = args.checkpoint / TRAINING_CODES_FILE
        codes = {"mu": torch.as_tensor(mu[pick], dtype=torch.float32),
                 "std": torch.as_tensor(np.concatenate(stds)[pick], dtype=torch.float32)}  # fmt: skip
        save_file(codes, str(codes_out), metadata={**meta, "codes": str(len(pick))})
        print(f"wrote {codes_out}: {len(pick)} codes of those maps")


if __name__ == "__main__":
    main()
