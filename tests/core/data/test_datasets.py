"""Tests of the C2G-Synth torch Dataset on a tiny shard written here in the synthesiser's format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

import c2g_core.data.datasets as datasets_mod
import c2g_core.data.store as gs
from c2g_core.data.datasets import C2GSynthDataset, collate_grasp_samples, default_cache_dir
from c2g_core.data.export import object_points
from c2g_core.data.formats import DatasetFormatError, DatasetNotFoundError
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.hand import default_hand
from c2g_core.objects import build_recipe_mesh, procedural_recipe
from c2g_core.objects.catalog import CatalogEntry, write_entries
from c2g_core.structs import GraspSample

N = 256
RECIPES = (procedural_recipe("can", 11), procedural_recipe("bottle", 12))


@pytest.fixture(scope="module")
def hand():
    return default_hand()


def _grasp_params(hand, recipe, rng) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Parameters placing the default hand's index tip 2 mm off the object's +x side."""
    mesh = build_recipe_mesh(recipe)
    go = rng.normal(0, 0.5, 3).astype(np.float32)
    hp = rng.normal(0, 0.1, 45).astype(np.float32)
    out = hand(torch.from_numpy(go)[None], torch.from_numpy(hp)[None])
    tip = out.vertices[0, int(hand.tip_ids[1])].double().numpy()
    side = mesh.vertices[np.argmax(mesh.vertices[:, 0])]
    return go, hp, (side + [0.002, 0, 0] - tip).astype(np.float32)


def _write_shard(path: Path, hand, rows: list, hand_model: str = "default", drop: str | None = None,
                 hold: tuple[list, list] | None = None) -> None:  # fmt: skip
    rng = np.random.default_rng(0)
    params = [_grasp_params(hand, RECIPES[i], rng) for i in rows]
    k = len(rows)
    arrays = {
        "object_id": np.array([RECIPES[i].object_id for i in rows], dtype="<U64"),
        "hand_model": np.array([hand_model] * k, dtype="<U32"),
        "object_scale": np.ones(k, np.float32),
        "global_orient": np.stack([p[0] for p in params]),
        "hand_pose": np.stack([p[1] for p in params]),
        "transl": np.stack([p[2] for p in params]),
        "grasp_type": np.array(["power"] * k, dtype="<U16"),
        "vol_cm3": np.ones(k, np.float32),
        "depth_cm": np.full(k, 0.2, np.float32),
        "sd_cm": np.full(k, 0.5, np.float32),
        "eps": np.full(k, 0.01, np.float32),
        "meta_json": np.array(json.dumps({"seed": 0})),
    }
    if hold is not None:  # re-judged: robust hold rates under gravity −z and palm-out
        arrays["hold_rate"], arrays["hold_rate_palm"] = (np.asarray(h, np.float32) for h in hold)
    if drop:
        arrays.pop(drop)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)


@pytest.fixture(scope="module")
def synth(tmp_path_factory, hand) -> dict:
    base = tmp_path_factory.mktemp("synth")
    catalog = base / "objects.json"
    entries = [CatalogEntry(r, "train", (0.1, 0.1, 0.1), 1e-4, 100) for r in RECIPES]
    write_entries(catalog, entries)
    root = base / "grasps"
    _write_shard(root / "train" / "shard_000_of_002.npz", hand, [0, 1, 0])
    _write_shard(root / "train" / "shard_001_of_002.npz", hand, [1, 1])
    return {"root": root, "catalog": catalog}


def _dataset(synth, hand, cache_dir: Path, **kw) -> C2GSynthDataset:
    return C2GSynthDataset("train", root=synth["root"], catalog=synth["catalog"], hand=hand, num_points=N,
                           cache_dir=cache_dir, **kw)  # fmt: skip


