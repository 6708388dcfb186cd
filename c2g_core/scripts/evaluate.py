"""``c2g eval``: the paper's ablation rows on one object set, with the peer metrics, a table and two figures.

Rows (display names as in the paper's Table 2; short keys for ``--rows``):

* ``param2mesh`` → ``Param2Mesh``: the end-to-end baseline (needs ``param2mesh.safetensors``);
* ``wo-pap`` → ``Ours w/o PAP``: GraspNet's raw hands for the sampled contact maps C′;
* ``global`` → ``Ours global opt``: the same hands refined over all parameters;
* ``pap`` → ``Ours``: the same hands refined with penetration-aware partial optimisation;
* where the object has GT grasps: ``gt`` → ``GT``, ``wo-pap-gt`` → ``Ours w/o PAP (GT)`` (GraspNet fed the GT
  contact maps, recomputed from the GT hand as ``1 − tanh(100 d)``) and ``pap-gt`` → ``Ours (GT)`` (those refined
  with PAP).

Every generated row of an object uses the same latent codes (seeded by ``--seed`` and the object name), so rows
differ only in the stage that the ablation changes. GT rows use up to K GT grasps per object (a seeded subset).

Metrics per grasp (``c2g_core.metrics``): penetration depth (cm), shell and filled voxel volume (cm³), simulation
displacement (cm; pybullet, the peer settings, worker processes), contact (a vertex inside or within 5 mm) and
success (volume < 5 cm³ and SD < 2 cm); with the robust test (``--robust-runs``, default 8) also the hold rate
(the share of perturbed simulations with SD < 2 cm, :mod:`c2g_core.metrics.robust`), its median SD and robust
success. Per row: means of depth and volume, mean and standard deviation of SD, contact rate, GSR, E-GSR (the
mean hold rate, 0 where the volume is 5 cm³ or more) and R-GSR (percent), and diversity (cm): the mean over
objects of :func:`grasp_diversity`, the mean pairwise mean absolute hand-vertex difference between the row's
grasps of one object.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
import multiprocessing
import os
import time
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import torch
import tyro
from tqdm.auto import tqdm

from c2g_core.data import grasp_store as gs
from c2g_core.data.catalog import read_catalog
from c2g_core.data.objects import make_object_mesh as make_catalog_mesh
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.geometry.objects import SUPPORTED_SUFFIXES, ObjectMesh, load_object, make_object_mesh
from c2g_core.hand import default_hand, load_mano
from c2g_core.metrics import grasp_diversity, grasp_success, grasps_in_contact, measure_penetration, prepare_object
from c2g_core.metrics.penetration import PenetrationConfig
from c2g_core.metrics.robust import DEFAULT_MIN_HOLD_RATE, PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.simulation import SimConfig, simulation_displacement
from c2g_core.metrics.success import expected_success_rate, robust_success
from c2g_core.pipeline import GraspEngine
from c2g_core.refine import RefineConfig
from c2g_core.scripts import eval_report
from c2g_core.structs import HandParams
from c2g_core.train.checkpoint import to_plain

log = logging.getLogger(__name__)

ASSETS = Path(__file__).resolve().parents[2] / "assets"
DEFAULT_GRASPS_ROOT = ASSETS / "data" / "grasps"
DEFAULT_CATALOG = ASSETS / "data" / "objects.json"
SPLITS = ("train", "val", "test")

RowKey = Literal["param2mesh", "wo-pap", "global", "pap", "pap-ranked", "gt", "wo-pap-gt", "pap-gt"]
ROW_NAMES: dict[str, str] = {
    "param2mesh": "Param2Mesh", "wo-pap": "Ours w/o PAP", "global": "Ours global opt", "pap": "Ours",
    "pap-ranked": "Ours, ranked", "wo-pap-gt": "Ours w/o PAP (GT)", "pap-gt": "Ours (GT)", "gt": "GT",
}  # fmt: skip
"""Row key → the paper's name, in the paper's order ("Ours, ranked" is not in the paper)."""
ALL_ROWS: tuple[RowKey, ...] = ("param2mesh", "wo-pap", "global", "pap", "wo-pap-gt", "pap-gt", "gt")
"""The paper's rows (the default)."""
EXTRA_ROWS: tuple[RowKey, ...] = ("pap-ranked",)
"""Rows outside the paper, run only when asked for."""
METRIC_KEYS = ("dep_cm", "vol_cm3", "sd_mean_cm", "sd_std_cm", "cr_pct", "div_cm", "gsr_pct", "egsr_pct", "rgsr_pct")


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Evaluate the pipeline and its ablations on an object set."""

    objects: tuple[str, ...] = ("test",)
    """A C2G-Synth split (train/val/test; GT grasps from --grasps-root), a folder (the `c2g data export` layout
    <id>/object.obj + grasps.npz with GT grasps, or plain mesh files), or mesh files / bundled object names."""
    grasps_per_object: int = 16
    """Generated grasps K per object and row (and at most K GT grasps per object)."""
    out: Path = Path("out/eval")
    """Output folder: results.json, table.md, scatter_vol_sd.png, tsne_pose.png, poses.npz."""
    checkpoint: Path | None = None
    """Folder with contact_cvae/graspnet(/param2mesh).safetensors (default: the shipped weights)."""
    seed: int = 0
    """Seed of the latent samples, the object point samples and the GT subsets; fixed seed, same results."""
    workers: int = 0
    """Processes for the simulation: 0 = one per CPU core, 1 = in this process."""
    strict: bool = False
    """Strict SD: 1 s of gravity along each of the six axis directions, worst displacement."""
    limit_objects: int | None = None
    """Evaluate only the first N objects."""
    rows: tuple[RowKey, ...] = ALL_ROWS
    """Rows to run (GT rows only on objects with GT grasps; param2mesh only with its weights). ``pap-ranked`` (not in
    the paper, not run by default): ``candidates`` PAP hands per kept hand, the best K kept (``c2g generate
    --candidates``)."""
    candidates: int = 4
    """Hands made per kept hand in the ``pap-ranked`` row."""
    refine: RefineConfig = RefineConfig()
    """Refinement of the PAP and global rows (Adam steps, lr, loss weights, selection); each row sets the mode."""
    num_points: int = 2048
    """Object points sampled for the networks and the contact maps."""
    hand: str = "default"
    """'default' for the embedded CC0 hand, or a MANO_RIGHT.pkl / converted .npz."""
    units: Literal["m", "cm", "mm"] = "m"
    """Units of mesh files given by path."""
    grasps_root: Path = DEFAULT_GRASPS_ROOT
    """Root of the C2G-Synth grasp shards (<root>/<split>/shard_*.npz), for a split's GT grasps."""
    min_gt_grasps: int | None = None
    """GT rows use the split's grasp set: objects with at least this many GT grasps (default 20 for val and test,
    1 for train; 1 uses every GT grasp). The generated rows score every object of the split."""
    catalog: Path = DEFAULT_CATALOG
    """The C2G-Synth object catalog, for a split's objects."""
    tsne_objects: int = 4
    """Objects shown in tsne_pose.png (those with the most GT grasps first)."""
    tsne_max_per_set: int = 200
    """At most this many grasps per set (GT, each row) in one t-SNE panel."""
    tsne_successful_only: bool = True
    """Show only successful grasps in the t-SNE (the paper's Fig. 5), where at least 3 are left."""
    sdf_resolution: int = 64
    """Resolution of the object SDF grid used by the refinement (the engine's default is 64)."""
    progress: bool = True
    """Show progress bars."""
    sim: SimConfig = SimConfig()
    """Simulation settings (the peer values; --strict overrides sim.strict)."""
    robust_runs: int = 8
    """Perturbed simulations per grasp of the robust test (hold rate, E-GSR, R-GSR); 0 runs only the paper's
    single simulation."""
    perturb_seed: int = 0
    """Seed of the robust test's perturbation set."""
    min_hold_rate: float = DEFAULT_MIN_HOLD_RATE
    """Hold rate at or above which a grasp succeeds robustly (R-GSR)."""
    penetration: PenetrationConfig = PenetrationConfig()
    """Penetration metric settings."""


