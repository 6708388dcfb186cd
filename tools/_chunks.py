"""Resumable labelling in chunks, shared by the tools that label hands object by object
(``realizable_maps.py``, ``self_training.py``; imported as a sibling module when they run as ``python tools/X.py``).

:func:`label_in_chunks` writes ``OUT/chunks/chunk_NNNN.npz``, one per ``chunk`` items, each with the seconds it
took, and skips the chunks already written, so a killed run resumes; :func:`read_chunks` joins them.
"""

from __future__ import annotations

import argparse
import json
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

import numpy as np
from tqdm import tqdm

from c2g_core.data import store as gs

T = TypeVar("T")


def label_in_chunks(
    out: Path, items: Sequence[T], chunk: int, label: Callable[[Sequence[T]], dict[str, np.ndarray]],
    args: argparse.Namespace,
) -> None:  # fmt: skip
    """``label`` each run of ``chunk`` items into ``out/chunks/`` (chunks already there are skipped); the
    command's ``args`` go to ``out/label_args.json``."""
    chunks = out / "chunks"
    chunks.mkdir(parents=True, exist_ok=True)
    (out / "label_args.json").write_text(json.dumps({k: str(v) for k, v in vars(args).items()}, indent=1))
    for c, lo in enumerate(tqdm(range(0, len(items), chunk), desc=f"chunks of {chunk} objects")):
        path = chunks / f"chunk_{c:04d}.npz"
        if path.is_file():
            continue
        t = time.perf_counter()
        arrays = label(items[lo : lo + chunk])
        gs.write_npz_atomic(path, {**arrays, "seconds": np.array(time.perf_counter() - t)})


def read_chunks(out: Path, command: str) -> dict[str, np.ndarray]:
    """Every chunk under ``out/chunks/`` joined, with each chunk's seconds as ``chunk_seconds``; ``command`` (the
    label command) is named when there are none."""
    files = sorted((out / "chunks").glob("chunk_*.npz"))
    if not files:
        raise SystemExit(f"no labels under {out}/chunks: run `{command} --out {out}` first")
    parts = [dict(np.load(f, allow_pickle=False)) for f in files]
    labels = {k: np.concatenate([p[k] for p in parts]) for k in parts[0] if k != "seconds"}
    labels["chunk_seconds"] = np.array([float(p["seconds"]) for p in parts])
    return labels
