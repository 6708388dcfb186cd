"""Every per-grasp figure of the paper's tables for a few hands of one object: the check behind ``c2g check``,
``c2g generate --simulate`` and the viewer's "Check grasp".

A simulated check runs the paper's canonical single simulation (``sd_cm``, the paper's GSR) and the robust test of
:mod:`c2g_core.metrics.robust` (``hold_rate``, ``sd_median_cm``, E-GSR and R-GSR)."""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from jaxtyping import Bool, Float, Int

from c2g_core.metrics.arrays import MeshLike
from c2g_core.metrics.contact import grasps_in_contact
from c2g_core.metrics.penetration import PenetrationConfig, measure_penetration
from c2g_core.metrics.robust import PerturbConfig, prepare_variants, robust_displacements
from c2g_core.metrics.simulation import SimConfig, simulation_displacements
from c2g_core.metrics.success import (
    MAX_SD_CM,
    MAX_VOL_CM3,
    expected_success_rate,
    grasp_success,
    robust_success,
    robust_success_rate,
    success_rate,
)

_SIM, _PENETRATION, _PERTURB = SimConfig(), PenetrationConfig(), PerturbConfig()  # the evaluation's settings


@dataclasses.dataclass(frozen=True)
class GraspChecks:
    """Per-grasp metrics of ``num_grasps`` hands (the evaluation's definitions)."""

    vol_cm3: Float[np.ndarray, " num_grasps"]
    """Penetration volume (shell voxels inside the hand), cm³."""
    depth_cm: Float[np.ndarray, " num_grasps"]
    """Deepest hand vertex inside the object, cm."""
    in_contact: Bool[np.ndarray, " num_grasps"]
    """A hand vertex inside the object or within 5 mm of it."""
    sd_cm: Float[np.ndarray, " num_grasps"] | None = None
    """Simulation displacement of the canonical single run (pybullet, static hand, gravity −z of the object frame),
    cm; None when not simulated."""
    hold_rate: Float[np.ndarray, " num_grasps"] | None = None
    """Share of the perturbed simulations with SD < 2 cm; None when the robust test was not run."""
    sd_median_cm: Float[np.ndarray, " num_grasps"] | None = None
    """Median displacement of the perturbed simulations, cm; None when the robust test was not run."""
    runs: int = 0
    """Perturbed simulations per grasp (0 when the robust test was not run)."""
    min_hold_rate: float = 0.5
    """Hold rate at or above which a grasp holds robustly."""

    @property
    def success(self) -> Bool[np.ndarray, " num_grasps"] | None:
        """The paper's success rule on the canonical run, Vol < 5 cm³ and SD < 2 cm; None when not simulated."""
        return None if self.sd_cm is None else grasp_success(self.vol_cm3, self.sd_cm)

    @property
    def success_robust(self) -> Bool[np.ndarray, " num_grasps"] | None:
        """Vol < 5 cm³ and a hold rate of at least ``min_hold_rate``; None when the robust test was not run."""
        return None if self.hold_rate is None else robust_success(self.vol_cm3, self.hold_rate, self.min_hold_rate)

    @property
    def gsr_pct(self) -> float | None:
        """The paper's GSR of the set, percent; None when not simulated."""
        return None if self.sd_cm is None else success_rate(self.vol_cm3, self.sd_cm)

    @property
    def egsr_pct(self) -> float | None:
        """Expected GSR over the perturbations, percent; None when the robust test was not run."""
        return None if self.hold_rate is None else expected_success_rate(self.vol_cm3, self.hold_rate)

    @property
    def rgsr_pct(self) -> float | None:
        """Robust GSR, percent; None when the robust test was not run."""
        return None if self.hold_rate is None else robust_success_rate(self.vol_cm3, self.hold_rate,
                                                                       self.min_hold_rate)  # fmt: skip

    def record(self, i: int) -> dict:
        """The figures of grasp ``i`` as a JSON-ready dict (only what was measured)."""
        out: dict = {"vol_cm3": float(self.vol_cm3[i]), "depth_cm": float(self.depth_cm[i]),
                     "in_contact": bool(self.in_contact[i])}  # fmt: skip
        success, robust = self.success, self.success_robust
        if self.sd_cm is not None and success is not None:
            out |= {"sd_cm": float(self.sd_cm[i]), "success": bool(success[i])}
        if self.hold_rate is not None and self.sd_median_cm is not None and robust is not None:
            out |= {"hold_rate": float(self.hold_rate[i]), "sd_median_cm": float(self.sd_median_cm[i]),
                    "success_robust": bool(robust[i])}  # fmt: skip
        return out

    def summary(self) -> dict:
        """The set's rates as a JSON-ready dict (only what was measured)."""
        out: dict = {"num_grasps": len(self)}
        for name in ("gsr_pct", "egsr_pct", "rgsr_pct"):
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        if self.runs:
            out |= {"perturbed_runs": self.runs, "min_hold_rate": self.min_hold_rate}
        return out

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
        text = f"{text} · SD {self.sd_cm[i]:.2f} cm → " + (f"fails ({', '.join(why)})" if why else "holds")
        if self.hold_rate is None:
            return text
        held = int(round(self.hold_rate[i] * self.runs))
        return f"{text} · holds in {held} of {self.runs} perturbed simulations"


def check_grasps(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    simulate: bool = True,
    sim: SimConfig = _SIM,
    penetration: PenetrationConfig = _PENETRATION,
    workers: int = 0,
    robust: PerturbConfig | None = _PERTURB,
    progress: bool = False,
) -> GraspChecks:
    """Measure penetration, contact and (with ``simulate``) the simulation displacements of each hand.

    Args:
        obj: The object in its own frame, metres.
        hand_verts: Posed hands in the object frame, metres.
        hand_faces: The hand's closed faces.
        simulate: Run the canonical pybullet simulation and, unless ``robust`` is None, the perturbed ones.
        sim: Simulation settings of the canonical run (the evaluation's by default).
        penetration: Penetration-metric settings.
        workers: Simulation processes; 0 or 1 runs in this process.
        robust: The perturbation set of the robust test; None runs the canonical simulation only.
        progress: Show progress bars over the simulations.

    Returns:
        The per-grasp figures.
    """
    pen = measure_penetration(obj, hand_verts, hand_faces, penetration)
    checks = GraspChecks(vol_cm3=pen.vol_cm3, depth_cm=pen.depth_cm, in_contact=grasps_in_contact(obj, hand_verts))
    if not simulate:
        return checks
    variants = prepare_variants(obj, sim, robust) if robust is not None else None
    canonical = variants[0] if variants is not None and robust.vhacd_variants[0] == sim.vhacd else obj
    sd = simulation_displacements(canonical, hand_verts, hand_faces, sim, workers=workers, progress=progress)
    checks = dataclasses.replace(checks, sd_cm=np.asarray(sd, dtype=np.float64))
    if robust is None:
        return checks
    rob = robust_displacements(obj, hand_verts, hand_faces, sim, robust, workers=workers, progress=progress,
                               variants=variants)  # fmt: skip
    return dataclasses.replace(checks, hold_rate=rob.hold_rate, sd_median_cm=rob.sd_median_cm, runs=robust.runs,
                               min_hold_rate=robust.min_hold_rate)  # fmt: skip
