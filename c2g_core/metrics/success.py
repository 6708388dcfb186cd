"""Grasp success and the grasp success rate GSR (the paper's GSR).

A grasp succeeds iff its penetration volume is below ``max_vol_cm3`` (5 cm³) and its simulation
displacement below ``max_sd_cm`` (2 cm), the Contact2Grasp paper's definition (contact is not
required). GSR is the percentage of successful grasps.

With the robust test (:mod:`c2g_core.metrics.robust`) each grasp also has a hold rate, the share of its perturbed
simulations with SD below 2 cm. E-GSR is the expected GSR over those perturbations (the mean hold rate, counting
grasps with ``vol ≥ 5 cm³`` as 0); R-GSR is the share of grasps with ``vol < 5 cm³`` and a hold rate at or above
a threshold (default 0.5).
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


def robust_success(
    vol_cm3: Float[np.ndarray, " num_grasps"],
    hold_rate: Float[np.ndarray, " num_grasps"],
    min_hold_rate: float = 0.5,
    max_vol_cm3: float = MAX_VOL_CM3,
) -> Bool[np.ndarray, " num_grasps"]:
    """Flag robustly successful grasps: ``vol_cm3 < max_vol_cm3`` and ``hold_rate ≥ min_hold_rate``."""
    vol = np.asarray(vol_cm3, dtype=np.float64)
    rate = np.asarray(hold_rate, dtype=np.float64)
    if vol.shape != rate.shape:
        raise ValueError(f"vol_cm3 {vol.shape} and hold_rate {rate.shape} differ in shape")
    return (vol < max_vol_cm3) & (rate >= min_hold_rate)


def expected_success_rate(
    vol_cm3: Float[np.ndarray, " num_grasps"],
    hold_rate: Float[np.ndarray, " num_grasps"],
    max_vol_cm3: float = MAX_VOL_CM3,
) -> float:
    """E-GSR in percent: the mean over grasps of the hold rate where ``vol_cm3 < max_vol_cm3``, else 0."""
    vol = np.asarray(vol_cm3, dtype=np.float64)
    rate = np.asarray(hold_rate, dtype=np.float64)
    if vol.shape != rate.shape:
        raise ValueError(f"vol_cm3 {vol.shape} and hold_rate {rate.shape} differ in shape")
    return 100.0 * float(np.where(vol < max_vol_cm3, rate, 0.0).mean()) if vol.size else 0.0


def robust_success_rate(
    vol_cm3: Float[np.ndarray, " num_grasps"],
    hold_rate: Float[np.ndarray, " num_grasps"],
    min_hold_rate: float = 0.5,
    max_vol_cm3: float = MAX_VOL_CM3,
) -> float:
    """R-GSR in percent: the share of grasps that :func:`robust_success` flags (0 for no grasps)."""
    ok = robust_success(vol_cm3, hold_rate, min_hold_rate, max_vol_cm3)
    return 100.0 * float(ok.mean()) if ok.size else 0.0