@dataclasses.dataclass(frozen=True)
class EvalObject:
    """One object to evaluate (object frame = the centred ``mesh``), with its GT grasps if any."""

    name: str
    mesh: ObjectMesh
    gt: dict[str, np.ndarray] | None
    """``global_orient`` (M, 3), ``hand_pose`` (M, 45, absolute), ``transl`` (M, 3), object frame; or None."""


@dataclasses.dataclass(frozen=True)
class RowGrasps:
    """The grasps of one row for one object."""

    row: str
    object: str
    verts: np.ndarray  # (K, V, 3) float32, object frame
    params: dict[str, np.ndarray]  # global_orient (K, 3), hand_pose (K, 45), transl (K, 3)


# ---------------------------------------------------------------------------------------------- objects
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
        base = make_catalog_mesh(recipe)
        for scale in groups:
            name = oid if abs(scale - 1.0) < 1e-9 else f"{oid}@{scale:g}"
            mesh = make_object_mesh(base, name, scale=scale, num_points=cfg.num_points, seed=cfg.seed)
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
        mesh = load_object(sub / "object.obj", units=cfg.units, num_points=cfg.num_points, seed=cfg.seed)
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
        mesh = load_object(f, units=cfg.units, num_points=cfg.num_points, seed=cfg.seed)
        out.append(EvalObject(mesh.name, mesh, None))
    names = [o.name for o in out]
    if len(set(names)) != len(names):
        raise ValueError(f"object names must be unique, got {names}")
    return out


