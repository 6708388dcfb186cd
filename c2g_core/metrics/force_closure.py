"""Ferrari–Canny grasp quality ε (the L1 / "minimum resisted wrench" metric) and contact extraction.

Wrench model (hard point contacts with Coulomb friction, optionally soft fingers):

* Each contact ``i`` at ``p_i`` with unit *inward* normal ``n_i`` (pointing into the object) gets
  a friction cone linearised by ``num_edges`` edges ``f_ij = n_i + μ (cos θ_j t1 + sin θ_j t2)``,
  ``θ_j = 2πj / num_edges``, with ``t1, t2`` an orthonormal tangent basis. Every edge has unit
  normal component, i.e. each contact applies at most unit normal force (the L1 bound of
  Ferrari & Canny 1992).
* The primitive wrench is ``w_ij = (f_ij, (p_i − c) × f_ij / L)``: torques are about the centre
  ``c`` and divided by a characteristic length ``L`` so forces and torques share units. By
  default ``c`` is the object's vertex mean (the simulated centre of mass) and ``L`` the object's
  radius (largest vertex distance from ``c``); without an object, ``c`` is the origin and ``L``
  the largest contact distance from it.
* ``torsion_m > 0`` adds soft-finger torsional friction: wrenches ``(n_i, ((p_i − c) × n_i ±
  torsion_m · n_i) / L)``. Hard point contacts cannot resist torque about the line through two
  contacts, so two hard contacts never give 6-D force closure; with torsion they can.

ε is the radius of the largest origin-centred ball inside the convex hull of all primitive
wrenches (scipy ``ConvexHull`` with Qhull's ``QJ`` joggle): the distance from the origin to the
nearest hull facet. It is 0 when the wrenches do not span 6-D or the origin is not strictly
inside the hull (no force closure); it is never negative.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import NamedTuple

import numpy as np
import torch
from jaxtyping import Float, Int
from scipy.spatial import ConvexHull, QhullError

from c2g_core.geometry.distance import signed_distance
from c2g_core.metrics.arrays import MeshLike, as_float64, as_int64, mesh_arrays

logger = logging.getLogger(__name__)

_RANK_TOL = 1e-9


@dataclasses.dataclass(frozen=True)
class ForceClosureConfig:
    """Settings of contact extraction and the Ferrari–Canny metric."""

    friction: float = 0.5
    """Coulomb friction coefficient μ of the linearised cones."""
    num_edges: int = 8
    """Edges per friction cone."""
    threshold_m: float = 0.004
    """A hand vertex is in contact if its signed distance to the object is at most this many metres (penetrating
    vertices included)."""
    torsion_m: float = 0.0
    """Soft-finger torsional friction moment per unit normal force, metres (0: hard contacts)."""


class GraspContacts(NamedTuple):
    """Contacts of one posed hand on an object (object frame, metres)."""

    points: Float[np.ndarray, "num_contacts 3"]
    """Contact points on the object surface (closest surface points of the contact vertices)."""
    normals: Float[np.ndarray, "num_contacts 3"]
    """Unit inward surface normals there (minus the outward face normal)."""
    labels: Int[np.ndarray, " num_contacts"]
    """Hand label (part or segment) of each contact."""
    vertex_ids: Int[np.ndarray, " num_contacts"]
    """Hand vertex of each contact."""
    distances: Float[np.ndarray, " num_contacts"]
    """Signed distance of that vertex to the object, metres (negative inside)."""
    centre: Float[np.ndarray, "3"]
    """Torque centre: the object's vertex mean."""
    radius: float
    """Characteristic length: largest object-vertex distance from `centre`, metres."""


