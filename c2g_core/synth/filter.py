"""Physics filter of C2G-Synth: keep grasps that hold whichever way gravity points (glue over ``c2g_core.metrics``).

A static hand in a single fixed gravity direction rewards cradles (the object resting on a palm under it), so the
paper-style SD test (35 steps, gravity −z, peer settings) is paired with direction-free and adversarial checks
(docs/dataset_card.md). A candidate is kept when, in this order (cheapest first, the first failure is its reject
reason):

1. ``contact``: the thumb and at least one other part touch the object;
2. ``cradle``: the palm does not face up under the object (palm normal · +z ≤ ``cradle_max_up``);
3. ``penetration``: shell-voxel volume ≤ ``max_vol_cm3`` and depth ≤ ``max_depth_cm``;
4. ``epsilon``: the Ferrari–Canny ε of the per-segment contacts ≥ ``min_eps`` (force closure, direction-free);
5. ``sd``: SD(−z) ≤ ``max_sd_cm``;
6. ``sd_palm``: SD with gravity pulling the object out of the palm (along the palm normal) ≤ ``max_sd_cm``.

With ``robust_runs > 0`` tests 5 and 6 are the robust test instead (:mod:`c2g_core.metrics.robust`): the grasp must
hold (SD < ``max_sd_cm``) in at least ``min_hold_rate`` of ``robust_runs`` perturbed simulations, with gravity −z
and then palm-out; the canonical single run is still recorded as ``sd_cm``. 0 (the default) is the single-run
filter that made the shards of ``c2g-synth-1``; their hold rates are added afterwards (:mod:`c2g_core.synth.rejudge`).

Kept grasps also get the number of the six axis gravity directions under which the 35-step SD stays below
``max_sd_cm`` (recorded, not filtered on: a static, non-squeezing hand rarely holds in all six).
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import torch
import trimesh

from c2g_core import metrics
from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.hand.model import HandModel
from c2g_core.hand.topology import THUMB

DEFAULT_SIM = metrics.SimConfig()
"""Peer simulation settings (gravity is set per test)."""

REJECT_REASONS: tuple[str, ...] = ("kept", "contact", "cradle", "penetration", "epsilon", "sd", "sd_palm")
"""Reject codes in test order (0 = kept)."""


@dataclasses.dataclass(frozen=True)
class FilterConfig:
    """Thresholds of the physics filter."""

    max_vol_cm3: float = 2.5
    """Largest shell-voxel penetration volume (peer convention, 0.5 cm voxels), cm³."""
    max_depth_cm: float = 0.6
    """Largest penetration depth of a hand vertex, cm."""
    min_eps: float | None = None
    """Smallest Ferrari–Canny ε (μ 0.5, 8-edge cones, per-segment contacts within 4 mm); None records ε
    without filtering on it."""
    max_sd_cm: float = 2.0
    """Largest simulation displacement (35 steps, peer settings), cm; the paper's success bar."""
    cradle_max_up: float = 0.5
    """Reject hands whose palm normal has a +z component above this (palm under the object, facing up)."""
    palm_out_test: bool = True
    """Also require SD ≤ `max_sd_cm` with gravity along the palm normal (pulling the object out of the palm)."""
    axis_test: bool = True
    """Record for kept grasps how many of the six axis gravity directions hold (not a filter)."""
    contact_threshold_m: float = 0.004
    """Contact distance of the ε contacts, metres."""
    friction: float = 0.5
    """Friction coefficient of the ε friction cones."""
    robust_runs: int = 0
    """Perturbed simulations of the robust SD tests (0: the single-run tests)."""
    robust_seed: int = 0
    """Seed of the robust tests' perturbation set."""
    min_hold_rate: float = 0.75
    """Hold rate a grasp needs in each robust SD test (with `robust_runs > 0`)."""


