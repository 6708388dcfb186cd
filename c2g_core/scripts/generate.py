"""``c2g generate``: grasps for one object, written as npz + PLY/GLB + a JSON summary."""

from __future__ import annotations

import dataclasses
import json
import logging
import time
import warnings
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import trimesh
import tyro
from tqdm import tqdm

from c2g_core.atomic import write_atomic
from c2g_core.errors import ArgumentError
from c2g_core.geometry.objects import ObjectScaleWarning, load_object, require_hand_scale
from c2g_core.metrics.penetration import require_voxel_budget
from c2g_core.pipeline import COMMAND_SAMPLING, EngineConfig, SamplingConfig, grasp_records, load_engine, paper_pipeline
from c2g_core.structs import GraspResult

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class GenerateConfig:
    """Generate grasps for one object with the full pipeline (ContactCVAE → GraspNet → refinement)."""

    object: str = "mug.obj"
    """Object mesh (.obj .ply .stl .off .glb) or the bare name of a bundled object."""
    units: Literal["m", "cm", "mm"] | None = None
    """Units of the object file; outputs are in metres in the file's own frame after this scale. None: metres, and
    an object over 1 m or under 1 cm is refused with the units that would fit."""
    out: Path = Path("out/generate")
    """Output folder (created)."""
    sampling: Annotated[SamplingConfig, tyro.conf.arg(name="")] = COMMAND_SAMPLING
    """How many grasps and how they are made (the ranking simulates, and the refinement runs, in one process per
    CPU core)."""
    paper: bool = False
    """Make the paper's pipeline instead of the default: one PAP hand per grasp (as --candidates 1), codes drawn
    from N(0, I) as with --prior standard, and the paper's refinement losses, without the touch and
    hand-in-object terms (their weights set to 0)."""
    engine: Annotated[EngineConfig, tyro.conf.arg(name="")] = EngineConfig()
    """Weights and hand."""
    metrics: bool = True
    """Measure penetration volume and depth and contact per grasp for summary.json."""
    simulate: bool = False
    """Also simulate each grasp in pybullet: summary.json gets the paper's single run (sd_cm, success: Vol < 5 cm³
    and SD < 2 cm) and the robust test (hold_rate: the share of 8 perturbed simulations that hold, sd_median_cm,
    success_robust), and the set's gsr_pct, egsr_pct and rgsr_pct (as `c2g check` reports them)."""
    progress: bool = True
    """Show a progress bar over the refinement steps."""


def _to_file_frame(result: GraspResult, offset: np.ndarray) -> dict[str, np.ndarray]:
    """Shift object-frame arrays into the object file's frame (``T_file_obj`` is a translation)."""
    return {
        "hand_verts": (result.hand_verts + offset).astype(np.float32),
        "hand_faces": result.hand_faces.astype(np.int64),
        "global_orient": result.global_orient.astype(np.float32),
        "hand_pose": result.hand_pose.astype(np.float32),
        "transl": (result.transl + offset).astype(np.float32),
        "contact": result.contact.astype(np.float32),
        "points": (result.points + offset).astype(np.float32),
    }


OUTPUT_NAMES = ("grasps.npz", "object.obj", "scene.glb", "summary.json")
"""What c2g generate writes into its folder, besides one grasp_NNN.ply per hand."""


def check_arguments(cfg: GenerateConfig) -> None:
    """Refuse values that cannot work before any slow work (one line each)."""
    s = cfg.sampling
    checks = (("--num-grasps", s.num_grasps, 1), ("--candidates", s.candidates, 1), ("--rank-runs", s.rank_runs, 1),
              ("--refine.steps", s.refine.steps, 0), ("--num-points", cfg.engine.num_points, 1))  # fmt: skip
    for name, value, low in checks:
        if value < low:
            raise ArgumentError(f"{name} must be at least {low}, got {value}")
    if cfg.out.exists() and not cfg.out.is_dir():
        raise ArgumentError(f"--out {cfg.out} is a file; give a folder (it is created, and an earlier output of "
                            "c2g generate in it is replaced)")  # fmt: skip


def clear_previous_outputs(out: Path) -> list[Path]:
    """Remove what an earlier c2g generate wrote into ``out`` (so no stale grasp files stay beside new ones)."""
    old = [out / n for n in OUTPUT_NAMES] + sorted(out.glob("grasp_[0-9][0-9][0-9].ply"))
    removed = [p for p in old if p.is_file()]
    for p in removed:
        p.unlink()
    return removed


