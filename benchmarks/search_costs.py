"""What the refinement's nearest-vertex search costs, and why rigid per-bone distance fields would not be exact.

    python benchmarks/search_costs.py --grasps 16

Prints, for GraspNet's hands of the mug (shipped weights): the time to build one KD-tree over a hand's vertices and
to answer the 2048 object points with the interior test's 3 cm bound, per grasp, for pykdtree (what c2g uses) and
scipy's cKDTree (what it used until 2026-12-25); the share of object points within
that bound; and how much of the default hand is blended by skinning (vertices whose largest skinning weight is
below 0.9 or 0.7), which a distance field per rigid bone gets wrong in proportion to the joint's bend.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from scipy.spatial import cKDTree

from c2g_core.geometry import load_object
from c2g_core.geometry._pykdtree import KDTree
from c2g_core.pipeline import GraspEngine

CUTOFF_M = 0.03


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--grasps", type=int, default=16, help="hands to time (default: 16)")
    ap.add_argument("--repeats", type=int, default=5, help="timing repeats (default: 5)")
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained()
    obj = load_object("mug")
    contact = engine.decode_contact(obj, engine.sample_latents(args.grasps, seed=2))
    verts = engine.predict_grasp(obj, contact).vertices.astype(np.float64)
    points = np.asarray(obj.points, np.float64)
    makers = {"pykdtree": KDTree, "scipy cKDTree": lambda v: cKDTree(v, balanced_tree=False, compact_nodes=False)}
    times: dict[str, tuple[float, float]] = {}
    for _ in range(args.repeats):  # the two trees alternate, so that the machine's drift hits both
        for name, make in makers.items():
            t = time.perf_counter()
            trees = [make(v) for v in verts]
            build = time.perf_counter() - t
            t = time.perf_counter()
            dists = [tree.query(points, k=1, distance_upper_bound=CUTOFF_M)[0] for tree in trees]
            query = time.perf_counter() - t
            best = times.get(name, (np.inf, np.inf))
            times[name] = (min(best[0], build / len(verts)), min(best[1], query / len(verts)))
    near = np.mean([np.isfinite(d).mean() for d in dists])
    w = engine.hand.weights.max(dim=1).values.numpy()
    print(f"{len(verts)} hands of {engine.hand.num_verts} vertices, {len(points)} object points")
    bound = f"{CUTOFF_M * 100:.0f} cm"
    for name, (build, query) in times.items():
        print(f"{name}: build {build * 1e3:.2f} ms, query with a {bound} bound {query * 1e3:.2f} ms per hand "
              f"(fastest of {args.repeats}, one thread)")
    print(f"object points within {CUTOFF_M * 100:.0f} cm of the hand: {near:.0%}")
    print(f"vertices blended by skinning: largest weight < 0.9: {(w < 0.9).mean():.0%}, < 0.7: {(w < 0.7).mean():.0%}")


if __name__ == "__main__":
    main()