class FilterResult(NamedTuple):
    """Per-candidate filter outcome (NaN where a test was not reached)."""

    reason: np.ndarray  # (B,) int, index into REJECT_REASONS (0 kept)
    vol_cm3: np.ndarray
    vol_filled_cm3: np.ndarray
    depth_cm: np.ndarray
    eps: np.ndarray
    sd_cm: np.ndarray
    sd_palm_cm: np.ndarray
    dirs_held: np.ndarray  # (B,) int, -1 where not measured
    palm_up: np.ndarray  # (B,) palm normal · +z
    hold_rate: np.ndarray  # (B,) robust −z hold rate (NaN where not run)
    hold_rate_palm: np.ndarray  # (B,) robust palm-out hold rate
    sd_median_cm: np.ndarray  # (B,) median −z displacement of the robust runs


def segment_labels(hand: HandModel) -> np.ndarray:
    """Per-vertex segment labels (dominant skinning joint, 16 segments) for per-segment ε contacts."""
    return hand.weights.argmax(dim=1).numpy()


def palm_normals(global_orient: torch.Tensor, palmar_rest: torch.Tensor) -> np.ndarray:
    """(B, 3) posed palm normals (out of the palm) from the global rotation."""
    return (axis_angle_to_matrix(global_orient) @ palmar_rest[:, None].to(global_orient))[..., 0].numpy()


