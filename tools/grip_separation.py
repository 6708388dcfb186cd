"""How well the grip loss (``c2g_core.losses.grip``) separates evaluated hands that hold from hands that slip.

    .venv/bin/python tools/grip_separation.py docs/results/test

Reads ``DIR/results.json`` and ``DIR/poses.npz`` of a `c2g eval` run, re-poses every evaluated hand on the same
object points (the run's objects, seed and point count), computes its grip loss (prior vertices, as in the
refinement) and prints, per row, the median loss of hands that stay put (SD ≤ 2 cm) and of hands that slip, and the
AUC: the chance that a hand that stays put has the lower loss than one that slips (0.5: no separation), and the
correlation of the loss with the penetration volume.

Then a ranking table: per object and row, keep the best k of the K evaluated hands, ranked by penetration volume
under the GSR bound first and the grip loss second, by the volume alone, or by the grip loss alone, and print the GSR
of the kept hands. Both scores need no simulation, so such a ranking could run at inference (sample more hands than
asked for, keep the best); here the volume is read from the run's records.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from c2g_core.evaluation import objects_of_run
from c2g_core.hand import default_hand
from c2g_core.losses.grip import grip_loss
from c2g_core.metrics.success import MAX_SD_CM, MAX_VOL_CM3
from c2g_core.refine.ranking import GraspScores, rank_grasps


def kept_success(groups: list[np.ndarray], success: np.ndarray, order, k: int) -> float:
    """GSR (%) of the best ``k`` hands of each group (index arrays); ``order(idx)`` ranks a group, best first."""
    kept = [success[idx[order(idx)[:k]]] for idx in groups]
    return 100.0 * float(np.mean(np.concatenate(kept)))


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
    engine_cfg = c.get("engine", c)  # results.json nests the engine settings since the evaluation package
    if engine_cfg.get("hand", "default") != "default":
        raise SystemExit(f"{args.run}: evaluated with hand {engine_cfg['hand']!r}; this tool poses the default hand")
    objects = objects_of_run(c)
    records = {(g["row"], g["object"], g["index"]): g for g in res["grasps"]}
    hand = default_hand()
    rows, names = [str(r) for r in poses["row"]], [str(o) for o in poses["object"]]
    table, ranking = {}, {}
    for row in dict.fromkeys(rows):
        losses, slipped, vol, success, groups = [], [], [], [], []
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
            recs = [records[(row, obj_name, int(poses["index"][i]))] for i in idx]
            groups.append(np.arange(len(slipped), len(slipped) + k))
            slipped += [r["sd_cm"] > MAX_SD_CM for r in recs]
            vol += [r["vol_cm3"] for r in recs]
            success += [bool(r["success"]) for r in recs]
        e, s, v, ok = np.array(losses), np.array(slipped), np.array(vol), np.array(success)
        most = max(len(g) for g in groups)
        ranked = lambda i, v=v, e=e: rank_grasps(GraspScores(v[i], e[i]))  # noqa: E731
        ranking[row] = {
            k: {"volume then grip": kept_success(groups, ok, ranked, k),
                "volume": kept_success(groups, ok, lambda i, v=v: np.argsort(v[i], kind="stable"), k),
                "grip": kept_success(groups, ok, lambda i, e=e: np.argsort(e[i], kind="stable"), k)}
            for k in sorted({most, max(1, most // 2), max(1, most // 4), 1}, reverse=True)
        }  # fmt: skip
        if s.all() or not s.any():
            continue
        table[row] = {"held": int((~s).sum()), "slipped": int(s.sum()), "median_held": float(np.median(e[~s])),
                      "median_slipped": float(np.median(e[s])), "auc": auc(e[~s], e[s]),
                      "corr_volume": float(np.corrcoef(e, v)[0, 1])}  # fmt: skip
    print(f"| row ({args.run}) | held | slipped | grip loss, held (median) | slipped (median) | AUC | corr. with Vol |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for row, t in table.items():
        print(
            f"| {row} | {t['held']} | {t['slipped']} | {t['median_held']:.2f} | {t['median_slipped']:.2f} | "
            f"{t['auc']:.2f} | {t['corr_volume']:+.2f} |"
        )
    print(f"\n| row: GSR (%) of the best k per object, ranked by | k | volume < {MAX_VOL_CM3:g} cm³, then grip | "
          "volume | grip |")  # fmt: skip
    print("|---|---:|---:|---:|---:|")
    for row, by_k in ranking.items():
        for k, r in by_k.items():
            print(f"| {row} | {k} | {r['volume then grip']:.1f} | {r['volume']:.1f} | {r['grip']:.1f} |")
    if args.out is not None:
        args.out.write_text(json.dumps({"separation": table, "ranking": ranking}, indent=1))


if __name__ == "__main__":
    main()
