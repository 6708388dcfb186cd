"""Hand–object penetration volume and depth, as the peer code measures them.

* **Volume** (GraspTTA / ObMan ``intersect_vox``): voxelise the object with trimesh at ``pitch``
  (0.5 cm), take the voxel centres, count those inside the closed hand mesh and multiply by
  ``pitch**3``. trimesh's ``voxelized`` gives *surface (shell)* voxels only, which is the peer
  convention (it under-estimates deep penetration); the filled solid (``.fill()``) is reported too.
  The peer code tests with ``hand_mesh.contains`` (ray parity); here only the voxel centres inside
  the hand's bounding box are tested, with point-cloud-utils' fast winding number (inside iff
  > 0.5), which agrees with ray parity on a closed mesh up to points lying on the surface.
* **Depth** (GraspTTA ``penetration.py``): the largest distance from a hand vertex inside the object
  to the object surface, 0 if no vertex is inside; computed with point-cloud-utils' exact signed
  distance (negative inside) instead of ray parity plus ``closest_point``.

Units: inputs in metres (object frame); volumes in cm³, depths in cm.
"""

from __future__ import annotations

import collections
import dataclasses
import logging
import threading
from typing import NamedTuple

import numpy as np
import point_cloud_utils as pcu
import torch
import trimesh
from jaxtyping import Float, Int

from c2g_core.errors import UserInputError
from c2g_core.geometry.distance import signed_distance
from c2g_core.metrics.arrays import MeshLike, as_float64, as_int64, mesh_arrays, mesh_key

logger = logging.getLogger(__name__)

_VOXEL_CACHE_SIZE = 64
_voxel_cache: collections.OrderedDict[str, ObjectVoxels] = collections.OrderedDict()
_voxel_lock = threading.Lock()


@dataclasses.dataclass(frozen=True)
class PenetrationConfig:
    """Settings of the penetration metrics."""

    pitch: float = 0.005
    """Voxel edge of the object voxelisation, metres (the peer code's 0.5 cm)."""
    winding_threshold: float = 0.5
    """A voxel centre is inside the hand iff the hand's winding number there exceeds this."""


@dataclasses.dataclass(frozen=True)
class ObjectVoxels:
    """An object prepared once for penetration queries (object frame, metres)."""

    vertices: Float[np.ndarray, "num_verts 3"]
    """Object mesh vertices, float64."""
    faces: Int[np.ndarray, "num_faces 3"]
    """Object mesh faces, int64."""
    pitch: float
    """Voxel edge, metres."""
    shell_points: Float[np.ndarray, "num_shell 3"]
    """Centres of the surface voxels (trimesh `mesh.voxelized(pitch).points`), the peer convention."""
    filled_points: Float[np.ndarray, "num_filled 3"]
    """Centres of the filled voxelisation (`.fill()`): shell plus interior voxels."""


class PenetrationResult(NamedTuple):
    """Penetration of ``num_grasps`` hands into one object."""

    vol_cm3: Float[np.ndarray, " num_grasps"]
    """Shell-voxel penetration volume (peer convention), cm³."""
    vol_filled_cm3: Float[np.ndarray, " num_grasps"]
    """Filled-voxel penetration volume, cm³."""
    depth_cm: Float[np.ndarray, " num_grasps"]
    """Largest depth of a hand vertex inside the object, cm (0 if none is inside)."""


MAX_VOXELS_PER_AXIS = 1000
"""Largest object extent the penetration metric voxelises, in voxels (5 m at the peer's 0.5 cm): a grid for a
hand-held object, never gigabytes for a file in the wrong units."""


class ObjectTooLargeError(UserInputError):
    """An object too large for the metrics' grids (most likely a file in other units)."""


def require_voxel_budget(vertices: Float[np.ndarray, "num_obj_verts 3"], pitch: float = 0.005) -> None:
    """Refuse an object whose voxel grid would exceed :data:`MAX_VOXELS_PER_AXIS` per axis (before any work).

    Raises:
        ObjectTooLargeError: With the object's size and a units hint.
    """
    v = np.asarray(vertices, dtype=np.float64)
    cells = float(np.max(np.ptp(v, axis=0))) / pitch if len(v) else 0.0
    if not np.isfinite(cells) or cells > MAX_VOXELS_PER_AXIS:
        raise ObjectTooLargeError(
            f"the object is {cells * pitch:.4g} m across, {cells:.0f} voxels of {pitch * 100:g} cm: the penetration "
            f"metric voxelises at most {MAX_VOXELS_PER_AXIS} per axis ({MAX_VOXELS_PER_AXIS * pitch:g} m); check the "
            "object's units (--units)")  # fmt: skip


def voxelize_object(obj: MeshLike | ObjectVoxels, pitch: float = 0.005) -> ObjectVoxels:
    """Voxelise an object with trimesh, cached in memory per mesh and pitch.

    Args:
        obj: The object (``ObjectMesh``, ``(vertices, faces)`` in metres, or an ``ObjectVoxels``,
            returned as is if its pitch matches).
        pitch: Voxel edge, metres.

    Returns:
        The shell and filled voxel centres with the mesh.
    """
    if isinstance(obj, ObjectVoxels):
        if abs(obj.pitch - pitch) <= 1e-12:
            return obj
        obj = (obj.vertices, obj.faces)
    vertices, faces = mesh_arrays(obj)
    require_voxel_budget(vertices, pitch)
    key = mesh_key(vertices, faces, f"vox:{pitch!r}")
    with _voxel_lock:
        hit = _voxel_cache.get(key)
        if hit is not None:
            _voxel_cache.move_to_end(key)
            return hit
    mesh = trimesh.Trimesh(vertices, faces, process=False)
    vox = mesh.voxelized(pitch)
    shell = np.asarray(vox.points, dtype=np.float64)
    filled = np.asarray(vox.copy().fill().points, dtype=np.float64)
    for arr in (vertices, faces, shell, filled):
        arr.setflags(write=False)
    result = ObjectVoxels(vertices=vertices, faces=faces, pitch=float(pitch), shell_points=shell, filled_points=filled)
    logger.debug("voxelised object: %d shell / %d filled voxels at %.4g m", len(shell), len(filled), pitch)
    with _voxel_lock:
        _voxel_cache[key] = result
        while len(_voxel_cache) > _VOXEL_CACHE_SIZE:
            _voxel_cache.popitem(last=False)
    return result