# ---------------------------------------------------------------------------------------------- generation
def generate_rows(engine: GraspEngine, obj: EvalObject, cfg: EvalConfig) -> list[RowGrasps]:
    """Run every requested row on one object; all generated rows share the same latent codes."""
    rows = set(cfg.rows)
    k, seed = cfg.grasps_per_object, object_seed(cfg.seed, obj.name)
    out: list[RowGrasps] = []

    def emit(key: str, params: HandParams) -> None:
        p = {n: np.asarray(v, dtype=np.float32) for n, v in params.to_numpy().items()}
        out.append(RowGrasps(ROW_NAMES[key], obj.name, engine.hand_vertices(params).astype(np.float32), p))

    if "param2mesh" in rows and engine.param2mesh is not None:
        emit("param2mesh", engine.predict_param2mesh(obj.mesh, k, seed).params)
    if "pap-ranked" in rows:
        res = engine.synthesize(obj.mesh, k, seed=seed, mode="pap", steps=cfg.refine.steps, cfg=cfg.refine,
                                candidates=cfg.candidates)  # fmt: skip
        emit("pap-ranked", HandParams.from_numpy(res.global_orient, res.hand_pose, res.transl))
    if rows & {"wo-pap", "global", "pap"}:
        contact = engine.decode_contact(obj.mesh, engine.sample_latents(k, seed))
        pred = engine.predict_grasp(obj.mesh, contact)
        if "wo-pap" in rows:
            emit("wo-pap", pred.params)
        for key, mode in (("global", "global"), ("pap", "pap")):
            if key in rows:
                res = engine.refine(obj.mesh, contact, pred.params, mode=mode, steps=cfg.refine.steps, record=False,
                                    cfg=cfg.refine)  # fmt: skip
                emit(key, res.params)
    if obj.gt is not None and rows & {"gt", "wo-pap-gt", "pap-gt"}:
        m = len(obj.gt["transl"])
        idx = np.arange(m) if m <= k else np.sort(np.random.default_rng(seed).choice(m, k, replace=False))
        gt = HandParams.from_numpy(*(obj.gt[n][idx] for n in ("global_orient", "hand_pose", "transl")))
        if "gt" in rows:
            emit("gt", gt)
        if rows & {"wo-pap-gt", "pap-gt"}:
            verts = torch.as_tensor(engine.hand_vertices(gt))
            points = torch.tensor(np.asarray(obj.mesh.points, dtype=np.float32))[None].expand(len(idx), -1, -1)
            with torch.no_grad():
                gt_contact = compute_contact_map(points, verts).numpy()  # the paper's 1 − tanh(100 d)
            pred = engine.predict_grasp(obj.mesh, gt_contact)
            if "wo-pap-gt" in rows:
                emit("wo-pap-gt", pred.params)
            if "pap-gt" in rows:
                emit("pap-gt", engine.refine(obj.mesh, gt_contact, pred.params, mode="pap", steps=cfg.refine.steps,
                                             record=False, cfg=cfg.refine).params)  # fmt: skip
    return out


