"""Which GT contact maps does the shipped GraspNet turn into hands that hold? Label them, and write the ones it does.

    .venv/bin/python tools/realizable_maps.py label --out runs/realizable          # resumable, chunk by chunk
    .venv/bin/python tools/realizable_maps.py shard --out runs/realizable          # the maps it realises, as a shard

``label`` takes the train objects of C2G-Synth in a seeded random order, up to ``--grasps-per-object`` GT grasps of
each (the robust grasp set, the subset `c2g eval`'s GT rows take), and runs each GT contact map through the pipeline
as the ``Ours (GT)`` row does (GraspNet, then PAP with the shipped settings); every resulting hand gets its
penetration volume and its robust hold rate (``--robust-runs`` perturbed simulations, gravity −z). Chunks of
``--chunk`` objects are written to ``OUT/chunks/`` as they finish, so a killed run resumes.

``shard`` writes the GT grasps whose pipeline hand succeeds robustly (volume under 5 cm³, hold rate at least
``--min-hold-rate``) to ``OUT/grasps/train/shard_000_of_001.npz`` with their stored columns, and links
``OUT/grasps/val`` to the val split, so ``c2g train contact cpu --data OUT/grasps ...`` trains on the maps GraspNet
can realise and validates as usual. It prints how many grasps and objects were labelled and kept, and the share
kept per object category, and writes every label into one file, ``OUT/labels.npz`` (with each chunk's seconds).
A label's ``row`` indexes the train grasp set as ``load_split_grasps`` reads it, so label and shard with the same
train shards (a new train shard shifts the rows; ``shard`` checks each row's object and parameters).

The question it answered (model card, "A ContactCVAE of the maps GraspNet realises, tried"): the ContactCVAE learns
every GT map, but GraspNet and PAP turn only some of them into hands that hold (37 % on 200 train objects); does a
ContactCVAE trained on those sample maps GraspNet can use? (It did not.) Not part of c2g's pipeline: a measurement.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import torch
from _chunks import label_in_chunks, read_chunks

from c2g_core.allocator import keep_freed_memory
from c2g_core.data import store as gs
from c2g_core.evaluation import EvalConfig, RowContext
from c2g_core.evaluation.objects import EvalObject, object_seed, resolve_objects
from c2g_core.evaluation.rows import gt_subset
from c2g_core.metrics import measure_penetration
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.success import robust_success
from c2g_core.objects.catalog import read_catalog
from c2g_core.pipeline import load_engine


def _rows_of(cols: dict[str, np.ndarray], name: str) -> np.ndarray:
    """Rows of ``cols`` (the split's grasp set) that an evaluation object ``name`` (``id`` or ``id@scale``) holds."""
    oid, _, scale = name.partition("@")
    idx = np.nonzero(cols["object_id"] == oid)[0]
    scales = np.asarray(cols["object_scale"][idx], dtype=np.float64) if "object_scale" in cols else np.ones(len(idx))
    return idx[np.abs(scales - (float(scale) if scale else 1.0)) < 1e-6]


def label(args: argparse.Namespace) -> None:
    keep_freed_memory()
    cfg = EvalConfig(objects=("train",), grasps_per_object=args.grasps_per_object, min_gt_grasps=1,
                     progress=False, seed=args.seed)  # fmt: skip
    cols = gs.load_split_grasps(cfg.grasps_root, "train", 1)
    objects = [o for o in resolve_objects(cfg) if o.gt is not None]
    order = np.random.default_rng(args.seed).permutation(len(objects))
    objects = [objects[i] for i in order[: args.max_objects]]
    engine = load_engine(cfg.engine)
    faces = engine.hand.faces.numpy().astype(np.int64)
    perturb = PerturbConfig(runs=args.robust_runs, seed=0)

    def label_chunk(chunk: Sequence[EvalObject]) -> dict[str, np.ndarray]:
        names, rows, orients, vols, jobs = [], [], [], [], []
        for obj in chunk:
            ctx = RowContext(engine, obj, cfg)
            sel = _rows_of(cols, obj.name)
            sub = sel[gt_subset(len(sel), ctx.k, object_seed(cfg.seed, obj.name))]
            assert ctx.gt is not None and np.array_equal(cols["global_orient"][sub], ctx.gt.global_orient.numpy())
            assert ctx.gt_contact is not None and ctx.gt_prediction is not None
            hands = ctx.refine(ctx.gt_contact, ctx.gt_prediction.params, "pap")
            verts = engine.hand_vertices(hands)
            pen = measure_penetration(obj.mesh, verts, faces, cfg.penetration)
            names += [obj.name] * len(sub)
            rows.append(sub)
            orients.append(cols["global_orient"][sub])
            vols.append(pen.vol_cm3)
            jobs.append(RobustJob(prepare_or_none(obj.mesh, cfg.sim, perturb), verts, faces, cfg.sim))
        rates = np.concatenate([r.hold_rate for r in robust_batch(jobs, perturb, args.workers)])
        return {"object": np.array(names), "row": np.concatenate(rows), "global_orient": np.concatenate(orients),
                "vol_cm3": np.concatenate(vols).astype(np.float32), "hold_rate": rates.astype(np.float32)}

    label_in_chunks(args.out, objects, args.chunk, label_chunk, args)


def shard(args: argparse.Namespace) -> None:
    labels = read_chunks(args.out, "tools/realizable_maps.py label")
    ok = robust_success(labels["vol_cm3"], labels["hold_rate"], args.min_hold_rate)
    root = EvalConfig().grasps_root
    cols = gs.load_split_grasps(root, "train", 1)
    rows = np.sort(labels["row"][ok])
    ids = np.char.partition(labels["object"].astype(str), "@")[:, 0]
    same = np.array_equal(ids, cols["object_id"][labels["row"]].astype(str))
    if not same or ("global_orient" in labels and not np.array_equal(labels["global_orient"],
                                                                     cols["global_orient"][labels["row"]])):
        raise SystemExit(f"{args.out}/chunks: the labels' rows no longer match the train grasp set under {root} "
                         "(shards were added since labelling); label again into a new --out")
    kept = gs.select_rows(cols, np.isin(np.arange(len(cols["object_id"])), rows))
    dest = args.out / "grasps" / "train" / gs.shard_name(0, 1)
    dest.parent.mkdir(parents=True, exist_ok=True)
    gs.write_npz_atomic(dest, {**kept, "meta_json": gs.meta_array({"source": "tools/realizable_maps.py shard",
                                                                   "min_hold_rate": args.min_hold_rate})})
    val = args.out / "grasps" / "val"
    if not val.exists():
        os.symlink(os.path.relpath(root / "val", val.parent), val)
    gs.write_npz_atomic(args.out / "labels.npz", labels)
    recipes = {r.object_id: r for r in read_catalog(EvalConfig().catalog)["train"]}
    category = np.array([recipes[i].category for i in ids])
    shares = sorted((ok[category == c].mean(), c, int((category == c).sum())) for c in set(category.tolist()))
    print("kept per category: " + ", ".join(f"{c} {100 * r:.0f} % of {n}" for r, c, n in shares))
    n_obj = len(set(labels["object"].tolist()))
    print(f"labelled {len(ok)} GT grasps of {n_obj} train objects; GraspNet + PAP holds robustly on {int(ok.sum())} "
          f"({100 * ok.mean():.1f} %) of {len(set(kept['object_id'].tolist()))} objects; E-GSR of the labelled: "
          f"{100 * np.where(labels['vol_cm3'] < 5, labels['hold_rate'], 0).mean():.1f} %; wrote {dest}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("what", choices=["label", "shard"], help="label the maps, or write the realised ones as a shard")
    ap.add_argument("--out", type=Path, default=Path("runs/realizable"), help="output folder (default: %(default)s)")
    ap.add_argument("--grasps-per-object", type=int, default=8, help="GT grasps per object (default: 8)")
    ap.add_argument("--max-objects", type=int, default=None, help="label only this many objects (default: all)")
    ap.add_argument("--chunk", type=int, default=8, help="objects per checkpoint (default: 8)")
    ap.add_argument("--robust-runs", type=int, default=8, help="perturbed simulations per hand (default: 8)")
    ap.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2)")
    ap.add_argument("--seed", type=int, default=0, help="object order, GT subsets and points (default: 0)")
    ap.add_argument("--min-hold-rate", type=float, default=0.5, help="shard: the bar of a realised map (default: 0.5)")
    args = ap.parse_args()
    torch.set_num_threads(2)
    label(args) if args.what == "label" else shard(args)


if __name__ == "__main__":
    main()
