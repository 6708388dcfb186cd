"""Pairs of a sampled contact map and the refined hand for it that holds: GraspNet's own samples as training data.

    .venv/bin/python tools/self_training.py label --out runs/selftrain            # resumable, chunk by chunk
    .venv/bin/python tools/self_training.py shard --out runs/selftrain            # the pairs that hold, as a shard

``label`` takes the train objects of C2G-Synth in a seeded random order and runs the paper's pipeline on each, as
the ``Ours`` row of ``c2g eval`` does: ``--grasps-per-object`` codes z ~ N(0, I), their contact maps C′, GraspNet's
hands, then PAP (with ``--refine-touch`` and ``--refine-hand-sdf``, the refinement's touch and hand-in-object terms;
0 for both is the paper's refinement). Every refined hand gets its penetration volume and its robust hold rate
(``--robust-runs`` perturbed simulations, gravity −z). Chunks of ``--chunk`` objects are written to
``OUT/chunks/`` as they finish (maps as float16), so a killed run resumes.

``shard`` keeps the pairs whose refined hand succeeds robustly (volume under 5 cm³, hold rate at least
``--min-hold-rate``) and whose map has at least ``--min-contact-points`` points in contact, and writes them as a
C2G-Synth shard (``OUT/grasps/train/shard_000_of_001_seed900.npz``):
the refined hand as the grasp, in the shard's frame, and the sampled map, moved onto the training points
(``--num-points``, the points ``c2g train`` reads) by nearest neighbour, as the ``contact_map`` column, which the
dataset gives the networks in place of the map of the hand (``c2g_core.data.datasets``). Beside it, links to
``--gt-shards`` of the train split's own shards (the GT grasps the run keeps seeing; the pairs are
written ``--repeat`` times, so that batches hold a chosen share of them) and to the val split, so
``c2g train grasp cpu --data OUT/grasps ...`` fine-tunes GraspNet on both and validates as usual.

The question it asks (model card, "GraspNet trained on its own samples, tried"): GraspNet was only ever shown GT
maps and their reconstructions, which are larger than the prior's samples, and it turns the samples into hands that
hold less often than the GT maps (docs/model_card.md, "Which property of the sampled maps costs the hold"); does
it hold more after seeing samples with the refined hands that held on them as targets? (It did not: val E-GSR
−5.9 and −7.3 points; its hands sat shallower.) Not part of c2g's pipeline: a measurement.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from _chunks import label_in_chunks, read_chunks

from c2g_core.allocator import keep_freed_memory
from c2g_core.data import store as gs
from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.evaluation import EvalConfig, RowContext
from c2g_core.evaluation.objects import EvalObject, resolve_objects
from c2g_core.geometry.nn import tree_query
from c2g_core.metrics import measure_penetration
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.success import robust_success
from c2g_core.objects.catalog import read_catalog
from c2g_core.pipeline import load_engine

SHARD_SEED = 900
"""The pass seed in the written shard's name, so it sorts after the synthesis passes (which use 0, 1, 2)."""


