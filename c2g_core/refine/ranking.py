"""Ranking made grasps without the simulation (not in the paper).

A grasp passes the evaluation when its penetration volume is under 5 cm³ and the object stays put in the
simulation. Neither the volume alone nor the grip loss alone (``c2g_core.losses.grip``) predicts that well: hands
that penetrate deeply often balance their contacts, and hands pushed out of the object often slip. Ranked by the
volume bound first and the grip loss second, the best of several refined hands hold far more often (README,
"Refinement settings": keeping the best 8 of 32 PAP hands per object gives 52.5 % GSR on val against 25.8 % for
8 unranked ones). :meth:`c2g_core.pipeline.GraspEngine.synthesize` uses it when asked for more candidates than
grasps.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import torch
from jaxtyping import Float, Int

from c2g_core.geometry.objects import ObjectMesh
from c2g_core.hand.model import HandModel
from c2g_core.losses.grip import grip_loss
from c2g_core.metrics.penetration import PenetrationConfig, measure_penetration
from c2g_core.metrics.success import MAX_VOL_CM3


@dataclasses.dataclass(frozen=True)
class RankConfig:
    """How made grasps are ranked."""

    vol_bound_cm3: float = MAX_VOL_CM3
    """Hands whose penetration volume is at or over this rank after every hand under it (the GSR's bound)."""
    penetration: PenetrationConfig = PenetrationConfig()
    """Volume metric settings (the evaluation's)."""


class GraspScores(NamedTuple):
    """Simulation-free scores of ``num_grasps`` hands of one object."""

    vol_cm3: Float[np.ndarray, " num_grasps"]
    """Penetration volume (shell voxels, the evaluation's metric), cm³."""
    grip: Float[np.ndarray, " num_grasps"]
    """Grip loss against the object's sampled points (0: balanced contacts)."""


def score_grasps(
    hand: HandModel, obj: ObjectMesh, hand_verts: Float[np.ndarray, "num_grasps num_verts 3"],
    cfg: RankConfig = RankConfig(),
) -> GraspScores:  # fmt: skip
    """Penetration volume and grip loss of each hand (object frame, metres)."""
    verts = np.asarray(hand_verts, dtype=np.float32)
    pen = measure_penetration(obj, verts, hand.faces.numpy(), cfg.penetration)
    k = len(verts)
    points = torch.as_tensor(np.array(obj.points, dtype=np.float32))[None].expand(k, -1, -1)
    normals = torch.as_tensor(np.array(obj.normals, dtype=np.float32))[None].expand(k, -1, -1)
    with torch.no_grad():
        grip = grip_loss(points, normals, torch.as_tensor(verts), hand.prior_ids, fast_search=True)
    return GraspScores(vol_cm3=pen.vol_cm3, grip=grip.numpy().astype(np.float64))


def rank_grasps(scores: GraspScores, cfg: RankConfig = RankConfig()) -> Int[np.ndarray, " num_grasps"]:
    """Indices of the hands, best first: under the volume bound before over it, then by grip loss, then by index."""
    over = np.asarray(scores.vol_cm3) >= cfg.vol_bound_cm3
    return np.lexsort((np.arange(len(over)), np.asarray(scores.grip), over))
