"""How well the evaluation's SD reproduces the SD the physics filter recorded for the same GT grasps.

    .venv/bin/python tools/gt_sd_agreement.py docs/results/test_gt/results.json --split test

Reads a `c2g eval --rows gt` results.json (GT grasps of a split, all of them: --grasps-per-object at least the
largest count per object) and the split's shards, and prints the share of equal SDs (to 1 µm), the median absolute
difference, the correlation and the share of grasps at or above the 2 cm success threshold in the evaluation.
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2g_core.data.store import load_split_grasps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path)
    ap.add_argument("--split", default="test")
    ap.add_argument("--root", type=Path, default=Path("assets/data/grasps"))
    args = ap.parse_args()
    grasps = load_split_grasps(args.root, args.split, min_grasps=1)  # every kept grasp
    rows = defaultdict(list)
    for i, obj in enumerate(grasps["object_id"]):
        rows[str(obj)].append(i)
    recs = [r for r in json.loads(args.results.read_text())["grasps"] if r["row"] == "GT"]
    pairs = np.array([(grasps["sd_cm"][rows[r["object"]][r["index"]]], r["sd_cm"]) for r in recs], dtype=np.float64)
    diff = np.abs(pairs[:, 0] - pairs[:, 1])
    print(f"{len(pairs)} GT grasps: equal to 1 µm {100 * np.mean(diff < 1e-4):.1f} %, median |Δ SD| "
          f"{10 * np.median(diff):.2f} mm, correlation {np.corrcoef(pairs.T)[0, 1]:.2f}, evaluation SD ≥ 2 cm "
          f"{100 * np.mean(pairs[:, 1] >= 2.0):.1f} % (filter: {100 * np.mean(pairs[:, 0] >= 2.0):.1f} %)")  # fmt: skip


if __name__ == "__main__":
    main()
