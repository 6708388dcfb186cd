"""How close to the GT hand must GraspNet's hand get before it holds? Walk from one to the other and simulate.

    .venv/bin/python tools/path_to_gt.py --objects val --grasps-per-object 4 --out docs/results/path_to_gt/val

For each GT grasp of the evaluation objects (the subset `c2g eval`'s GT rows take), GraspNet predicts a hand from
the GT contact map (the ``Ours w/o PAP (GT)`` row's hand). The tool then poses hands on the straight path between
that hand (t = 0) and the GT hand (t = 1): the translation linearly, the wrist and each finger joint by the
geodesic between the two rotations. Every hand on the path gets its mean vertex distance to the GT hand, its
penetration volume and its robust hold rate (``--robust-runs`` perturbed simulations, gravity −z), and each t its
E-GSR (mean hold rate, 0 at 5 cm³ or more). With ``--pap`` the hand at every t is also refined by PAP with the
paper's settings, as `c2g eval`'s ``Ours (GT)`` row refines t = 0. ``--blend wrist`` moves only the wrist
(global rotation and translation) towards the GT hand and keeps GraspNet's fingers, ``--blend fingers`` only the
fingers: at t = 1, which of the two GraspNet gets wrong.

It answers the question the training runs leave open: GraspNet's mean vertex error on val is about 2.5 cm and its
hands hold in about a quarter of the runs; is that error the reason, and how small would it have to be? Prints a
table and writes ``OUT/path.json`` (per t: the figures; per hand: the object, t, error, volume, hold rate). A
measurement, not part of c2g's pipeline.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp
from tqdm import tqdm

from c2g_core.allocator import keep_freed_memory
from c2g_core.evaluation import EvalConfig, RowContext
from c2g_core.evaluation.objects import resolve_objects
from c2g_core.metrics import measure_penetration
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.success import expected_success_rate
from c2g_core.pipeline import load_engine
from c2g_core.structs import HandParams


def blend_hands(a: HandParams, b: HandParams, t: float, parts: str = "all") -> HandParams:
    """The hand a fraction ``t`` of the way from ``a`` to ``b``: translation linear, every joint rotation along
    its geodesic (``t`` = 0 gives ``a``, 1 gives ``b``). ``parts`` = ``"wrist"`` blends only the wrist (global
    rotation and translation) and keeps ``a``'s fingers, ``"fingers"`` only the 15 finger joints."""
    rot_a = np.concatenate([a.global_orient.numpy()[:, None], a.hand_pose.numpy().reshape(-1, 15, 3)], axis=1)
    rot_b = np.concatenate([b.global_orient.numpy()[:, None], b.hand_pose.numpy().reshape(-1, 15, 3)], axis=1)
    flat_a, flat_b = rot_a.reshape(-1, 3), rot_b.reshape(-1, 3)
    out = np.empty_like(flat_a)
    for i in range(len(flat_a)):  # 16 joints per hand: cheap
        out[i] = Slerp([0.0, 1.0], Rotation.from_rotvec([flat_a[i], flat_b[i]]))(t).as_rotvec()
    out = out.reshape(rot_a.shape)
    transl = (1 - t) * a.transl.numpy() + t * b.transl.numpy()
    if parts == "wrist":
        out[:, 1:] = rot_a[:, 1:]
    elif parts == "fingers":
        out[:, 0], transl = rot_a[:, 0], a.transl.numpy()
    return HandParams.from_numpy(out[:, 0], out[:, 1:].reshape(len(out), 45), transl)