def test_samples_match_their_definition(synth, hand, tmp_path) -> None:
    ds = _dataset(synth, hand, tmp_path / "cache")
    assert len(ds) == 5
    assert [ds.object_id(i) for i in range(5)] == [RECIPES[i].object_id for i in (0, 1, 0, 1, 1)]
    for i in range(len(ds)):
        s = ds[i]
        assert isinstance(s, GraspSample)
        assert s.points.shape == (N, 3) and s.normals.shape == (N, 3) and s.contact.shape == (N,)
        assert s.hand_verts.shape == (hand.num_verts, 3) and s.hand_pose.shape == (45,)
        assert all(a.dtype == np.float32 for a in s)
        np.testing.assert_allclose(np.linalg.norm(s.normals, axis=1), 1.0, atol=1e-5)
        out = hand(torch.from_numpy(s.global_orient)[None], torch.from_numpy(s.hand_pose)[None],
                   transl=torch.from_numpy(s.transl)[None])  # fmt: skip
        np.testing.assert_allclose(s.hand_verts, out.vertices[0].numpy(), atol=1e-6)
        expected = compute_contact_map(torch.from_numpy(s.points)[None], torch.from_numpy(s.hand_verts)[None])[0]
        np.testing.assert_allclose(s.contact, expected.numpy(), atol=1e-6)
        assert 0.0 <= s.contact.min() and s.contact.max() <= 1.0 and s.contact.max() > 0.05  # hand is near
    # the points lie on the centred catalog mesh and are the ones `c2g data export` writes
    mesh = build_recipe_mesh(RECIPES[0])
    dist = np.abs(mesh.nearest.signed_distance(ds[0].points[:32].astype(np.float64)))
    assert dist.max() < 1e-6
    points, normals = object_points(mesh, RECIPES[0].object_id, N, seed=0)
    np.testing.assert_array_equal(ds[0].points, points)
    np.testing.assert_array_equal(ds[0].normals, normals)


def test_deterministic_and_cached(synth, hand, tmp_path, monkeypatch) -> None:
    cache = tmp_path / "cache"
    first = _dataset(synth, hand, cache)
    items = [first[i] for i in range(len(first))]
    assert first.stats == {"objects_sampled": 2, "shards_computed": 2}
    assert len(list((cache / "objects").glob("*.npz"))) == 2
    assert len(list((cache / "contact" / "train").glob("shard_*.npy"))) == 2
    for _ in range(2):  # a second epoch is served from memory
        [first[i] for i in range(len(first))]
    assert first.stats == {"objects_sampled": 2, "shards_computed": 2}

    # a new dataset on the same cache recomputes nothing: meshing or contact would raise
    def boom(*args, **kwargs):
        raise AssertionError("recomputed despite the cache")

    monkeypatch.setattr(datasets_mod, "build_recipe_mesh", boom)
    monkeypatch.setattr(datasets_mod, "compute_contact_map", boom)
    again = _dataset(synth, hand, cache)
    for a, b in zip(items, (again[i] for i in range(len(again)))):
        for x, y in zip(a, b):
            np.testing.assert_array_equal(x, y)
    assert again.stats == {"objects_sampled": 0, "shards_computed": 0}
    monkeypatch.undo()

    # a fresh cache gives bit-identical samples (determinism); another seed gives other points
    fresh = _dataset(synth, hand, tmp_path / "other")
    for x, y in zip(items[3], fresh[3]):
        np.testing.assert_array_equal(x, y)
    other_seed = _dataset(synth, hand, tmp_path / "other", seed=1)
    assert not np.array_equal(other_seed[0].points, items[0].points)


def test_a_batch_poses_its_hands_together_and_equals_its_items(synth, hand, tmp_path) -> None:
    ds = _dataset(synth, hand, tmp_path / "cache")
    indices = [3, 0, 4, 0, 1]  # both shards, out of order, one index twice
    batch = ds.__getitems__(indices)
    assert len(batch) == len(indices)
    for i, got in zip(indices, batch):
        want = ds[i]
        for name, x, y in zip(GraspSample._fields, got, want):
            if name == "hand_verts":
                np.testing.assert_allclose(x, y, atol=1e-6)
            else:
                np.testing.assert_array_equal(x, y, err_msg=name)
    batch[1].hand_verts[:] = 0.0  # each item owns its arrays
    assert np.abs(batch[3].hand_verts).max() > 0


def test_collate_and_transform(synth, hand, tmp_path) -> None:
    shift = lambda s: s._replace(points=s.points + 1.0)  # noqa: E731
    ds = _dataset(synth, hand, tmp_path / "cache", transform=shift)
    plain = _dataset(synth, hand, tmp_path / "cache")
    np.testing.assert_allclose(ds[0].points, plain[0].points + 1.0)
    loader = torch.utils.data.DataLoader(plain, batch_size=2, collate_fn=collate_grasp_samples)
    batch = next(iter(loader))
    assert isinstance(batch, GraspSample)
    assert batch.points.shape == (2, N, 3) and batch.contact.shape == (2, N)
    assert batch.hand_verts.shape == (2, hand.num_verts, 3) and batch.hand_pose.dtype == torch.float32
    default = torch.utils.data.default_collate([plain[0], plain[1]])
    assert isinstance(default, GraspSample)
    for x, y in zip(batch, default):
        torch.testing.assert_close(x, y)


