"""Summary statistics of C2G-Synth grasp shards (what the dataset card reports), as pure functions."""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from c2g_core.data.store import (
    ALL_COLUMNS,
    DEFAULT_MIN_HOLD_RATE,
    concat_columns,
    grasp_set_min_hold_rate,
    list_shards,
    min_grasps_per_object,
    parse_shard_name,
    read_npz,
    robust_mask,
    select_rows,
)
from c2g_core.objects.catalog import read_catalog


def summarize_columns(cols: Mapping[str, np.ndarray]) -> dict:
    """Counts and metric summaries of one set of grasp columns (one shard, a split, …)."""
    n = int(len(cols["object_id"]))
    if n == 0:
        return {"grasps": 0, "objects": 0}
    per_object = np.array(sorted(Counter(cols["object_id"].tolist()).values()))
    out: dict = {
        "grasps": n,
        "objects": int(len(per_object)),
        "grasps_per_object": {"min": int(per_object.min()), "median": float(np.median(per_object)),
                              "max": int(per_object.max())},
        "grasp_types": dict(sorted(Counter(cols["grasp_type"].tolist()).items())),
    }  # fmt: skip
    for key in ("vol_cm3", "depth_cm", "sd_cm", "sd_palm_cm", "eps", "dirs_held"):
        if key in cols:
            v = np.asarray(cols[key], dtype=np.float64)
            out[key] = {"mean": float(v.mean()), "median": float(np.median(v)), "p95": float(np.quantile(v, 0.95))}
    if "eps" in cols:
        out["eps_positive_pct"] = float(100.0 * (np.asarray(cols["eps"]) > 0).mean())
    return out


APPROACH_SIDES: tuple[str, ...] = ("+x", "-x", "+y", "-y", "+z", "-z")
"""Sides of the object (its centred frame; +z is up for the procedural objects) a hand can come from."""


def approach_sides(global_orient: np.ndarray, palmar_rest: np.ndarray) -> np.ndarray:
    """(K, 3) unit vectors from the object towards the hand: minus the posed palm normal (the palm faces the object).

    Args:
        global_orient: (K, 3) axis-angle global rotations of the grasps.
        palmar_rest: (3,) palm normal of the hand at rest (out of the palm), e.g. from
            :func:`c2g_core.hand.anatomy.palm_axes`.
    """
    rot = Rotation.from_rotvec(np.asarray(global_orient, dtype=np.float64).reshape(-1, 3))
    return -rot.apply(np.asarray(palmar_rest, dtype=np.float64))


def approach_summary(object_ids: np.ndarray, sides: np.ndarray, min_grasps: int = 5) -> dict:
    """How the approach directions spread: the share of grasps per side, and per object the mean resultant length.

    The mean resultant length of an object's unit approach vectors is 1 when every hand comes from the same
    direction and near 0 when they come from all round; the median is over objects with ``min_grasps`` or more.
    """
    if len(sides) == 0:
        return {}
    axis = np.abs(sides).argmax(axis=1)
    sign = np.take_along_axis(sides, axis[:, None], axis=1)[:, 0] < 0
    label = 2 * axis + sign  # index into APPROACH_SIDES
    shares = {name: float(100.0 * np.mean(label == i)) for i, name in enumerate(APPROACH_SIDES)}
    ids = np.asarray(object_ids).astype(str)
    lengths = [float(np.linalg.norm(sides[ids == o].mean(axis=0))) for o in sorted(set(ids))
               if int((ids == o).sum()) >= min_grasps]  # fmt: skip
    return {
        "approach_side_pct": shares,
        "approach_resultant_median": float(np.median(lengths)) if lengths else None,
        "approach_objects_measured": len(lengths),
    }


def coverage(
    cols: Mapping[str, np.ndarray] | None, object_ids: Sequence[str], bars: Sequence[int] = (10, 20),
    min_grasps: int = 1,
) -> dict:
    """How many of a split's catalog objects have at least ``bar`` grasps, for each bar (the dataset's size bars),
    and the split's grasp set: the objects with at least ``min_grasps`` grasps, and those left out with their counts.
    """
    counts = Counter(cols["object_id"].tolist()) if cols is not None else Counter()
    kept = [o for o in object_ids if counts.get(o, 0) >= min_grasps]
    return {
        "catalog_objects": len(object_ids),
        "objects_with_at_least": {str(b): sum(counts.get(o, 0) >= b for o in object_ids) for b in bars},
        "grasp_set": {
            "min_grasps": int(min_grasps),
            "objects": len(kept),
            "grasps": int(sum(counts[o] for o in kept)),
            "left_out": {o: int(counts.get(o, 0)) for o in object_ids if counts.get(o, 0) < min_grasps},
        },
    }


