"""Mesh building blocks for the procedural objects.

Revolved profiles, rounded boxes, swept tubes and manifold3d booleans. Every function returns
a closed, outward-oriented ``trimesh.Trimesh`` in metres (or points for helpers) and is
deterministic in its inputs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np
import trimesh

from c2g_core.geometry.repair import manifold_union


def orient_outward(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Flip the winding of a closed mesh whose signed volume is negative."""
    if mesh.volume < 0.0:
        mesh.invert()
    return mesh


def revolve_profile(profile_rz: Sequence[Sequence[float]] | np.ndarray, sections: int) -> trimesh.Trimesh:
    """Revolve a (radius, height) polyline about +z into a closed solid.

    Args:
        profile_rz: (N, 2) points in metres; the first and last point must lie on the axis
            (radius 0) so that the surface closes.
        sections: Number of angular segments.

    Returns:
        A watertight, outward-oriented mesh.
    """
    profile = np.asarray(profile_rz, dtype=np.float64)
    assert profile[0, 0] == 0.0 and profile[-1, 0] == 0.0, "profile must start and end on axis"
    mesh = trimesh.creation.revolve(profile, sections=sections)
    return orient_outward(mesh)


def ellipsoid_points(radii: Sequence[float] | np.ndarray, num_lat: int = 6, num_lon: int = 12) -> np.ndarray:
    """Return points on an axis-aligned ellipsoid centred at the origin, shape (M, 3)."""
    lat = np.linspace(-0.5 * np.pi, 0.5 * np.pi, num_lat + 1)
    lon = np.linspace(0.0, 2.0 * np.pi, num_lon, endpoint=False)
    la, lo = np.meshgrid(lat, lon, indexing="ij")
    pts = np.stack([np.cos(la) * np.cos(lo), np.cos(la) * np.sin(lo), np.sin(la)], axis=-1)
    return pts.reshape(-1, 3) * np.asarray(radii, dtype=np.float64)


def rounded_box(
    size: Sequence[float] | np.ndarray,
    radius_xy: float,
    radius_z: float,
    *,
    center: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
    num_lat: int = 6,
    num_lon: int = 16,
) -> trimesh.Trimesh:
    """Make a box with rounded vertical corners and rounded top/bottom edges.

    The box is the convex hull of eight ellipsoids (radii ``radius_xy, radius_xy, radius_z``)
    placed at the corners of the inner box.

    Args:
        size: Full extents (x, y, z) in metres.
        radius_xy: Corner radius seen from above, at most half the smaller of x and y.
        radius_z: Vertical rounding radius, at most half of z.
        center: Box centre in metres.
        num_lat: Latitude rings per corner ellipsoid.
        num_lon: Longitude segments per corner ellipsoid.

    Returns:
        A convex, watertight mesh.
    """
    sx, sy, sz = (float(s) for s in size)
    rxy = min(radius_xy, 0.5 * min(sx, sy) - 1e-5)
    rz = min(radius_z, 0.5 * sz - 1e-5)
    half = np.array([0.5 * sx - rxy, 0.5 * sy - rxy, 0.5 * sz - rz])
    corner = ellipsoid_points((rxy, rxy, rz), num_lat, num_lon)
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    pts = (signs[:, None, :] * half + corner[None]).reshape(-1, 3) + np.asarray(center)
    return orient_outward(trimesh.convex.convex_hull(pts))


def cylinder_z(radius: float, z0: float, z1: float, sections: int, xy: Sequence[float] | np.ndarray = (0, 0)):
    """Make a closed cylinder along +z from ``z0`` to ``z1`` centred at ``xy``."""
    mesh = revolve_profile([[0.0, z0], [radius, z0], [radius, z1], [0.0, z1]], sections)
    mesh.apply_translation([xy[0], xy[1], 0.0])
    return mesh


def sweep_tube(
    centerline: np.ndarray,
    radii: np.ndarray,
    *,
    binormal: Sequence[float] | np.ndarray,
    sections: int,
    closed: bool,
    ring_scale: Callable[[np.ndarray], np.ndarray] | None = None,
) -> trimesh.Trimesh:
    """Sweep a circle along a planar curve.

    Args:
        centerline: (N, 3) curve points in metres, lying in a plane normal to ``binormal``.
        radii: (N,) tube radius at each point; for an open tube the first and last radii
            are ignored and these points become the pole vertices that close the ends.
        binormal: Unit normal of the curve's plane.
        sections: Vertices per ring.
        closed: Whether the curve is a closed loop (a torus-like handle).
        ring_scale: Optional map from ring angles (sections,) to radial factors, for
            non-circular cross-sections.

    Returns:
        A watertight, outward-oriented mesh.
    """
    b = np.asarray(binormal, dtype=np.float64)
    b = b / np.linalg.norm(b)
    if closed:
        tangents = np.roll(centerline, -1, axis=0) - np.roll(centerline, 1, axis=0)
    else:
        tangents = np.gradient(centerline, axis=0)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    normals = np.cross(b, tangents)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    theta = np.linspace(0.0, 2.0 * np.pi, sections, endpoint=False)
    factor = np.ones_like(theta) if ring_scale is None else ring_scale(theta)
    ring_idx = np.arange(len(centerline)) if closed else np.arange(1, len(centerline) - 1)
    rings = centerline[ring_idx, None, :] + radii[ring_idx, None, None] * factor[None, :, None] * (
        np.cos(theta)[None, :, None] * normals[ring_idx, None, :] + np.sin(theta)[None, :, None] * b
    )
    verts = rings.reshape(-1, 3)
    num_rings = len(ring_idx)
    j = np.arange(sections)
    jn = (j + 1) % sections
    faces = []
    num_links = num_rings if closed else num_rings - 1
    for i in range(num_links):
        i2 = (i + 1) % num_rings
        a, bb = i * sections + j, i * sections + jn
        c, d = i2 * sections + j, i2 * sections + jn
        faces.append(np.stack([a, c, bb], axis=1))
        faces.append(np.stack([bb, c, d], axis=1))
    if not closed:
        start = len(verts)
        verts = np.vstack([verts, centerline[0], centerline[-1]])
        last = (num_rings - 1) * sections
        faces.append(np.stack([j, jn, np.full(sections, start)], axis=1))
        faces.append(np.stack([last + jn, last + j, np.full(sections, start + 1)], axis=1))
    mesh = trimesh.Trimesh(verts, np.concatenate(faces), process=True)
    return orient_outward(mesh)


def union(meshes: Sequence[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Return the manifold3d union of closed meshes (:func:`~c2g_core.geometry.repair.manifold_union`)."""
    return manifold_union(list(meshes))


def difference(a: trimesh.Trimesh, b: trimesh.Trimesh) -> trimesh.Trimesh:
    """Return the manifold3d difference ``a - b``."""
    return trimesh.boolean.difference([a, b], engine="manifold")


def shoulder_arc(
    start: Sequence[float] | np.ndarray, end: Sequence[float] | np.ndarray, num: int, power: float = 1.0
) -> np.ndarray:
    """Return a quarter-ellipse from ``start`` (r, z) to ``end`` (r, z), shape (num, 2).

    The curve leaves ``start`` vertically and reaches ``end`` horizontally (a shoulder);
    ``power`` != 1 makes the shoulder squarer (< 1) or more conical (> 1).
    """
    t = np.linspace(0.0, 0.5 * np.pi, num)
    (r0, z0), (r1, z1) = start, end
    r = r1 + (r0 - r1) * np.cos(t) ** power
    z = z0 + (z1 - z0) * np.sin(t) ** power
    return np.stack([r, z], axis=1)
