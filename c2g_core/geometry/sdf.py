"""Signed distance grids of objects, queried by differentiable trilinear interpolation (torch).

Convention: signed distances are in metres and NEGATIVE inside the object (trimesh's
``proximity.signed_distance`` uses the opposite sign). ``SdfGrid.values[i, j, k]`` is the signed
distance at ``bbox_min + (i, j, k) * spacing``: the first tensor axis runs along x, the second
along y, the third along z, with samples on both box faces (``align_corners=True``).

Grids are built with point-cloud-utils (exact distances, fast-winding-number signs) over the
object's bounding box plus padding. Outside the grid box a query is clamped to the box and the
distance from the box is added, a continuous upper-bound-like extension.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
from pathlib import Path

import numpy as np
import torch
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.atomic import atomic_open
from c2g_core.geometry.distance import plain_mesh_arrays, signed_distance
from c2g_core.geometry.objects import ObjectMesh

logger = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class SdfGrid:
    """A regular grid of signed distances over an axis-aligned box, in the object frame."""

    values: Float[Tensor, "res_x res_y res_z"]
    """Signed distances in metres, negative inside; axis order x, y, z."""
    bbox_min: Float[Tensor, "3"]
    """Position of `values[0, 0, 0]`, metres, object frame."""
    bbox_max: Float[Tensor, "3"]
    """Position of `values[-1, -1, -1]`, metres, object frame."""

    @property
    def resolution(self) -> tuple[int, int, int]:
        """Number of samples along x, y, z."""
        r = self.values.shape
        return int(r[0]), int(r[1]), int(r[2])

    @property
    def spacing(self) -> Float[Tensor, "3"]:
        """Distance between neighbouring samples along x, y, z, metres."""
        res = torch.tensor(self.resolution, dtype=self.bbox_min.dtype, device=self.bbox_min.device)
        return (self.bbox_max - self.bbox_min) / (res - 1)

    def to(self, device: torch.device | str | None = None, dtype: torch.dtype | None = None) -> SdfGrid:
        """Return a copy on another device and/or dtype."""
        return SdfGrid(
            values=self.values.to(device=device, dtype=dtype),
            bbox_min=self.bbox_min.to(device=device, dtype=dtype),
            bbox_max=self.bbox_max.to(device=device, dtype=dtype),
        )

    def query(self, points: Float[Tensor, "*batch 3"], scale: float | Tensor = 1.0) -> Float[Tensor, "*batch"]:
        """Interpolate the signed distance at points, differentiably w.r.t. the points.

        Args:
            points: Query points in the object frame, metres.
            scale: Uniform scale ``s`` of the object (a float, or a tensor broadcastable to
                ``points.shape[:-1]``, e.g. ``(B, 1)`` for ``(B, P, 3)`` points); the scaled
                object's distance is ``s * sdf(x / s)``.

        Returns:
            Signed distances in metres, negative inside; in ``points``' dtype. Outside the grid
            box, the value at the nearest box point plus the distance to the box.
        """
        s = torch.as_tensor(scale, dtype=points.dtype, device=points.device)
        x = points / s[..., None]
        lo = self.bbox_min.to(points)
        hi = self.bbox_max.to(points)
        clamped = torch.minimum(torch.maximum(x, lo), hi)
        outside = torch.linalg.vector_norm(x - clamped, dim=-1)  # 0 inside the box
        u = 2.0 * (clamped - lo) / (hi - lo) - 1.0  # [-1, 1] per axis, (..., 3) as (x, y, z)
        # grid_sample's 5-D input is (N, C, D, H, W) and its grid's last axis is (W, H, D) order.
        # values is (x, y, z) = (D, H, W), so the grid coordinates are (z, y, x).
        grid = u.flip(-1).reshape(1, 1, 1, -1, 3)
        vol = self.values.to(points)[None, None]  # (1, 1, Rx, Ry, Rz)
        sampled = torch.nn.functional.grid_sample(
            vol, grid, mode="bilinear", padding_mode="border", align_corners=True
        )  # (1, 1, 1, 1, P)
        sdf = sampled.reshape(x.shape[:-1]) + outside
        return s * sdf


def signed_distance_exact(
    points: Float[np.ndarray, "num_points 3"],
    vertices: Float[np.ndarray, "num_verts 3"],
    faces: Int[np.ndarray, "num_faces 3"],
) -> Float[np.ndarray, " num_points"]:
    """Compute signed distances to a mesh with point-cloud-utils (negative inside, mesh units).

    Args:
        points: Query points in the mesh's frame.
        vertices: Mesh vertices (the mesh should be watertight for meaningful signs).
        faces: Triangle vertex indices.

    Returns:
        Signed distances, float64.
    """
    return signed_distance(points, vertices, faces, refine_magnitude=False)[0]


def build_sdf_grid(
    obj: ObjectMesh | tuple[Float[np.ndarray, "num_verts 3"], Int[np.ndarray, "num_faces 3"]],
    resolution: int = 64,
    padding: float = 0.03,
    cache_dir: Path | str | None = None,
) -> SdfGrid:
    """Sample an object's signed distance on a regular grid over its bounding box plus padding.

    Args:
        obj: An ``ObjectMesh`` or ``(vertices, faces)`` in the object frame, metres; it should be
            watertight.
        resolution: Samples per axis (the grid is ``resolution**3``, anisotropic for a
            non-cubic box).
        padding: Margin added on every side of the bounding box, metres.
        cache_dir: Optional folder for ``<sha1>.npz`` caches keyed by the mesh, resolution and
            padding (e.g. ``~/.cache/c2g/sdf``); None disables caching.

    Returns:
        The grid as float32 CPU tensors.
    """
    if resolution < 2:
        raise ValueError(f"resolution must be >= 2, got {resolution}")
    vertices, faces = (obj.vertices, obj.faces) if isinstance(obj, ObjectMesh) else obj
    v, f = plain_mesh_arrays(vertices, faces)
    lo = v.min(axis=0) - padding
    hi = v.max(axis=0) + padding
    cache_file = None
    if cache_dir is not None:
        key = hashlib.sha1(v.tobytes() + f.tobytes() + f"{resolution}:{padding!r}".encode()).hexdigest()
        cache_file = Path(cache_dir).expanduser() / f"{key}.npz"
        if cache_file.is_file():
            with np.load(cache_file) as data:
                logger.debug("SDF grid cache hit: %s", cache_file)
                return SdfGrid(
                    values=torch.from_numpy(data["values"]),
                    bbox_min=torch.from_numpy(data["bbox_min"]),
                    bbox_max=torch.from_numpy(data["bbox_max"]),
                )
    axes = [np.linspace(lo[d], hi[d], resolution) for d in range(3)]
    grid_pts = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)  # x slowest
    values = signed_distance_exact(grid_pts, v, f).reshape(resolution, resolution, resolution)
    values32 = values.astype(np.float32)
    lo32, hi32 = lo.astype(np.float32), hi.astype(np.float32)
    if cache_file is not None:
        with atomic_open(cache_file) as fh:
            np.savez(fh, values=values32, bbox_min=lo32, bbox_max=hi32)
    return SdfGrid(values=torch.from_numpy(values32), bbox_min=torch.from_numpy(lo32), bbox_max=torch.from_numpy(hi32))
