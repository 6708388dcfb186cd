"""Check that two `c2g eval` runs agree: per-row metric differences and the share of identical per-grasp records.

    .venv/bin/python tools/compare_results.py docs/results/test/results.json /tmp/rerun/results.json

Exits with status 1 when a row metric differs by more than --tol (absolute, in the metric's unit).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

METRICS = ("dep_cm", "vol_cm3", "sd_mean_cm", "sd_std_cm", "cr_pct", "div_cm", "gsr_pct")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a", type=Path)
    ap.add_argument("b", type=Path)
    ap.add_argument("--tol", type=float, default=1e-6, help="largest tolerated |Δ| of a row metric")
    args = ap.parse_args()
    ra, rb = (json.loads(p.read_text()) for p in (args.a, args.b))
    worst = 0.0
    for row in ra["rows"]:
        if row not in rb["rows"]:
            print(f"{row}: missing in {args.b}")
            worst = float("inf")
            continue
        d = {m: rb["rows"][row][m] - ra["rows"][row][m] for m in METRICS}
        worst = max(worst, *(abs(v) for v in d.values()))
        print(f"{row:20s} " + "  ".join(f"{m} {v:+.3g}" for m, v in d.items()))
    keys = ("row", "object", "index")
    ga = {tuple(g[k] for k in keys): g for g in ra["grasps"]}
    gb = {tuple(g[k] for k in keys): g for g in rb["grasps"]}
    common = ga.keys() & gb.keys()
    same = sum(all(ga[k][f] == gb[k][f] for f in ga[k]) for k in common)
    print(f"per-grasp records: {len(common)} in both, {same} identical in every field; largest row |Δ| {worst:.3g}")
    sys.exit(0 if worst <= args.tol else 1)


if __name__ == "__main__":
    main()
