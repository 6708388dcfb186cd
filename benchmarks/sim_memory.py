"""Memory of a process over many pybullet simulations: resident size every 100 runs of one hand on the mug.

    python benchmarks/sim_memory.py --runs 400
    python benchmarks/sim_memory.py --runs 400 --fresh-lists   # hand pybullet new lists each run (the old way)

pybullet 3.2.7 keeps a reference to every list given to ``createCollisionShape``; ``c2g_core.metrics.simulation``
hands it the same list objects every run, so the size stays flat. ``--fresh-lists`` shows what fresh lists cost.
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

import c2g_core.metrics.simulation as sim
from c2g_core.geometry import load_object
from c2g_core.hand import default_hand


class _FreshLists:
    """New lists per run, as before the fix."""

    def fill(self, vertices: np.ndarray, faces: np.ndarray) -> tuple[list, list]:
        return vertices.tolist(), faces.reshape(-1).tolist()


def _rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096 / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=400, help="simulations to run (default: 400)")
    ap.add_argument("--fresh-lists", action="store_true", help="give pybullet new lists every run")
    args = ap.parse_args()
    if args.fresh_lists:
        sim._mesh_lists = _FreshLists()  # type: ignore[assignment]
    hand, mug = default_hand(), load_object("mug")
    prepared = sim.prepare_object((mug.vertices, mug.faces), sim.SimConfig())
    with torch.no_grad():  # a flat hand 12 cm above the mug's centre
        verts = hand(torch.zeros(1, 3), torch.zeros(1, 45), transl=torch.tensor([[0.0, 0.0, 0.12]])).vertices[0]
    verts, faces = verts.numpy().astype(np.float64), hand.faces.numpy()
    for i in range(args.runs + 1):
        sim.simulate_prepared(prepared, verts, faces, sim.SimConfig())
        if i % 100 == 0:
            print(f"{i} runs: {_rss_mb():.0f} MB", flush=True)


if __name__ == "__main__":
    main()
