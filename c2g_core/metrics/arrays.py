"""Helpers shared by the metrics: array coercion, mesh arrays and mesh cache keys (the signed distance is
:func:`c2g_core.geometry.distance.signed_distance`)."""

from __future__ import annotations

import hashlib

import numpy as np
import torch
from jaxtyping import Float, Int

from c2g_core.geometry.objects import ObjectMesh

MeshLike = ObjectMesh | tuple[Float[np.ndarray, "num_obj_verts 3"], Int[np.ndarray, "num_obj_faces 3"]]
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