# ---------------------------------------------------------------------------------------------- simulation
def _simulate_job(job: tuple[Any, np.ndarray, np.ndarray, SimConfig]) -> float:
    """Pool entry point (module level, so it pickles under ``spawn``)."""
    prepared, verts, faces, sim = job
    return simulation_displacement(prepared, None, verts, faces, sim)


def simulate(jobs: list[tuple[Any, np.ndarray, np.ndarray, SimConfig]], workers: int, progress: bool) -> np.ndarray:
    """Displacements (cm) of all jobs, in order; in ``workers`` spawned processes when > 1."""
    if workers <= 1 or len(jobs) <= 1:
        return np.array([_simulate_job(j) for j in tqdm(jobs, desc="simulate", disable=not progress)])
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(processes=min(workers, len(jobs))) as pool:
        it = pool.imap(_simulate_job, jobs, chunksize=max(1, len(jobs) // (8 * workers)))
        return np.array(list(tqdm(it, total=len(jobs), desc="simulate", disable=not progress)))


# ---------------------------------------------------------------------------------------------- summary
def summarise(records: list[dict], groups: list[RowGrasps]) -> dict[str, dict[str, float]]:
    """Per-row metrics (paper order) from per-grasp records; diversity is the mean over objects."""
    rows: dict[str, dict[str, float]] = {}
    for name in ROW_NAMES.values():
        rec = [r for r in records if r["row"] == name]
        if not rec:
            continue
        a = lambda key, rec=rec: np.array([r[key] for r in rec], dtype=np.float64)  # noqa: E731
        divs = [grasp_diversity(g.verts) for g in groups if g.row == name and len(g.verts) >= 2]
        rows[name] = {
            "dep_cm": float(a("depth_cm").mean()), "vol_cm3": float(a("vol_cm3").mean()),
            "sd_mean_cm": float(a("sd_cm").mean()), "sd_std_cm": float(a("sd_cm").std()),
            "cr_pct": 100.0 * float(a("in_contact").mean()), "div_cm": float(np.mean(divs)) if divs else 0.0,
            "gsr_pct": 100.0 * float(a("success").mean()), "vol_filled_cm3": float(a("vol_filled_cm3").mean()),
            "num_grasps": len(rec), "num_objects": len({r["object"] for r in rec}),
        }  # fmt: skip
        if all("hold_rate" in r for r in rec):
            rows[name] |= {"egsr_pct": expected_success_rate(a("vol_cm3"), a("hold_rate")),
                           "rgsr_pct": 100.0 * float(a("success_robust").mean())}  # fmt: skip
    return rows


def run_eval(cfg: EvalConfig, engine: GraspEngine | None = None) -> dict:
    """Run the evaluation and write every output; returns the results dict (as in results.json)."""
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    if engine is None:
        hand = default_hand() if cfg.hand == "default" else load_mano(cfg.hand, flat_hand_mean=True)
        engine = GraspEngine.from_pretrained(cfg.checkpoint, hand=hand)
        engine.sdf_resolution = cfg.sdf_resolution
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
    records: list[dict] = []
    for g in tqdm(groups, desc="penetration", disable=not cfg.progress):
        mesh = by_name[g.object].mesh
        pen = measure_penetration(mesh, g.verts, faces, cfg.penetration)
        touch = grasps_in_contact(mesh, g.verts)
        for i in range(len(g.verts)):
            records.append({
                "row": g.row, "object": g.object, "index": i, "depth_cm": float(pen.depth_cm[i]),
                "vol_cm3": float(pen.vol_cm3[i]), "vol_filled_cm3": float(pen.vol_filled_cm3[i]),
                "in_contact": bool(touch[i]),
            })  # fmt: skip
    timings["penetration_s"] = time.perf_counter() - t

    t = time.perf_counter()
    sim = dataclasses.replace(cfg.sim, strict=cfg.strict or cfg.sim.strict)
    prepared = {o.name: prepare_object(o.mesh, sim) for o in tqdm(objects, desc="V-HACD", disable=not cfg.progress)}
    jobs = [(prepared[g.object], g.verts[i], faces, sim) for g in groups for i in range(len(g.verts))]
    workers = cfg.workers if cfg.workers > 0 else (os.cpu_count() or 1)
    sd = simulate(jobs, workers, cfg.progress)
    ok = grasp_success(np.array([r["vol_cm3"] for r in records]), sd)
    for r, d, s in zip(records, sd, ok):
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
        robust_ok = robust_success(np.array([r["vol_cm3"] for r in records]), rates, cfg.min_hold_rate)
        for r, rate, med, ok_r in zip(records, rates, medians, robust_ok):
            r["hold_rate"], r["sd_median_cm"], r["success_robust"] = float(rate), float(med), bool(ok_r)
        timings["robust_s"] = time.perf_counter() - t

    results = {
        "rows": summarise(records, groups),
        "grasps": records,
        "config": to_plain(cfg),
        "meta": {
            "objects": [{"name": o.name, "num_gt": 0 if o.gt is None else len(o.gt["transl"])} for o in objects],
            "checkpoint": str(cfg.checkpoint) if cfg.checkpoint is not None else "shipped (assets/checkpoints)",
            "hand": engine.hand.name, "param2mesh": engine.param2mesh is not None,
            "diversity": "mean over objects of the mean pairwise mean absolute hand-vertex coordinate difference, cm",
            "sd_std": "population standard deviation of SD over grasps (the paper's 'Var' column, ±)",
            "timings_s": timings,
        },
    }  # fmt: skip
    cfg.out.mkdir(parents=True, exist_ok=True)
    t = time.perf_counter()
    eval_report.write_poses(cfg.out / "poses.npz", groups)
    eval_report.write_table(cfg.out / "table.md", results)
    eval_report.plot_scatter(cfg.out / "scatter_vol_sd.png", results)
    eval_report.plot_tsne(cfg.out / "tsne_pose.png", groups, objects, results, cfg)
    timings["report_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - t0
    tmp = cfg.out / ".results.json.tmp"
    tmp.write_text(json.dumps(results, indent=1))
    tmp.replace(cfg.out / "results.json")
    return results


def main(cfg: Annotated[EvalConfig, tyro.conf.arg(name="")]) -> None:
    """Evaluate the paper's ablation rows (Param2Mesh, Ours w/o PAP, Ours global opt, Ours, and GT, Ours (GT),
    Ours w/o PAP (GT) where GT grasps exist) on the same objects and seeds.

    Writes DIR/results.json (per-row metrics: dep_cm, vol_cm3, sd_mean_cm, sd_std_cm, cr_pct, div_cm, gsr_pct,
    egsr_pct, rgsr_pct;
    per-grasp records; the config), DIR/table.md (the paper's layout, with its published numbers beside ours),
    DIR/scatter_vol_sd.png (Ptr-Vol vs SD, Fig. 4), DIR/tsne_pose.png (t-SNE of pose parameters, Fig. 5) and
    DIR/poses.npz (the evaluated hand parameters).
    """
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    results = run_eval(cfg)
    log.info("%s", eval_report.format_rows(results["rows"]))
    log.info("wrote %s", cfg.out)


if __name__ == "__main__":
    tyro.cli(main)
