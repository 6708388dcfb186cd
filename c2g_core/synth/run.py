"""The C2G-Synth production driver: per-object synthesis + filter, sharding, checkpoints and resumption.

A split's objects (catalog order) go to shards by ``k % n``. Each object is synthesised in rounds of
``hands_per_object`` optimised hands until ``grasps_per_object`` pass the physics filter or ``max_rounds`` is
reached; its kept grasps (at most ``grasps_per_object``, chosen round-robin over grasp types by energy) are
checkpointed to a per-object partial file. When every object of a shard has one, the shard is written once and
the partial files are removed. A rerun skips finished shards and finished objects. Another ``seed`` is another pass
over the same objects, stored in its own shards next to the first. The seed of round ``r`` of an
object is derived from the global seed and the object id, so results do not depend on order or worker count;
torch runs with a fixed number of threads per worker.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import shutil
import tempfile
import time
import typing
from collections import Counter
from collections.abc import Iterator
from concurrent.futures import FIRST_COMPLETED, Future, wait
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from c2g_core.atomic import write_text_atomic
from c2g_core.data import store as gs
from c2g_core.errors import ArgumentError
from c2g_core.hand.mano import default_hand
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog
from c2g_core.objects.recipes import ObjectRecipe, build_recipe_mesh
from c2g_core.synth.filter import REJECT_REASONS, FilterConfig, filter_grasps, palm_normals
from c2g_core.synth.init import TEMPLATE_NAMES, InitConfig
from c2g_core.synth.optimise import GRASP_TYPES, CloseConfig, OptimConfig, hand_context, object_sdf, synthesize_batch
from c2g_core.synth.rejudge import RejudgeConfig, rejudge_shard
from c2g_core.workers import spawn_pool

logger = logging.getLogger(__name__)

SYNTH_VERSION = "c2g-synth-1"
"""Version tag of the synthesis algorithm, stored in every shard's meta (bump when results change)."""


@dataclasses.dataclass(frozen=True)
class SynthConfig:
    """Everything that decides the content of a C2G-Synth shard (plus where and how fast to run)."""

    split: str = "train"
    """Catalog split to synthesise: train, val or test."""
    shard: str = "all/1"
    """Shard(s) to make, `i/n` (shard i of n; objects k with k % n == i) or `all/n` (every shard of n)."""
    seed: int = 0
    """Seed (≥ 0) of this pass over the split; s > 0 writes `shard_<i>_of_<n>_seed<s>.npz` beside seed 0's."""
    # Each object's round seeds derive from it and the object id; the dataset reads every pass, so a second seed
    # adds grasps to objects that already have some.
    grasps_per_object: int = 10
    """Kept grasps wanted per object (at most this many are stored)."""
    hands_per_object: int = 32
    """Optimised candidate hands per round."""
    max_rounds: int = 3
    """Rounds of `hands_per_object` candidates per object at most (stop early once enough are kept)."""
    iterations: int = 800
    """Optimisation steps per round (sets `optim.iterations`)."""
    limit_objects: int | None = None
    """Use only the first N objects of the split (before sharding); None for all."""
    object_ids: tuple[str, ...] = ()
    """Use only these object ids of the split (before sharding); empty for all."""
    skip_object_ids: tuple[str, ...] = ()
    """Leave these object ids out of their shards (after sharding, so every other object keeps its shard)."""
    out: Path | None = None
    """Output root (required: the shipped dataset is assets/data/grasps); shards go to
    OUT/SPLIT/shard_I_of_N.npz."""
    work_dir: Path | None = None
    """Folder of per-object checkpoints; `<out>/.partial` when None."""
    catalog: Path = DEFAULT_CATALOG_PATH
    """Object catalog JSON."""
    workers: int = 2
    """Worker processes (objects run in parallel); 0 runs in this process."""
    torch_threads: int = 1
    """Torch threads per worker (results are reproducible for a fixed value)."""
    progress: bool = True
    """Show a tqdm progress bar."""
    init: InitConfig = InitConfig()
    """Initialisation around the convex hull."""
    optim: OptimConfig = OptimConfig()
    """Energy weights and annealing schedule."""
    close: CloseConfig = CloseConfig()
    """Close-until-contact post-process."""
    filter: FilterConfig = FilterConfig()
    """Physics-filter thresholds."""


