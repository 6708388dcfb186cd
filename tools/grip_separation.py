"""How well the grip loss (``c2g_core.losses.grip``) separates evaluated hands that hold from hands that slip.

    .venv/bin/python tools/grip_separation.py docs/results/test

Reads ``DIR/results.json`` and ``DIR/poses.npz`` of a `c2g eval` run, re-poses every evaluated hand on the same
object points (the run's objects, seed and point count), computes its grip loss (prior vertices, as in the
refinement) and prints, per row, the median loss of hands that stay put (SD ≤ 2 cm) and of hands that slip, and the
AUC: the chance that a hand that stays put has the lower loss than one that slips (0.5: no separation).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from c2g_core.hand import default_hand
from c2g_core.losses.grip import grip_loss
from c2g_core.scripts.evaluate import EvalConfig, resolve_objects

SLIP_CM = 2.0


def auc(lower: np.ndarray, higher: np.ndarray) -> float:
    """P(a < b) + P(a = b) / 2 for a from ``lower``, b from ``higher`` (Mann–Whitney)."""
    a, b = np.asarray(lower)[:, None], np.asarray(higher)[None]
    return float((a < b).mean() + 0.5 * (a == b).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="a `c2g eval --out` folder (results.json, poses.npz)")
    ap.add_argument("--out", type=Path, default=None, help="write the table as JSON here too")
    args = ap.parse_args()
    res = json.loads((args.run / "results.json").read_text())
    poses = np.load(args.run / "poses.npz")
    c = res["config"]
    if c.get("hand", "default") != "default":
        raise SystemExit(f"{args.run}: evaluated with hand {c['hand']!r}; this tool poses the default hand")
    cfg = EvalConfig(objects=tuple(c["objects"]), grasps_per_object=c["grasps_per_object"], seed=c["seed"],
                     num_points=c["num_points"], limit_objects=c["limit_objects"], progress=False)  # fmt: skip
    objects = {o.name: o.mesh for o in resolve_objects(cfg)}
    sd = {(g["row"], g["object"], g["index"]): g["sd_cm"] for g in res["grasps"]}
    hand = default_hand()
    rows, names = [str(r) for r in poses["row"]], [str(o) for o in poses["object"]]
    table = {}
    for row in dict.fromkeys(rows):
        losses, slipped = [], []
        for obj_name in dict.fromkeys(n for r, n in zip(rows, names) if r == row):
            idx = [i for i, (r, n) in enumerate(zip(rows, names)) if r == row and n == obj_name]
            mesh = objects[obj_name]
            k = len(idx)
            points = torch.tensor(np.asarray(mesh.points, np.float32))[None].expand(k, -1, -1)
            normals = torch.tensor(np.asarray(mesh.normals, np.float32))[None].expand(k, -1, -1)
            with torch.no_grad():
                go, hp, tr = (torch.tensor(poses[key][idx]) for key in ("global_orient", "hand_pose", "transl"))
                verts = hand(go, hand.hand_pose_from_full(hp), transl=tr).vertices.float()
                losses += grip_loss(points, normals, verts, hand.prior_ids, fast_search=True).tolist()
            slipped += [sd[(row, obj_name, int(poses["index"][i]))] > SLIP_CM for i in idx]
        e, s = np.array(losses), np.array(slipped)
        if s.all() or not s.any():
            continue
        table[row] = {"held": int((~s).sum()), "slipped": int(s.sum()), "median_held": float(np.median(e[~s])),
                      "median_slipped": float(np.median(e[s])), "auc": auc(e[~s], e[s])}  # fmt: skip
    print(f"| row ({args.run}) | held | slipped | grip loss, held (median) | slipped (median) | AUC |")
    print("|---|---:|---:|---:|---:|---:|")
    for row, t in table.items():
        print(
            f"| {row} | {t['held']} | {t['slipped']} | {t['median_held']:.2f} | {t['median_slipped']:.2f} | "
            f"{t['auc']:.2f} |"
        )
    if args.out is not None:
        args.out.write_text(json.dumps(table, indent=1))


if __name__ == "__main__":
    main()
