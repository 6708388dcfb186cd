"""Clean and repair triangle meshes so that they bound a proper volume.

The steps, in order (each only when needed):

1. ``clean_mesh``: merge duplicate vertices (also across texture seams), drop faces that use a
   non-finite vertex, repeat a vertex, have (near-)zero area or duplicate another face.
2. ``repair_mesh``: make the winding consistent and outward (``fix_normals``); if the mesh is
   open, cap every small boundary loop (at most ``max_hole_edges`` edges) with a triangle fan
   around the loop's centroid; if it has several closed parts, merge them into one volume with a
   manifold3d union (this removes overlaps, e.g. a mug handle that pierces the body); if it is
   still not watertight, fall back to the convex hull with a warning.

``decimate_mesh`` bounds the size of very large inputs (run between cleaning and repair): a closed,
consistently wound mesh is simplified with manifold3d (which keeps it closed); anything else is
decimated by vertex clustering on a uniform grid, and the repair steps then close it.
"""

from __future__ import annotations

import logging
import warnings
from typing import NamedTuple

import numpy as np
import trimesh

logger = logging.getLogger(__name__)

_AREA_EPS_REL = 1e-12
"""Faces with area below this fraction of the squared bounding-box diagonal count as degenerate."""


class RepairResult(NamedTuple):
    """A repaired mesh and what was done to it."""

    mesh: trimesh.Trimesh
    watertight: bool
    """Whether the returned mesh is watertight (closed, consistently wound, 2-manifold edges)."""
    repaired: bool
    """Whether any repair step (hole capping, union, convex hull) changed the geometry."""
    steps: tuple[str, ...]
    """Names of the repair steps that were applied, for logging."""


def clean_mesh(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Merge vertices and drop non-finite, degenerate and duplicate faces.

    Vertices are merged ignoring texture coordinates and vertex normals, because OBJ exporters
    (e.g. pybullet_data's) split vertices at texture seams, which leaves the mesh looking open.

    Args:
        mesh: Input mesh (not modified).

    Returns:
        A new mesh with only finite, non-degenerate, unique faces and referenced vertices.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
    if len(vertices) == 0 or len(faces) == 0:
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), process=False)
    # Faces must index existing, finite vertices.
    valid = np.all((faces >= 0) & (faces < len(vertices)), axis=1)
    faces = faces[valid]
    finite_v = np.all(np.isfinite(vertices), axis=1)
    faces = faces[np.all(finite_v[faces], axis=1)]
    out = trimesh.Trimesh(vertices, faces, process=False)
    out.remove_unreferenced_vertices()  # drops the non-finite ones before merging
    out.merge_vertices(merge_tex=True, merge_norm=True)
    faces = np.asarray(out.faces, dtype=np.int64)
    vertices = np.asarray(out.vertices, dtype=np.float64)
    if len(faces) == 0:
        return trimesh.Trimesh(np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64), process=False)
    repeated = (faces[:, 0] == faces[:, 1]) | (faces[:, 1] == faces[:, 2]) | (faces[:, 0] == faces[:, 2])
    tri = vertices[faces]
    area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    diag2 = float(np.sum(np.ptp(vertices[np.unique(faces)], axis=0) ** 2))
    faces = faces[~repeated & (area2 > _AREA_EPS_REL * diag2)]
    # Duplicate faces (same vertex set, either winding) are removed, keeping the first.
    if len(faces):
        _, first = np.unique(np.sort(faces, axis=1), axis=0, return_index=True)
        faces = faces[np.sort(first)]
    out = trimesh.Trimesh(vertices, faces, process=False)
    out.remove_unreferenced_vertices()
    return out


