"""Paired comparison of two rows of a `c2g eval` results.json (same objects, same grasp indices).

    python tools/compare_rows.py docs/results/test/results.json --a wo-pap --b pap --metric vol_cm3
    python tools/compare_rows.py OLD/results.json --against docs/results/test/results.json --a pap --metric success
    python tools/compare_rows.py docs/results/test_robust/results.json --a wo-pap --b pap --metric expected_success
    python tools/compare_rows.py A/results.json --against B/results.json --also A1/results.json B1/results.json \
        --a pap --metric expected_success

``--also`` pools more pairs of files (the same two settings run again with another ``--seed``, say) into one
comparison: the bootstrap still resamples objects, each with all its grasps from every pair.

With ``--against``, row ``--a`` of the first file is compared with row ``--b`` (default: the same row) of the
second, e.g. the same row under two sets of weights.

An ``outside_judge.py --out`` file (one set of hands, e.g. a row written by ``export_eval_hands.py``) counts as a
results.json with one row: its ``holds`` verdicts are the metric ``success``, its grasps are indexed in the order
judged, and ``--a`` / ``--b`` are ignored for it:

    python tools/compare_rows.py OUTSIDE_A.json --against OUTSIDE_B.json --metric success

Prints the two means, the mean paired difference b − a with a bootstrap 95 % interval over objects, and how many
grasps went down, up or stayed.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from c2g_core.evaluation import row_names
from c2g_core.metrics.success import MAX_VOL_CM3


def _metric(grasp: dict, name: str) -> float:
    if name == "expected_success":
        return float(grasp["hold_rate"]) if grasp["vol_cm3"] < MAX_VOL_CM3 else 0.0
    if name not in grasp:
        fields = sorted(k for k, v in grasp.items() if isinstance(v, (int, float)) and k != "index")
        raise SystemExit(f"no per-grasp field '{name}'; use expected_success or one of {fields}")
    return float(grasp[name])


def _load(path: Path, key: str) -> tuple[list[dict], str]:
    """The grasps of ``path`` as `c2g eval` records, and the row key to read (an outside judge's file: one row)."""
    data = json.loads(path.read_text())
    grasps = data["grasps"]
    if "total" in data and grasps and "row" not in grasps[0]:  # tools/outside_judge.py
        grasps = [{"row": path.stem, "object": g["object"], "index": g["grasp"], "success": float(g["holds"]),
                   "vol_cm3": g["vol_cm3"], "sd_cm": g["sd_cm"]} for g in grasps]  # fmt: skip
        return grasps, path.stem
    return grasps, key


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, help="results.json written by c2g eval")
    ap.add_argument("--a", default="wo-pap", help="row key of the baseline (default: wo-pap)")
    ap.add_argument("--b", default=None, help="row key compared with it (default: pap, or --a with --against)")
    ap.add_argument("--against", type=Path, default=None, help="a second results.json that holds row --b")
    ap.add_argument("--metric", default="vol_cm3",
                    help="per-grasp field (default: vol_cm3), or expected_success: the grasp's share of E-GSR "
                         "(its hold rate where vol < 5 cm³, else 0)")  # fmt: skip
    ap.add_argument("--also", nargs=2, action="append", default=[], type=Path, metavar=("A", "B"),
                    help="another pair of results.json (e.g. the same runs with another --seed) whose grasps are "
                         "pooled with the first pair's, each object's grasps from all pairs in its bootstrap "
                         "sample; repeatable")  # fmt: skip
    ap.add_argument("--seed", type=int, default=0, help="bootstrap seed")
    args = ap.parse_args()
    args.b = args.b or (args.a if args.against else "pap")
    args.a, args.b = (row_names().get(k, k) for k in (args.a, args.b))  # row keys or the table's names
    pairs_of_files = [(args.results, args.against or args.results), *(tuple(p) for p in args.also)]
    val, label = {}, {}
    for n, files in enumerate(pairs_of_files):  # a grasp is (object, (pair of files, index))
        for side, key, path in (("a", args.a, files[0]), ("b", args.b, files[1])):
            grasps, key = _load(path, key)
            label[side] = key
            if key not in {g["row"] for g in grasps}:
                raise SystemExit(f"{path}: no row '{key}' (rows: {sorted({g['row'] for g in grasps})})")
            val.update({(side, g["object"], (n, g["index"])): _metric(g, args.metric) for g in grasps
                        if g["row"] == key})  # fmt: skip
    pairs = sorted((o, i) for (r, o, i) in val if r == "a" and ("b", o, i) in val)
    a = np.array([val[("a", o, i)] for o, i in pairs])
    b = np.array([val[("b", o, i)] for o, i in pairs])
    objects = sorted({o for o, _ in pairs})
    per_obj = np.array([np.mean([val[("b", o, i)] - val[("a", o, i)] for oo, i in pairs if oo == o])
                        for o in objects])  # fmt: skip
    rng = np.random.default_rng(args.seed)
    boot = [per_obj[rng.integers(0, len(per_obj), len(per_obj))].mean() for _ in range(10000)]
    lo, hi = np.quantile(boot, [0.025, 0.975])
    d = b - a
    print(f"{len(pairs)} paired grasps on {len(objects)} objects, metric {args.metric}")
    print(f"mean {label['a']}: {a.mean():.3f}   mean {label['b']}: {b.mean():.3f}   paired difference {d.mean():+.3f}"
          f" (95 % bootstrap over objects: {lo:+.3f} … {hi:+.3f})")
    print(f"grasps lower: {(d < 0).sum()}, higher: {(d > 0).sum()}, equal: {(d == 0).sum()}")


if __name__ == "__main__":
    main()
