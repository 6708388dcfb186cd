"""Grasp success and the grasp success rate GSR (paper_notes §5.5).

A grasp succeeds iff its penetration volume is below ``max_vol_cm3`` (5 cm³) and its simulation
displacement below ``max_sd_cm`` (2 cm), the Contact2Grasp paper's definition (contact is not
required). GSR is the percentage of successful grasps.
"""

from __future__ import annotations

import numpy as np
from jaxtyping import Bool, Float

MAX_VOL_CM3 = 5.0
"""The paper's penetration-volume bound, cm³."""
MAX_SD_CM = 2.0
"""The paper's simulation-displacement bound, cm."""


def grasp_success(
    vol_cm3: Float[np.ndarray, " num_grasps"],
    sd_cm: Float[np.ndarray, " num_grasps"],
    max_vol_cm3: float = MAX_VOL_CM3,
    max_sd_cm: float = MAX_SD_CM,
) -> Bool[np.ndarray, " num_grasps"]:
    """Flag successful grasps: ``vol_cm3 < max_vol_cm3`` and ``sd_cm < max_sd_cm``.

    Args:
        vol_cm3: Penetration volumes, cm³ (e.g. ``PenetrationResult.vol_cm3``).
        sd_cm: Simulation displacements, cm.
        max_vol_cm3: Volume bound (exclusive), cm³.
        max_sd_cm: Displacement bound (exclusive), cm.

    Returns:
        True where the grasp succeeds.
    """
    vol = np.asarray(vol_cm3, dtype=np.float64)
    sd = np.asarray(sd_cm, dtype=np.float64)
    if vol.shape != sd.shape:
        raise ValueError(f"vol_cm3 {vol.shape} and sd_cm {sd.shape} differ in shape")
    return (vol < max_vol_cm3) & (sd < max_sd_cm)


def success_rate(
    vol_cm3: Float[np.ndarray, " num_grasps"],
    sd_cm: Float[np.ndarray, " num_grasps"],
    max_vol_cm3: float = MAX_VOL_CM3,
    max_sd_cm: float = MAX_SD_CM,
) -> float:
    """Return the grasp success rate GSR in percent (0 for no grasps).

    Args:
        vol_cm3: Penetration volumes, cm³.
        sd_cm: Simulation displacements, cm.
        max_vol_cm3: Volume bound (exclusive), cm³.
        max_sd_cm: Displacement bound (exclusive), cm.

    Returns:
        GSR, percent.
    """
    ok = grasp_success(vol_cm3, sd_cm, max_vol_cm3, max_sd_cm)
    return 100.0 * float(ok.mean()) if ok.size else 0.0