def label(args: argparse.Namespace) -> None:
    keep_freed_memory()
    cfg = EvalConfig(objects=("train",), grasps_per_object=args.grasps_per_object, min_gt_grasps=1,
                     progress=False, seed=args.seed)  # fmt: skip
    cfg = dataclasses.replace(cfg, refine=dataclasses.replace(cfg.refine, w_touch=args.refine_touch,
                                                              w_hand_sdf=args.refine_hand_sdf))  # fmt: skip
    objects = resolve_objects(cfg)
    order = np.random.default_rng(args.seed).permutation(len(objects))
    objects = [objects[i] for i in order[: args.max_objects]]
    engine = load_engine(cfg.engine)
    faces = engine.hand.faces.numpy().astype(np.int64)
    perturb = PerturbConfig(runs=args.robust_runs, seed=0)

    def label_chunk(chunk: Sequence[EvalObject]) -> dict[str, np.ndarray]:
        out: dict[str, list[np.ndarray]] = {k: [] for k in ("object", "offset", "points", "contact", "global_orient",
                                                             "hand_pose", "transl", "vol_cm3")}  # fmt: skip
        jobs = []
        for obj in chunk:
            ctx = RowContext(engine, obj, cfg)
            hands = ctx.refined("pap")
            verts = engine.hand_vertices(hands)
            pen = measure_penetration(obj.mesh, verts, faces, cfg.penetration)
            k = len(verts)
            out["object"].append(np.array([obj.name] * k))
            out["offset"].append(np.repeat(obj.mesh.T_file_obj[None, :3, 3], k, axis=0).astype(np.float32))
            out["points"].append(np.repeat(obj.mesh.points[None].astype(np.float16), k, axis=0))
            out["contact"].append(ctx.contact.astype(np.float16))
            for name, v in hands.to_numpy().items():
                out[name].append(v.astype(np.float32))
            out["vol_cm3"].append(pen.vol_cm3.astype(np.float32))
            jobs.append(RobustJob(prepare_or_none(obj.mesh, cfg.sim, perturb), verts, faces, cfg.sim))
        rates = np.concatenate([r.hold_rate for r in robust_batch(jobs, perturb, args.workers)])
        return {**{k: np.concatenate(v) for k, v in out.items()}, "hold_rate": rates.astype(np.float32)}

    label_in_chunks(args.out, objects, args.chunk, label_chunk, args)


def _maps_on_training_points(labels: dict[str, np.ndarray], ok: np.ndarray, num_points: int) -> np.ndarray:
    """The kept sampled maps moved onto the training points of their objects (nearest labelled point)."""
    root = EvalConfig().grasps_root
    ds = C2GSynthDataset("train", root=root, num_points=num_points, min_grasps_per_object=1, min_hold_rate=None)
    maps = []
    for i in np.nonzero(ok)[0]:
        oid, _, scale = str(labels["object"][i]).partition("@")
        train_points, _ = ds.object_points(oid, float(scale) if scale else 1.0)
        labelled = labels["points"][i].astype(np.float64) + labels["offset"][i]
        idx = tree_query(labelled, np.asarray(train_points, dtype=np.float64), 1)[:, 0]
        maps.append(labels["contact"][i][idx])
    return np.stack(maps).astype(np.float16)


