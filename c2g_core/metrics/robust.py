"""A simulation test whose verdict reproduces: each grasp is simulated under a seeded set of perturbations.

The paper's test is one 35-step pybullet run (:mod:`c2g_core.metrics.simulation`). Near the 2 cm bar its verdict
depends on things a grasp's quality must not depend on: the object's convex decomposition, which hand triangles
are given to the collision mesh, the solver's iteration count, and sub-millimetre changes of where the object
starts. The robust test runs ``runs`` simulations of each grasp, each under one draw of

* the object's **start pose**: a shift of its centre by at most ``max_shift_m`` (uniform direction and length)
  and a rotation about its centre by at most ``max_tilt_rad`` (uniform axis and angle);
* the **decomposition**: one of ``vhacd_variants`` (each computed once per object and cached on disk);
* the **hand collision mesh**: one of ``crop_variants`` (cropped to the triangles near the object, or whole);
* the **solver iterations**: one of ``solver_iterations``.

Run ``i`` uses decomposition ``i mod D`` and hand mesh ``(i div D) mod C``, so every combination is used equally
often when ``runs`` is a multiple of ``D·C``; the continuous draws and the iteration counts come from a generator
seeded with ``seed`` (the same seed, the same perturbations, the same numbers). The outputs per grasp are the
displacement of every run, ``hold_rate`` (the share of runs with SD below the paper's 2 cm) and ``sd_median_cm``.
A grasp whose first ``early_stop_runs`` runs all move the object by more than ``early_stop_sd_cm`` is not run
further (it falls whatever the perturbation; its hold rate is 0 and its median that of the runs made). With
``stop_when_decided`` a grasp also stops once so many runs dropped it that its hold rate can no longer reach
``min_hold_rate``: for callers that need only the verdict (C2G-Synth's filter); a grasp that holds runs every run,
so its numbers are those of the full set.

Per set: E-GSR (:func:`~c2g_core.metrics.success.expected_success_rate`) and R-GSR
(:func:`~c2g_core.metrics.success.robust_success_rate`). The canonical single run stays the paper's ``sd_cm``.
"""

from __future__ import annotations

import dataclasses
import logging
import math
from typing import Any

import numpy as np
import torch
from jaxtyping import Float, Int
from scipy.spatial.transform import Rotation
from tqdm.auto import tqdm

from c2g_core.errors import MissingExtraError
from c2g_core.metrics.arrays import MeshLike, as_float64, as_int64
from c2g_core.metrics.simulation import (
    PreparedObject,
    SimConfig,
    VhacdConfig,
    crop_hand_faces,
    prepare_object,
    simulate_prepared,
)
from c2g_core.metrics.success import MAX_SD_CM
from c2g_core.workers import process_map

logger = logging.getLogger(__name__)
_SIM = SimConfig()

DEFAULT_MIN_HOLD_RATE = 0.5
"""Hold rate at or above which a grasp holds robustly (with ``vol < 5 cm³``)."""


@dataclasses.dataclass(frozen=True)
class PerturbConfig:
    """The perturbation set of the robust simulation test (module docstring)."""

    runs: int = 8
    """Perturbed simulations per grasp."""
    seed: int = 0
    """Seed of the draws; another seed gives another (disjoint) set of perturbations."""
    max_shift_m: float = 0.0005
    """Largest shift of the object's start position, metres."""
    max_tilt_rad: float = math.radians(2.0)
    """Largest rotation of the object's start pose about its centre, radians."""
    vhacd_variants: tuple[VhacdConfig, ...] = (VhacdConfig(), VhacdConfig(resolution=100_000))
    """Convex decompositions of the object (each computed once per object and cached)."""
    crop_variants: tuple[float | None, ...] = (0.01, None)
    """Hand collision meshes: keep triangles within this distance of the object, metres (None: the whole hand)."""
    solver_iterations: tuple[int, ...] = (100, 150, 200)
    """Constraint-solver iterations, one drawn per run."""
    min_hold_rate: float = DEFAULT_MIN_HOLD_RATE
    """A grasp holds robustly when its hold rate is at least this (and its volume below 5 cm³)."""
    early_stop_runs: int = 3
    """Stop after this many runs when every one moved the object by more than `early_stop_sd_cm` (0: never)."""
    early_stop_sd_cm: float = 5.0
    """Displacement that counts as clearly falling for the early stop, cm."""
    stop_when_decided: bool = False
    """Stop a grasp's runs once it cannot reach `min_hold_rate` any more (skipped runs count as drops, so its hold
    rate stays below the bar, as the full set's would; the verdict is the full set's, the numbers of a dropped grasp
    are not)."""

    @property
    def max_drops(self) -> int:
        """Most runs a grasp may drop and still hold robustly (hold rate at least `min_hold_rate`)."""
        return self.runs - next(h for h in range(self.runs + 1) if h / self.runs >= self.min_hold_rate)

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError(f"runs must be at least 1, got {self.runs}")
        if not self.vhacd_variants or not self.crop_variants or not self.solver_iterations:
            raise ValueError("vhacd_variants, crop_variants and solver_iterations must each name at least one value")
        if not 0.0 <= self.min_hold_rate <= 1.0:
            raise ValueError(f"min_hold_rate must lie in [0, 1], got {self.min_hold_rate}")


