"""What fetching one training batch from C2G-Synth costs: the batch at once, and the same items one at a time.

    python benchmarks/profile_data.py --split val --batches 20

``C2GSynthDataset.__getitems__`` (what ``torch.utils.data.DataLoader`` calls for a batch) poses the hands of each
shard's rows in one hand-layer call; ``dataset[i]`` poses one. Both are timed on the same random batches, after a
warm-up pass that fills the object-point and contact caches, and the items are checked to agree. Not part of
``c2g bench``: it needs the committed dataset and its contact cache (computed on first use).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from c2g_core.allocator import keep_freed_memory
from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.hand import default_hand


def main() -> None:
    keep_freed_memory()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--split", default="val", help="split to read (default: val)")
    ap.add_argument("--root", default="assets/data/grasps", help="C2G-Synth folder (default: assets/data/grasps)")
    ap.add_argument("--batch", type=int, default=32, help="batch size (default: 32)")
    ap.add_argument("--batches", type=int, default=20, help="timed batches (default: 20)")
    ap.add_argument("--num-points", type=int, default=2048, help="object points per sample (default: 2048)")
    args = ap.parse_args()
    ds = C2GSynthDataset(args.split, root=args.root, hand=default_hand(), num_points=args.num_points)
    rng = np.random.default_rng(0)
    batches = [rng.choice(len(ds), size=min(args.batch, len(ds)), replace=False).tolist() for _ in range(args.batches)]
    ds.__getitems__(list(range(len(ds))))  # warm: every object's points and every shard's contact maps cached
    together, alone = [], []
    for batch in batches:
        t = time.perf_counter()
        got = ds.__getitems__(batch)
        together.append(time.perf_counter() - t)
        t = time.perf_counter()
        want = [ds[i] for i in batch]
        alone.append(time.perf_counter() - t)
        for a, b in zip(got, want):
            np.testing.assert_allclose(a.hand_verts, b.hand_verts, atol=1e-6)
            np.testing.assert_array_equal(a.contact, b.contact)
    t_b, t_1 = statistics.median(together), statistics.median(alone)
    print(
        f"{args.split}, {len(ds)} grasps, batch {args.batch}, {args.num_points} points: batch at once "
        f"{1e3 * t_b:.1f} ms, one at a time {1e3 * t_1:.1f} ms ({t_1 / t_b:.1f}x); items agree"
    )


if __name__ == "__main__":
    main()
