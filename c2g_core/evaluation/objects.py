"""The objects of an evaluation: a C2G-Synth split (with its GT grasps), an export folder, or mesh files."""

from __future__ import annotations

import dataclasses
import hashlib
import logging
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from c2g_core.data import store as gs
from c2g_core.evaluation.config import SPLITS, EvalConfig
from c2g_core.geometry.objects import SUPPORTED_SUFFIXES, ObjectMesh, load_object, make_object_mesh
from c2g_core.objects.catalog import read_catalog
from c2g_core.objects.recipes import build_recipe_mesh
from c2g_core.pipeline import EngineConfig

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class EvalObject:
    """One object to evaluate (object frame = the centred ``mesh``), with its GT grasps if any."""

    name: str
    mesh: ObjectMesh
    gt: dict[str, np.ndarray] | None
    """`global_orient` (M, 3), `hand_pose` (M, 45, absolute), `transl` (M, 3), object frame; or None."""


def object_seed(seed: int, name: str) -> int:
    """A per-object seed derived from the run seed and the object name (stable across runs and machines)."""
    return int.from_bytes(hashlib.sha256(f"eval:{seed}:{name}".encode()).digest()[:4], "little")


def _shift_gt(arrays: dict[str, np.ndarray], idx: np.ndarray, offset: np.ndarray) -> dict[str, np.ndarray]:
    """GT parameters of rows ``idx``, translated from the source frame into the object frame (``p - offset``)."""
    return {
        "global_orient": np.asarray(arrays["global_orient"][idx], dtype=np.float32),
        "hand_pose": np.asarray(arrays["hand_pose"][idx], dtype=np.float32),
        "transl": (np.asarray(arrays["transl"][idx], dtype=np.float64) - offset).astype(np.float32),
    }


def _split_objects(cfg: EvalConfig, split: str) -> list[EvalObject]:
    recipes = read_catalog(cfg.catalog)[split]
    if cfg.limit_objects is not None:
        recipes = recipes[: cfg.limit_objects]
    cols = gs.load_split_grasps(cfg.grasps_root, split, cfg.min_gt_grasps) if gs.list_shards(cfg.grasps_root, split) \
        else None  # fmt: skip
    if cols is None:
        log.warning("no grasp shards under %s/%s: GT rows are skipped", cfg.grasps_root, split)
    out = []
    for recipe in recipes:
        oid = recipe.object_id
        idx = np.nonzero(cols["object_id"] == oid)[0] if cols is not None else np.zeros(0, dtype=np.int64)
        scales = np.asarray(cols["object_scale"][idx], dtype=np.float64) if len(idx) and "object_scale" in cols \
            else np.ones(len(idx))  # fmt: skip
        groups = sorted(set(np.round(scales, 6).tolist())) or [1.0]
        base = build_recipe_mesh(recipe)
        for scale in groups:
            name = oid if abs(scale - 1.0) < 1e-9 else f"{oid}@{scale:g}"
            mesh = make_object_mesh(base, name, scale=scale, num_points=cfg.engine.num_points, seed=cfg.seed)
            sel = idx[np.abs(scales - scale) < 1e-6]
            gt = _shift_gt(cols, sel, mesh.T_file_obj[:3, 3]) if len(sel) else None
            out.append(EvalObject(name, mesh, gt))
    return out


def _export_objects(cfg: EvalConfig, folder: Path) -> list[EvalObject]:
    out = []
    subdirs = sorted(p for p in folder.iterdir() if (p / "object.obj").is_file())
    if cfg.limit_objects is not None:
        subdirs = subdirs[: cfg.limit_objects]
    for sub in subdirs:
        mesh = load_object(sub / "object.obj", units=cfg.units, num_points=cfg.engine.num_points, seed=cfg.seed)
        gt = None
        if (sub / "grasps.npz").is_file():
            with np.load(sub / "grasps.npz", allow_pickle=False) as z:
                arrays = {k: z[k] for k in ("global_orient", "hand_pose", "transl") if k in z}
            if len(arrays) == 3 and len(arrays["transl"]):
                # grasps.npz is in metres in the file's frame; the object frame is centred at its bbox centre
                gt = _shift_gt(arrays, np.arange(len(arrays["transl"])), mesh.T_file_obj[:3, 3])
        out.append(EvalObject(sub.name, dataclasses.replace(mesh, name=sub.name), gt))
    return out


def resolve_objects(cfg: EvalConfig) -> list[EvalObject]:
    """Turn ``cfg.objects`` (a split, a folder, or files / bundled names) into the objects to evaluate."""
    if len(cfg.objects) == 1 and cfg.objects[0] in SPLITS and not Path(cfg.objects[0]).exists():
        return _split_objects(cfg, cfg.objects[0])
    if len(cfg.objects) == 1 and Path(cfg.objects[0]).is_dir():
        folder = Path(cfg.objects[0])
        if any((p / "object.obj").is_file() for p in folder.iterdir()):
            return _export_objects(cfg, folder)
        files: list[str | Path] = sorted(p for p in folder.iterdir() if p.suffix.lower() in SUPPORTED_SUFFIXES)
    else:
        files = list(cfg.objects)
    if cfg.limit_objects is not None:
        files = files[: cfg.limit_objects]
    out = []
    for f in files:
        mesh = load_object(f, units=cfg.units, num_points=cfg.engine.num_points, seed=cfg.seed)
        out.append(EvalObject(mesh.name, mesh, None))
    names = [o.name for o in out]
    if len(set(names)) != len(names):
        raise ValueError(f"object names must be unique, got {names}")
    return out


def config_of_run(config: Mapping[str, Any]) -> EvalConfig:
    """The settings that choose a finished evaluation's objects, rebuilt from its ``results.json`` ``"config"``: the
    same objects, grasps per object, seed, point count and object limit (the bundled catalog and grasp shards, not
    the paths it recorded)."""
    engine = config.get("engine", config)  # results.json nests the engine settings since the evaluation package
    return EvalConfig(objects=tuple(config["objects"]), grasps_per_object=config["grasps_per_object"],
                      seed=config["seed"], engine=EngineConfig(num_points=engine["num_points"]),
                      limit_objects=config["limit_objects"], progress=False)  # fmt: skip


def objects_of_run(config: Mapping[str, Any]) -> dict[str, ObjectMesh]:
    """The objects of a finished evaluation, by name (see :func:`config_of_run`)."""
    return {o.name: o.mesh for o in resolve_objects(config_of_run(config))}