@dataclasses.dataclass(frozen=True)
class Perturbation:
    """One perturbed run: which decomposition, hand mesh and solver, and the object's start pose."""

    vhacd_index: int
    """Index into `PerturbConfig.vhacd_variants`."""
    crop_index: int
    """Index into `PerturbConfig.crop_variants`."""
    solver_iterations: int
    """Constraint-solver iterations."""
    shift_m: tuple[float, float, float]
    """Shift of the object's start position (object frame), metres."""
    quat_xyzw: tuple[float, float, float, float]
    """Rotation of the object about its centre at the start."""


@dataclasses.dataclass(frozen=True)
class RobustSD:
    """Per-grasp results of the robust test."""

    sd_runs_cm: Float[np.ndarray, "num_grasps runs"]
    """Displacement of every perturbed run, cm; NaN for runs skipped by the early stop."""
    hold_rate: Float[np.ndarray, " num_grasps"]
    """Share of the runs with SD below 2 cm (skipped runs count as drops)."""
    sd_median_cm: Float[np.ndarray, " num_grasps"]
    """Median displacement of the runs made, cm."""
    runs_made: Int[np.ndarray, " num_grasps"]
    """Runs actually simulated (`runs` unless stopped early)."""


def draw_perturbations(cfg: PerturbConfig = PerturbConfig()) -> list[Perturbation]:
    """The ``cfg.runs`` perturbations of ``cfg.seed`` (deterministic)."""
    rng = np.random.default_rng(cfg.seed)
    nv, nc = len(cfg.vhacd_variants), len(cfg.crop_variants)
    out = []
    for i in range(cfg.runs):
        direction = rng.normal(size=3)
        direction /= max(float(np.linalg.norm(direction)), 1e-12)
        shift = direction * cfg.max_shift_m * rng.uniform()
        axis = rng.normal(size=3)
        axis /= max(float(np.linalg.norm(axis)), 1e-12)
        quat = Rotation.from_rotvec(axis * cfg.max_tilt_rad * rng.uniform()).as_quat()  # x, y, z, w
        iters = int(cfg.solver_iterations[int(rng.integers(len(cfg.solver_iterations)))])
        out.append(Perturbation(
            vhacd_index=i % nv, crop_index=(i // nv) % nc, solver_iterations=iters,
            shift_m=tuple(float(v) for v in shift), quat_xyzw=tuple(float(v) for v in quat),
        ))  # fmt: skip
    return out


def prepare_variants(
    obj: MeshLike | PreparedObject, sim: SimConfig = _SIM, perturb: PerturbConfig = PerturbConfig()
) -> list[PreparedObject]:
    """One prepared object per decomposition of ``perturb.vhacd_variants`` (cached on disk)."""
    if isinstance(obj, PreparedObject):
        obj = (obj.vertices, obj.faces)
    return [prepare_object(obj, dataclasses.replace(sim, vhacd=v)) for v in perturb.vhacd_variants]


def _grasp_runs(
    variants: list[PreparedObject],
    hand_verts: np.ndarray,
    faces_by_crop: list[np.ndarray],
    sim: SimConfig,
    perturbations: list[Perturbation],
    early_stop_runs: int,
    early_stop_sd_cm: float,
    max_drops: int | None = None,
) -> np.ndarray:
    """Every run of one grasp (NaN after an early stop, or once more than ``max_drops`` runs dropped it), cm."""
    out = np.full(len(perturbations), np.nan)
    drops = 0
    for i, pt in enumerate(perturbations):
        cfg = dataclasses.replace(sim, solver_iterations=pt.solver_iterations)
        out[i] = simulate_prepared(variants[pt.vhacd_index], hand_verts, faces_by_crop[pt.crop_index], cfg,
                                   pt.shift_m, pt.quat_xyzw)  # fmt: skip
        if early_stop_runs and i + 1 == early_stop_runs and np.all(out[: i + 1] > early_stop_sd_cm):
            break
        drops += not out[i] < MAX_SD_CM  # the hold test of _summarise
        if max_drops is not None and drops > max_drops:
            break
    return out


def _worker(args: tuple) -> np.ndarray:
    """Pool entry point (module level, so it pickles under ``spawn``)."""
    return _grasp_runs(*args)


def _summarise(runs: np.ndarray, perturb: PerturbConfig) -> RobustSD:
    made = np.isfinite(runs)
    held = np.where(made, runs < MAX_SD_CM, False)
    med = np.array([np.median(r[m]) if m.any() else np.nan for r, m in zip(runs, made)], dtype=np.float64)
    return RobustSD(sd_runs_cm=runs, hold_rate=held.sum(axis=1) / perturb.runs, sd_median_cm=med,
                    runs_made=made.sum(axis=1).astype(np.int64))  # fmt: skip


@dataclasses.dataclass(frozen=True)
class RobustJob:
    """The grasps of one object to judge: its prepared decompositions, the hands and the base settings."""

    variants: list[PreparedObject] | None
    """The object's decompositions (:func:`prepare_variants`); None when V-HACD failed (every run fails)."""
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"]
    """Posed hands in the object frame, metres."""
    hand_faces: Int[np.ndarray, "num_faces 3"]
    """Hand faces shared by the hands."""
    sim: SimConfig = _SIM
    """Base settings (gravity direction, friction, mass, steps)."""


def robust_batch(
    jobs: list[RobustJob], perturb: PerturbConfig = PerturbConfig(), workers: int = 0, progress: bool = False
) -> list[RobustSD]:
    """Judge the grasps of several objects in one worker pool (one task per grasp); one result per job."""
    perts = draw_perturbations(perturb)
    max_drops = perturb.max_drops if perturb.stop_when_decided else None
    tasks: list[Any] = []
    for job in jobs:
        hv, hf = as_float64(job.hand_verts), as_int64(job.hand_faces)
        if hv.ndim != 3 or hv.shape[-1] != 3:
            raise ValueError(f"hand_verts must be (num_grasps, num_verts, 3), got {hv.shape}")
        if job.variants is None or not len(hv):
            continue
        base = job.variants[0]
        crops = {c: crop_hand_faces(base.vertices, base.faces, hv, hf, c) if c is not None else [hf] * len(hv)
                 for c in set(perturb.crop_variants)}  # fmt: skip
        tasks += [(job.variants, hv[g], [crops[c][g] for c in perturb.crop_variants], job.sim, perts,
                   perturb.early_stop_runs, perturb.early_stop_sd_cm, max_drops) for g in range(len(hv))]  # fmt: skip
    if workers <= 1 or len(tasks) <= 1:
        rows = [_grasp_runs(*t) for t in tqdm(tasks, disable=not progress, desc="robust SD")]
    else:
        it = process_map(_worker, tasks, min(workers, len(tasks)))
        rows = list(tqdm(it, total=len(tasks), disable=not progress, desc="robust SD"))
    out, it = [], iter(rows)
    for job in jobs:
        k = len(job.hand_verts)
        if job.variants is None or not k:
            runs = np.full((k, perturb.runs), float(job.sim.failure_cm))
        else:
            runs = np.stack([next(it) for _ in range(k)])
        out.append(_summarise(runs, perturb))
    return out


def prepare_or_none(
    obj: MeshLike | PreparedObject, sim: SimConfig = _SIM, perturb: PerturbConfig = PerturbConfig()
) -> list[PreparedObject] | None:
    """:func:`prepare_variants`, or None (logged) when V-HACD fails: then every run reports ``sim.failure_cm``."""
    try:
        return prepare_variants(obj, sim, perturb)
    except MissingExtraError:  # not a bad mesh: the user must install the extra
        raise
    except Exception as err:
        logger.warning("V-HACD failed (%s: %s); every run reports %.3g cm", type(err).__name__, err, sim.failure_cm)
        return None


def robust_displacements(
    obj: MeshLike | PreparedObject,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    sim: SimConfig = _SIM,
    perturb: PerturbConfig = PerturbConfig(),
    workers: int = 0,
    progress: bool = False,
    variants: list[PreparedObject] | None = None,
) -> RobustSD:
    """Simulate every grasp of one object under the perturbation set and summarise each grasp.

    Args:
        obj: The object in its own frame, metres (``ObjectMesh``, ``(vertices, faces)`` or ``PreparedObject``).
        hand_verts: Posed hands in the object frame, metres.
        hand_faces: Hand faces shared by all hands.
        sim: The base settings (gravity direction, friction, mass, steps); the perturbations replace its
            decomposition, hand cropping and solver iterations.
        perturb: The perturbation set.
        workers: Worker processes over grasps (``spawn``); 0 or 1 runs in this process.
        progress: Show a tqdm progress bar.
        variants: The prepared decompositions, when the caller has them (:func:`prepare_variants`).

    Returns:
        The per-run displacements and per-grasp hold rates and medians.
    """
    hv = as_float64(hand_verts)
    if variants is None and len(hv):
        variants = prepare_or_none(obj, sim, perturb)
    job = RobustJob(variants, hv, as_int64(hand_faces), sim)
    return robust_batch([job], perturb, workers, progress)[0]