def _tangent_basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Return unit tangents ``t1, t2`` (each ``(C, 3)``) with ``(t1, t2, n)`` right-handed."""
    helper = np.where(np.abs(n[:, :1]) < 0.9, np.array([[1.0, 0.0, 0.0]]), np.array([[0.0, 1.0, 0.0]]))
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(n, t1)
    return t1, t2


def contact_wrenches(
    points: Float[np.ndarray, "num_contacts 3"],
    normals: Float[np.ndarray, "num_contacts 3"],
    friction: float = 0.5,
    num_edges: int = 8,
    centre: Float[np.ndarray, "3"] | None = None,
    torque_length_m: float | None = None,
    torsion_m: float = 0.0,
) -> Float[np.ndarray, "num_wrenches 6"]:
    """Build the primitive wrenches of linearised friction cones (see the module docstring).

    Args:
        points: Contact points, metres.
        normals: Inward surface normals (normalised internally).
        friction: Friction coefficient μ ≥ 0.
        num_edges: Cone edges per contact (μ = 0 uses the normal alone).
        centre: Torque centre; the origin if None.
        torque_length_m: Characteristic length ``L``; the largest contact distance from ``centre``
            if None.
        torsion_m: Soft-finger torsional moment per unit normal force, metres.

    Returns:
        Wrenches ``(force, torque / L)``, one row per cone edge (and torsion primitive).
    """
    p = as_float64(points).reshape(-1, 3)
    n = as_float64(normals).reshape(-1, 3)
    n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    c = np.zeros(3) if centre is None else as_float64(centre).reshape(3)
    r = p - c
    length = float(np.linalg.norm(r, axis=1).max(initial=0.0)) if torque_length_m is None else float(torque_length_m)
    length = max(length, 1e-9)
    if friction > 0:
        t1, t2 = _tangent_basis(n)
        theta = 2.0 * np.pi * np.arange(num_edges) / num_edges
        forces = n[:, None] + friction * (
            np.cos(theta)[None, :, None] * t1[:, None] + np.sin(theta)[None, :, None] * t2[:, None]
        )  # (C, E, 3)
    else:
        forces = n[:, None]  # (C, 1, 3)
    torques = np.cross(r[:, None], forces)  # (C, E, 3)
    wrenches = [np.concatenate([forces, torques / length], axis=-1).reshape(-1, 6)]
    if torsion_m > 0:
        base = np.cross(r, n)
        for sign in (1.0, -1.0):
            wrenches.append(np.concatenate([n, (base + sign * torsion_m * n) / length], axis=-1))
    return np.concatenate(wrenches, axis=0)


def wrench_hull_epsilon(wrenches: Float[np.ndarray, "num_wrenches dim"]) -> float:
    """Return the distance from the origin to the nearest facet of the wrenches' convex hull.

    Args:
        wrenches: Primitive wrenches (any dimension ``d``; 6 for grasps).

    Returns:
        The distance if the origin is strictly inside the hull, else 0 (also when the wrenches
        span fewer than ``d`` dimensions, so the hull has no interior).
    """
    w = as_float64(wrenches)
    if w.ndim != 2 or w.shape[0] < w.shape[1] + 1:
        return 0.0
    sv = np.linalg.svd(w, compute_uv=False)
    if sv[-1] <= _RANK_TOL * max(float(sv[0]), 1e-300):
        return 0.0  # the wrenches span less than d dimensions: the origin cannot be interior
    try:
        hull = ConvexHull(w, qhull_options="QJ")
    except QhullError as err:
        logger.debug("Qhull failed on %d wrenches: %s", len(w), err)
        return 0.0
    # Facets satisfy normal · x + offset <= 0 inside, with unit normals: origin distance = -offset.
    return max(float((-hull.equations[:, -1]).min()), 0.0)


def ferrari_canny_epsilon(
    points: Float[np.ndarray, "num_contacts 3"],
    normals: Float[np.ndarray, "num_contacts 3"],
    friction: float = 0.5,
    num_edges: int = 8,
    centre: Float[np.ndarray, "3"] | None = None,
    torque_length_m: float | None = None,
    torsion_m: float = 0.0,
) -> float:
    """Compute the Ferrari–Canny ε of a set of contacts (0 without force closure).

    Args:
        points: Contact points on the object surface, metres.
        normals: Unit inward surface normals at the contacts.
        friction: Friction coefficient μ.
        num_edges: Edges per linearised friction cone.
        centre: Torque centre (e.g. ``GraspContacts.centre``); the origin if None.
        torque_length_m: Torque scale ``L`` (e.g. ``GraspContacts.radius``); the largest contact
            distance from ``centre`` if None.
        torsion_m: Soft-finger torsional moment per unit normal force, metres (0: hard contacts).

    Returns:
        The distance from the origin to the nearest facet of the wrench hull if the origin is
        strictly inside it, else 0. Dimensionless (forces per unit normal force, torques / L).
    """
    if len(points) == 0:
        return 0.0
    w = contact_wrenches(points, normals, friction, num_edges, centre, torque_length_m, torsion_m)
    return wrench_hull_epsilon(w)


def object_centre_radius(obj: MeshLike) -> tuple[Float[np.ndarray, "3"], float]:
    """Return the object's vertex mean and its largest vertex distance from it (metres)."""
    vertices, _ = mesh_arrays(obj)
    centre = vertices.mean(axis=0)
    return centre, float(np.linalg.norm(vertices - centre, axis=1).max())


