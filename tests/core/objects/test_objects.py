"""Tests for the procedural objects, pybullet_data loaders and the object catalog."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from c2g_core.objects import (
    OBMAN_CATEGORIES,
    PROCEDURAL_CATEGORIES,
    CatalogConfig,
    ObjectMeshError,
    ObjectRecipe,
    blob_recipe,
    build_catalog_entries,
    build_recipe_mesh,
    named_recipe,
    procedural_recipe,
    read_catalog,
)
from c2g_core.objects.catalog import (
    DEFAULT_CATALOG_PATH,
    SPLITS,
    group_by_split,
    object_kind,
    read_catalog_entries,
    write_entries,
)

SEEDS = (0, 1, 7, 123, 99_999)


def _assert_valid(mesh, lo: float = 0.05, hi: float = 0.25) -> None:
    assert mesh.is_watertight
    assert mesh.is_winding_consistent
    assert mesh.volume > 0.0
    assert mesh.body_count == 1
    assert np.isfinite(mesh.vertices).all()
    assert lo <= mesh.extents.max() <= hi
    np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-9)


def test_categories_cover_obman() -> None:
    assert set(OBMAN_CATEGORIES) <= set(PROCEDURAL_CATEGORIES)
    assert 4 <= len(PROCEDURAL_CATEGORIES) - len(OBMAN_CATEGORIES) <= 6


@pytest.mark.parametrize("category", PROCEDURAL_CATEGORIES)
def test_procedural_valid(category: str) -> None:
    for seed in SEEDS:
        mesh = build_recipe_mesh(procedural_recipe(category, seed))
        _assert_valid(mesh)
        assert len(mesh.faces) <= 3000


@pytest.mark.parametrize("category", PROCEDURAL_CATEGORIES)
def test_procedural_deterministic_and_seed_dependent(category: str) -> None:
    a = build_recipe_mesh(procedural_recipe(category, 5))
    b = build_recipe_mesh(procedural_recipe(category, 5))
    assert np.array_equal(a.vertices, b.vertices)
    assert np.array_equal(a.faces, b.faces)
    c = build_recipe_mesh(procedural_recipe(category, 6))
    assert not np.allclose(a.extents, c.extents)


@pytest.mark.parametrize(
    ("category", "lo", "hi"),
    [
        ("mug", (0.07, 0.07, 0.08), (0.135, 0.095, 0.11)),
        ("bowl", (0.12, 0.12, 0.03), (0.18, 0.18, 0.09)),
        ("cellphone", (0.14, 0.068, 0.007), (0.165, 0.078, 0.012)),
    ],
)
def test_category_size_ranges(category: str, lo: tuple, hi: tuple) -> None:
    for seed in SEEDS:
        ext = build_recipe_mesh(procedural_recipe(category, seed)).extents
        assert np.all(ext >= np.array(lo) - 1e-6) and np.all(ext <= np.array(hi) + 1e-6), ext


@pytest.mark.parametrize("category", ["mug", "bowl", "wineglass"])
def test_hollow_objects_have_a_cavity(category: str) -> None:
    mesh = build_recipe_mesh(procedural_recipe(category, 3))
    # A real cavity: the volume is well below that of the convex hull.
    assert mesh.volume < 0.75 * mesh.convex_hull.volume
    # A point on the revolution axis, three quarters up, is empty (the mug's handle shifts
    # its axis off the bounding-box centre; the body starts at the -x bound).
    axis_x = mesh.bounds[0, 0] + 0.04 if category == "mug" else 0.0
    probe = np.array([[axis_x, 0.0, mesh.bounds[0, 2] + 0.75 * mesh.extents[2]]])
    assert not mesh.contains(probe)[0]


@pytest.mark.parametrize("name", ["mug", "duck", "bunny", "torus", "toy_cube", "toy_prism"])
def test_named_pybullet_objects(name: str) -> None:
    mesh = build_recipe_mesh(named_recipe(name))
    _assert_valid(mesh)
    again = build_recipe_mesh(named_recipe(name))
    assert np.array_equal(mesh.vertices, again.vertices)


def test_pybullet_mug_is_repaired() -> None:
    mesh = build_recipe_mesh(named_recipe("mug"))
    assert 200e-6 < mesh.volume < 260e-6  # about 227 cm^3 with a real cavity
    assert mesh.volume < 0.6 * mesh.convex_hull.volume


@pytest.mark.parametrize("index", [0, 42, 121, 500, 999])
def test_blobs_load_as_unions(index: int) -> None:
    mesh = build_recipe_mesh(blob_recipe(index))
    _assert_valid(mesh)


@pytest.mark.parametrize("index", [168, 295, 824])
def test_bad_blobs_are_rejected(index: int) -> None:
    with pytest.raises(ObjectMeshError):
        build_recipe_mesh(blob_recipe(index))


def test_recipe_is_frozen_and_hashable() -> None:
    recipe = procedural_recipe("can", 3)
    with pytest.raises(dataclasses.FrozenInstanceError):
        recipe.seed = 4  # type: ignore[misc]
    assert len({recipe, procedural_recipe("can", 3)}) == 1


def _check_split(catalog: dict[str, list[ObjectRecipe]], config: CatalogConfig) -> None:
    ids = [r.object_id for s in SPLITS for r in catalog[s]]
    assert len(ids) == len(set(ids)), "an object is in two splits"
    extra = dict(config.train_extension)
    for split, n_proc, n_blob in zip(SPLITS, config.procedural_per_category, config.blobs):
        recipes = catalog[split]
        for category in PROCEDURAL_CATEGORIES:
            want = n_proc + (extra.get(category, 0) if split == "train" else 0)
            assert sum(r.category == category and r.source == "procedural" for r in recipes) == want
        assert sum(r.category == "blob" for r in recipes) == n_blob + (extra.get("blob", 0) if split == "train" else 0)
    train_seeds = {(r.category, r.seed) for r in catalog["train"] if r.source == "procedural"}
    for split in ("val", "test"):
        assert not train_seeds & {(r.category, r.seed) for r in catalog[split] if r.source == "procedural"}
    test_named = {r.category for r in catalog["test"] if r.source == "pybullet" and r.category != "blob"}
    assert test_named == set(config.test_named)


def test_catalog_extension_appends_to_train_only() -> None:
    base_cfg = CatalogConfig(procedural_per_category=(1, 1, 1), blobs=(2, 1, 1), train_extension=())
    ext_cfg = dataclasses.replace(base_cfg, train_extension=(("mug", 2), ("blob", 2)))
    base, ext = group_by_split(build_catalog_entries(1, base_cfg)), group_by_split(build_catalog_entries(1, ext_cfg))
    _check_split(ext, ext_cfg)
    assert ext["val"] == base["val"] and ext["test"] == base["test"]
    n = len(base["train"])
    assert ext["train"][:n] == base["train"], "the extension changed or reordered the base objects"
    added = ext["train"][n:]
    assert [r.category for r in added] == ["mug", "mug", "blob", "blob"]
    assert {r.seed for r in added if r.category == "mug"}.isdisjoint(
        {r.seed for s in SPLITS for r in base[s] if r.category == "mug"})  # fmt: skip
    with pytest.raises(KeyError, match="teapot"):
        build_catalog_entries(1, dataclasses.replace(base_cfg, train_extension=(("teapot", 1),)))


def test_small_catalog_split_and_round_trip(tmp_path: Path) -> None:
    config = CatalogConfig(procedural_per_category=(2, 1, 1), blobs=(3, 1, 1), train_extension=(("knife", 1),))
    entries = build_catalog_entries(seed=3, config=config)
    catalog = group_by_split(entries)
    _check_split(catalog, config)
    assert build_catalog_entries(seed=3, config=config) == entries
    path = tmp_path / "objects.json"
    write_entries(path, entries, seed=3)
    assert read_catalog_entries(path) == entries
    assert read_catalog(path) == catalog


def test_shipped_catalog() -> None:
    assert DEFAULT_CATALOG_PATH.is_file(), "assets/data/objects.json is missing: rebuild it (dataset card)"
    config = CatalogConfig()
    catalog = read_catalog(DEFAULT_CATALOG_PATH)
    _check_split(catalog, config)
    assert len(catalog["train"]) >= 650
    assert 25 <= len(catalog["val"]) <= 35
    assert 35 <= len(catalog["test"]) <= 45
    header = json.loads(DEFAULT_CATALOG_PATH.read_text())
    assert header["counts"] == {s: len(catalog[s]) for s in SPLITS}
    # Meshes rebuilt from a sample of recipes match the recorded geometry.
    entries = read_catalog_entries(DEFAULT_CATALOG_PATH)
    rng = np.random.default_rng(0)
    for k in rng.choice(len(entries), size=24, replace=False):
        entry = entries[int(k)]
        mesh = build_recipe_mesh(entry.recipe)
        np.testing.assert_allclose(mesh.extents, entry.extents, atol=2e-6)
        np.testing.assert_allclose(mesh.volume, entry.volume, rtol=1e-5, atol=1e-9)
        assert len(mesh.faces) == entry.num_faces


def test_object_kind_names_the_yield_table_rows() -> None:
    assert object_kind(procedural_recipe("can", 3)) == "can"
    assert object_kind(blob_recipe(42)) == "blob"
    assert object_kind(named_recipe("duck")) == "pb_duck"