def parse_shard(spec: str) -> tuple[list[int], int]:
    """``"i/n"`` → ([i], n); ``"all/n"`` → ([0..n-1], n)."""
    try:
        a, b = spec.split("/")
        n = int(b)
        idx = list(range(n)) if a == "all" else [int(a)]
    except ValueError as err:
        raise ValueError(f"--shard must look like 'i/n' or 'all/n', got {spec!r}") from err
    if n < 1 or any(not 0 <= i < n for i in idx):
        raise ValueError(f"shard index out of range in {spec!r}")
    return idx, n


def object_seed(seed: int, object_id: str, round_index: int) -> int:
    """Deterministic 63-bit seed of one round of one object."""
    h = hashlib.sha256(f"{seed}:{object_id}:{round_index}".encode()).digest()
    return int.from_bytes(h[:8], "little") >> 1


ROBUST_FILTER_FIELDS = ("robust_runs", "robust_seed", "min_hold_rate")
"""Fields of :class:`FilterConfig` a shard records only when its filter used the robust test."""


def content_config(cfg: SynthConfig) -> dict:
    """The part of the config that decides shard content (paths and speed settings left out)."""
    d = dataclasses.asdict(cfg)
    for k in ("shard", "out", "work_dir", "workers", "progress", "catalog", "limit_objects", "object_ids",
              "skip_object_ids"):
        d.pop(k)
    return _without_unused_robust_fields(json.loads(json.dumps(d, default=str)))


def _without_unused_robust_fields(config: dict) -> dict:
    """A single-run filter records what it did before the robust test existed: no robust fields (some versions
    recorded them anyway, unused)."""
    if config["filter"].get("robust_runs", 0) == 0:
        for k in ROBUST_FILTER_FIELDS:
            config["filter"].pop(k, None)
    return config


def split_objects(cfg: SynthConfig) -> list[ObjectRecipe]:
    """The split's recipes after ``object_ids`` / ``limit_objects``."""
    recipes = read_catalog(cfg.catalog)[cfg.split]
    if cfg.object_ids:
        wanted = set(cfg.object_ids)
        recipes = [r for r in recipes if r.object_id in wanted]
    if cfg.limit_objects is not None:
        recipes = recipes[: cfg.limit_objects]
    return recipes


def shard_columns(cfg: SynthConfig) -> dict[str, tuple[str, tuple[int, ...]]]:
    """The columns a shard of ``cfg`` stores: the synthesis columns, plus the robust ones with a robust filter."""
    return gs.ALL_COLUMNS if cfg.filter.robust_runs > 0 else gs.GRASP_COLUMNS


def _select(types: list[str], energy: np.ndarray, k: int) -> list[int]:
    """Up to ``k`` indices, round-robin over grasp types, lowest energy first within a type."""
    by_type = {
        t: sorted((i for i, ti in enumerate(types) if ti == t), key=lambda i: (energy[i], i)) for t in GRASP_TYPES
    }
    out: list[int] = []
    while len(out) < k and any(by_type.values()):
        for t in GRASP_TYPES:
            if by_type[t] and len(out) < k:
                out.append(by_type[t].pop(0))
    return sorted(out)


_WORKER: dict = {}


def _worker_init(threads: int) -> None:
    torch.set_num_threads(threads)
    hand = default_hand()
    _WORKER.update(hand=hand, ctx=hand_context(hand))


