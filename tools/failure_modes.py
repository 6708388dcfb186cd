"""Why the grasps of each row of a `c2g eval` results.json fail: volume, slip, or both.

    python tools/failure_modes.py docs/results/test/results.json
    python tools/failure_modes.py docs/results/compare_refine_weights_val/variant_*/results.json

A grasp succeeds iff Vol < 5 cm³ and SD < 2 cm (``c2g_core.metrics.success``). For every row this prints, as
percentages of its grasps, the successes, the failures on volume alone, on SD alone and on both, and the grasps
that drop the object (SD > 10 cm) or do not penetrate it at all (Vol = 0).
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict
from pathlib import Path

import numpy as np

from c2g_core.metrics.success import MAX_SD_CM, MAX_VOL_CM3

DROPPED_SD_CM = 10.0


def _pct(mask: np.ndarray) -> float:
    return float(100 * mask.mean())


def failure_modes(grasps: list[dict]) -> dict[str, dict[str, float]]:
    """Per row: n, and the percentages ok / vol_only / sd_only / both / dropped / no_penetration."""
    by_row: dict[str, list[dict]] = defaultdict(list)
    for g in grasps:
        by_row[g["row"]].append(g)
    out = {}
    for row, gs in by_row.items():
        vol = np.array([g["vol_cm3"] for g in gs])
        sd = np.array([g["sd_cm"] for g in gs])
        bad_vol, bad_sd = vol >= MAX_VOL_CM3, sd >= MAX_SD_CM
        out[row] = {"n": len(gs), "ok": _pct(~bad_vol & ~bad_sd), "vol_only": _pct(bad_vol & ~bad_sd),
                    "sd_only": _pct(~bad_vol & bad_sd), "both": _pct(bad_vol & bad_sd),
                    "dropped": _pct(sd > DROPPED_SD_CM), "no_penetration": _pct(vol == 0)}  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, nargs="+", help="results.json files written by c2g eval")
    args = ap.parse_args()
    cols = ("ok", "vol_only", "sd_only", "both", "dropped", "no_penetration")
    print("| file | row | grasps | " + " | ".join(f"{c} (%)" for c in cols) + " |")
    print("|---|---|---:|" + "---:|" * len(cols))
    for path in args.results:
        for row, m in failure_modes(json.loads(path.read_text())["grasps"]).items():
            print(f"| {path.parent.name} | {row} | {m['n']} | " + " | ".join(f"{m[c]:.1f}" for c in cols) + " |")


if __name__ == "__main__":
    main()
