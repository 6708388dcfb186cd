"""Paired comparison of two rows of a `c2g eval` results.json (same objects, same grasp indices).

    python tools/compare_rows.py docs/results/test/results.json --a wo-pap --b pap --metric vol_cm3

Prints the two means, the mean paired difference b − a with a bootstrap 95 % interval over objects, and how many
grasps went down, up or stayed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from c2g_core.scripts.evaluate import ROW_NAMES


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, help="results.json written by c2g eval")
    ap.add_argument("--a", default="wo-pap", help="row key of the baseline (default: wo-pap)")
    ap.add_argument("--b", default="pap", help="row key compared with it (default: pap)")
    ap.add_argument("--metric", default="vol_cm3", help="per-grasp field (default: vol_cm3)")
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = ap.parse_args()
    grasps = json.loads(args.results.read_text())["grasps"]
    rows = {g["row"] for g in grasps}
    args.a, args.b = (ROW_NAMES.get(k, k) for k in (args.a, args.b))  # row keys or the table's names
    for key in (args.a, args.b):
        if key not in rows:
            raise SystemExit(f"{args.results}: no row '{key}' (rows: {sorted(rows)})")
    val = {(g["row"], g["object"], g["index"]): float(g[args.metric]) for g in grasps}
    pairs = sorted((o, i) for (r, o, i) in val if r == args.a and (args.b, o, i) in val)
    a = np.array([val[(args.a, o, i)] for o, i in pairs])
    b = np.array([val[(args.b, o, i)] for o, i in pairs])
    objects = sorted({o for o, _ in pairs})
    per_obj = np.array([np.mean([val[(args.b, o, i)] - val[(args.a, o, i)] for oo, i in pairs if oo == o])
                        for o in objects])  # fmt: skip
    rng = np.random.default_rng(args.seed)
    boot = [per_obj[rng.integers(0, len(per_obj), len(per_obj))].mean() for _ in range(10000)]
    lo, hi = np.quantile(boot, [0.025, 0.975])
    d = b - a
    print(f"{len(pairs)} paired grasps on {len(objects)} objects, metric {args.metric}")
    print(f"mean {args.a}: {a.mean():.3f}   mean {args.b}: {b.mean():.3f}   paired difference {d.mean():+.3f}"
          f" (95 % bootstrap over objects: {lo:+.3f} … {hi:+.3f})")
    print(f"grasps lower: {(d < 0).sum()}, higher: {(d > 0).sum()}, equal: {(d == 0).sum()}")


if __name__ == "__main__":
    main()