def count_points_inside(
    points: Float[np.ndarray, "num_points 3"],
    mesh_verts: Float[np.ndarray, "num_verts 3"],
    mesh_faces: Int[np.ndarray, "num_faces 3"],
    winding_threshold: float = 0.5,
) -> int:
    """Count points inside a closed mesh, testing only those in the mesh's bounding box.

    Args:
        points: Query points, metres.
        mesh_verts: Vertices of a closed, outward-wound mesh.
        mesh_faces: Its faces.
        winding_threshold: Inside iff the (fast) winding number exceeds this.

    Returns:
        The number of points inside.
    """
    lo, hi = mesh_verts.min(axis=0), mesh_verts.max(axis=0)
    in_box = np.all((points >= lo) & (points <= hi), axis=1)
    if not in_box.any():
        return 0
    candidates = np.ascontiguousarray(points[in_box])
    winding = pcu.triangle_soup_fast_winding_number(mesh_verts, mesh_faces, candidates)
    return int(np.count_nonzero(np.asarray(winding) > winding_threshold))


def penetration_volume(
    voxels: ObjectVoxels,
    hand_verts: Float[np.ndarray, "num_verts 3"],
    hand_faces: Int[np.ndarray, "num_faces 3"],
    winding_threshold: float = 0.5,
) -> tuple[float, float]:
    """Compute the shell and filled voxel penetration volumes of one hand, cm³.

    Args:
        voxels: The prepared object (see ``voxelize_object``).
        hand_verts: Posed hand vertices in the object frame, metres.
        hand_faces: Closed (watertight) hand faces.
        winding_threshold: Inside iff the hand's winding number exceeds this.

    Returns:
        ``(shell_cm3, filled_cm3)``: inside voxel count × pitch³, in cm³.
    """
    v, f = as_float64(hand_verts), as_int64(hand_faces)
    cell_cm3 = (voxels.pitch * 100.0) ** 3
    shell = count_points_inside(voxels.shell_points, v, f, winding_threshold)
    filled = count_points_inside(voxels.filled_points, v, f, winding_threshold)
    return shell * cell_cm3, filled * cell_cm3


def penetration_depth(
    obj: MeshLike | ObjectVoxels,
    hand_verts: Float[np.ndarray, "*batch num_verts 3"],
) -> Float[np.ndarray, "*batch"]:
    """Compute the largest depth of hand vertices inside the object, cm (0 where none is inside).

    Args:
        obj: The object, metres; it should be watertight for meaningful signs.
        hand_verts: Posed hand vertices in the object frame, metres; any leading batch shape.

    Returns:
        The maximum over vertices of ``max(0, -signed_distance)`` in cm, per hand.
    """
    vertices, faces = (obj.vertices, obj.faces) if isinstance(obj, ObjectVoxels) else mesh_arrays(obj)
    hv = as_float64(hand_verts)
    sdf, _, _ = signed_distance(hv.reshape(-1, 3), vertices, faces)
    depth = np.maximum(-np.asarray(sdf, dtype=np.float64), 0.0).reshape(hv.shape[:-1])
    return depth.max(axis=-1) * 100.0


def measure_penetration(
    obj: MeshLike | ObjectVoxels,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    hand_faces: Int[np.ndarray, "num_faces 3"] | torch.Tensor,
    cfg: PenetrationConfig = PenetrationConfig(),
) -> PenetrationResult:
    """Measure the penetration volume (shell and filled) and depth of several grasps of one object.

    Args:
        obj: The object (an ``ObjectMesh``, ``(vertices, faces)`` in metres, or a prepared
            ``ObjectVoxels``); voxelisation is cached per mesh and pitch.
        hand_verts: Posed hand vertices of ``num_grasps`` hands in the object frame, metres
            (numpy or torch).
        hand_faces: Closed, watertight hand faces (e.g. ``HandModel.faces``).
        cfg: Metric settings.

    Returns:
        Per-grasp volumes in cm³ and depths in cm.
    """
    hv = as_float64(hand_verts)
    if hv.ndim != 3 or hv.shape[-1] != 3:
        raise ValueError(f"hand_verts must be (num_grasps, num_verts, 3), got {hv.shape}")
    hf = as_int64(hand_faces)
    voxels = voxelize_object(obj, cfg.pitch)
    vols = np.array([penetration_volume(voxels, hv[k], hf, cfg.winding_threshold) for k in range(hv.shape[0])])
    vols = vols.reshape(hv.shape[0], 2)
    depth = penetration_depth(voxels, hv) if hv.shape[0] else np.zeros(0)
    return PenetrationResult(vol_cm3=vols[:, 0].copy(), vol_filled_cm3=vols[:, 1].copy(), depth_cm=depth)