def robust_hold_rates(
    obj: tuple[np.ndarray, np.ndarray],
    vertices: np.ndarray,
    faces: np.ndarray,
    palm_dirs: np.ndarray,
    perturb: metrics.PerturbConfig,
    min_hold_rate: float,
    palm_out: bool = True,
    sim: metrics.SimConfig = DEFAULT_SIM,
    variants: list[metrics.PreparedObject] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The filter's two SD tests done robustly: gravity −z for every hand, then gravity along the palm normal
    (pulling the object out of the palm) for the hands whose −z hold rate is at least ``min_hold_rate``.

    Args:
        obj: The object (vertices, faces), metres.
        vertices: (B, V, 3) posed hands.
        faces: Hand faces.
        palm_dirs: (B, 3) posed palm normals.
        perturb: The perturbation set.
        min_hold_rate: −z hold rate a hand needs before its palm-out test runs.
        palm_out: Run the palm-out test at all.
        sim: Base simulation settings (gravity is set per test).
        variants: The object's prepared decompositions, when the caller has them.

    Returns:
        ``(hold_rate, hold_rate_palm, sd_median_cm)``, each (B,); ``hold_rate_palm`` is NaN where not run.
    """
    variants = variants if variants is not None else metrics.prepare_variants(obj, sim, perturb)
    down = dataclasses.replace(sim, gravity_dir=(0.0, 0.0, -1.0), strict=False)
    rob = metrics.robust_displacements(obj, vertices, faces, down, perturb, variants=variants)
    palm = np.full(len(vertices), np.nan)
    if palm_out:
        for g in np.nonzero(rob.hold_rate >= min_hold_rate)[0]:
            out = dataclasses.replace(down, gravity_dir=tuple(float(v) for v in palm_dirs[g]))
            palm[g] = metrics.robust_displacements(obj, vertices[g : g + 1], faces, out, perturb,
                                                   variants=variants).hold_rate[0]  # fmt: skip
    return rob.hold_rate, palm, rob.sd_median_cm


def filter_grasps(
    mesh: trimesh.Trimesh,
    hand: HandModel,
    vertices: np.ndarray,
    touching: np.ndarray,
    palm_dirs: np.ndarray,
    cfg: FilterConfig = FilterConfig(),
    sim: metrics.SimConfig = DEFAULT_SIM,
) -> FilterResult:
    """Run the filter on ``B`` posed hands of one object (object frame, metres).

    Args:
        mesh: The object (centred, watertight).
        hand: The hand model (faces and labels).
        vertices: (B, V, 3) posed hands.
        touching: (B, 6) bool, part touches (palm, thumb, index, middle, ring, pinky).
        palm_dirs: (B, 3) posed palm normals.
        cfg: Thresholds.
        sim: Simulation settings (peer values; gravity is set per test).
    """
    b = vertices.shape[0]
    faces = hand.faces.numpy()
    obj = (np.asarray(mesh.vertices, dtype=np.float64), np.asarray(mesh.faces, dtype=np.int64))
    labels = segment_labels(hand)
    nan = lambda: np.full(b, np.nan)  # noqa: E731
    res = FilterResult(np.zeros(b, dtype=np.int64), nan(), nan(), nan(), nan(), nan(), nan(),
                       np.full(b, -1, dtype=np.int64), palm_dirs[:, 2].astype(np.float64),
                       nan(), nan(), nan())  # fmt: skip
    # The filter keeps only grasps that hold, so a grasp stops as soon as it cannot (the kept grasps' numbers are
    # those of the full set, and a shard regenerates byte for byte either way).
    perturb = metrics.PerturbConfig(runs=max(cfg.robust_runs, 1), seed=cfg.robust_seed,
                                    min_hold_rate=cfg.min_hold_rate, stop_when_decided=True)  # fmt: skip
    prepared, variants = None, None
    for k in range(b):
        others = touching[k].sum() - touching[k, THUMB]
        if not (touching[k, THUMB] and others >= 1):
            res.reason[k] = 1
            continue
        if palm_dirs[k, 2] > cfg.cradle_max_up:
            res.reason[k] = 2
            continue
        pen = metrics.measure_penetration(obj, vertices[k : k + 1], faces)
        res.vol_cm3[k], res.vol_filled_cm3[k], res.depth_cm[k] = pen.vol_cm3[0], pen.vol_filled_cm3[0], pen.depth_cm[0]
        if pen.vol_cm3[0] > cfg.max_vol_cm3 or pen.depth_cm[0] > cfg.max_depth_cm:
            res.reason[k] = 3
            continue
        c = metrics.grasp_contacts(obj, vertices[k], labels, cfg.contact_threshold_m)
        res.eps[k] = metrics.ferrari_canny_epsilon(c.points, c.normals, cfg.friction, 8, c.centre, c.radius)
        if cfg.min_eps is not None and res.eps[k] < cfg.min_eps:
            res.reason[k] = 4
            continue
        if prepared is None:
            prepared = metrics.prepare_object(obj, sim)
        down = dataclasses.replace(sim, gravity_dir=(0.0, 0.0, -1.0), strict=False)
        out = dataclasses.replace(down, gravity_dir=tuple(float(v) for v in palm_dirs[k]))
        res.sd_cm[k] = metrics.simulation_displacement(prepared, None, vertices[k], faces, down)
        robust = cfg.robust_runs > 0
        if robust:
            if variants is None:
                variants = metrics.prepare_variants(obj, sim, perturb)
            hold, palm, med = robust_hold_rates(obj, vertices[k : k + 1], faces, palm_dirs[k : k + 1], perturb,
                                                cfg.min_hold_rate, cfg.palm_out_test, sim, variants)  # fmt: skip
            res.hold_rate[k], res.hold_rate_palm[k], res.sd_median_cm[k] = hold[0], palm[0], med[0]
        if (res.hold_rate[k] < cfg.min_hold_rate) if robust else (res.sd_cm[k] > cfg.max_sd_cm):
            res.reason[k] = 5
            continue
        if cfg.palm_out_test:
            res.sd_palm_cm[k] = metrics.simulation_displacement(prepared, None, vertices[k], faces, out)
            if (res.hold_rate_palm[k] < cfg.min_hold_rate) if robust else (res.sd_palm_cm[k] > cfg.max_sd_cm):
                res.reason[k] = 6
                continue
        if cfg.axis_test:
            held = 0
            for d in metrics.AXIS_DIRECTIONS:
                sd = metrics.simulation_displacement(prepared, None, vertices[k], faces,
                                                     dataclasses.replace(down, gravity_dir=d))
                held += int(sd <= cfg.max_sd_cm)
            res.dirs_held[k] = held
    return res