def robust_summary(cols: Mapping[str, np.ndarray], min_hold_rate: float = DEFAULT_MIN_HOLD_RATE) -> dict:
    """How many stored grasps the robust test judged, their hold rates, and how many pass the grasp set's bar."""
    rate = np.asarray(cols["hold_rate"], dtype=np.float64)
    palm = np.asarray(cols["hold_rate_palm"], dtype=np.float64)
    judged = np.isfinite(rate)
    if not judged.any():
        return {"judged": 0, "min_hold_rate": min_hold_rate}
    passed = robust_mask(cols, min_hold_rate) & judged
    both = np.where(np.isfinite(palm), np.minimum(rate, palm), 0.0)[judged]
    return {
        "judged": int(judged.sum()), "min_hold_rate": min_hold_rate,
        "hold_rate_mean": float(rate[judged].mean()), "hold_rate_median": float(np.median(rate[judged])),
        "hold_rate_palm_mean": float(np.nanmean(palm[judged])) if np.isfinite(palm[judged]).any() else None,
        "both_hold_rates_mean": float(both.mean()),
        "passed": int(passed.sum()), "passed_pct": float(100.0 * passed.sum() / judged.sum()),
        "sd_median_cm_mean": float(np.nanmean(np.asarray(cols["sd_median_cm"], dtype=np.float64)[judged])),
    }  # fmt: skip


def summarize_split(
    root: Path, split: str, catalog: Path | None = None, palmar_rest: np.ndarray | None = None
) -> dict:
    """Finished shards of a split (all seed passes) plus the objects already checkpointed in shards being made.

    ``passes`` maps each seed to ``{"done": finished shards, "total": shards of that pass}``. With a ``catalog``
    the summary also counts the split's objects that reach the size bars and its grasp set (:func:`coverage`, over
    the grasps the readers keep by default, i.e. with the split's ``grasp_set_min_hold_rate``; ``robust_coverage``
    the same with the robust filter applied); every other figure covers all stored grasps, and ``robust`` says how
    many were re-judged and passed (:func:`robust_summary`); with the hand's rest palm normal ``palmar_rest`` it
    summarises the approach directions (:func:`approach_summary`).
    """
    shards = list_shards(root, split)
    parts = [read_npz(p) for p in shards]
    cols = concat_columns(parts, ALL_COLUMNS) if parts else None
    bar = grasp_set_min_hold_rate(split)
    kept = select_rows(cols, robust_mask(cols, bar)) if cols is not None else None
    robust_kept = select_rows(cols, robust_mask(cols, DEFAULT_MIN_HOLD_RATE)) if cols is not None else None
    ids = [r.object_id for r in read_catalog(catalog).get(split, [])] if catalog is not None else []
    passes: dict[str, dict[str, int]] = {}
    for p in shards:
        _, count, seed = parse_shard_name(p.name)  # type: ignore[misc]
        entry = passes.setdefault(str(seed), {"done": 0, "total": count})
        entry["done"] += 1
    partial_objects = sorted(p.stem for p in (Path(root) / ".partial" / split).glob("shard_*/*.npz"))
    return {
        "split": split,
        "grasp_set_min_hold_rate": bar,
        "shards_done": len(shards),
        "passes": dict(sorted(passes.items(), key=lambda kv: int(kv[0]))),
        "per_shard": {p.name: int(len(c["object_id"])) for p, c in zip(shards, parts)},
        **(summarize_columns(cols) if cols is not None else {"grasps": 0, "objects": 0}),
        **({"robust": robust_summary(cols)} if cols is not None else {}),
        "in_progress_objects": partial_objects,
        **(coverage(kept, ids, min_grasps=min_grasps_per_object(split)) if catalog is not None else {}),
        **({"robust_coverage": coverage(robust_kept, ids, min_grasps=min_grasps_per_object(split))}
           if catalog is not None else {}),
        **(approach_summary(cols["object_id"], approach_sides(cols["global_orient"], palmar_rest))
           if palmar_rest is not None and cols is not None else {}),
    }  # fmt: skip
