"""Pickle-free, byte-deterministic storage of C2G-Synth grasps: shards, per-object partial files, loading.

Layout under a root (``assets/data/grasps``)::

    <root>/<split>/shard_<i:03d>_of_<n:03d>[_seed<s>].npz          final shard (written once, when every object is done)
    <root>/.partial/<split>/shard_<i>_of_<n>[_seed<s>]/<object_id>.npz   per-object checkpoints, removed after

A split may hold several passes over its objects, one per synthesis seed: seed 0 names its shards without a
suffix, seed ``s > 0`` appends ``_seed<s>``. Every pass is a complete, independently reproducible set of shards.

Every file is an ``.npz`` (a zip of ``.npy`` arrays) written with fixed zip timestamps and no compression, to a
temporary name and then ``os.replace``-d, so a killed run never leaves a half-written file and regenerating a
shard gives the same bytes. Strings are numpy unicode arrays; ``meta_json`` is a 0-d unicode array holding JSON.
"""

from __future__ import annotations

import io
import json
import logging
import re
import zipfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Literal

import numpy as np

from c2g_core.atomic import atomic_path

SHARD_RE = re.compile(r"^shard_(\d{3})_of_(\d{3})(?:_seed([1-9]\d*))?\.npz$")
"""Final shard file names; groups: index, count, seed (None for seed 0)."""
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)

GRASP_COLUMNS: dict[str, tuple[str, tuple[int, ...]]] = {
    "object_id": ("<U64", ()),
    "hand_model": ("<U32", ()),
    "object_scale": ("float32", ()),
    "global_orient": ("float32", (3,)),
    "hand_pose": ("float32", (45,)),
    "transl": ("float32", (3,)),
    "grasp_type": ("<U16", ()),
    "template": ("<U16", ()),
    "vol_cm3": ("float32", ()),
    "vol_filled_cm3": ("float32", ()),
    "depth_cm": ("float32", ()),
    "sd_cm": ("float32", ()),
    "sd_palm_cm": ("float32", ()),
    "eps": ("float32", ()),
    "dirs_held": ("int8", ()),
    "palm_up": ("float32", ()),
    "energy": ("float32", ()),
    "e_fc": ("float32", ()),
    "e_dis": ("float32", ()),
    "e_pen": ("float32", ()),
    "e_inside": ("float32", ()),
    "e_spen": ("float32", ()),
    "e_joints": ("float32", ()),
    "e_prior": ("float32", ()),
}
"""Per-grasp columns of a shard: dtype and trailing shape (leading axis K = number of grasps)."""

ROBUST_COLUMNS: dict[str, tuple[str, tuple[int, ...]]] = {
    "hold_rate": ("float32", ()),
    "hold_rate_palm": ("float32", ()),
    "sd_median_cm": ("float32", ()),
}
"""Columns of the robust simulation test (:mod:`c2g_core.synth.rejudge`): the hold rate with gravity along −z and
with gravity pulling the object out of the palm (NaN where not run), and the median −z displacement, cm. A shard
made before the robust test has none of them until it is re-judged; readers then see NaN ("not judged")."""
ALL_COLUMNS = {**GRASP_COLUMNS, **ROBUST_COLUMNS}
"""Every per-grasp column a shard may hold."""


def _stem(index: int, count: int, seed: int) -> str:
    if seed < 0:
        raise ValueError(f"synthesis seeds are ≥ 0, got {seed}")
    return f"shard_{index:03d}_of_{count:03d}" + (f"_seed{seed}" if seed else "")


def shard_name(index: int, count: int, seed: int = 0) -> str:
    """File name of shard ``index`` of ``count`` of the pass made with ``seed``."""
    return _stem(index, count, seed) + ".npz"


def parse_shard_name(name: str) -> tuple[int, int, int] | None:
    """(index, count, seed) of a final shard file name, or None when ``name`` is not one."""
    m = SHARD_RE.search(name)
    return (int(m.group(1)), int(m.group(2)), int(m.group(3) or 0)) if m else None


def is_top_up_shard(path: str | Path) -> bool:
    """Whether a shard file is a top-up: a one-shard pass (``--shard all/1``, ``shard_000_of_001_seed<s>.npz``)."""
    key = parse_shard_name(Path(path).name)
    return key is not None and key[1] == 1


def shard_path(root: Path, split: str, index: int, count: int, seed: int = 0) -> Path:
    """Path of a final shard."""
    return Path(root) / split / shard_name(index, count, seed)


def partial_dir(
    root: Path, split: str, index: int, count: int, work_dir: Path | None = None, seed: int = 0
) -> Path:
    """Folder of the per-object checkpoints of one shard."""
    base = Path(work_dir) if work_dir is not None else Path(root) / ".partial"
    return base / split / _stem(index, count, seed)


