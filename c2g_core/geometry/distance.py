"""Exact signed distance from points to a triangle mesh (negative inside), the one implementation c2g uses.

point-cloud-utils finds the closest triangle and its barycentric coordinates exactly and signs by the fast winding
number. The distance value it returns can be off by micrometres, so by default the magnitude is recomputed from the
closest point (what the metrics need); ``refine_magnitude=False`` returns point-cloud-utils' value as it is (what the
SDF grids are built from).
"""

from __future__ import annotations

import numpy as np
import point_cloud_utils as pcu
from jaxtyping import Float, Int


def plain_mesh_arrays(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """C-contiguous float64 vertices and int64 faces (point-cloud-utils misreads trimesh's ``TrackedArray``)."""
    return np.array(vertices, dtype=np.float64, order="C"), np.array(faces, dtype=np.int64, order="C")


def signed_distance(
    points: Float[np.ndarray, "num_points 3"],
    vertices: Float[np.ndarray, "num_verts 3"],
    faces: Int[np.ndarray, "num_faces 3"],
    refine_magnitude: bool = True,
) -> tuple[Float[np.ndarray, " num_points"], Int[np.ndarray, " num_points"], Float[np.ndarray, "num_points 3"]]:
    """Signed distances of ``points`` to a mesh, with the closest face and the closest point.

    Args:
        points: Query points in the mesh's frame.
        vertices: Mesh vertices (the mesh should be watertight for meaningful signs).
        faces: Triangle vertex indices.
        refine_magnitude: Recompute the distance from the closest point (exact to rounding).

    Returns:
        ``(signed distances float64, closest face ids, closest points)``.
    """
    v, f = plain_mesh_arrays(vertices, faces)
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    sdf, fid, bary = pcu.signed_distance_to_mesh(p, v, f)
    fid = np.asarray(fid, dtype=np.int64)
    closest = (np.asarray(bary, dtype=np.float64)[:, :, None] * v[f[fid]]).sum(axis=1)
    if not refine_magnitude:
        return np.asarray(sdf, dtype=np.float64), fid, closest
    dist = np.linalg.norm(p - closest, axis=1)
    return np.where(np.asarray(sdf) < 0, -dist, dist), fid, closest