def write_outputs(out: Path, arrays: dict[str, np.ndarray], object_mesh: trimesh.Trimesh) -> list[Path]:
    """Write grasps.npz, object.obj (the object in the same frame), one PLY per hand and scene.glb, replacing what
    an earlier run wrote into ``out``."""
    out.mkdir(parents=True, exist_ok=True)
    if clear_previous_outputs(out):
        log.info("replaced the earlier output in %s", out)

    def save_npz(path: Path) -> None:
        with open(path, "wb") as f:
            np.savez_compressed(f, **arrays)

    write_atomic(out / "grasps.npz", save_npz)
    write_atomic(out / "object.obj", lambda p: object_mesh.export(p, file_type="obj"))
    written = [out / "grasps.npz", out / "object.obj"]
    scene = trimesh.Scene()
    scene.add_geometry(object_mesh, geom_name="object")
    colours = (np.array([[230, 160, 130], [130, 180, 230], [160, 220, 140], [220, 200, 120]]))
    for k, verts in enumerate(arrays["hand_verts"]):
        mesh = trimesh.Trimesh(verts, arrays["hand_faces"], process=False)
        path = out / f"grasp_{k:03d}.ply"
        mesh.export(path)
        written.append(path)
        mesh.visual.face_colors = np.append(colours[k % len(colours)], 255)
        scene.add_geometry(mesh, geom_name=f"hand_{k:03d}")
    scene.export(out / "scene.glb")
    written.append(out / "scene.glb")
    return written


def main(cfg: Annotated[GenerateConfig, tyro.conf.arg(name="")]) -> None:
    """Generate grasps for one object: sample contact maps, predict hands, refine them, and write the results.

    Writes DIR/grasps.npz (hand_verts, hand_faces, global_orient, hand_pose, transl, contact, points; metres, the
    object file's frame), DIR/grasp_000.ply ..., DIR/scene.glb and DIR/summary.json.
    """
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    t0 = time.perf_counter()
    check_arguments(cfg)
    sampling = paper_pipeline(cfg.sampling) if cfg.paper else cfg.sampling
    refine = sampling.refine
    with warnings.catch_warnings():
        if cfg.units is None:  # the size check below says what to do
            warnings.simplefilter("ignore", ObjectScaleWarning)
        obj = load_object(cfg.object, units=cfg.units or "m", num_points=cfg.engine.num_points, seed=sampling.seed)
    if cfg.units is None:
        require_hand_scale(obj, cfg.object)
    if cfg.metrics or cfg.simulate:
        require_voxel_budget(obj.vertices)  # the metrics would refuse it after the generation
    engine = load_engine(cfg.engine)
    if refine.mode != "none" and sampling.num_grasps * sampling.candidates > 1:
        engine.refine_pool(refine.processes)  # the helpers start while the maps and hands are made
    hand = engine.hand
    t_load = time.perf_counter() - t0
    with tqdm(total=refine.steps if refine.mode != "none" else 0, desc=f"refine ({refine.mode})", unit="step",
              disable=not cfg.progress) as bar:  # fmt: skip

        def on_step(step: int, params: object, terms: dict) -> None:
            if step == 1:
                bar.reset()  # time the rate from the first step, not from model and object loading
            bar.update(1)
            bar.set_postfix(penetration_mm=f"{1e3 * float(terms['penetration'].mean()):.2f}", refresh=False)

        result = engine.synthesize(obj, sampling, on_step=on_step)
    engine.close()
    offset = np.asarray(obj.T_file_obj, dtype=np.float64)[:3, 3]
    arrays = _to_file_frame(result, offset)
    file_mesh = trimesh.Trimesh(obj.vertices + offset, obj.faces, process=False)
    write_outputs(cfg.out, arrays, file_mesh)

    per_grasp: list[dict] = [{} for _ in range(len(result))]
    rates: dict = {}
    if cfg.metrics or cfg.simulate:
        from c2g_core.metrics import check_grasps

        t = time.perf_counter()
        checks = check_grasps(obj, result.hand_verts, result.hand_faces, simulate=cfg.simulate)
        result.timings_s["metrics_s"] = time.perf_counter() - t
        per_grasp = [checks.record(k) for k in range(len(result))]
        rates = {k: v for k, v in checks.summary().items() if k != "num_grasps"}
        if checks.success is not None and checks.hold_rate is not None:
            log.info("GSR %.1f %% (%d of %d grasps hold: Vol < 5 cm³ and SD < 2 cm); E-GSR %.1f %%, R-GSR %.1f %% "
                     "(%d perturbed simulations per grasp)", rates["gsr_pct"], int(checks.success.sum()), len(checks),
                     rates["egsr_pct"], rates["rgsr_pct"], checks.runs)  # fmt: skip
    for rec, extra in zip(per_grasp, grasp_records(result)):
        rec.update(extra)
    summary = {
        "object": obj.name, "source_path": obj.source_path, "units": cfg.units or "m",
        "num_grasps": sampling.num_grasps, "seed": sampling.seed, "candidates": sampling.candidates,
        "ranked_by": result.ranked_by, "rank_runs": sampling.rank_runs if result.ranked_by == "simulation" else None,
        "prior": result.prior,
        "neighbour_objects": sampling.neighbour_objects if result.prior == "neighbours" else None,
        "refine": refine.mode, "steps": refine.steps,
        "refine_extra_terms": {"w_touch": refine.w_touch, "w_hand_sdf": refine.w_hand_sdf, "w_grip": refine.w_grip},
        "hand": hand.name,
        "timings_s": {"load_s": t_load, **result.timings_s, "total_s": time.perf_counter() - t0},
        **rates,
        "grasps": per_grasp,
    }  # fmt: skip
    (cfg.out / "summary.json").write_text(json.dumps(summary, indent=2))
    log.info("wrote %d grasps of %s to %s", len(result), obj.name, cfg.out)
