"""Re-judge stored C2G-Synth grasps with the robust simulation test and record their hold rates in the shards.

C2G-Synth's physics filter kept grasps on single pybullet runs (gravity −z, then gravity pulling the object out of
the palm). Grasps are stored as parameters, so nothing needs regenerating: for every stored grasp this module poses
the hand, runs the robust test (:mod:`c2g_core.metrics.robust`) with each of the two gravity directions (the
palm-out one only where the −z one holds at ``min_hold_rate``) and writes the shard again with the columns of
:data:`~c2g_core.data.store.ROBUST_COLUMNS` added and the settings in ``meta_json["rejudge"]``. Every other
array keeps its bytes, so ``c2g data verify`` remakes a re-judged shard by synthesising it and re-judging the result.

Objects are checkpointed one by one (``<root>/.partial/rejudge/<split>/<shard stem>/<object_id>.npz``), so a killed
run resumes where it stopped; the shard file is replaced atomically once all its objects are done. Results do not
depend on the worker count.
"""

from __future__ import annotations

import dataclasses
import logging
import shutil
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from c2g_core.data import store as gs
from c2g_core.data.export import pose_hands
from c2g_core.hand.mano import default_hand
from c2g_core.metrics.robust import PerturbConfig
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog
from c2g_core.objects.recipes import ObjectRecipe, build_recipe_mesh
from c2g_core.synth.filter import palm_normals, robust_hold_rates
from c2g_core.synth.optimise import hand_context
from c2g_core.workers import process_map

logger = logging.getLogger(__name__)

REJUDGE_VERSION = "c2g-robust-1"
"""Version tag of the re-judging (perturbation set and rule), stored in every re-judged shard."""


@dataclasses.dataclass(frozen=True)
class RejudgeConfig:
    """Settings of a re-judging (the first three decide the content and are recorded in the shard)."""

    runs: int = 8
    """Perturbed simulations per grasp and gravity direction."""
    seed: int = 0
    """Seed of the perturbation set."""
    min_hold_rate: float = 0.5
    """Hold rate (−z) a grasp needs before its palm-out test runs (at most the grasp set's bar, so every grasp that
    may be kept has both rates)."""
    workers: int = 2
    """Worker processes (objects run in parallel); 0 runs in this process."""
    progress: bool = True
    """Show a progress bar."""

    def content(self) -> dict:
        """The recorded part: version, runs, seed and bar."""
        return {"version": REJUDGE_VERSION, "runs": self.runs, "seed": self.seed, "min_hold_rate": self.min_hold_rate}

    def perturb(self) -> PerturbConfig:
        """The perturbation set."""
        return PerturbConfig(runs=self.runs, seed=self.seed, min_hold_rate=self.min_hold_rate)


_WORKER: dict = {}


def _worker_init() -> None:
    torch.set_num_threads(1)
    hand = default_hand()
    _WORKER.update(hand=hand, palmar=hand_context(hand).palmar)


def robust_columns(recipe: ObjectRecipe, cols: dict[str, np.ndarray], cfg: RejudgeConfig) -> dict[str, np.ndarray]:
    """The robust columns of one object's stored grasps (all rows of ``cols`` belong to ``recipe``)."""
    if not _WORKER:
        _worker_init()
    hand, palmar = _WORKER["hand"], _WORKER["palmar"]
    k = len(cols["object_id"])
    out = {name: np.full((k, *shape), np.nan, dtype=dt) for name, (dt, shape) in gs.ROBUST_COLUMNS.items()}
    if not k:
        return out
    mesh = build_recipe_mesh(recipe)
    obj = (np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64))
    verts = pose_hands(hand, cols, np.arange(k)).numpy().astype(np.float64)
    faces = hand.faces.numpy()
    palm = palm_normals(torch.as_tensor(cols["global_orient"]), palmar)
    hold, hold_palm, median = robust_hold_rates(obj, verts, faces, palm, cfg.perturb(), cfg.min_hold_rate)
    out["hold_rate"][:], out["hold_rate_palm"][:], out["sd_median_cm"][:] = hold, hold_palm, median
    return out


