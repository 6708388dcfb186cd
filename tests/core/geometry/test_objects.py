"""load_object: bundled objects, name resolution, errors, units, frames, sampling."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
import trimesh
from scipy.spatial import cKDTree

from c2g_core.geometry import (
    BUNDLED_OBJECTS_DIR,
    ObjectLoadError,
    ObjectScaleWarning,
    list_bundled_objects,
    load_object,
    sample_surface_points,
    signed_distance_exact,
)
from c2g_core.geometry.objects import _load_cached

EXPECTED = {"mug.obj", "duck.obj", "bunny.obj", "torus.obj", "sphere.obj", "cube.obj", "cylinder.obj", "prism.obj"}


def test_bundled_list() -> None:
    assert EXPECTED <= set(list_bundled_objects())


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_every_bundled_object_loads_watertight_in_metres(name: str) -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no size warning, no convex-hull warning
        obj = load_object(name, num_points=1024)
    assert obj.watertight and not obj.repaired  # bundled files are already repaired
    assert obj.trimesh().is_watertight and obj.trimesh().volume > 0
    assert 0.05 <= obj.extents.max() <= 0.25 and obj.scale == 1.0
    np.testing.assert_allclose(obj.vertices.min(0) + obj.vertices.max(0), 0.0, atol=1e-12)  # bbox-centred
    assert obj.points.shape == (1024, 3) and obj.points.dtype == np.float32
    assert obj.normals.dtype == np.float32 and obj.faces.dtype == np.int64
    np.testing.assert_allclose(np.linalg.norm(obj.normals, axis=1), 1.0, atol=1e-5)
    # Outward normals: 1 mm along the normal is outside (sdf > 0), 1 mm against is inside.
    p, n = obj.points.astype(np.float64), obj.normals.astype(np.float64)
    assert (signed_distance_exact(p + 1e-3 * n, obj.vertices, obj.faces) > 0).mean() > 0.97
    assert (signed_distance_exact(p - 1e-3 * n, obj.vertices, obj.faces) < 0).mean() > 0.97
    assert obj.source_path == str(BUNDLED_OBJECTS_DIR / name)


def test_mug_volume_and_bare_name_resolution() -> None:
    a, b = load_object("mug"), load_object("mug.obj")
    assert a.source_path == b.source_path
    assert abs(a.trimesh().volume * 1e6 - 227.0) < 2.0  # cm^3, the duck of pybullet_data
    assert a.name == "mug"


def test_unknown_name_lists_bundled_objects() -> None:
    with pytest.raises(ObjectLoadError, match="mug.obj"):
        load_object("no_such_object")


@pytest.mark.parametrize(
    ("filename", "content"),
    [
        ("empty.obj", b""),
        ("empty.ply", b""),
        ("garbage.obj", b"\x00\x01\xffnot a mesh\n" * 20),
        ("garbage.stl", b"solid x\nfacet nonsense\n"),
        ("garbage.ply", b"ply\nformat ascii 1.0\nelement vertex 3\nend_header\n1 2\n"),
        ("garbage.off", b"OFF\n3 1 0\n0 0\n"),
        ("garbage.glb", b"glTF\x02\x00\x00\x00garbage"),
        ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n"),
        ("flat.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n"),
        ("mesh.txt", b"v 0 0 0\n"),
    ],
)
def test_bad_files_raise_object_load_error(tmp_path: Path, filename: str, content: bytes) -> None:
    path = tmp_path / filename
    path.write_bytes(content)
    with pytest.raises(ObjectLoadError, match=filename.split(".", maxsplit=1)[0]):
        load_object(path)


def test_bad_units_raise() -> None:
    # Under --jaxtyping-packages the runtime type check rejects the string first (a TypeError).
    with pytest.raises((ObjectLoadError, TypeError)):
        load_object("cube", units="inch")  # type: ignore[arg-type]
    with pytest.raises(ObjectLoadError):
        load_object("cube", units=-1.0)


def test_mm_file_warns_and_units_and_T_file_obj(tmp_path: Path) -> None:
    mug = load_object("mug")
    offset_mm = np.array([100.0, 200.0, -300.0])
    file_verts = mug.vertices * 1000.0 + offset_mm  # the mug in millimetres, off-centre
    path = tmp_path / "mug_mm.ply"
    trimesh.Trimesh(file_verts, mug.faces, process=False).export(path)

    with pytest.warns(ObjectScaleWarning, match="units='mm'"):
        load_object(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        obj = load_object(path, units="mm")
    assert obj.scale == 0.001 and obj.watertight
    np.testing.assert_allclose(obj.extents, mug.extents, atol=1e-7)
    # T_file_obj maps object-frame points to the scaled file frame; / scale gives file units.
    homog = np.c_[obj.vertices, np.ones(len(obj.vertices))]
    back_mm = (homog @ obj.T_file_obj.T)[:, :3] / obj.scale
    dist, _ = cKDTree(file_verts).query(back_mm)
    assert dist.max() < 1e-4  # mm; the PLY stores float32
    np.testing.assert_allclose(obj.T_file_obj[:3, 3], offset_mm / 1000.0, atol=1e-7)
    np.testing.assert_allclose(obj.T_file_obj[:3, :3], np.eye(3))
    # Same mesh given with a float factor.
    assert load_object(path, units=0.001).scale == 0.001


def test_tiny_object_warns(tmp_path: Path) -> None:
    path = tmp_path / "tiny.stl"
    trimesh.creation.box(extents=(0.005, 0.004, 0.003)).export(path)
    with pytest.warns(ObjectScaleWarning, match="tiny"):
        load_object(path)


def test_sampling_is_seeded_and_area_weighted() -> None:
    box = trimesh.creation.box(extents=(0.1, 0.02, 0.02))
    v, f = np.array(box.vertices), np.array(box.faces)
    a = sample_surface_points(v, f, 20000, seed=3)
    b = sample_surface_points(v, f, 20000, seed=3)
    c = sample_surface_points(v, f, 20000, seed=4)
    assert np.array_equal(a.points, b.points) and np.array_equal(a.normals, b.normals)
    assert not np.array_equal(a.points, c.points)
    # Area fraction of the two +-x end faces: 2 * 0.02^2 / (4 * 0.1 * 0.02 + 2 * 0.02^2) = 1/11.
    on_ends = np.abs(np.abs(a.normals[:, 0]) - 1.0) < 1e-9
    assert abs(on_ends.mean() - 1 / 11) < 0.01
    np.testing.assert_allclose(np.abs(a.points).max(0), [0.05, 0.01, 0.01], atol=1e-12)
    # load_object is deterministic for a seed, even without the cache.
    x = load_object("bunny", num_points=256, seed=11)
    _load_cached.cache_clear()
    y = load_object("bunny", num_points=256, seed=11)
    assert x is not y and np.array_equal(x.points, y.points)
    assert not np.array_equal(x.points, load_object("bunny", num_points=256, seed=12).points)


def test_nan_vertices_are_dropped_and_the_warning_says_so(tmp_path) -> None:
    import warnings as _w

    import trimesh as _t

    from c2g_core.geometry.objects import ObjectRepairWarning

    box = _t.creation.box(extents=(0.05, 0.05, 0.05))
    v = np.vstack([box.vertices, [[np.nan, 0.0, 0.0]]])
    f = np.vstack([box.faces, [[0, 1, len(v) - 1]]])
    path = tmp_path / "nan_box.obj"
    path.write_text("".join(f"v {a} {b} {c}\n" for a, b, c in v) + "".join(f"f {a+1} {b+1} {c+1}\n" for a, b, c in f))
    with _w.catch_warnings(record=True) as caught:
        _w.simplefilter("always")
        obj = load_object(path)
    text = " ".join(str(w.message) for w in caught if issubclass(w.category, ObjectRepairWarning))
    assert "dropped 1 vertices with NaN or infinite coordinates and the 1 faces that use them" in text
    assert obj.watertight and np.isfinite(obj.vertices).all()
