"""Plot one loss column of several `c2g train` runs against the step (a running mean), into one PNG.

    .venv/bin/python tools/plot_train_logs.py --column vertex --scale 100 --ylabel "training vertex error (cm)" \
        --title "GraspNet, cpu preset: object frame (paper) vs contact frame" \
        --run docs/results/training/graspnet_object_frame.csv "object frame" \
        --run docs/results/training/graspnet_contact_frame.csv.gz "contact frame" \
        --out docs/images/graspnet_frame_curves.png

A log may be gzipped (``.csv.gz``, as the large committed ones are). ``A.csv+B.csv`` draws a run resumed or
fine-tuned from another as one curve: B's steps continue from A's last step.
"""

from __future__ import annotations

import argparse
import csv
import gzip
from pathlib import Path

import matplotlib
import numpy as np

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def _read_chain(paths: list[str], column: str) -> tuple[np.ndarray, np.ndarray]:
    """Steps and values of one or more logs, each continuing from the previous one's last step."""
    steps, values, offset = [], [], 0
    for path in paths:
        with (gzip.open(path, "rt") if path.endswith(".gz") else open(path)) as f:
            rows = list(csv.DictReader(f))
        if not rows:
            raise SystemExit(f"{path}: no rows")
        if column not in rows[0]:
            raise SystemExit(f"{path}: no column {column!r}; it has {', '.join(rows[0])}")
        steps.append(np.array([int(r["step"]) for r in rows]) + offset)
        values.append(np.array([float(r[column]) for r in rows]))
        offset = int(steps[-1][-1])
    return np.concatenate(steps), np.concatenate(values)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--run", nargs=2, action="append", metavar=("CSV", "LABEL"), required=True)
    ap.add_argument("--column", default="total")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply the column by this (e.g. 100 for m → cm)")
    ap.add_argument("--window", type=int, default=50, help="running-mean window, steps")
    ap.add_argument("--ylabel", default=None)
    ap.add_argument("--title", default=None)
    ap.add_argument("--out", type=Path, required=True)
    args = ap.parse_args()
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for paths, label in args.run:
        step, y = _read_chain(paths.split("+"), args.column)
        y = y * args.scale
        k = min(args.window, len(y))
        smooth = np.convolve(y, np.ones(k) / k, mode="valid")
        ax.plot(step[k - 1 :], smooth, label=f"{label} (last {smooth[-1]:.3g})")
    ax.set_xlabel("step (batch 32)")
    ax.set_ylabel(args.ylabel or args.column)
    ax.set_title(args.title or f"{args.column}, running mean over {args.window} steps")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=110)


if __name__ == "__main__":
    main()
