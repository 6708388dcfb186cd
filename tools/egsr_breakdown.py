"""E-GSR of every row of a `c2g eval` results.json, per object category and on the objects of the split's grasp set.

    .venv/bin/python tools/egsr_breakdown.py docs/results/test_robust/results.json --split test
    .venv/bin/python tools/egsr_breakdown.py docs/results/test_ranked4_robust/results.json --split test

A grasp's share of E-GSR is its hold rate where its penetration volume is under 5 cm³, else 0 (docs/robust_test.md).
The generated rows score every catalog object, also those that C2G-Synth's filter found (almost) no grasp for, the
objects outside the split's grasp set (dataset card, "Why boxes, jars, cans and fruit get almost no grasps"); this
prints each row's E-GSR on the grasp set's objects and on the others beside its overall figure, then per category.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2g_core.data import store as gs
from c2g_core.metrics.success import MAX_VOL_CM3
from c2g_core.objects.catalog import read_catalog


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, help="results.json written by c2g eval with the robust test on")
    ap.add_argument("--split", default="test", help="the split the results are of (default: test)")
    ap.add_argument("--root", type=Path, default=Path("assets/data/grasps"), help="root of the grasp shards")
    args = ap.parse_args()
    records = json.loads(args.results.read_text())["grasps"]
    if not records or "hold_rate" not in records[0]:
        raise SystemExit(f"{args.results}: no hold rates (was it run with --robust-runs 0?)")
    in_set = set(gs.load_split_grasps(args.root, args.split)["object_id"].astype(str).tolist())
    category = {r.object_id: r.category for r in read_catalog()[args.split]}
    share: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for g in records:
        e = float(g["hold_rate"]) if g["vol_cm3"] < MAX_VOL_CM3 and g["hold_rate"] is not None else 0.0
        obj = g["object"].split("@")[0]
        row = share[g["row"]]
        row["all"].append(e)
        row["grasp set" if obj in in_set else "outside it"].append(e)
        row[category.get(obj, obj)].append(e)

    def pct(v: list[float]) -> str:
        return f"{100 * np.mean(v):5.1f} ({len(v)})" if v else "–"

    print(f"E-GSR % (grasps) of {args.results}; grasp set: the {len(in_set)} {args.split} objects with ≥ "
          f"{gs.min_grasps_per_object(args.split)} GT grasps at the split's bar")
    for name, row in share.items():
        print(f"{name}: all {pct(row['all'])}, grasp set {pct(row['grasp set'])}, outside it {pct(row['outside it'])}")
        cats = sorted((k for k in row if k not in ("all", "grasp set", "outside it")), key=lambda k: -np.mean(row[k]))
        print("  " + ", ".join(f"{k} {pct(row[k])}" for k in cats))


if __name__ == "__main__":
    main()