def write_npz_atomic(path: Path, arrays: Mapping[str, np.ndarray]) -> None:
    """Write arrays as an uncompressed ``.npz`` with fixed timestamps (same arrays → same bytes), atomically."""
    path = Path(path)
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED) as zf:
        for name in sorted(arrays):
            arr = np.asarray(arrays[name])
            if arr.dtype == object:
                raise ValueError(f"column '{name}' is an object array; only plain dtypes are stored")
            buf = io.BytesIO()
            np.lib.format.write_array(buf, arr if arr.flags.c_contiguous else arr.copy(), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue())


def read_npz(path: Path) -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` (no pickle allowed)."""
    with np.load(path, allow_pickle=False) as z:
        return {k: z[k] for k in z.files}


def empty_columns(columns: Mapping[str, tuple[str, tuple[int, ...]]] = GRASP_COLUMNS) -> dict[str, np.ndarray]:
    """Zero-length arrays of every column of ``columns`` (default: the synthesis columns)."""
    return {k: np.zeros((0, *shape), dtype=dt) for k, (dt, shape) in columns.items()}


def concat_columns(
    parts: Sequence[Mapping[str, np.ndarray]], columns: Mapping[str, tuple[str, tuple[int, ...]]] = GRASP_COLUMNS
) -> dict[str, np.ndarray]:
    """Concatenate per-object column dicts in order (dtype-normalised).

    A float column of ``columns`` that a part lacks is NaN for that part's rows (a shard that was not re-judged).
    """
    out = empty_columns(columns)
    for k, (dt, shape) in columns.items():
        arrs = []
        for p in parts:
            n = len(p["object_id"]) if "object_id" in p else len(p[k])
            if not n:
                continue
            if k in p:
                arrs.append(np.asarray(p[k]).astype(dt))
            elif np.dtype(dt).kind == "f":
                arrs.append(np.full((n, *shape), np.nan, dtype=dt))
            else:
                raise KeyError(f"column '{k}' is missing")
        if arrs:
            out[k] = np.concatenate(arrs, axis=0)
    return out


def meta_array(meta: Mapping) -> np.ndarray:
    """0-d unicode array holding ``meta`` as sorted-key JSON."""
    return np.array(json.dumps(meta, sort_keys=True, separators=(",", ":")))


def read_meta(arrays: Mapping[str, np.ndarray]) -> dict:
    """Parse ``meta_json`` of a shard or partial file."""
    return json.loads(str(arrays["meta_json"]))


def list_shards(root: Path, split: str) -> list[Path]:
    """Final shard files of a split, pass by pass (seed 0 first), then by shard count and index.

    Adding a pass appends its grasps after the earlier ones, so whatever reads "the first K grasps" of an object
    keeps reading the same ones.
    """
    folder = Path(root) / split
    if not folder.is_dir():
        return []
    keyed = [(key, p) for p in folder.iterdir() if (key := parse_shard_name(p.name)) is not None]
    return [p for _, p in sorted(keyed, key=lambda kp: (kp[0][2], kp[0][1], kp[0][0]))]


HELD_OUT_MIN_GRASPS = 20
"""Grasps a val or test object needs to be in its split's grasp set.

This is ObMan's rule made explicit: ObMan holds only the objects GraspIt found grasps for. The objects of the
catalog's val and test lists that the planner cannot grasp often enough stay in the catalog (``c2g eval`` still
scores generated grasps on every one of them) but give no GT grasps (dataset card, "Counts")."""


def min_grasps_per_object(split: str) -> int:
    """Grasps an object of ``split`` needs to be in the split's grasp set: 20 for val and test, 1 otherwise."""
    return HELD_OUT_MIN_GRASPS if split in ("val", "test") else 1


def grasp_set_mask(object_ids: np.ndarray, min_grasps: int) -> tuple[np.ndarray, dict[str, int]]:
    """Rows whose object has at least ``min_grasps`` rows, and the left-out objects with their grasp counts."""
    ids = np.asarray(object_ids).astype(str)
    names, inverse, counts = np.unique(ids, return_inverse=True, return_counts=True)
    keep = counts[inverse] >= int(min_grasps)
    return keep, {str(n): int(c) for n, c in zip(names, counts) if c < min_grasps}


def select_rows(cols: Mapping[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    """The rows ``mask`` of every per-grasp column (0-d entries such as ``meta_json`` are dropped)."""
    return {k: np.asarray(v)[mask] for k, v in cols.items() if np.ndim(v) > 0}


DEFAULT_MIN_HOLD_RATE = 0.75
"""Hold rate (both robust tests: gravity −z and palm-out) of the robust filter: the bar ``c2g data stats`` reports,
the synthesis top-up filters with, and ``--min-hold-rate`` of the readers applies.

The dataset asks more than the metric's robust success (0.5, :data:`c2g_core.metrics.robust.DEFAULT_MIN_HOLD_RATE`):
GT grasps are the networks' targets and the evaluation's reference, so they should hold whatever simulation judges
them (docs/robust_test.md). Grasps of shards that were not re-judged (NaN) always pass."""

GRASP_SET_MIN_HOLD_RATE: Mapping[str, float | None] = MappingProxyType(
    {"train": DEFAULT_MIN_HOLD_RATE, "val": DEFAULT_MIN_HOLD_RATE, "test": DEFAULT_MIN_HOLD_RATE}
)
"""The robust bar each split's grasp set applies by default (None: every stored grasp; a split not named here: None).

val and test switched to :data:`DEFAULT_MIN_HOLD_RATE` once the robust top-up brought 80 % of their objects back to
20 grasps at the bar (2026-12-22), train once its re-judging and top-up brought it back to its size bars, 10,000
grasps with 500 objects at 10 (2026-12-24; docs/robust_test.md, "Switching the grasp sets"). Reverting a split is one
entry here (None); the readers take ``min_hold_rate=None`` (every grasp) or a number to override it for one call."""

SplitBar = float | None | Literal["split"]
"""A reader's ``min_hold_rate``: a bar in [0, 1], None for every grasp, or ``"split"`` for
:func:`grasp_set_min_hold_rate` of the split being read (the default)."""


def grasp_set_min_hold_rate(split: str) -> float | None:
    """The robust bar of ``split``'s grasp set (:data:`GRASP_SET_MIN_HOLD_RATE`)."""
    return GRASP_SET_MIN_HOLD_RATE.get(split)


def resolve_min_hold_rate(min_hold_rate: SplitBar, split: str) -> float | None:
    """A reader's ``min_hold_rate`` as a number or None: ``"split"`` becomes the split's grasp-set bar.

    Raises:
        ValueError: A number outside [0, 1], or a string other than ``"split"``.
    """
    if min_hold_rate == "split":
        return grasp_set_min_hold_rate(split)
    if min_hold_rate is None:
        return None
    if isinstance(min_hold_rate, str) or not 0.0 <= float(min_hold_rate) <= 1.0:
        raise ValueError(f"min_hold_rate must be in [0, 1], None or 'split', got {min_hold_rate!r}")
    return float(min_hold_rate)


def robust_mask(cols: Mapping[str, np.ndarray], min_hold_rate: float | None) -> np.ndarray:
    """Rows that pass the robust filter: both hold rates at least ``min_hold_rate``, or not judged (NaN).

    ``None`` keeps every row.
    """
    n = len(cols["object_id"])
    if min_hold_rate is None or "hold_rate" not in cols:
        return np.ones(n, dtype=bool)
    judged = np.isfinite(cols["hold_rate"])
    ok = (cols["hold_rate"] >= min_hold_rate) & (np.nan_to_num(cols["hold_rate_palm"], nan=-1.0) >= min_hold_rate)
    return ~judged | ok


def load_split_grasps(
    root: Path, split: str, min_grasps: int | None = None, min_hold_rate: SplitBar = "split"
) -> dict[str, np.ndarray]:
    """The grasp set of a split (every final shard, in :func:`list_shards` order) as one column dict.

    Args:
        root: Folder that holds ``<split>/shard_*.npz``.
        split: Split name.
        min_grasps: Leave out objects with fewer grasps (default :func:`min_grasps_per_object`; 1 keeps all).
        min_hold_rate: Leave out re-judged grasps whose robust hold rates are below this (None keeps them; default
            ``"split"``: the split's grasp-set bar, :func:`grasp_set_min_hold_rate`); the object minimum counts the
            grasps that remain.
    """
    cols = concat_columns([read_npz(p) for p in list_shards(root, split)], ALL_COLUMNS)
    cols = select_rows(cols, robust_mask(cols, resolve_min_hold_rate(min_hold_rate, split)))
    need = min_grasps_per_object(split) if min_grasps is None else int(min_grasps)
    keep, left_out = grasp_set_mask(cols["object_id"], need)
    if left_out:
        logging.getLogger(__name__).info(
            "%s/%s: %d objects with fewer than %d grasps are not in the grasp set (%s); a minimum of 1 keeps them",
            root, split, len(left_out), need, ", ".join(f"{k} {v}" for k, v in left_out.items()),
        )
    return select_rows(cols, keep)