def synthesize_object(recipe: ObjectRecipe, cfg: SynthConfig) -> tuple[dict[str, np.ndarray], dict]:
    """Synthesise and filter one object's grasps; returns its kept columns and its statistics."""
    if not _WORKER:
        _worker_init(cfg.torch_threads)
    hand, ctx = _WORKER["hand"], _WORKER["ctx"]
    mesh = build_recipe_mesh(recipe)
    optim = dataclasses.replace(cfg.optim, iterations=cfg.iterations)
    sdf = object_sdf(mesh, optim)
    rows: list[dict[str, np.ndarray]] = []
    reasons: Counter[str] = Counter()
    types_all: Counter[str] = Counter()
    acc, n_cand, t0 = [], 0, time.time()
    for r in range(cfg.max_rounds):
        res = synthesize_batch(hand, ctx, mesh, sdf, cfg.hands_per_object, object_seed(cfg.seed, recipe.object_id, r),
                               cfg.init, optim, cfg.close)  # fmt: skip
        acc.append(res.acceptance)
        n_cand += cfg.hands_per_object
        palm = palm_normals(res.global_orient, ctx.palmar)
        fr = filter_grasps(mesh, hand, res.vertices.numpy(), res.touching.numpy(), palm, cfg.filter)
        reasons.update(REJECT_REASONS[i] for i in fr.reason)
        types_all.update(res.grasp_type)
        t = res.terms
        for k in np.nonzero(fr.reason == 0)[0]:
            rows.append({
                "object_id": recipe.object_id, "hand_model": hand.name, "object_scale": 1.0,
                "global_orient": res.global_orient[k].numpy(), "hand_pose": res.hand_pose[k].numpy(),
                "transl": res.transl[k].numpy(), "grasp_type": res.grasp_type[k],
                "template": TEMPLATE_NAMES[int(res.template[k])],
                "vol_cm3": fr.vol_cm3[k], "vol_filled_cm3": fr.vol_filled_cm3[k], "depth_cm": fr.depth_cm[k],
                "sd_cm": fr.sd_cm[k], "sd_palm_cm": fr.sd_palm_cm[k], "eps": fr.eps[k], "dirs_held": fr.dirs_held[k],
                "palm_up": fr.palm_up[k], "energy": float(res.energy[k]), "e_fc": float(t.fc[k]),
                "e_dis": float(t.dis[k]), "e_pen": float(t.pen[k]), "e_inside": float(t.inside[k]),
                "e_spen": float(t.spen[k]), "e_joints": float(t.joints[k]), "e_prior": float(t.prior[k]),
                "hold_rate": fr.hold_rate[k], "hold_rate_palm": fr.hold_rate_palm[k],
                "sd_median_cm": fr.sd_median_cm[k],
            })  # fmt: skip
        if len(rows) >= cfg.grasps_per_object:
            break
    pick = _select([str(x["grasp_type"]) for x in rows], np.array([x["energy"] for x in rows]), cfg.grasps_per_object)
    columns = shard_columns(cfg)
    cols = gs.concat_columns([{k: np.asarray([rows[i][k] for i in pick]).reshape(len(pick), *shape)
                               for k, (_, shape) in columns.items()}], columns) if pick else gs.empty_columns(columns)
    stats = {
        "object_id": recipe.object_id, "candidates": n_cand, "passed": len(rows), "kept": len(pick),
        "reasons": dict(sorted(reasons.items())), "types_candidates": dict(sorted(types_all.items())),
        "acceptance": float(np.mean(acc)),
    }
    logger.info("%s: %d/%d kept in %.0fs", recipe.object_id, len(pick), n_cand, time.time() - t0)
    return cols, stats


def _run_one(args: tuple[ObjectRecipe, SynthConfig, str]) -> dict:
    recipe, cfg, path = args
    t0 = time.time()
    cols, stats = synthesize_object(recipe, cfg)
    gs.write_npz_atomic(Path(path), {**cols, "meta_json": gs.meta_array({"stats": stats})})
    return {**stats, "seconds": time.time() - t0}


def _results(tasks: Iterator[tuple[int, tuple]], cfg: SynthConfig, workers: int) -> Iterator[tuple[int, dict]]:
    """Run ``(shard, job)`` tasks on ``workers`` processes (0: in this one) and yield ``(shard, stats)`` as they
    finish.

    With a pool, at most one task per worker is in flight and the next is drawn from ``tasks`` only when a worker
    is free, so a shard is opened (its partial folder made) only once its first object can start.
    """
    if workers <= 0:
        _worker_init(cfg.torch_threads)
        for i, job in tasks:
            yield i, _run_one(job)
        return
    with spawn_pool(workers, _worker_init, (cfg.torch_threads,)) as pool:
        running: dict[Future, int] = {}

        def submit() -> None:
            task = next(tasks, None)
            if task is not None:
                i, job = task
                running[pool.submit(_run_one, job)] = i

        for _ in range(workers):
            submit()
        while running:
            finished, _ = wait(running, return_when=FIRST_COMPLETED)
            for fut in finished:
                i = running.pop(fut)
                st = fut.result()  # a task's error, or WorkerDiedError for a killed worker
                submit()  # keep the freed worker busy while the result is handled
                yield i, st


def _check_partial_config(pdir: Path, cfg: SynthConfig) -> None:
    """Refuse to mix checkpoints made with another config (a resumed run must use the same settings)."""
    want = json.dumps({"version": SYNTH_VERSION, "config": content_config(cfg)}, sort_keys=True, indent=1)
    path = pdir / "config.json"
    if path.is_file():
        if path.read_text() != want:
            raise RuntimeError(
                f"the checkpoints in {pdir} were made with other settings; rerun with the same settings, "
                f"or delete that folder to start the shard again"
            )
        return
    write_text_atomic(path, want)


