"""Configuration of an evaluation run (``c2g eval``): which objects, which rows, how many grasps, which metrics."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Annotated, Literal

import tyro

from c2g_core.assets import ASSETS
from c2g_core.metrics.penetration import PenetrationConfig
from c2g_core.metrics.robust import DEFAULT_MIN_HOLD_RATE
from c2g_core.metrics.simulation import SimConfig
from c2g_core.networks.latent_prior import NEIGHBOUR_OBJECTS, LatentPrior
from c2g_core.pipeline import DEFAULT_RANK_RUNS, EngineConfig
from c2g_core.refine import RefineConfig

DEFAULT_GRASPS_ROOT = ASSETS / "data" / "grasps"
DEFAULT_CATALOG = ASSETS / "data" / "objects.json"
SPLITS = ("train", "val", "test")

RowKey = Literal["param2mesh", "wo-pap", "global", "pap", "pap-ranked", "pap-sim-ranked", "gt", "wo-pap-gt", "pap-gt"]
"""Keys of the built-in rows (:mod:`c2g_core.evaluation.rows`); rows registered by tools add their own keys."""
PAPER_ROWS: tuple[RowKey, ...] = ("param2mesh", "wo-pap", "global", "pap", "wo-pap-gt", "pap-gt", "gt")
"""The paper's rows (the default)."""


@dataclasses.dataclass(frozen=True)
class EvalConfig:
    """Evaluate the pipeline and its ablations on an object set."""

    objects: tuple[str, ...] = ("test",)
    """A C2G-Synth split (train/val/test; GT grasps from --grasps-root), a folder (the `c2g data export` layout,
    one <id>/object.obj + grasps.npz with GT grasps per object, or plain mesh files), or mesh files / bundled object
    names."""
    grasps_per_object: int = 16
    """Generated grasps K per object and row (and at most K GT grasps per object)."""
    out: Path = Path("out/eval")
    """Output folder: results.json, table.md, scatter_vol_sd.png, tsne_pose.png, poses.npz."""
    seed: int = 0
    """Seed of the latent samples, the object point samples and the GT subsets; fixed seed, same results."""
    workers: int = 0
    """Processes for the simulation: 0 = one per CPU core, 1 = in this process."""
    strict: bool = False
    """Strict SD: 1 s of gravity along each of the six axis directions, worst displacement."""
    limit_objects: int | None = None
    """Evaluate only the first N objects."""
    rows: tuple[RowKey | str, ...] = PAPER_ROWS
    """Rows to run (GT rows only on objects with GT grasps; param2mesh only with its weights). pap-ranked (not in
    the paper, not run by default) makes --candidates PAP hands per kept hand and keeps the best K,
    as `c2g generate --candidates` does; pap-sim-ranked does the same ranked in simulation (`--rank-by
    simulation`)."""
    candidates: int = 4
    """Hands made per kept hand in the pap-ranked and pap-sim-ranked rows."""
    rank_runs: int = DEFAULT_RANK_RUNS
    """Perturbed pybullet runs per hand in the pap-sim-ranked row's ranking (seed 1000, disjoint from the
    evaluation's runs; the user default's; 2 until 2026-12-22)."""
    prior: LatentPrior = "standard"
    """Where every row's latent codes come from: 'standard' z ~ N(0, I) (the paper), 'training-codes' (the
    posterior of a random training map), 'neighbours' (the posterior of a training map of one of the training
    objects most like the object) or 'learned' (the fitted p(z | object) beside the weights)."""
    neighbour_objects: int = NEIGHBOUR_OBJECTS
    """Training objects the 'neighbours' prior draws its maps from (the most similar first)."""
    refine: RefineConfig = RefineConfig()
    """Refinement of the PAP and global rows (Adam steps, lr, loss weights, selection); each row sets the mode."""
    units: Literal["m", "cm", "mm"] = "m"
    """Units of mesh files given by path."""
    grasps_root: Path = DEFAULT_GRASPS_ROOT
    """Root of the C2G-Synth grasp shards (<root>/<split>/shard_*.npz), for a split's GT grasps."""
    min_gt_grasps: int | None = None
    """GT rows use the objects with at least this many GT grasps; None: the split's grasp set (20 for val and
    test, 1 for train); 1 uses every GT grasp. The generated rows score every object of the split."""
    catalog: Path = DEFAULT_CATALOG
    """The C2G-Synth object catalog, for a split's objects."""
    tsne_objects: int = 4
    """Objects shown in tsne_pose.png (those with the most GT grasps first)."""
    tsne_max_per_set: int = 200
    """At most this many grasps per set (GT, each row) in one t-SNE panel."""
    tsne_successful_only: bool = True
    """Show only successful grasps in the t-SNE (the paper's Fig. 5), where at least 3 are left."""
    progress: bool = True
    """Show progress bars."""
    engine: Annotated[EngineConfig, tyro.conf.arg(name="")] = EngineConfig()
    """Weights and hand."""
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