def test_missing_or_empty_split_names_path_and_command(synth, hand, tmp_path) -> None:
    with pytest.raises(DatasetNotFoundError, match=r"does not exist.*c2g data synth --split val") as info:
        C2GSynthDataset("val", root=synth["root"], catalog=synth["catalog"], hand=hand, cache_dir=tmp_path)
    assert str(synth["root"] / "val") in str(info.value)
    (tmp_path / "empty" / "test").mkdir(parents=True)
    with pytest.raises(DatasetNotFoundError, match=r"holds no shard.*c2g data synth --split test"):
        C2GSynthDataset("test", root=tmp_path / "empty", catalog=synth["catalog"], hand=hand, cache_dir=tmp_path)


def test_malformed_shards(synth, hand, tmp_path) -> None:
    root = tmp_path / "grasps"
    _write_shard(root / "train" / "shard_000_of_001.npz", hand, [0], drop="transl")
    with pytest.raises(DatasetFormatError, match=r"shard_000_of_001\.npz.*transl"):
        C2GSynthDataset("train", root=root, catalog=synth["catalog"], hand=hand, cache_dir=tmp_path)
    _write_shard(root / "train" / "shard_000_of_001.npz", hand, [0], hand_model="MANO_RIGHT")
    with pytest.raises(ValueError, match="MANO_RIGHT"):
        C2GSynthDataset("train", root=root, catalog=synth["catalog"], hand=hand, cache_dir=tmp_path)
    (root / "train" / "shard_000_of_001.npz").write_bytes(b"not a zip")
    with pytest.raises(DatasetFormatError, match=r"shard_000_of_001\.npz"):
        C2GSynthDataset("train", root=root, catalog=synth["catalog"], hand=hand, cache_dir=tmp_path)


def test_a_shard_with_its_own_maps_gives_them_in_place_of_the_hands(synth, hand, tmp_path) -> None:
    root = tmp_path / "grasps"
    path = root / "train" / "shard_000_of_001.npz"
    _write_shard(path, hand, [0, 1])
    arrays = dict(np.load(path, allow_pickle=False))
    stored = np.random.default_rng(1).uniform(0, 1, (2, N)).astype(np.float16)
    np.savez(path, **arrays, contact_map=stored)
    ds = C2GSynthDataset("train", root=root, catalog=synth["catalog"], hand=hand, num_points=N, cache_dir=tmp_path)
    for i in range(2):
        np.testing.assert_array_equal(ds[i].contact, stored[i].astype(np.float32))
        expected = compute_contact_map(torch.from_numpy(ds[i].points)[None], torch.from_numpy(ds[i].hand_verts)[None])
        assert np.abs(ds[i].contact - expected[0].numpy()).max() > 0.1  # not the map of the hand
    assert ds.stats["shards_computed"] == 0
    # maps for another point count name the fix
    with pytest.raises(DatasetFormatError, match=rf"contact_map.*{N // 2} points.*num_points={N}"):
        C2GSynthDataset("train", root=root, catalog=synth["catalog"], hand=hand, num_points=N // 2,
                        cache_dir=tmp_path)  # fmt: skip