def run_synth(cfg: SynthConfig) -> list[Path]:
    """Make (or finish) the configured shards; returns the shard paths that exist afterwards."""
    if cfg.out is None:
        raise ArgumentError("--out is required (the shipped dataset's root is assets/data/grasps; a run writes "
                            "there only when named)")  # fmt: skip
    indices, count = parse_shard(cfg.shard)
    recipes = split_objects(cfg)
    skip = set(cfg.skip_object_ids)
    unknown = sorted(skip - {r.object_id for r in recipes})
    if unknown:
        raise ValueError(f"--skip-object-ids names objects that are not among the {cfg.split} objects: {unknown[:5]}")
    paths = [gs.shard_path(cfg.out, cfg.split, i, count, cfg.seed) for i in indices]
    missing = []
    for i, path in zip(indices, paths):
        if path.is_file():
            logger.info("shard %s exists, skipped", path)
        else:
            missing.append((i, [r for k, r in enumerate(recipes) if k % count == i and r.object_id not in skip]))
    if missing:
        _make_shards(cfg, count, missing)
    return paths


def _make_shards(cfg: SynthConfig, count: int, shards: list[tuple[int, list[ObjectRecipe]]]) -> list[Path]:
    """Synthesise the missing objects of the given shards of ``count`` (checkpointing each), writing each shard
    once its objects are all done; returns the shard paths in the given order.

    One worker pool serves all the shards, and a shard's first objects start while the last ones of the shard
    before it still run, so no worker idles at a shard boundary. Results do not depend on this schedule.
    """
    names = [f"{i}/{count}" for i, _ in shards]
    pdirs = {i: gs.partial_dir(cfg.out, cfg.split, i, count, cfg.work_dir, seed=cfg.seed) for i, _ in shards}
    todo = sum(not (pdirs[i] / f"{r.object_id}.npz").is_file() for i, members in shards for r in members)
    desc = f"{cfg.split} {names[0]}" if len(names) == 1 else f"{cfg.split} shards {names[0]}…{names[-1]}"
    bar = tqdm(total=sum(len(m) for _, m in shards), desc=desc, disable=not cfg.progress, dynamic_ncols=True)
    members_of = dict(shards)
    pending: dict[int, int] = {}
    paths: dict[int, Path] = {}

    def tasks() -> Iterator[tuple[int, tuple]]:
        for i, members in shards:
            pdir = pdirs[i]
            pdir.mkdir(parents=True, exist_ok=True)
            _check_partial_config(pdir, cfg)
            jobs = [(r, cfg, str(pdir / f"{r.object_id}.npz")) for r in members
                    if not (pdir / f"{r.object_id}.npz").is_file()]  # fmt: skip
            bar.update(len(members) - len(jobs))
            pending[i] = len(jobs)
            if not jobs:
                paths[i] = _write_shard(cfg, i, count, members, pdir)
            for job in jobs:
                yield i, job

    t0, kept, cand, accs = time.time(), 0, 0, []
    try:
        for i, st in _results(tasks(), cfg, workers=min(cfg.workers, todo) if todo > 1 else 0):
            kept, cand = kept + st["kept"], cand + st["candidates"]
            accs.append(st["acceptance"])
            bar.update(1)
            bar.set_postfix(grasps_s=f"{kept / max(time.time() - t0, 1e-9):.3f}", kept=kept,
                            pass_rate=f"{kept / max(cand, 1):.2f}", accept=f"{np.mean(accs):.2f}")  # fmt: skip
            logger.info("object %s: kept %d of %d candidates in %.0f s (reasons %s)", st["object_id"], st["kept"],
                        st["candidates"], st["seconds"], st["reasons"])  # fmt: skip
            pending[i] -= 1
            if pending[i] == 0:
                paths[i] = _write_shard(cfg, i, count, members_of[i], pdirs[i])
    finally:
        bar.close()
    return [paths[i] for i, _ in shards]