def shard(args: argparse.Namespace) -> None:
    labels = read_chunks(args.out, "tools/self_training.py label")
    ok = robust_success(labels["vol_cm3"], labels["hold_rate"], args.min_hold_rate)
    ok &= (labels["contact"] >= 0.5).sum(axis=1) >= args.min_contact_points
    names = labels["object"].astype(str)
    ids = np.char.partition(names, "@")[:, 0]
    scales = np.array([float(s) if s else 1.0 for s in np.char.partition(names, "@")[:, 2]], dtype=np.float32)
    root = EvalConfig().grasps_root
    hand_model = str(gs.load_split_grasps(root, "train", 1)["hand_model"][0])
    kept = {
        "object_id": ids[ok],
        "hand_model": np.full(int(ok.sum()), hand_model),
        "object_scale": scales[ok],
        "global_orient": labels["global_orient"][ok],
        "hand_pose": labels["hand_pose"][ok],
        "transl": labels["transl"][ok] + labels["offset"][ok],
        "contact_map": _maps_on_training_points(labels, ok, args.num_points),
    }
    kept = {k: np.concatenate([v] * args.repeat) for k, v in kept.items()}  # oversampled beside the GT grasps
    train = args.out / "grasps" / "train"
    train.mkdir(parents=True, exist_ok=True)
    meta = {"source": "tools/self_training.py shard", "min_hold_rate": args.min_hold_rate,
            "num_points": args.num_points, "repeat": args.repeat}  # fmt: skip
    gs.write_npz_atomic(train / gs.shard_name(0, 1, SHARD_SEED), {**kept, "meta_json": gs.meta_array(meta)})
    gt = gs.list_shards(root, "train")[: args.gt_shards]
    for p in gt:
        link = train / p.name
        if not link.exists():
            os.symlink(os.path.relpath(p, train), link)
    val = args.out / "grasps" / "val"
    if not val.exists():
        os.symlink(os.path.relpath(root / "val", val.parent), val)
    gs.write_npz_atomic(args.out / "labels.npz", {k: v for k, v in labels.items() if k not in ("points", "contact")})
    recipes = {r.object_id: r for r in read_catalog(EvalConfig().catalog)["train"]}
    category = np.array([recipes[i].category for i in ids])
    shares = sorted((ok[category == c].mean(), c, int((category == c).sum())) for c in set(category.tolist()))
    print("kept per category: " + ", ".join(f"{c} {100 * r:.0f} % of {n}" for r, c, n in shares))
    size = (labels["contact"] >= 0.5).sum(axis=1)
    held = robust_success(labels["vol_cm3"], labels["hold_rate"], args.min_hold_rate)
    bins = [(0, 10), (10, 50), (50, 150), (150, None)]
    print("hands that hold by map size (points >= 0.5 of 2048): " + ", ".join(
        f"{lo}{'+' if hi is None else f'-{hi - 1}'} {100 * held[m].mean():.0f} % of {int(m.sum())}"
        for lo, hi in bins if (m := (size >= lo) & (size < (hi or 10**9))).any()))  # fmt: skip
    egsr = 100 * np.where(labels["vol_cm3"] < 5, labels["hold_rate"], 0).mean()
    print(f"labelled {len(ok)} hands of {len(set(names.tolist()))} train objects; {int(ok.sum())} "
          f"({100 * ok.mean():.1f} %) hold robustly, on {len(set(ids[ok].tolist()))} objects; E-GSR of the "
          f"labelled: {egsr:.1f} %; wrote them {args.repeat}× into {train}, with {len(gt)} GT shards beside "
          "them")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["label", "shard"], help="label sampled maps, or write the pairs that hold")
    ap.add_argument("--out", type=Path, default=Path("runs/selftrain"), help="output folder (default: %(default)s)")
    ap.add_argument("--grasps-per-object", type=int, default=8, help="codes per object (default: 8)")
    ap.add_argument("--max-objects", type=int, default=None, help="label only this many objects (default: all)")
    ap.add_argument("--chunk", type=int, default=8, help="objects per checkpoint (default: 8)")
    ap.add_argument("--robust-runs", type=int, default=8, help="perturbed simulations per hand (default: 8)")
    ap.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2)")
    ap.add_argument("--seed", type=int, default=0, help="object order, codes and points (default: 0)")
    ap.add_argument("--refine-touch", type=float, default=2.0, help="PAP's touch weight (default: 2; paper: 0)")
    ap.add_argument("--refine-hand-sdf", type=float, default=0.4,
                    help="PAP's hand-in-object weight (default: 0.4; paper: 0)")  # fmt: skip
    ap.add_argument("--min-hold-rate", type=float, default=0.75, help="shard: the bar of a kept pair (default: 0.75)")
    ap.add_argument("--num-points", type=int, default=1024, help="shard: the training points (default: 1024)")
    ap.add_argument("--gt-shards", type=int, default=None, help="shard: train shards linked beside (default: all)")
    ap.add_argument("--repeat", type=int, default=1, help="shard: copies of each kept pair (default: 1)")
    ap.add_argument("--min-contact-points", type=int, default=0,
                    help="shard: keep only maps with this many points >= 0.5 of the 2048 (default: 0)")  # fmt: skip
    args = ap.parse_args()
    torch.set_num_threads(2)
    label(args) if args.what == "label" else shard(args)


if __name__ == "__main__":
    main()