def test_default_cache_dir_is_outside_the_repo(monkeypatch, tmp_path) -> None:
    monkeypatch.delenv("C2G_CACHE_DIR", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    assert default_cache_dir() == tmp_path / ".cache" / "c2g" / "dataset"
    repo = Path(datasets_mod.__file__).resolve().parents[2]
    assert not default_cache_dir().resolve().is_relative_to(repo)


def test_val_and_test_hold_only_objects_with_20_grasps(hand, tmp_path) -> None:
    root = tmp_path / "grasps"
    catalog = tmp_path / "objects.json"
    write_entries(catalog, [CatalogEntry(r, "val", (0.1, 0.1, 0.1), 1e-4, 100) for r in RECIPES])
    _write_shard(root / "val" / "shard_000_of_001.npz", hand, [0] * 12 + [1] * 3)
    _write_shard(root / "val" / "shard_000_of_001_seed1.npz", hand, [0] * 8 + [1] * 2)
    ds = C2GSynthDataset("val", root=root, catalog=catalog, hand=hand, num_points=N, cache_dir=tmp_path / "c")
    assert len(ds) == 20 and ds.min_grasps_per_object == 20  # the can's 12 + 8; the bottle's 5 are left out
    assert set(ds.object_ids.tolist()) == {RECIPES[0].object_id}
    every = C2GSynthDataset("val", root=root, catalog=catalog, hand=hand, num_points=N, cache_dir=tmp_path / "c",
                            min_grasps_per_object=1)  # fmt: skip
    assert len(every) == 25
    with pytest.raises(DatasetNotFoundError, match=r"no object has 30 or more grasps.*min_grasps_per_object=1"):
        C2GSynthDataset("val", root=root, catalog=catalog, hand=hand, cache_dir=tmp_path / "c",
                        min_grasps_per_object=30)  # fmt: skip


def test_the_robust_filter_drops_grasps_that_do_not_hold_and_keeps_unjudged_shards(hand, tmp_path) -> None:
    root = tmp_path / "grasps"
    catalog = tmp_path / "objects.json"
    write_entries(catalog, [CatalogEntry(r, "train", (0.1, 0.1, 0.1), 1e-4, 100) for r in RECIPES])
    nan = float("nan")
    # row 1 fails under −z, row 2 palm-out, row 3 was judged under −z only (its palm-out test never ran)
    _write_shard(root / "train" / "shard_000_of_002.npz", hand, [0, 0, 1, 1, 1],
                 hold=([1.0, 0.5, 1.0, 0.25, 0.875], [0.75, 1.0, 0.625, nan, 1.0]))  # fmt: skip
    _write_shard(root / "train" / "shard_001_of_002.npz", hand, [1, 1])  # not re-judged
    kw = dict(root=root, catalog=catalog, hand=hand, num_points=N, cache_dir=tmp_path / "c")
    assert len(C2GSynthDataset("train", min_hold_rate=None, **kw)) == 7
    ds = C2GSynthDataset("train", min_hold_rate=0.75, **kw)
    assert len(ds) == 4  # rows 0 and 4 of the judged shard, both of the other
    assert ds.object_ids.tolist().count(RECIPES[0].object_id) == 1
    ids = np.array([RECIPES[i].object_id for i in (0, 1, 1, 1)])
    np.testing.assert_array_equal(np.sort(ds.object_ids), np.sort(ids))
    # the object minimum counts what the filter leaves: the can keeps one grasp, so a minimum of 2 drops it
    assert set(C2GSynthDataset("train", min_hold_rate=0.75, min_grasps_per_object=2, **kw).object_ids) == {
        RECIPES[1].object_id}


def test_by_default_each_split_applies_its_own_grasp_set_bar(hand, tmp_path) -> None:
    root = tmp_path / "grasps"
    catalog = tmp_path / "objects.json"
    write_entries(catalog, [CatalogEntry(r, s, (0.1, 0.1, 0.1), 1e-4, 100) for r in RECIPES for s in ("train", "val")])
    hold = ([1.0] * 20 + [0.5] * 5, [1.0] * 25)  # 20 hold in every run, 5 only in half of them under −z
    for split in ("train", "val"):
        _write_shard(root / split / "shard_000_of_001.npz", hand, [0] * 25, hold=hold)
    kw = dict(root=root, catalog=catalog, hand=hand, num_points=N, cache_dir=tmp_path / "c", min_grasps_per_object=1)
    assert all(gs.grasp_set_min_hold_rate(s) == gs.DEFAULT_MIN_HOLD_RATE for s in ("train", "val", "test"))
    assert gs.grasp_set_min_hold_rate("extra") is None  # a split the mapping does not name keeps every grasp
    for split in ("train", "val"):
        assert len(C2GSynthDataset(split, **kw)) == 20 and C2GSynthDataset(split, **kw).min_hold_rate == 0.75
        assert len(C2GSynthDataset(split, min_hold_rate=None, **kw)) == 25
    with pytest.raises(ValueError, match="min_hold_rate must be in"):
        gs.resolve_min_hold_rate(1.5, "val")
