"""Private helpers shared by the metrics: array coercion and mesh cache keys."""

from __future__ import annotations

import hashlib

import numpy as np
import point_cloud_utils as pcu
import torch
from jaxtyping import Float, Int

from c2g_core.geometry.objects import ObjectMesh

MeshLike = ObjectMesh | tuple[Float[np.ndarray, "num_verts 3"], Int[np.ndarray, "num_faces 3"]]
"""An ``ObjectMesh`` or a ``(vertices, faces)`` pair in the object frame, metres."""


def as_float64(x: np.ndarray | torch.Tensor) -> np.ndarray:
    """Return a C-contiguous float64 copy-or-view of an array or (detached, CPU) tensor."""
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.ascontiguousarray(np.asarray(x, dtype=np.float64))


def as_int64(x: np.ndarray | torch.Tensor) -> np.ndarray:
    """Return a C-contiguous int64 array of an index array or tensor."""
    if isinstance(x, torch.Tensor):
        x = x.detach().cpu().numpy()
    return np.ascontiguousarray(np.asarray(x, dtype=np.int64))


def mesh_arrays(obj: MeshLike) -> tuple[np.ndarray, np.ndarray]:
    """Return plain contiguous ``(vertices float64, faces int64)`` of an object.

    point-cloud-utils misreads trimesh's ``TrackedArray`` and non-contiguous arrays, hence the copies.
    """
    vertices, faces = (obj.vertices, obj.faces) if isinstance(obj, ObjectMesh) else obj
    return as_float64(vertices), as_int64(faces)


def mesh_key(vertices: np.ndarray, faces: np.ndarray, extra: str = "") -> str:
    """Return a sha1 hex digest identifying a mesh (its float64/int64 bytes) plus ``extra``."""
    h = hashlib.sha1()
    h.update(as_float64(vertices).tobytes())
    h.update(as_int64(faces).tobytes())
    h.update(extra.encode())
    return h.hexdigest()


def signed_distance(
    points: Float[np.ndarray, "num_points 3"],
    vertices: Float[np.ndarray, "num_verts 3"],
    faces: Int[np.ndarray, "num_faces 3"],
) -> tuple[Float[np.ndarray, " num_points"], Int[np.ndarray, " num_points"], Float[np.ndarray, "num_points 3"]]:
    """Exact signed distance to a mesh (negative inside), with the closest face and point.

    point-cloud-utils finds the closest triangle and barycentric coordinates exactly and signs by
    the winding number, but the distance value it returns can be off by micrometres, so the
    magnitude is recomputed from the closest point.

    Args:
        points: Query points, metres.
        vertices: Mesh vertices (float64, contiguous).
        faces: Mesh faces (int64, contiguous).

    Returns:
        ``(signed distances, closest face ids, closest points)``.
    """
    p = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    if p.shape[0] == 0:
        return np.zeros(0), np.zeros(0, dtype=np.int64), np.zeros((0, 3))
    sdf, fid, bary = pcu.signed_distance_to_mesh(p, vertices, faces)
    fid = np.asarray(fid, dtype=np.int64)
    closest = (np.asarray(bary, dtype=np.float64)[:, :, None] * vertices[faces[fid]]).sum(axis=1)
    dist = np.linalg.norm(p - closest, axis=1)
    return np.where(np.asarray(sdf) < 0, -dist, dist), fid, closest
