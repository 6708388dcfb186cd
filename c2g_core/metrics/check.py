"""Every per-grasp figure of the paper's tables for a few hands of one object: the check behind ``c2g generate
--simulate`` and the viewer's "Check grasp"."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from jaxtyping import Bool, Float, Int

from c2g_core.metrics._mesh import MeshLike
from c2g_core.metrics.contact import grasps_in_contact
from c2g_core.metrics.penetration import PenetrationConfig, measure_penetration
from c2g_core.metrics.simulation import SimConfig, simulation_displacements
from c2g_core.metrics.success import MAX_SD_CM, MAX_VOL_CM3, grasp_success

_SIM, _PENETRATION = SimConfig(), PenetrationConfig()  # the evaluation's settings


@dataclasses.dataclass(frozen=True)
class GraspChecks:
    """Per-grasp metrics of ``num_grasps`` hands (the evaluation's definitions)."""

    vol_cm3: Float[np.ndarray, " num_grasps"]
    """Penetration volume (shell voxels inside the hand), cm³."""
    depth_cm: Float[np.ndarray, " num_grasps"]
    """Deepest hand vertex inside the object, cm."""
    in_contact: Bool[np.ndarray, " num_grasps"]
    """A hand vertex inside the object or within 5 mm of it."""
    sd_cm: Float[np.ndarray, " num_grasps"] | None
    """Simulation displacement (pybullet, static hand, gravity −z of the object frame), cm; None when not simulated."""

    @property
    def success(self) -> Bool[np.ndarray, " num_grasps"] | None:
        """The paper's success rule, Vol < 5 cm³ and SD < 2 cm; None when not simulated."""
        return None if self.sd_cm is None else grasp_success(self.vol_cm3, self.sd_cm)

    def __len__(self) -> int:
        return int(len(self.vol_cm3))

    def describe(self, i: int = 0) -> str:
        """One line for grasp ``i``: the figures, and whether it holds by the paper's rule."""
        text = (f"Vol {self.vol_cm3[i]:.2f} cm³ · depth {self.depth_cm[i]:.2f} cm · "
                + ("touches" if self.in_contact[i] else "no contact"))  # fmt: skip
        if self.sd_cm is None:
            return text
        why = [f"Vol ≥ {MAX_VOL_CM3:g} cm³"] if self.vol_cm3[i] >= MAX_VOL_CM3 else []
        why += [f"SD ≥ {MAX_SD_CM:g} cm"] if self.sd_cm[i] >= MAX_SD_CM else []
        return f"{text} · SD {self.sd_cm[i]:.2f} cm → " + (f"fails ({', '.join(why)})" if why else "holds")


def check_grasps(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    simulate: bool = True,
    sim: SimConfig = _SIM,
    penetration: PenetrationConfig = _PENETRATION,
    workers: int = 0,
) -> GraspChecks:
    """Measure penetration, contact and (with ``simulate``) the simulation displacement of each hand.

    Args:
        obj: The object in its own frame, metres.
        hand_verts: Posed hands in the object frame, metres.
        hand_faces: The hand's closed faces.
        simulate: Run the pybullet simulation (0.25 s per hand on the mug after a one-off V-HACD of the object).
        sim: Simulation settings (the evaluation's by default).
        penetration: Penetration-metric settings.
        workers: Simulation processes; 0 or 1 runs in this process.

    Returns:
        The per-grasp figures.
    """
    pen = measure_penetration(obj, hand_verts, hand_faces, penetration)
    sd = simulation_displacements(obj, hand_verts, hand_faces, sim, workers=workers) if simulate else None
    return GraspChecks(vol_cm3=pen.vol_cm3, depth_cm=pen.depth_cm, in_contact=grasps_in_contact(obj, hand_verts),
                       sd_cm=None if sd is None else np.asarray(sd, dtype=np.float64))  # fmt: skip