def _simplify_manifold(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh | None:
    """Simplify a closed, oriented mesh with manifold3d, growing the tolerance until it fits; None if not manifold."""
    import manifold3d  # noqa: PLC0415 - a dependency of trimesh's boolean engine, only needed here

    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    man = manifold3d.Manifold(
        manifold3d.Mesh64(vert_properties=vertices, tri_verts=np.asarray(mesh.faces, dtype=np.uint64))
    )
    if man.status() != manifold3d.Error.NoError or man.is_empty():
        return None
    diag = float(np.linalg.norm(np.ptp(vertices, axis=0)))
    tol = 1e-5 * diag
    for _ in range(24):
        simplified = man.simplify(tol)
        if simplified.num_tri() <= max_faces:
            out = simplified.to_mesh64()
            faces = np.asarray(out.tri_verts, dtype=np.int64)
            return trimesh.Trimesh(np.asarray(out.vert_properties, dtype=np.float64)[:, :3], faces, process=False)
        tol *= 2.0
    return None


def _cluster_vertices(mesh: trimesh.Trimesh, max_faces: int) -> trimesh.Trimesh:
    """Vertex-clustering decimation: snap vertices to a uniform grid sized for ``max_faces``, then clean."""
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    lo, extent = vertices.min(axis=0), np.maximum(np.ptp(vertices, axis=0), 1e-300)
    # A closed surface on an n^3 grid has about 4 n^2 triangles after clustering.
    cells = max(2, int(np.sqrt(max_faces / 4.0)))
    while True:
        cell = float(extent.max()) / cells
        keys = np.floor((vertices - lo) / cell).astype(np.int64)
        _, cluster = np.unique(keys, axis=0, return_inverse=True)
        cluster = cluster.reshape(-1)
        counts = np.bincount(cluster)
        centres = np.stack([np.bincount(cluster, weights=vertices[:, d]) for d in range(3)], axis=1) / counts[:, None]
        out = clean_mesh(trimesh.Trimesh(centres, cluster[faces], process=False))
        if len(out.faces) <= max_faces or cells <= 2:
            return out
        cells = max(2, int(cells * 0.7))


def decimate_mesh(mesh: trimesh.Trimesh, max_faces: int) -> tuple[trimesh.Trimesh, str | None]:
    """Reduce a cleaned mesh to at most ``max_faces`` triangles (returned unchanged if it already fits).

    Args:
        mesh: Output of ``clean_mesh`` (not modified).
        max_faces: Face budget.

    Returns:
        ``(mesh, method)`` with ``method`` None (unchanged), ``"manifold simplify"`` or ``"vertex clustering"``.
    """
    if len(mesh.faces) <= max_faces:
        return mesh, None
    try:
        simplified = _simplify_manifold(mesh, max_faces)
    except Exception as err:  # manifold3d raises several error types on bad input
        logger.info("manifold simplify failed: %s", err)
        simplified = None
    if simplified is not None and len(simplified.faces) > 0:
        return clean_mesh(simplified), "manifold simplify"
    return _cluster_vertices(mesh, max_faces), "vertex clustering"


def boundary_loops(faces: np.ndarray) -> tuple[list[list[int]], int]:
    """Return the closed boundary loops of a mesh as lists of vertex ids, in face-edge order, and the number of
    boundary edges.

    A boundary edge is a directed face edge ``(a, b)`` whose reverse ``(b, a)`` is not a face
    edge. Loops through a vertex with several outgoing boundary edges are skipped (ambiguous), so the loops
    cover every boundary edge only when the holes are simple. Each loop starts at its smallest vertex id.
    """
    directed = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    edge_set = {(int(a), int(b)) for a, b in directed}
    nxt: dict[int, list[int]] = {}
    for a, b in edge_set:
        if (b, a) not in edge_set:
            nxt.setdefault(a, []).append(b)
    loops: list[list[int]] = []
    visited: set[int] = set()
    for start in sorted(nxt):
        if start in visited or len(nxt[start]) != 1:
            continue
        loop, v, ok = [start], nxt[start][0], True
        while v != start:
            if v in visited or v not in nxt or len(nxt[v]) != 1 or len(loop) > len(nxt):
                ok = False
                break
            loop.append(v)
            v = nxt[v][0]
        visited.update(loop)
        if ok and len(loop) >= 3:
            loops.append(loop)
    return loops, sum(len(v) for v in nxt.values())


def cap_boundary_loops(mesh: trimesh.Trimesh, max_hole_edges: int | None = 64) -> tuple[trimesh.Trimesh, int]:
    """Close small holes with a triangle fan around each hole's centroid (one new vertex per hole).

    The one hole-filling of c2g's meshes: uploads (:func:`repair_mesh`) and the catalog's pybullet meshes. The hand
    model, whose vertex count is fixed, fans from a loop vertex instead
    (:func:`~c2g_core.hand.topology.close_boundary_loops`), over the same :func:`boundary_loops`.

    Args:
        mesh: Mesh with consistently wound faces (not modified).
        max_hole_edges: Loops with more edges than this are left open (None: cap every loop).

    Returns:
        ``(capped_mesh, num_capped)``. Cap triangles run against the loop's face-edge direction,
        so they continue the winding of the surrounding surface.
    """
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    new_vertices, new_faces = [vertices], [faces]
    next_id, capped = len(vertices), 0
    for loop in boundary_loops(faces)[0]:
        if max_hole_edges is not None and len(loop) > max_hole_edges:
            continue
        centre = vertices[loop].mean(axis=0)
        ids = np.asarray(loop, dtype=np.int64)
        # Boundary edge (a, b) belongs to a face; the cap uses (b, a, centre).
        fan = np.stack([np.roll(ids, -1), ids, np.full_like(ids, next_id)], axis=1)
        new_vertices.append(centre[None])
        new_faces.append(fan)
        next_id += 1
        capped += 1
    out = trimesh.Trimesh(np.concatenate(new_vertices), np.concatenate(new_faces), process=False)
    return out, capped


def _orient_outward(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Make winding consistent per body and outward (positive volume) where watertight."""
    mesh = mesh.copy()
    trimesh.repair.fix_normals(mesh, multibody=True)
    if mesh.is_watertight and mesh.volume < 0:
        mesh.invert()
    return mesh


def manifold_union(meshes: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """The manifold3d union of closed meshes (one mesh is returned as it is): the one union of c2g's meshes
    (procedural shapes, the catalog's pybullet parts, uploads made of several bodies)."""
    if len(meshes) == 1:
        return meshes[0]
    return trimesh.boolean.union(list(meshes), engine="manifold")


def _union_bodies(mesh: trimesh.Trimesh) -> trimesh.Trimesh | None:
    """Union the connected components with manifold3d; None if that fails or is not closed."""
    bodies = mesh.split(only_watertight=False)
    if len(bodies) < 2 or not all(b.is_watertight for b in bodies):
        return None
    try:
        union = manifold_union([_orient_outward(b) for b in bodies])
    except Exception as err:  # manifold3d raises several error types on bad input
        logger.info("manifold union failed: %s", err)
        return None
    if not isinstance(union, trimesh.Trimesh) or len(union.faces) == 0 or not union.is_watertight:
        return None
    return _orient_outward(clean_mesh(union))


def repair_mesh(mesh: trimesh.Trimesh, name: str = "mesh", max_hole_edges: int = 64) -> RepairResult:
    """Turn a cleaned mesh into a single watertight, outward-wound volume where possible.

    Args:
        mesh: Output of ``clean_mesh`` (not modified).
        name: Used in log and warning messages.
        max_hole_edges: Largest boundary loop that is capped.

    Returns:
        The repaired mesh with flags. Watertight inputs made of one body come back unchanged
        except for the winding fix. The convex hull is used only as a last resort, with a warning.
    """
    steps: list[str] = []
    out = _orient_outward(mesh)
    if not out.is_watertight:
        capped, num = cap_boundary_loops(out, max_hole_edges)
        if num:
            out = _orient_outward(clean_mesh(capped))
            steps.append(f"capped {num} hole(s)")
    union = _union_bodies(out)  # None unless there are several bodies, all closed
    if union is not None:
        out = union
        steps.append("manifold union of bodies")
    if not out.is_watertight:
        warnings.warn(
            f"{name}: could not make the mesh watertight (hole capping and union failed); "
            "using its convex hull instead, so concavities are lost. Repair the file "
            "(e.g. close it in Blender or MeshLab) for exact geometry.",
            stacklevel=3,
        )
        out = _orient_outward(clean_mesh(out.convex_hull))
        steps.append("convex hull")
    if steps:
        logger.debug("%s: repaired mesh (%s)", name, ", ".join(steps))  # the load warning says it to the user
    return RepairResult(mesh=out, watertight=bool(out.is_watertight), repaired=bool(steps), steps=tuple(steps))