def _write_shard(cfg: SynthConfig, i: int, count: int, members: list[ObjectRecipe], pdir: Path) -> Path:
    """Gather a finished shard's per-object checkpoints into its shard file, then remove them."""
    final = gs.shard_path(cfg.out, cfg.split, i, count, cfg.seed)
    parts, stats = [], []
    for r in members:
        arr = gs.read_npz(pdir / f"{r.object_id}.npz")
        stats.append(gs.read_meta(arr)["stats"])
        parts.append(arr)
    meta = {"version": SYNTH_VERSION, "split": cfg.split, "shard": [i, count], "seed": cfg.seed,
            "config": content_config(cfg), "objects": [r.object_id for r in members], "stats": stats}  # fmt: skip
    gs.write_npz_atomic(final, {**gs.concat_columns(parts, shard_columns(cfg)), "meta_json": gs.meta_array(meta)})
    shutil.rmtree(pdir)
    logger.info("wrote %s (%d grasps)", final, sum(s["kept"] for s in stats))
    return final


# ----------------------------------------------------------------------------- regeneration check
def _dataclass_from_json(cls: type, data: dict):
    """Rebuild a (nested) frozen config dataclass from its JSON form; fields absent from ``data`` keep defaults."""
    hints = typing.get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(data) - names)
    if unknown:
        raise ValueError(f"{cls.__name__} has no field(s) {unknown}: the shard was made by another c2g version")
    kw = {}
    for name, value in data.items():
        t = hints[name]
        if dataclasses.is_dataclass(t):
            value = _dataclass_from_json(t, value)
        elif typing.get_origin(t) is tuple and isinstance(value, list):
            value = tuple(value)
        kw[name] = value
    return cls(**kw)


def config_from_meta(meta: dict, **speed) -> SynthConfig:
    """The :class:`SynthConfig` a shard was made with, from its ``meta_json``.

    ``speed`` sets the fields that do not decide content (``out``, ``work_dir``, ``workers``, ``progress``,
    ``catalog``). Raises ``ValueError`` when the shard was made by another synthesis version.
    """
    if meta.get("version") != SYNTH_VERSION:
        raise ValueError(f"the shard was made by synthesis version {meta.get('version')!r}, this is {SYNTH_VERSION!r}")
    cfg = dataclasses.replace(_dataclass_from_json(SynthConfig, meta["config"]), **speed)
    if content_config(cfg) != _without_unused_robust_fields(json.loads(json.dumps(meta["config"]))):
        raise ValueError("the recorded settings do not round-trip through SynthConfig")
    return cfg


def verify_shard(path: Path, workers: int = 2, catalog: Path = DEFAULT_CATALOG_PATH, progress: bool = True,
                 work_dir: Path | None = None) -> list[str]:  # fmt: skip
    """Regenerate a finished shard from the settings and object list recorded in it, and compare.

    The shard is remade from scratch in a temporary folder (``work_dir``, or one under the system temp dir),
    with the recorded config, seed, shard index and objects; a re-judged shard (``meta_json["rejudge"]``) is then
    re-judged with its recorded settings (:mod:`c2g_core.synth.rejudge`).

    Returns:
        The names of the arrays that differ (``meta_json`` included); empty when the files are byte-identical.
    """
    path = Path(path)
    ref = gs.read_npz(path)
    meta = gs.read_meta(ref)
    i, count = meta["shard"]
    by_id = {r.object_id: r for r in read_catalog(catalog)[meta["split"]]}
    missing = [o for o in meta["objects"] if o not in by_id]
    if missing:
        raise ValueError(f"{path}: objects {missing[:5]} are not in the {meta['split']} split of {catalog}")
    with tempfile.TemporaryDirectory(prefix="c2g-verify-", dir=work_dir) as tmp:
        cfg = config_from_meta(meta, out=Path(tmp), work_dir=None, workers=workers, progress=progress,
                               catalog=Path(catalog))  # fmt: skip
        fresh_path = _make_shards(cfg, count, [(i, [by_id[o] for o in meta["objects"]])])[0]
        if "rejudge" in meta:
            settings = {k: v for k, v in meta["rejudge"].items() if k != "version"}
            rejudge_shard(fresh_path, RejudgeConfig(**settings, workers=workers, progress=progress), catalog)
        if fresh_path.read_bytes() == path.read_bytes():
            return []
        fresh = gs.read_npz(fresh_path)
    keys = sorted(set(ref) | set(fresh))
    return [k for k in keys if k not in ref or k not in fresh or not _same_bytes(ref[k], fresh[k])]


def _same_bytes(a: np.ndarray, b: np.ndarray) -> bool:
    """Equal dtype, shape and bytes (NaN-safe, unlike ``np.array_equal``; works for string columns)."""
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
