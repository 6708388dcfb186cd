"""Why the grasps of each row of a `c2g eval` results.json fail: volume, slip, or both.

    python tools/failure_modes.py docs/results/test/results.json
    python tools/failure_modes.py docs/results/compare_refine_weights_val/variant_*/results.json
    python tools/failure_modes.py docs/results/finetune/shipped/val/results.json --by-volume 0 1 3 5 8 15

A grasp succeeds iff Vol < 5 cm³ and SD < 2 cm (``c2g_core.metrics.success``). For every row this prints, as
percentages of its grasps, the successes, the failures on volume alone, on SD alone and on both, and the grasps
that drop the object (SD > 10 cm) or do not penetrate it at all (Vol = 0).

``--by-volume EDGES`` (results with the robust test's hold rates) prints instead, per row and penetration-volume bin
``[edge, next edge)``, the hands in it and their mean hold rate and contact share, then the row's E-GSR beside its
mean hold rate with the volume bound left out: how much a hand holds as a function of how deep it sits.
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


def _by_row(grasps: list[dict]) -> dict[str, list[dict]]:
    """The grasps of a results.json grouped by row, in the file's order."""
    by_row: dict[str, list[dict]] = defaultdict(list)
    for g in grasps:
        by_row[g["row"]].append(g)
    return by_row


def failure_modes(grasps: list[dict]) -> dict[str, dict[str, float]]:
    """Per row: n, and the percentages ok / vol_only / sd_only / both / dropped / no_penetration."""
    out = {}
    for row, gs in _by_row(grasps).items():
        vol = np.array([g["vol_cm3"] for g in gs])
        sd = np.array([g["sd_cm"] for g in gs])
        bad_vol, bad_sd = vol >= MAX_VOL_CM3, sd >= MAX_SD_CM
        out[row] = {"n": len(gs), "ok": _pct(~bad_vol & ~bad_sd), "vol_only": _pct(bad_vol & ~bad_sd),
                    "sd_only": _pct(~bad_vol & bad_sd), "both": _pct(bad_vol & bad_sd),
                    "dropped": _pct(sd > DROPPED_SD_CM), "no_penetration": _pct(vol == 0)}  # fmt: skip
    return out


def hold_by_volume(grasps: list[dict], edges: list[float]) -> list[dict[str, float]]:
    """One row's hands per volume bin ``[lo, hi)`` (the last bin open-ended): count, mean hold rate, contact share."""
    vol = np.array([g["vol_cm3"] for g in grasps], dtype=np.float64)
    hold = np.array([g["hold_rate"] for g in grasps], dtype=np.float64)
    contact = np.array([g["in_contact"] for g in grasps], dtype=np.float64)
    out = []
    for lo, hi in zip(edges, [*edges[1:], np.inf]):
        m = (vol >= lo) & (vol < hi)
        out.append({"lo": lo, "hi": hi, "hands": int(m.sum()),
                    "hold_rate": float(hold[m].mean()) if m.any() else float("nan"),
                    "in_contact_pct": _pct(contact[m]) if m.any() else float("nan")})  # fmt: skip
    return out


def _print_by_volume(path: Path, edges: list[float]) -> None:
    for row, gs in _by_row(json.loads(path.read_text())["grasps"]).items():
        if "hold_rate" not in gs[0]:
            raise SystemExit(f"{path}: row {row!r} has no hold rates (run c2g eval with the robust test on)")
        print(f"\n{path}, {row}: {len(gs)} hands\n\n| Vol (cm³) | hands | mean hold rate | in contact (%) |")
        print("|---|---:|---:|---:|")
        for b in hold_by_volume(gs, edges):
            hi = "" if np.isinf(b["hi"]) else f"{b['hi']:g}"
            print(f"| {b['lo']:g}–{hi} | {b['hands']} | {b['hold_rate']:.2f} | {b['in_contact_pct']:.0f} |")
        vol, hold = np.array([g["vol_cm3"] for g in gs]), np.array([g["hold_rate"] for g in gs])
        print(f"\nE-GSR {100 * np.where(vol < MAX_VOL_CM3, hold, 0.0).mean():.1f} %; mean hold rate with no volume "
              f"bound {100 * hold.mean():.1f} %; at or over {MAX_VOL_CM3:g} cm³: {_pct(vol >= MAX_VOL_CM3):.1f} %")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results", type=Path, nargs="+", help="results.json files written by c2g eval")
    ap.add_argument("--by-volume", type=float, nargs="+", metavar="EDGE",
                    help="hold rate per penetration-volume bin with these lower edges, cm³ (e.g. 0 1 3 5 8)")
    args = ap.parse_args()
    if args.by_volume:
        for path in args.results:
            _print_by_volume(path, sorted(args.by_volume))
        return
    cols = ("ok", "vol_only", "sd_only", "both", "dropped", "no_penetration")
    print("| file | row | grasps | " + " | ".join(f"{c} (%)" for c in cols) + " |")
    print("|---|---|---:|" + "---:|" * len(cols))
    for path in args.results:
        for row, m in failure_modes(json.loads(path.read_text())["grasps"]).items():
            print(f"| {path.parent.name} | {row} | {m['n']} | " + " | ".join(f"{m[c]:.1f}" for c in cols) + " |")


if __name__ == "__main__":
    main()
