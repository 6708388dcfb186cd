"""Time the ranking's simulations of 64 PAP hands of the mug in this process and in a worker pool.

    .venv/bin/python benchmarks/rank_workers.py [--workers 2] [--repeats 2]

Prints the seconds of each ``score_grasps`` call (``RankConfig(by="simulation")``, the default 4 runs per hand) and
whether the pool's hold rates equal the in-process ones.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_core.refine.ranking import RankConfig, score_grasps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2, help="pool size to compare with in-process ranking")
    ap.add_argument("--repeats", type=int, default=2, help="timed calls of each way")
    args = ap.parse_args()
    engine, mug = GraspEngine.from_pretrained(), load_object("mug")
    hands = engine.synthesize(mug, k=64, seed=1, mode="pap", steps=200, candidates=1).hand_verts
    times: dict[int, list[float]] = {0: [], args.workers: []}
    rates: dict[int, np.ndarray] = {}
    for _ in range(args.repeats):
        for w, ts in times.items():
            t = time.perf_counter()
            rates[w] = score_grasps(engine.hand, mug, hands, RankConfig(by="simulation", workers=w)).hold_rate
            ts.append(time.perf_counter() - t)
    for w, ts in times.items():
        print(f"workers {w}: " + ", ".join(f"{t:.1f} s" for t in ts))
    print("same hold rates:", bool(np.array_equal(rates[0], rates[args.workers])))


if __name__ == "__main__":
    main()
