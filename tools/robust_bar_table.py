"""How the robust filter's bar trades kept grasps for an outside judge's verdict (docs/robust_test.md).

    .venv/bin/c2g data export --split test --out /tmp/export_test        # before the readers apply the robust bar
    .venv/bin/python tools/outside_judge.py /tmp/export_test --out /tmp/outside_test.json
    .venv/bin/python tools/robust_bar_table.py /tmp/outside_test.json --split test

Joins the outside judge's per-grasp verdicts with the hold rates the split's re-judged shards record (same order:
the export walks the grasp set object by object in shard order) and prints, for each bar, how many of the judged
grasps hold in at least that share of both robust tests (gravity −z and palm-out) and what share of those the
outside judge says hold.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2g_core.data import store as gs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("judged", type=Path, help="tools/outside_judge.py --out JSON")
    ap.add_argument("--split", default="test")
    ap.add_argument("--root", type=Path, default=Path("assets/data/grasps"))
    ap.add_argument("--min-grasps", type=int, default=None, help="the export's --min-grasps-per-object")
    ap.add_argument("--bars", type=float, nargs="+", default=[0.5, 0.625, 0.75, 0.875, 1.0])
    args = ap.parse_args()
    cols = gs.load_split_grasps(args.root, args.split, args.min_grasps, min_hold_rate=None)
    by_object: dict[str, list[dict]] = defaultdict(list)
    for r in json.loads(args.judged.read_text())["grasps"]:
        by_object[r["object"]].append(r)
    ids = cols["object_id"].astype(str)
    holds, rate, palm = [], [], []
    for oid, recs in by_object.items():
        idx = np.nonzero(ids == oid)[0]
        if len(idx) != len(recs):
            raise SystemExit(f"{oid}: {len(recs)} judged grasps but {len(idx)} stored; export with the same settings")
        holds += [r["holds"] for r in recs]
        rate += cols["hold_rate"][idx].tolist()
        palm += cols["hold_rate_palm"][idx].tolist()
    holds, rate, palm = np.array(holds), np.array(rate), np.nan_to_num(np.array(palm), nan=-1.0)
    judged = np.isfinite(rate)
    print(f"{args.split}: {judged.sum()} of {len(rate)} judged grasps re-judged; the outside judge says "
          f"{100 * holds[judged].mean():.1f} % of them hold")
    print("| bar (both robust tests) | kept | outside GSR of the kept |\n|---:|---:|---:|")
    for bar in args.bars:
        keep = judged & (rate >= bar) & (palm >= bar)
        share = 100 * keep.sum() / judged.sum()
        print(f"| {bar:g} | {keep.sum()} ({share:.0f} %) | {100 * holds[keep].mean():.1f} % |")


if __name__ == "__main__":
    main()