def grasp_contacts(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_verts 3"] | torch.Tensor,
    labels: Int[np.ndarray, " num_verts"] | torch.Tensor,
    threshold_m: float = 0.004,
) -> GraspContacts:
    """Extract at most one contact per hand label (part or segment) from a posed hand.

    For each label, among its vertices whose signed distance to the object is at most
    ``threshold_m`` (penetrating ones included), the vertex closest to the surface (smallest
    ``|sdf|``) is the contact vertex; the contact point is its closest surface point and the
    normal minus the outward normal of that surface triangle.

    Args:
        obj: The object in the object frame, metres (watertight, outward winding).
        hand_verts: Posed hand vertices in the object frame, metres.
        labels: Per-vertex labels, e.g. ``HandModel.parts`` (6 parts) or a finer segmentation
            such as the argmax of the skinning weights (16 segments).
        threshold_m: Contact distance bound, metres.

    Returns:
        The contacts, ordered by label, with the object's torque centre and radius.
    """
    vertices, faces = mesh_arrays(obj)
    hv = as_float64(hand_verts).reshape(-1, 3)
    lab = as_int64(labels).reshape(-1)
    if lab.shape[0] != hv.shape[0]:
        raise ValueError(f"labels has {lab.shape[0]} entries for {hv.shape[0]} hand vertices")
    centre, radius = object_centre_radius((vertices, faces))
    sdf, fid, closest = signed_distance(hv, vertices, faces)
    close = sdf <= threshold_m
    ids: list[int] = []
    for label in np.unique(lab[close]):
        cand = np.nonzero(close & (lab == label))[0]
        ids.append(int(cand[np.argmin(np.abs(sdf[cand]))]))
    idx = np.asarray(ids, dtype=np.int64)
    tri = vertices[faces[fid[idx]]]  # (C, 3, 3)
    pts = closest[idx]
    outward = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    outward /= np.maximum(np.linalg.norm(outward, axis=1, keepdims=True), 1e-300)
    return GraspContacts(
        points=pts.reshape(-1, 3), normals=-outward.reshape(-1, 3), labels=lab[idx], vertex_ids=idx,
        distances=sdf[idx], centre=centre, radius=radius,
    )  # fmt: skip


def grasp_epsilons(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    labels: Int[np.ndarray, " num_verts"] | torch.Tensor,
    cfg: ForceClosureConfig = ForceClosureConfig(),
) -> Float[np.ndarray, " num_grasps"]:
    """Compute ε for several grasps of one object (contacts by ``grasp_contacts``).

    Args:
        obj: The object, metres.
        hand_verts: Posed hands in the object frame, metres.
        labels: Per-vertex hand labels (parts or segments).
        cfg: Friction, cone edges, contact threshold and torsion.

    Returns:
        ε per grasp (0 without force closure).
    """
    hv = as_float64(hand_verts)
    out = np.zeros(hv.shape[0])
    for k in range(hv.shape[0]):
        c = grasp_contacts(obj, hv[k], labels, cfg.threshold_m)
        out[k] = ferrari_canny_epsilon(
            c.points, c.normals, cfg.friction, cfg.num_edges, c.centre, c.radius, cfg.torsion_m
        )
    return out
