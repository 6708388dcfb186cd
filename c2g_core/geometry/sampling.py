"""Area-weighted, seeded surface sampling of triangle meshes (numpy).

Points are drawn uniformly over the surface area: a face is picked with probability proportional
to its area, then a point is drawn uniformly inside it with the square-root barycentric trick.
Each point carries the (unit) normal of the face it lies on, so for an outward-wound mesh the
normals point outward. The same seed always gives the same samples.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from jaxtyping import Float, Int


class SurfaceSamples(NamedTuple):
    """Points sampled on a mesh surface."""

    points: Float[np.ndarray, "num_samples 3"]
    """Sample positions, in the mesh's frame and units."""
    normals: Float[np.ndarray, "num_samples 3"]
    """Unit normals of the faces the samples lie on (outward for an outward-wound mesh)."""
    face_idx: Int[np.ndarray, " num_samples"]
    """Index of the face each sample lies on."""


def face_areas_normals(
    vertices: Float[np.ndarray, "num_verts 3"], faces: Int[np.ndarray, "num_faces 3"]
) -> tuple[Float[np.ndarray, " num_faces"], Float[np.ndarray, "num_faces 3"]]:
    """Compute per-face areas and unit normals (right-hand rule on the face's vertex order).

    Args:
        vertices: Mesh vertices.
        faces: Triangle vertex indices.

    Returns:
        ``(areas, normals)``: areas in squared mesh units; unit normals (zero for degenerate faces).
    """
    tri = vertices[faces]  # (F, 3, 3)
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])  # (F, 3)
    norm = np.linalg.norm(cross, axis=-1)
    normals = np.where(norm[:, None] > 0, cross / np.maximum(norm, 1e-300)[:, None], 0.0)
    return 0.5 * norm, normals


def sample_surface_points(
    vertices: Float[np.ndarray, "num_verts 3"],
    faces: Int[np.ndarray, "num_faces 3"],
    num_samples: int,
    seed: int = 0,
) -> SurfaceSamples:
    """Sample points uniformly (area-weighted) on a triangle mesh, with face normals.

    Args:
        vertices: Mesh vertices (any frame and units; the samples share them).
        faces: Triangle vertex indices; the winding defines the normal direction.
        num_samples: Number of points to draw.
        seed: Seed of the ``numpy.random.default_rng`` generator; equal seeds give equal samples.

    Returns:
        The samples as float64 arrays (positions, unit normals, face indices).

    Raises:
        ValueError: If the mesh has no face with positive area or ``num_samples`` is negative.
    """
    if num_samples < 0:
        raise ValueError(f"num_samples must be >= 0, got {num_samples}")
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces, dtype=np.int64)
    areas, normals = face_areas_normals(vertices, faces)
    total = float(areas.sum())
    if not np.isfinite(total) or total <= 0.0:
        raise ValueError("cannot sample a mesh whose total surface area is zero")
    rng = np.random.default_rng(seed)
    cdf = np.cumsum(areas) / total
    face_idx = np.searchsorted(cdf, rng.random(num_samples), side="right")
    face_idx = np.minimum(face_idx, len(faces) - 1)  # guard against cdf[-1] < 1 by rounding
    r1, r2 = rng.random((2, num_samples))
    s1 = np.sqrt(r1)
    # Uniform point in a triangle: (1 - sqrt(r1)) a + sqrt(r1) (1 - r2) b + sqrt(r1) r2 c
    bary = np.stack([1.0 - s1, s1 * (1.0 - r2), s1 * r2], axis=-1)  # (N, 3)
    tri = vertices[faces[face_idx]]  # (N, 3, 3)
    points = np.einsum("nk,nkd->nd", bary, tri)
    return SurfaceSamples(points=points, normals=normals[face_idx], face_idx=face_idx)
