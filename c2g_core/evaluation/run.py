"""Running an evaluation: make every row's hands, measure every grasp, summarise each row, write the outputs.

Metrics per grasp (:mod:`c2g_core.metrics`): penetration depth (cm), shell and filled voxel volume (cm³), the paper's
simulation displacement (cm; pybullet, the peer settings, worker processes), contact (a vertex inside or within 5 mm)
and success (volume < 5 cm³ and SD < 2 cm); with the robust test (``robust_runs``, default 8) also the hold rate
(the share of perturbed simulations with SD < 2 cm, :mod:`c2g_core.metrics.robust`), its median SD and robust
success. Per row: means of depth and volume, mean and standard deviation of SD, contact rate, GSR, E-GSR (the mean
hold rate, 0 where the volume is 5 cm³ or more) and R-GSR (percent), and diversity (cm): the mean over objects of
:func:`~c2g_core.metrics.grasp_diversity` between the row's grasps of one object.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import os
import time
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from c2g_core.atomic import write_text_atomic
from c2g_core.checkpoint import to_plain
from c2g_core.evaluation import report
from c2g_core.evaluation.config import EvalConfig
from c2g_core.evaluation.objects import resolve_objects
from c2g_core.evaluation.rows import RowGrasps, generate_rows, get_row, table_order
from c2g_core.metrics import grasp_diversity, grasp_success, grasps_in_contact, measure_penetration, prepare_object
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.simulation import SimConfig, simulation_displacement
from c2g_core.metrics.success import expected_success_rate, robust_success
from c2g_core.pipeline import GraspEngine, load_engine
from c2g_core.workers import process_map

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class GraspRecord:
    """Every figure of one evaluated grasp (one entry of results.json's ``grasps``)."""

    row: str
    object: str
    index: int
    depth_cm: float
    vol_cm3: float
    vol_filled_cm3: float
    in_contact: bool
    sd_cm: float
    success: bool
    hold_rate: float | None = None
    sd_median_cm: float | None = None
    success_robust: bool | None = None

    def to_dict(self) -> dict:
        """The JSON form (robust fields only when measured)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclasses.dataclass(frozen=True)
class RowSummary:
    """The per-row metrics of the paper's tables (one entry of results.json's ``rows``)."""

    dep_cm: float
    vol_cm3: float
    sd_mean_cm: float
    sd_std_cm: float
    cr_pct: float
    div_cm: float
    gsr_pct: float
    vol_filled_cm3: float
    num_grasps: int
    num_objects: int
    egsr_pct: float | None = None
    rgsr_pct: float | None = None

    def to_dict(self) -> dict:
        """The JSON form (E-GSR and R-GSR only when measured)."""
        return {k: v for k, v in dataclasses.asdict(self).items() if v is not None}


@dataclasses.dataclass(frozen=True)
class EvalResults:
    """What an evaluation measured: per-row summaries (table order), per-grasp records, the config and metadata."""

    rows: dict[str, RowSummary]
    grasps: tuple[GraspRecord, ...]
    config: dict
    meta: dict

    def to_dict(self) -> dict:
        """The results.json form."""
        return {"rows": {k: v.to_dict() for k, v in self.rows.items()}, "grasps": [g.to_dict() for g in self.grasps],
                "config": self.config, "meta": self.meta}  # fmt: skip


def _simulate_job(job: tuple[Any, np.ndarray, np.ndarray, SimConfig]) -> float:
    """Pool entry point (module level, so it pickles under ``spawn``)."""
    prepared, verts, faces, sim = job
    return simulation_displacement(prepared, None, verts, faces, sim)


def simulate(jobs: list[tuple[Any, np.ndarray, np.ndarray, SimConfig]], workers: int, progress: bool) -> np.ndarray:
    """Displacements (cm) of all jobs, in order; in ``workers`` spawned processes when > 1."""
    if workers <= 1 or len(jobs) <= 1:
        return np.array([_simulate_job(j) for j in tqdm(jobs, desc="simulate", disable=not progress)])
    it = process_map(_simulate_job, jobs, min(workers, len(jobs)), chunksize=max(1, len(jobs) // (8 * workers)))
    return np.array(list(tqdm(it, total=len(jobs), desc="simulate", disable=not progress)))


def summarise(records: list[GraspRecord], groups: list[RowGrasps]) -> dict[str, RowSummary]:
    """Per-row metrics (table order) from per-grasp records; diversity is the mean over objects."""
    rows: dict[str, RowSummary] = {}
    for name in table_order():
        rec = [r for r in records if r.row == name]
        if not rec:
            continue
        a = lambda key, rec=rec: np.array([getattr(r, key) for r in rec], dtype=np.float64)  # noqa: E731
        divs = [grasp_diversity(g.verts) for g in groups if g.row == name and len(g.verts) >= 2]
        robust = all(r.hold_rate is not None for r in rec)
        rows[name] = RowSummary(
            dep_cm=float(a("depth_cm").mean()), vol_cm3=float(a("vol_cm3").mean()),
            sd_mean_cm=float(a("sd_cm").mean()), sd_std_cm=float(a("sd_cm").std()),
            cr_pct=100.0 * float(a("in_contact").mean()), div_cm=float(np.mean(divs)) if divs else 0.0,
            gsr_pct=100.0 * float(a("success").mean()), vol_filled_cm3=float(a("vol_filled_cm3").mean()),
            num_grasps=len(rec), num_objects=len({r.object for r in rec}),
            egsr_pct=expected_success_rate(a("vol_cm3"), a("hold_rate")) if robust else None,
            rgsr_pct=100.0 * float(a("success_robust").mean()) if robust else None,
        )  # fmt: skip
    return rows


def run_eval(cfg: EvalConfig, engine: GraspEngine | None = None) -> EvalResults:
    """Run the evaluation and write every output under ``cfg.out``; returns what was measured."""
    for key in cfg.rows:
        get_row(key)  # an unknown row fails before any slow work
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if engine is None:
        engine = load_engine(cfg.engine)
    if "param2mesh" in cfg.rows and engine.param2mesh is None:
        log.warning("no Param2Mesh weights: the Param2Mesh row is skipped")
    objects = resolve_objects(cfg)
    if not objects:
        raise ValueError(f"no objects found for {cfg.objects}")
    timings["load_s"] = time.perf_counter() - t0

    t = time.perf_counter()
    groups: list[RowGrasps] = []
    for obj in tqdm(objects, desc="generate", disable=not cfg.progress):
        groups += generate_rows(engine, obj, cfg)
    timings["generate_s"] = time.perf_counter() - t

    t = time.perf_counter()
    faces = engine.hand.faces.numpy().astype(np.int64)
    by_name = {o.name: o for o in objects}
    measured: list[dict] = []
    for g in tqdm(groups, desc="penetration", disable=not cfg.progress):
        mesh = by_name[g.object].mesh
        pen = measure_penetration(mesh, g.verts, faces, cfg.penetration)
        touch = grasps_in_contact(mesh, g.verts)
        measured += [{"row": g.row, "object": g.object, "index": i, "depth_cm": float(pen.depth_cm[i]),
                      "vol_cm3": float(pen.vol_cm3[i]), "vol_filled_cm3": float(pen.vol_filled_cm3[i]),
                      "in_contact": bool(touch[i])} for i in range(len(g.verts))]  # fmt: skip
    timings["penetration_s"] = time.perf_counter() - t

    t = time.perf_counter()
    sim = dataclasses.replace(cfg.sim, strict=cfg.strict or cfg.sim.strict)
    prepared = {o.name: prepare_object(o.mesh, sim) for o in tqdm(objects, desc="V-HACD", disable=not cfg.progress)}
    jobs = [(prepared[g.object], g.verts[i], faces, sim) for g in groups for i in range(len(g.verts))]
    workers = cfg.workers if cfg.workers > 0 else (os.cpu_count() or 1)
    sd = simulate(jobs, workers, cfg.progress)
    vol = np.array([r["vol_cm3"] for r in measured])
    for r, d, s in zip(measured, sd, grasp_success(vol, sd)):
        r["sd_cm"], r["success"] = float(d), bool(s)
    timings["simulate_s"] = time.perf_counter() - t
    if cfg.robust_runs > 0:
        t = time.perf_counter()
        perturb = PerturbConfig(runs=cfg.robust_runs, seed=cfg.perturb_seed, min_hold_rate=cfg.min_hold_rate)
        variants = {o.name: prepare_or_none(o.mesh, sim, perturb) for o in objects}
        robust = robust_batch([RobustJob(variants[g.object], g.verts, faces, sim) for g in groups], perturb, workers,
                              cfg.progress)  # fmt: skip
        rates = np.concatenate([r.hold_rate for r in robust]) if robust else np.zeros(0)
        medians = np.concatenate([r.sd_median_cm for r in robust]) if robust else np.zeros(0)
        for r, rate, med, ok in zip(measured, rates, medians, robust_success(vol, rates, cfg.min_hold_rate)):
            r["hold_rate"], r["sd_median_cm"], r["success_robust"] = float(rate), float(med), bool(ok)
        timings["robust_s"] = time.perf_counter() - t
    records = [GraspRecord(**r) for r in measured]

    results = EvalResults(
        rows=summarise(records, groups),
        grasps=tuple(records),
        config=to_plain(cfg),
        meta={
            "objects": [{"name": o.name, "num_gt": 0 if o.gt is None else len(o.gt["transl"])} for o in objects],
            "checkpoint": str(cfg.engine.checkpoint) if cfg.engine.checkpoint is not None
            else "shipped (assets/checkpoints)",
            "hand": engine.hand.name, "param2mesh": engine.param2mesh is not None,
            "diversity": "mean over objects of the mean pairwise mean absolute hand-vertex coordinate difference, cm",
            "sd_std": "population standard deviation of SD over grasps (the paper's 'Var' column, ±)",
            "timings_s": timings,
        },
    )  # fmt: skip
    cfg.out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    plain = results.to_dict()
    report.write_poses(cfg.out / "poses.npz", groups)
    report.write_table(cfg.out / "table.md", plain)
    report.plot_scatter(cfg.out / "scatter_vol_sd.png", plain)
    report.plot_tsne(cfg.out / "tsne_pose.png", groups, objects, plain, cfg)
    timings["report_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    write_text_atomic(cfg.out / "results.json", json.dumps(results.to_dict(), indent=1))
    return results
