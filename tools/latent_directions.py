"""The principal directions of the ContactCVAE's posterior means over C2G-Synth training maps, for the explorer.

    .venv/bin/python tools/latent_directions.py   # writes assets/checkpoints/contact_latent_directions.safetensors

Encodes the GT contact maps of every ``--shard-stride``-th train shard of the main synthesis pass (top-up shards,
``c2g_core.data.store.is_top_up_shard``, are left out; all their grasps) with the shipped ContactCVAE's posterior
encoder, takes the means mu, and stores their mean, the ``--directions`` leading principal directions (unit rows)
and the standard deviation of mu along each. `c2g-viz` shows one slider per direction, in units of that standard
deviation. Deterministic: same shards, same points (dataset seed 0), no
sampling.

With ``--codes N`` it also writes ``contact_latent_codes.safetensors``: the posterior means and standard deviations
of N of those maps (a seeded choice; ``all``: every map of every ``--codes-shard-stride``-th main-pass train shard),
the codes of the ``training-codes`` and ``neighbours`` priors (`c2g_core.networks.latent_prior`), with the training
object of each code and every object's ContactCVAE feature (the condition encoder's global feature of its points,
a unit row), which the ``neighbours`` prior ranks objects by:

    .venv/bin/python tools/latent_directions.py --codes all --codes-shard-stride 1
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
    ap.add_argument("--codes", default="0",
                    help="also write this many training codes, or 'all' (default: 0, none)")  # fmt: skip
    ap.add_argument("--codes-shard-stride", type=int, default=None,
                    help="with --codes all: encode every n-th main-pass train shard for the codes (default: "
                         "--shard-stride)")  # fmt: skip
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained(args.checkpoint)
    ds = C2GSynthDataset("train", min_grasps_per_object=1)
    main_pass = [i for i, p in enumerate(ds.shard_paths) if not is_top_up_shard(p)]
    shards = main_pass[:: args.shard_stride]
    mu, std, _ = encode_maps(engine, ds, shards, args.batch)
    mu = mu.astype(np.float64)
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
    codes_out = args.checkpoint / TRAINING_CODES_FILE
    if args.codes == "all":
        stride = args.codes_shard_stride or args.shard_stride
        code_shards = main_pass[::stride]
        mu_c, std_c, key = encode_maps(engine, ds, code_shards, args.batch)
        objects = sorted(set(key))
        index = np.array([objects.index(k) for k in key], dtype=np.int32)
        feature = object_features(engine, ds, objects)
        codes = {"mu": torch.as_tensor(mu_c), "std": torch.as_tensor(std_c), "object_index": torch.as_tensor(index),
                 "object_feature": torch.as_tensor(feature)}  # fmt: skip
        meta_c = {**meta, "shards": json.dumps([ds.shard_paths[i].name for i in code_shards]), "maps": str(len(mu_c)),
                  "codes": str(len(mu_c)),
                  "objects": json.dumps([f"{o}@{s:g}" for o, s in objects])}  # fmt: skip
        save_file(codes, str(codes_out), metadata=meta_c)
        print(f"wrote {codes_out}: {len(mu_c)} codes of {len(objects)} training objects")
    elif int(args.codes) > 0:
        pick = np.sort(np.random.default_rng(0).choice(len(mu), min(int(args.codes), len(mu)), replace=False))
        codes = {"mu": torch.as_tensor(mu[pick], dtype=torch.float32), "std": torch.as_tensor(std[pick])}
        save_file(codes, str(codes_out), metadata={**meta, "codes": str(len(pick))})
        print(f"wrote {codes_out}: {len(pick)} codes of those maps")


def encode_maps(
    engine: GraspEngine, ds: C2GSynthDataset, shards: list[int], batch: int
) -> tuple[np.ndarray, np.ndarray, list[tuple[str, float]]]:
    """Posterior means and standard deviations (float32) of every map of ``shards``, and each map's object
    (catalog id, scale)."""
    rows = np.flatnonzero(np.isin(ds.shard_of_item, shards)).tolist()
    mus, stds, keys = [], [], []
    with torch.no_grad():
        for start in tqdm(range(0, len(rows), batch), desc="encoding train maps", unit="batch"):
            chunk = rows[start : start + batch]
            items = ds.__getitems__(chunk)
            pts = torch.as_tensor(np.stack([it.points for it in items]))
            contact = torch.as_tensor(np.stack([it.contact for it in items]))
            mu_b, std_b = engine.cvae.encode(pts, contact)
            mus.append(mu_b.numpy())
            stds.append(std_b.numpy())
            keys += [(ds.object_id(i), ds.object_scale(i)) for i in chunk]
    return np.concatenate(mus).astype(np.float32), np.concatenate(stds).astype(np.float32), keys


def object_features(engine: GraspEngine, ds: C2GSynthDataset, objects: list[tuple[str, float]]) -> np.ndarray:
    """(M, G) float32 unit rows: the ContactCVAE condition encoder's global feature of each object's points (the
    points its training maps were encoded on)."""
    rows = []
    with torch.no_grad():
        for obj in tqdm(objects, desc="object features", unit="object"):
            pts, _ = ds.object_points(*obj)
            rows.append(engine.cvae.condition(torch.as_tensor(pts)[None]).global_feat[0].float().numpy())
    f = np.stack(rows)
    return (f / np.maximum(np.linalg.norm(f, axis=1, keepdims=True), 1e-12)).astype(np.float32)


if __name__ == "__main__":
    main()
