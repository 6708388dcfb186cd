"""Where between GT contact maps and sampled ones do GraspNet's hands stop holding? One GraspNet, five map sources.

    .venv/bin/python tools/map_sources.py --objects val --grasps-per-object 4 --out docs/results/map_sources/val

For each evaluation object with GT grasps (the subset `c2g eval`'s GT rows take), the same GraspNet and PAP (the
paper's settings) make hands from contact maps of five sources, ``--grasps-per-object`` of each:

* ``gt``: the GT hands' maps (``1 − tanh(100 d)``, as `c2g eval`'s GT-map rows);
* ``reconstruction``: those maps through the ContactCVAE, decoded from their posterior means (what training shows
  GraspNet for half its rows);
* ``gt, thinned``: the GT maps with only their ``--thin`` share of highest points kept (the rest set to 0): as
  sparse as a typical prior sample, from a GT hand;
* ``prior``: decoded from z ~ N(0, I) (the paper's ``Ours``);
* ``neighbours``: decoded from the posterior codes of similar training objects (``--prior neighbours``).

Every hand gets its penetration volume and robust hold rate (``--robust-runs`` perturbed simulations, gravity −z),
and every map its size (points ≥ 0.5) and, for the maps made from a GT map, its Dice with that map (points ≥ 0.5).
Prints a table per source, with and without PAP, and writes ``OUT/sources.json``. A measurement, not part of c2g's
pipeline: it says whether the loss between GT and sampled maps lies in the decoder (reconstruction) or in what the
prior draws (prior, neighbours).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from c2g_core.allocator import keep_freed_memory
from c2g_core.evaluation import EvalConfig, RowContext
from c2g_core.evaluation.objects import resolve_objects
from c2g_core.metrics import measure_penetration
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.success import expected_success_rate
from c2g_core.pipeline import load_engine

SOURCES = ("gt", "reconstruction", "gt, thinned", "prior", "neighbours")


def thin(maps: np.ndarray, share: float) -> np.ndarray:
    """Each map with only the ``share`` of its points ≥ 0.5 that have the highest values kept, the rest set to 0."""
    out = np.zeros_like(maps)
    for i, m in enumerate(maps):
        keep = max(1, int(round(share * int((m >= 0.5).sum()))))
        idx = np.argsort(-m)[:keep]
        out[i, idx] = m[idx]
    return out


def dice(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dice of the points ≥ 0.5 of each pair of maps."""
    a, b = a >= 0.5, b >= 0.5
    return 2 * (a & b).sum(-1) / np.maximum(a.sum(-1) + b.sum(-1), 1)


def main(args: argparse.Namespace) -> None:
    keep_freed_memory()
    cfg = EvalConfig(objects=(args.objects,), grasps_per_object=args.grasps_per_object, min_gt_grasps=1,
                     progress=False, seed=args.seed)  # fmt: skip
    objects = [o for o in resolve_objects(cfg) if o.gt is not None][: args.max_objects]
    engine = load_engine(cfg.engine)
    faces = engine.hand.faces.numpy().astype(np.int64)
    perturb = PerturbConfig(runs=args.robust_runs, seed=0)
    records: list[dict] = []
    for obj in tqdm(objects, desc="objects"):
        ctx = RowContext(engine, obj, cfg)
        assert ctx.gt_contact is not None
        gt = ctx.gt_contact
        k = len(gt)
        maps = {
            "gt": gt,
            "reconstruction": engine.decode_contact(obj.mesh, engine.encode_contact(obj.mesh, gt)),
            "gt, thinned": thin(gt, args.thin),
            "prior": engine.decode_contact(obj.mesh, engine.sample_latents(k, ctx.seed)),
            "neighbours": engine.decode_contact(obj.mesh, engine.sample_latents(k, ctx.seed, "neighbours", obj.mesh)),
        }
        hands, meta = [], []
        for name, contact in maps.items():
            pred = engine.predict_grasp(obj.mesh, contact)
            size = (contact >= 0.5).sum(-1)
            d = dice(contact, gt) if name in ("gt", "reconstruction", "gt, thinned") else np.full(k, np.nan)
            for kind in ("w/o PAP", "PAP"):
                p = pred.params if kind == "w/o PAP" else ctx.refine(contact, pred.params, "pap")
                hands.append(engine.hand_vertices(p))
                meta += [{"object": obj.name, "source": name, "kind": kind, "map_points": int(s), "dice_gt": float(x)}
                         for s, x in zip(size, d)]  # fmt: skip
        verts = np.concatenate(hands)
        pen = measure_penetration(obj.mesh, verts, faces, cfg.penetration)
        rates = robust_batch([RobustJob(prepare_or_none(obj.mesh, cfg.sim, perturb), verts, faces, cfg.sim)],
                             perturb, args.workers)[0].hold_rate  # fmt: skip
        records += [{**m, "vol_cm3": float(v), "hold_rate": float(r)} for m, v, r in zip(meta, pen.vol_cm3, rates)]
    summary = []
    print(f"{len(objects)} {args.objects} objects, {args.grasps_per_object} maps per source and object, "
          f"{args.robust_runs} runs; thinned to {args.thin:g} of the GT points\n")
    print("| maps | refinement | hands | median points ≥ 0.5 | Dice with GT | Vol (cm³) | hold rate | E-GSR (%) |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for name in SOURCES:
        for kind in ("w/o PAP", "PAP"):
            rs = [r for r in records if r["source"] == name and r["kind"] == kind]
            pts, dc, vol, hold = (np.array([r[c] for r in rs]) for c in ("map_points", "dice_gt", "vol_cm3",
                                                                          "hold_rate"))  # fmt: skip
            egsr = expected_success_rate(vol, hold)
            row = {"source": name, "kind": kind, "hands": len(rs), "median_points": float(np.median(pts)),
                   "dice_gt": float(np.nanmean(dc)) if np.isfinite(dc).any() else None,
                   "vol_cm3": float(vol.mean()), "hold_rate": float(hold.mean()), "egsr_pct": float(egsr)}  # fmt: skip
            summary.append(row)
            dtxt = "–" if row["dice_gt"] is None else f"{row['dice_gt']:.3f}"
            print(f"| {name} | {kind} | {len(rs)} | {np.median(pts):.0f} | {dtxt} | {vol.mean():.2f} | "
                  f"{hold.mean():.3f} | {egsr:.1f} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "sources.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                                       "summary": summary, "hands": records}, indent=1))  # fmt: skip


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", default="val", help="evaluation objects: val or test (default val)")
    ap.add_argument("--grasps-per-object", type=int, default=4, help="maps per source and object (default 4)")
    ap.add_argument("--max-objects", type=int, default=None, help="only the first N objects (default all)")
    ap.add_argument("--thin", type=float, default=0.4,
                    help="share of a GT map's points ≥ 0.5 the thinned source keeps (default 0.4: 90 of 217)")
    ap.add_argument("--robust-runs", type=int, default=8, help="perturbed simulations per hand (default 8)")
    ap.add_argument("--workers", type=int, default=1, help="simulation processes (default 1)")
    ap.add_argument("--seed", type=int, default=0, help="evaluation seed: which GT grasps and codes (default 0)")
    ap.add_argument("--out", type=Path, required=True, help="folder for sources.json")
    main(ap.parse_args())