def main(args: argparse.Namespace) -> None:
    keep_freed_memory()
    cfg = EvalConfig(objects=(args.objects,), grasps_per_object=args.grasps_per_object, min_gt_grasps=1,
                     progress=False, seed=args.seed)  # fmt: skip
    objects = [o for o in resolve_objects(cfg) if o.gt is not None][: args.max_objects]
    engine = load_engine(cfg.engine)
    faces = engine.hand.faces.numpy().astype(np.int64)
    perturb = PerturbConfig(runs=args.robust_runs, seed=0)
    ts = sorted(set(args.t))
    kinds = ["w/o PAP"] + (["PAP"] if args.pap else [])
    records: list[dict] = []
    for obj in tqdm(objects, desc="objects"):
        ctx = RowContext(engine, obj, cfg)
        assert ctx.gt is not None and ctx.gt_contact is not None and ctx.gt_prediction is not None
        gt_verts = engine.hand_vertices(ctx.gt)
        prep = prepare_or_none(obj.mesh, cfg.sim, perturb)
        hands, meta = [], []
        for t in ts:
            params = blend_hands(ctx.gt_prediction.params, ctx.gt, t, args.blend)
            for kind in kinds:
                p = params if kind == "w/o PAP" else ctx.refine(ctx.gt_contact, params, "pap")
                verts = engine.hand_vertices(p)
                hands.append(verts)
                err = np.linalg.norm(verts - gt_verts, axis=-1).mean(-1) * 100
                meta += [{"object": obj.name, "t": t, "kind": kind, "err_cm": float(e)} for e in err]
        verts = np.concatenate(hands)
        pen = measure_penetration(obj.mesh, verts, faces, cfg.penetration)
        rates = robust_batch([RobustJob(prep, verts, faces, cfg.sim)], perturb, args.workers)[0].hold_rate
        for m, v, r in zip(meta, pen.vol_cm3, rates):
            records.append({**m, "vol_cm3": float(v), "hold_rate": float(r)})
    summary = []
    print(f"{len(objects)} {args.objects} objects, {args.grasps_per_object} GT grasps each, {args.robust_runs} runs, "
          f"blend: {args.blend}\n")
    print("| t | refinement | hands | vertex error to GT (cm) | Vol (cm³) | hold rate | E-GSR (%) |")
    print("|---:|---|---:|---:|---:|---:|---:|")
    for t in ts:
        for kind in kinds:
            rs = [r for r in records if r["t"] == t and r["kind"] == kind]
            err, vol, hold = (np.array([r[k] for r in rs]) for k in ("err_cm", "vol_cm3", "hold_rate"))
            egsr = expected_success_rate(vol, hold)
            row = {"t": t, "kind": kind, "hands": len(rs), "err_cm": float(err.mean()), "vol_cm3": float(vol.mean()),
                   "hold_rate": float(hold.mean()), "egsr_pct": float(egsr)}  # fmt: skip
            summary.append(row)
            print(f"| {t:.2f} | {kind} | {len(rs)} | {err.mean():.2f} | {vol.mean():.2f} | {hold.mean():.3f} | "
                  f"{egsr:.1f} |")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "path.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                                    "summary": summary, "hands": records}, indent=1))  # fmt: skip


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--objects", default="val", help="evaluation objects: val or test (default val)")
    ap.add_argument("--grasps-per-object", type=int, default=4, help="GT grasps per object (default 4)")
    ap.add_argument("--max-objects", type=int, default=None, help="only the first N objects (default all)")
    ap.add_argument("--t", type=float, nargs="+", default=[0.0, 0.25, 0.5, 0.75, 0.9, 1.0],
                    help="fractions of the way from GraspNet's hand to the GT hand (default 0 .25 .5 .75 .9 1)")
    ap.add_argument("--blend", choices=["all", "wrist", "fingers"], default="all",
                    help="what moves towards the GT hand: all (default), the wrist only, the finger joints only")
    ap.add_argument("--pap", action="store_true", help="also refine each hand on the path with PAP")
    ap.add_argument("--robust-runs", type=int, default=8, help="perturbed simulations per hand (default 8)")
    ap.add_argument("--workers", type=int, default=1, help="simulation processes (default 1)")
    ap.add_argument("--seed", type=int, default=0, help="evaluation seed: which GT grasps (default 0)")
    ap.add_argument("--out", type=Path, required=True, help="folder for path.json")
    main(ap.parse_args())