def _run_one(args: tuple[ObjectRecipe, dict, RejudgeConfig, str]) -> tuple[str, float]:
    recipe, cols, cfg, path = args
    t0 = time.time()
    gs.write_npz_atomic(Path(path), robust_columns(recipe, cols, cfg))
    return recipe.object_id, time.time() - t0


def _results(jobs: list[tuple], workers: int) -> Iterator[tuple[str, float]]:
    if workers <= 0 or len(jobs) <= 1:
        for job in jobs:
            yield _run_one(job)
        return
    yield from process_map(_run_one, jobs, min(workers, len(jobs)), ordered=False, initializer=_worker_init)


def rejudge_arrays(arrays: dict[str, np.ndarray], recipes: dict[str, ObjectRecipe], cfg: RejudgeConfig,
                   work: Path) -> dict[str, np.ndarray]:  # fmt: skip
    """A shard's arrays with the robust columns added (objects checkpointed under ``work``)."""
    meta = gs.read_meta(arrays)
    ids = arrays["object_id"].astype(str)
    objects = list(dict.fromkeys(ids))
    missing = [o for o in objects if o not in recipes]
    if missing:
        raise ValueError(f"objects {missing[:5]} are not in the catalog")
    work.mkdir(parents=True, exist_ok=True)
    jobs = []
    for oid in objects:
        path = work / f"{oid}.npz"
        if not path.is_file():
            rows = ids == oid
            jobs.append((recipes[oid], {k: arrays[k][rows] for k in ("object_id", "global_orient", "hand_pose",
                                                                        "transl")}, cfg, str(path)))  # fmt: skip
    bar = tqdm(total=len(objects), initial=len(objects) - len(jobs), desc=f"re-judge {meta['split']}",
               disable=not cfg.progress, dynamic_ncols=True)  # fmt: skip
    for oid, seconds in _results(jobs, cfg.workers):
        logger.info("%s re-judged in %.0f s", oid, seconds)
        bar.update(1)
    bar.close()
    out = {k: v for k, v in arrays.items() if k != "meta_json"}
    per_object = {oid: gs.read_npz(work / f"{oid}.npz") for oid in objects}
    for name, (dt, shape) in gs.ROBUST_COLUMNS.items():
        col = np.full((len(ids), *shape), np.nan, dtype=dt)
        for oid in objects:
            col[ids == oid] = per_object[oid][name]
        out[name] = col
    meta["rejudge"] = cfg.content()
    return {**out, "meta_json": gs.meta_array(meta)}


def rejudge_shard(path: Path, cfg: RejudgeConfig = RejudgeConfig(), catalog: Path = DEFAULT_CATALOG_PATH,
                  work_dir: Path | None = None) -> bool:  # fmt: skip
    """Re-judge one final shard in place; returns False when it was already re-judged with these settings or made
    with the robust filter.

    Raises:
        ValueError: When the shard was re-judged with other settings (re-judge a fresh copy instead).
    """
    path = Path(path)
    arrays = gs.read_npz(path)
    meta = gs.read_meta(arrays)
    if "rejudge" in meta:
        if meta["rejudge"] != cfg.content():
            raise ValueError(f"{path} was re-judged with {meta['rejudge']}, not {cfg.content()}")
        return False
    if meta.get("config", {}).get("filter", {}).get("robust_runs", 0) > 0:
        return False  # made with the robust filter: its hold rates are already recorded
    recipes = {r.object_id: r for r in read_catalog(catalog)[meta["split"]]}
    root = path.parent.parent
    work = (Path(work_dir) if work_dir is not None else root / ".partial") / "rejudge" / meta["split"] / path.stem
    fresh = rejudge_arrays(arrays, recipes, cfg, work)
    gs.write_npz_atomic(path, fresh)
    shutil.rmtree(work)
    return True


def rejudge_split(root: Path, split: str, cfg: RejudgeConfig = RejudgeConfig(),
                  catalog: Path = DEFAULT_CATALOG_PATH) -> list[Path]:  # fmt: skip
    """Re-judge every final shard of a split (skipping those already done); returns the shards re-judged now."""
    done = []
    for path in gs.list_shards(root, split):
        if rejudge_shard(path, cfg, catalog):
            logger.info("re-judged %s", path)
            done.append(path)
    return done
