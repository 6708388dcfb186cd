"""Which objects of a split the robust filter left short of the size bar, and the synthesis pass that tops them up.

    .venv/bin/python tools/robust_topup.py --split test              # print the per-object counts and the command
    .venv/bin/python tools/robust_topup.py --split test --run        # run it (resumable: rerun the same line)

Reads the split's re-judged shards (`c2g data rejudge`), counts per object the grasps whose hold rates (gravity −z
and palm-out) are both at least ``--bar`` (the grasp set's robust bar), and for the objects with fewer than
``--target`` but at least ``--min-current`` of them (the others are the hard categories whose yield is under 2 %,
dataset card) writes one `c2g data synth` pass with the robust filter (``--filter.robust-runs 8``,
``--filter.min-hold-rate BAR``) and seed ``--seed``, asking each object for the grasps it lacks (objects are grouped
by that number, one command per group). The object lists are frozen in the commands it prints, so a rerun of a
printed command remakes the same shards.

Every shard of the split must be re-judged first; ``--judged-only`` plans for the objects whose grasps all are,
while the rest of the split is still being re-judged (train, where a shard holds whole objects).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from c2g_core.data import store as gs
from c2g_core.objects.catalog import read_catalog


def shortfalls(
    root: Path, split: str, bar: float, target: int, min_current: int, judged_only: bool = False
) -> dict[str, int]:
    """Object id → grasps it lacks, for the objects worth topping up (catalog order).

    With ``judged_only``, only objects whose every stored grasp is re-judged are considered; otherwise an
    unjudged grasp anywhere in the split is an error.
    """
    cols = gs.load_split_grasps(root, split, min_grasps=1, min_hold_rate=None)
    ids = cols["object_id"].astype(str)
    judged = np.isfinite(cols["hold_rate"])
    if not judged_only and not judged.all():
        raise SystemExit(f"{root}/{split}: not every shard is re-judged yet (run `c2g data rejudge --splits {split}`, "
                         "or plan for the judged objects with --judged-only)")  # fmt: skip
    unjudged = set(ids[~judged].tolist())
    kept = gs.robust_mask(cols, bar) & judged
    counts = Counter(ids[kept].tolist())
    out = {}
    for recipe in read_catalog()[split]:
        have = counts.get(recipe.object_id, 0)
        if recipe.object_id not in unjudged and min_current <= have < target:
            out[recipe.object_id] = target - have
    return out


def commands(
    need: dict[str, int], split: str, bar: float, seed: int, iterations: int, max_rounds: int, root: Path
) -> list[list[str]]:
    """One `c2g data synth` command per group of objects that lack about as many grasps."""
    groups: dict[int, list[str]] = {}
    for oid, n in need.items():
        groups.setdefault(5 * -(-n // 5), []).append(oid)  # round the need up to a multiple of 5
    return [[sys.executable, "-m", "c2g_core.scripts.main", "data", "synth", "default", "--split", split,
             "--out", str(root), "--shard", "all/1", "--seed", str(seed + i),
             "--grasps-per-object", str(n), "--max-rounds", str(max_rounds), "--iterations", str(iterations),
             "--filter.robust-runs", "8", "--filter.min-hold-rate", str(bar), "--object-ids", *sorted(ids)]
            for i, (n, ids) in enumerate(sorted(groups.items()))]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="test", help="split to plan for (default: test)")
    ap.add_argument(
        "--root", type=Path, default=Path("assets/data/grasps"), help="C2G-Synth root (default: assets/data/grasps)"
    )
    ap.add_argument(
        "--bar",
        type=float,
        default=gs.DEFAULT_MIN_HOLD_RATE,
        help="hold rate both robust tests need for a grasp to count (default: %(default)s)",
    )
    ap.add_argument(
        "--target",
        type=int,
        default=gs.HELD_OUT_MIN_GRASPS,
        help="grasps per object to top up to (default: %(default)s, the val/test bar; train's is 10)",
    )
    ap.add_argument(
        "--min-current",
        type=int,
        default=3,
        help="leave out objects with fewer grasps than this (hard categories; default: %(default)s)",
    )
    ap.add_argument("--seed", type=int, default=3, help="seed of the first group's pass (the next groups add 1 each)")
    ap.add_argument("--iterations", type=int, default=400, help="synthesis optimiser iterations (default: %(default)s)")
    ap.add_argument("--max-rounds", type=int, default=12, help="synthesis rounds per object (default: %(default)s)")
    ap.add_argument(
        "--judged-only",
        action="store_true",
        help="plan for the objects whose grasps are all re-judged (the rest of the split may not be yet)",
    )
    ap.add_argument("--run", action="store_true", help="run the commands (one after the other)")
    args = ap.parse_args()
    need = shortfalls(args.root, args.split, args.bar, args.target, args.min_current, args.judged_only)
    print(f"{args.split}: {len(need)} objects short of {args.target} grasps holding in ≥ {args.bar:.0%} of both "
          f"robust tests: " + ", ".join(f"{k} −{v}" for k, v in need.items()))  # fmt: skip
    for cmd in commands(need, args.split, args.bar, args.seed, args.iterations, args.max_rounds, args.root):
        print(" ".join(cmd), flush=True)
        if args.run:
            subprocess.run(cmd, check=True)
    sys.exit(0)


if __name__ == "__main__":
    main()
