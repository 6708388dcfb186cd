"""Ranking made grasps, by a simulation-free proxy or in a few simulations (not in the paper).

A grasp passes the evaluation when its penetration volume is under 5 cm³ and the object stays put in the
simulation. Neither the volume alone nor the grip loss alone (``c2g_core.losses.grip``) predicts that well: hands
that penetrate deeply often balance their contacts, and hands pushed out of the object often slip. Ranked by the
volume bound first and the grip loss second, the best of several refined hands hold far more often (README,
"Refinement settings": keeping the best 8 of 32 PAP hands per object gives 52.5 % GSR on val against 25.8 % for
8 unranked ones). :meth:`c2g_core.pipeline.GraspEngine.synthesize` uses it when asked for more candidates than
grasps.

With ``RankConfig.by = "simulation"`` (what users get by default where pybullet is installed), the ranking also
simulates each hand under gravity a few times (:data:`RANK_PERTURB`: 4 perturbed pybullet runs, alternately with the
hand's collision mesh cropped to the object and with the whole hand, start poses drawn from a seed of their own)
and prefers the hands that hold in more of them.
Those runs are disjoint from the evaluation's canonical run and from its robust test (seed 0), so a grasp kept for
holding in them is not judged by the same noise it was chosen on.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.util
import logging
import os
from typing import Literal, NamedTuple

import numpy as np
import torch
from jaxtyping import Float, Int

from c2g_core.geometry.objects import ObjectMesh
from c2g_core.hand.model import HandModel
from c2g_core.losses.grip import grip_loss
from c2g_core.metrics.penetration import PenetrationConfig, measure_penetration
from c2g_core.metrics.robust import PerturbConfig, robust_displacements
from c2g_core.metrics.simulation import SimConfig, VhacdConfig
from c2g_core.metrics.success import MAX_VOL_CM3

RankBy = Literal["proxy", "simulation"]
"""``proxy``: the volume bound, then the grip loss (no simulation); ``simulation``: the volume bound, then the hold
rate in the runs of :data:`RANK_PERTURB`, then the grip loss."""

RankChoice = Literal["auto", "proxy", "simulation"]
"""A user's choice of :data:`RankBy`: ``auto`` is ``simulation`` where pybullet (the ``sim`` extra) is installed and
``proxy`` elsewhere."""

log = logging.getLogger(__name__)


def simulation_available() -> bool:
    """Whether pybullet, which a ``simulation`` ranking needs, can be imported (without importing it)."""
    return importlib.util.find_spec("pybullet") is not None


@functools.cache
def _warn_no_simulation() -> None:
    log.warning("pybullet is not installed, so the candidates are ranked without simulation (hands that hold less "
                "often): pip install -e '.[sim]' (or pybullet==3.2.7)")


def resolve_rank_by(choice: RankChoice) -> RankBy:
    """The ranking a :data:`RankChoice` stands for here (``auto`` warns once when it has to fall back to ``proxy``)."""
    if choice != "auto":
        return choice
    if simulation_available():
        return "simulation"
    _warn_no_simulation()
    return "proxy"


RANK_PERTURB = PerturbConfig(runs=4, seed=1000, vhacd_variants=(VhacdConfig(),), early_stop_runs=0)
"""The simulations a ``simulation`` ranking runs per hand: the peer decomposition (the canonical run's, so no second
V-HACD per object), the cropped and the whole hand mesh in turn, start poses and solver iterations of seed 1000 (the
evaluation's robust test draws seed 0). 4 runs rather than 2 (until 2026-12-22): 8 candidates per grasp ranked by 4
runs hold more often than by 2 (E-GSR, paired by object: val +2.7 points, +0.5 … +5.0; test +2.7, +1.7 … +3.8;
docs/results.md, "Four ranking runs"). The first runs of a seed are the same whatever ``runs`` is, so
``--rank-runs 2`` is the earlier ranking."""


@dataclasses.dataclass(frozen=True)
class RankConfig:
    """How made grasps are ranked."""

    vol_bound_cm3: float = MAX_VOL_CM3
    """Hands whose penetration volume is at or over this rank after every hand under it (the GSR's bound)."""
    penetration: PenetrationConfig = PenetrationConfig()
    """Volume metric settings (the evaluation's)."""
    by: RankBy = "proxy"
    """What ranks the hands under the volume bound (:data:`RankBy`)."""
    perturb: PerturbConfig = RANK_PERTURB
    """The runs of a ``simulation`` ranking."""
    sim: SimConfig = SimConfig()
    """Base simulation settings of a ``simulation`` ranking (the paper's: gravity −z, 35 steps, 1 kg)."""
    workers: int | None = 0
    """Worker processes for a ``simulation`` ranking (0 or 1: in this process). None: one per CPU core, at most
    MAX_AUTO_WORKERS, when at least MIN_POOL_HANDS hands are simulated, else in this process (a pool costs
    about 3 s to start; 64 hands rank in 12 s instead of 18 on 2 cores, the same scores). A pool spawns
    processes, so the calling script needs multiprocessing's ``if __name__ == "__main__":`` guard."""


MIN_POOL_HANDS = 16
"""Fewest simulated hands for which ``RankConfig.workers = None`` starts a worker pool."""
MAX_AUTO_WORKERS = 8
"""Most worker processes ``RankConfig.workers = None`` starts."""


def ranking_workers(cfg: RankConfig, num_hands: int) -> int:
    """Worker processes a ``simulation`` ranking of ``num_hands`` hands uses (:attr:`RankConfig.workers`)."""
    if cfg.workers is not None:
        return cfg.workers
    if num_hands < MIN_POOL_HANDS:
        return 0
    return min(MAX_AUTO_WORKERS, os.cpu_count() or 1)


class GraspScores(NamedTuple):
    """Simulation-free scores of ``num_grasps`` hands of one object."""

    vol_cm3: Float[np.ndarray, " num_grasps"]
    """Penetration volume (shell voxels, the evaluation's metric), cm³."""
    grip: Float[np.ndarray, " num_grasps"]
    """Grip loss against the object's sampled points (0: balanced contacts)."""
    hold_rate: Float[np.ndarray, " num_grasps"] | None = None
    """Share of the ranking's simulations that hold (SD < 2 cm); None for a ``proxy`` ranking."""


def score_grasps(
    hand: HandModel, obj: ObjectMesh, hand_verts: Float[np.ndarray, "num_grasps num_verts 3"],
    cfg: RankConfig = RankConfig(),
) -> GraspScores:  # fmt: skip
    """Penetration volume and grip loss of each hand (object frame, metres), and with ``cfg.by = "simulation"`` the
    hold rate in the ranking's simulations (hands at or over the volume bound are not simulated: they rank last)."""
    verts = np.asarray(hand_verts, dtype=np.float32)
    pen = measure_penetration(obj, verts, hand.faces.numpy(), cfg.penetration)
    k = len(verts)
    points = torch.as_tensor(np.array(obj.points, dtype=np.float32))[None].expand(k, -1, -1)
    normals = torch.as_tensor(np.array(obj.normals, dtype=np.float32))[None].expand(k, -1, -1)
    with torch.no_grad():
        grip = grip_loss(points, normals, torch.as_tensor(verts), hand.prior_ids, fast_search=True)
    hold = None
    if cfg.by == "simulation":
        hold = np.zeros(k)
        under = np.flatnonzero(np.asarray(pen.vol_cm3) < cfg.vol_bound_cm3)
        if len(under):
            runs = robust_displacements(obj, verts[under], hand.faces.numpy(), cfg.sim, cfg.perturb,
                                        ranking_workers(cfg, len(under)))  # fmt: skip
            hold[under] = runs.hold_rate
    return GraspScores(vol_cm3=pen.vol_cm3, grip=grip.numpy().astype(np.float64), hold_rate=hold)


def rank_grasps(scores: GraspScores, cfg: RankConfig = RankConfig()) -> Int[np.ndarray, " num_grasps"]:
    """Indices of the hands, best first: under the volume bound before over it, then (when simulated) by hold rate,
    then by grip loss, then by index."""
    over = np.asarray(scores.vol_cm3) >= cfg.vol_bound_cm3
    keys = [np.arange(len(over)), np.asarray(scores.grip)]
    if scores.hold_rate is not None:
        keys.append(-np.asarray(scores.hold_rate, dtype=np.float64))
    return np.lexsort((*keys, over))
