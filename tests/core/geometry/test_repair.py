"""Mesh cleaning and repair: seams, duplicates, NaNs, hole capping + union, convex-hull fallback."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from c2g_core.geometry import clean_mesh, make_object_mesh, repair_mesh


def _open_tube() -> trimesh.Trimesh:
    """A 12-sided tube without end caps (like the pybullet mug's handle), through a box."""
    cyl = trimesh.creation.cylinder(radius=0.01, height=0.08, sections=12)
    axial = np.abs(cyl.face_normals[:, 2]) > 0.99
    tube = trimesh.Trimesh(cyl.vertices, cyl.faces[~axial], process=False)
    tube.remove_unreferenced_vertices()
    return tube


def test_open_tube_through_box_is_capped_and_unioned() -> None:
    box = trimesh.creation.box(extents=(0.05, 0.05, 0.05))
    tube = _open_tube()
    assert not tube.is_watertight
    mesh = trimesh.util.concatenate([box, tube])
    result = repair_mesh(clean_mesh(mesh))
    assert result.watertight and result.repaired
    assert any("capped 2" in s for s in result.steps) and any("union" in s for s in result.steps)
    assert len(result.mesh.split(only_watertight=False)) == 1
    # Volume of the union: the box plus the two tube ends sticking out 1.5 cm (12-gon prisms).
    prism_area = 0.5 * 12 * 0.01**2 * np.sin(2 * np.pi / 12)
    expected = 0.05**3 + prism_area * 2 * (0.04 - 0.025)
    assert abs(result.mesh.volume - expected) / expected < 1e-6


def test_seams_duplicates_nans_and_degenerates_are_cleaned() -> None:
    box = trimesh.creation.box(extents=(0.1, 0.1, 0.1))
    # Split every face's vertices (like texture seams), double the faces, add junk faces.
    soup = box.vertices[box.faces].reshape(-1, 3)
    faces = np.arange(len(soup)).reshape(-1, 3)
    verts = np.concatenate([soup, [[np.nan, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    n = len(soup)
    faces = np.concatenate([faces, faces[:, ::-1], [[0, 1, n], [0, 0, 1], [n + 1, n + 1, n + 1]]])
    cleaned = clean_mesh(trimesh.Trimesh(verts, faces, process=False))
    assert len(cleaned.vertices) == 8 and len(cleaned.faces) == 12
    obj = make_object_mesh(trimesh.Trimesh(verts, faces, process=False), name="box", num_points=64)
    assert obj.watertight and not obj.repaired and obj.trimesh().volume == pytest.approx(1e-3)


def test_big_hole_falls_back_to_convex_hull_with_warning() -> None:
    sphere = trimesh.creation.icosphere(subdivisions=4, radius=0.05)
    keep = sphere.triangles_center[:, 2] < 0.01  # a bowl with a ~100-edge rim
    bowl = trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)
    with pytest.warns(UserWarning, match="convex hull"):
        result = repair_mesh(clean_mesh(bowl))
    assert result.watertight and result.repaired and "convex hull" in result.steps


def _open_sphere(holes: int) -> trimesh.Trimesh:
    """An icosphere with the faces around ``holes`` far-apart vertices removed (one simple hole each)."""
    sphere = trimesh.creation.icosphere(subdivisions=2)
    centres = [0, int(np.argmin(sphere.vertices[:, 2]))][:holes]
    keep = ~np.isin(sphere.faces, centres).any(axis=1)
    return trimesh.Trimesh(sphere.vertices, sphere.faces[keep], process=False)


@pytest.mark.parametrize("holes", [1, 2])
def test_both_hole_fillings_close_simple_holes_over_the_same_loops(holes: int) -> None:
    from c2g_core.geometry.repair import boundary_loops, cap_boundary_loops
    from c2g_core.hand.topology import close_boundary_loops

    mesh = _open_sphere(holes)
    loops, edges = boundary_loops(np.asarray(mesh.faces))
    assert len(loops) == holes and sum(map(len, loops)) == edges and min(map(len, loops)) >= 5
    assert all(loop[0] == min(loop) for loop in loops)
    capped, n = cap_boundary_loops(mesh)  # centroid fans: one new vertex per hole
    assert n == holes and len(capped.vertices) == len(mesh.vertices) + holes and capped.is_watertight
    assert capped.volume > 0
    faces = close_boundary_loops(np.asarray(mesh.faces))  # vertex fans: no new vertex (the hand's way)
    closed = trimesh.Trimesh(mesh.vertices, faces, process=False)
    assert closed.is_watertight and closed.volume > 0
    assert len(faces) == len(mesh.faces) + sum(len(loop) - 2 for loop in loops)
    assert np.array_equal(close_boundary_loops(faces), faces)  # a closed mesh is left as it is
