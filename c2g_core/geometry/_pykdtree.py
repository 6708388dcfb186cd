"""pykdtree's KD-tree, single-threaded: c2g runs one tree per grasp on each torch thread.

pykdtree parallelises a query over its points with its own OpenMP runtime, separate from torch's. Two runtimes
whose idle threads spin on the same two cores slow both, so its runtime is loaded with one thread
(``OMP_NUM_THREADS`` is read once, when that runtime loads; the variable is restored straight after).
"""

from __future__ import annotations

import os

_saved = os.environ.get("OMP_NUM_THREADS")
os.environ["OMP_NUM_THREADS"] = "1"
try:
    from pykdtree.kdtree import KDTree
finally:
    if _saved is None:
        del os.environ["OMP_NUM_THREADS"]
    else:
        os.environ["OMP_NUM_THREADS"] = _saved

__all__ = ["KDTree"]
