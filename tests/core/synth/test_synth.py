"""Tests of the C2G-Synth grasp synthesiser: energies, init, skinning, labels, storage, the smoke run, export."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
import trimesh

from c2g_core.data import store as gs
from c2g_core.data.export import export_split
from c2g_core.geometry.normals import vertex_normals
from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.geometry.sdf import build_sdf_grid
from c2g_core.hand import anatomy, default_hand
from c2g_core.hand.lbs import MeanShapeSkinning
from c2g_core.objects.catalog import read_catalog, read_catalog_entries
from c2g_core.scripts.data import SYNTH_PRESETS
from c2g_core.synth import energies as en
from c2g_core.synth import run as synth_run
from c2g_core.synth.init import InitConfig, angles_to_pose, hand_frame, initial_hands
from c2g_core.synth.optimise import OptimConfig, hand_context, label_grasp_types


@pytest.fixture(scope="module")
def hand():
    return default_hand()


@pytest.fixture(scope="module")
def ctx(hand):
    return hand_context(hand)


@pytest.fixture(scope="module")
def sphere_sdf():
    mesh = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    return build_sdf_grid((np.asarray(mesh.vertices), np.asarray(mesh.faces)), resolution=40, padding=0.03)


# ----------------------------------------------------------------------------- energies
def test_force_closure_zero_for_opposing_normals() -> None:
    pts = torch.tensor([[[0.03, 0.0, 0.0], [-0.03, 0.0, 0.0]]])
    nrm = torch.tensor([[[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]])
    assert float(en.force_closure_energy(pts, nrm)) == pytest.approx(0.0, abs=1e-12)
    same = torch.tensor([[[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    assert float(en.force_closure_energy(pts, same)) == pytest.approx(4.0)
    # Opposing but offset normals leave a net torque.
    off = torch.tensor([[[0.03, 0.02, 0.0], [-0.03, 0.0, 0.0]]])
    assert float(en.force_closure_energy(off, nrm)) > 0.0


def test_penetration_and_distance_terms(sphere_sdf) -> None:
    far = torch.tensor([[[0.2, 0.0, 0.0], [0.0, 0.3, 0.0]]])
    assert float(en.hand_penetration_energy(sphere_sdf.query(far))) == 0.0
    inside = torch.tensor([[[0.0, 0.0, 0.0], [0.035, 0.0, 0.0]]])
    pen = float(en.hand_penetration_energy(sphere_sdf.query(inside)))
    assert pen == pytest.approx(0.04 + 0.005, abs=5e-3)  # trilinear error at the peak
    on = torch.tensor([[[0.04, 0.0, 0.0]]])
    assert float(en.contact_distance_energy(sphere_sdf.query(on))) < 1e-3


def test_sdf_normals_point_outward(sphere_sdf) -> None:
    dirs = torch.nn.functional.normalize(torch.randn(50, 3, generator=torch.Generator().manual_seed(0)), dim=-1)
    n = en.sdf_normals(sphere_sdf, 0.04 * dirs)
    assert float((n * dirs).sum(-1).min()) > 0.97


def test_inside_hand_term_zero_when_far(hand) -> None:
    z = torch.zeros(1, 3)
    out = hand(z, torch.zeros(1, 45), transl=z)
    n = vertex_normals(out.vertices, hand.faces)
    far = torch.tensor([[1.0, 1.0, 1.0], [0.5, 0.5, 0.5]])
    assert float(en.object_inside_hand_energy(far, out.vertices, n)) == 0.0
    centre = out.vertices[0, hand.parts == 0].mean(0, keepdim=True)  # inside the palm
    assert float(en.object_inside_hand_energy(centre, out.vertices, n)) > 0.0


def test_self_penetration_zero_at_rest_and_positive_when_touching(hand, ctx) -> None:
    z = torch.zeros(1, 3)
    kp = hand(z, torch.zeros(1, 45), transl=z).keypoints[:, ctx.spen_keypoints]
    assert float(en.self_penetration_energy(kp, ctx.spen_pairs)) == 0.0
    a, b = ctx.spen_pairs[0]
    kp2 = kp.clone()
    kp2[0, b] = kp2[0, a]
    assert float(en.self_penetration_energy(kp2, ctx.spen_pairs)) > 0.0


def test_prior_and_joint_limits(hand, ctx) -> None:
    t = ctx.templates[:1]
    assert float(en.prior_energy(t, t)) == 0.0
    assert float(hand.joint_limit_penalty(angles_to_pose(hand, t))) == pytest.approx(0.0, abs=1e-10)


# ----------------------------------------------------------------------------- hand helpers
def test_angles_to_pose_inverts_anatomical_angles(hand) -> None:
    ang = 0.3 * torch.randn(4, 15, 3, generator=torch.Generator().manual_seed(1))
    back = anatomy.anatomical_angles(angles_to_pose(hand, ang), hand.joint_frames)
    torch.testing.assert_close(back, ang, atol=1e-5, rtol=0)


def test_fast_skinning_matches_hand_model(hand) -> None:
    g = torch.Generator().manual_seed(2)
    orient, transl = torch.randn(3, 3, generator=g), torch.randn(3, 3, generator=g)
    pose = 0.3 * torch.randn(3, 45, generator=g)
    ref = hand(orient, pose, transl=transl)
    fast = MeanShapeSkinning(hand, torch.arange(0, hand.num_verts, 4))(orient, pose, transl)
    torch.testing.assert_close(fast.vertices, ref.vertices, atol=1e-5, rtol=0)
    torch.testing.assert_close(fast.keypoints, ref.keypoints, atol=1e-5, rtol=0)


def test_initial_hands_face_the_object_and_are_seeded(hand) -> None:
    mesh = trimesh.creation.box(extents=(0.06, 0.08, 0.12))
    a = initial_hands(hand, mesh, 8, InitConfig(normal_jitter=0.0), np.random.default_rng(0))
    b = initial_hands(hand, mesh, 8, InitConfig(normal_jitter=0.0), np.random.default_rng(0))
    torch.testing.assert_close(a.transl, b.transl, rtol=0, atol=0)
    frame = hand_frame(hand)
    rot = axis_angle_to_matrix(a.global_orient).double()
    palm = (rot @ torch.as_tensor(frame.palmar)[:, None])[..., 0]
    wrist = torch.as_tensor(frame.wrist)
    centre = (rot @ torch.as_tensor(frame.palm_centre - frame.wrist)[:, None])[..., 0] + wrist
    centre = centre + a.transl.double()
    to_obj = torch.nn.functional.normalize(-centre, dim=-1)
    assert float((palm * to_obj).sum(-1).min()) > 0.3
    assert len(set(a.template.tolist())) > 1


def test_grasp_type_labels() -> None:
    rows = torch.tensor([
        [1, 1, 1, 1, 1, 0],  # palm + thumb + fingers
        [0, 1, 1, 0, 0, 0],  # thumb + index
        [0, 1, 1, 1, 0, 0],  # thumb + index + middle
        [0, 1, 1, 1, 1, 1],  # thumb + 4 fingers
        [0, 1, 1, 0, 0, 0],  # thumb + index side
        [0, 0, 1, 1, 0, 0],  # no thumb
    ], dtype=torch.bool)  # fmt: skip
    side = torch.tensor([0, 0, 0, 0, 1, 0], dtype=torch.bool)
    assert label_grasp_types(rows, side) == ["power", "pinch", "tripod", "precision", "side", "other"]


# ----------------------------------------------------------------------------- storage
def test_npz_writer_is_deterministic(tmp_path: Path) -> None:
    cols = {"a": np.arange(5, dtype=np.float32), "s": np.array(["x", "yy"], dtype="<U8"),
            "meta_json": gs.meta_array({"k": 1})}  # fmt: skip
    gs.write_npz_atomic(tmp_path / "a.npz", cols)
    gs.write_npz_atomic(tmp_path / "b.npz", cols)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    back = gs.read_npz(tmp_path / "a.npz")
    assert back["s"].tolist() == ["x", "yy"] and gs.read_meta(back) == {"k": 1}
    assert not list(tmp_path.glob(".*tmp"))


def test_shard_names_carry_the_seed_pass() -> None:
    assert gs.shard_name(3, 53) == "shard_003_of_053.npz"  # seed 0 keeps the original name
    assert gs.shard_name(3, 53, seed=2) == "shard_003_of_053_seed2.npz"
    for args in ((3, 53, 0), (3, 53, 2), (0, 1, 17)):
        assert gs.parse_shard_name(gs.shard_name(*args)) == args
    for other in ("shard_003_of_053_seed0.npz", "shard_003_of_053.npz.tmp", "xshard_003_of_053.npz", "a.npz"):
        assert gs.parse_shard_name(other) is None, other
    assert gs.partial_dir(Path("r"), "train", 3, 53, seed=2) == Path("r/.partial/train/shard_003_of_053_seed2")
    with pytest.raises(ValueError, match="≥ 0"):
        gs.shard_name(0, 1, seed=-1)


def test_shards_list_pass_by_pass(tmp_path: Path) -> None:
    names = ["shard_001_of_004.npz", "shard_000_of_001_seed1.npz", "shard_000_of_004.npz", "shard_002_of_003_seed2.npz",
             "shard_000_of_003_seed2.npz", "notes.txt", ".shard_002_of_004.npz.99.tmp"]  # fmt: skip
    (tmp_path / "test").mkdir()
    for n in names:
        (tmp_path / "test" / n).write_bytes(b"")
    # seed 0 first, so a later pass appends its grasps instead of coming first in name order ("_of_001" < "_of_004")
    assert [p.name for p in gs.list_shards(tmp_path, "test")] == [
        "shard_000_of_004.npz", "shard_001_of_004.npz", "shard_000_of_001_seed1.npz",
        "shard_000_of_003_seed2.npz", "shard_002_of_003_seed2.npz",
    ]  # fmt: skip


def test_top_up_shards_are_the_one_shard_passes() -> None:
    assert gs.is_top_up_shard(Path("train/shard_000_of_001_seed3.npz"))
    assert not gs.is_top_up_shard("train/shard_000_of_053.npz")
    assert not gs.is_top_up_shard("train/shard_004_of_053_seed1.npz")
    assert not gs.is_top_up_shard("notes.txt")


def test_parse_shard() -> None:
    assert synth_run.parse_shard("2/5") == ([2], 5)
    assert synth_run.parse_shard("all/3") == ([0, 1, 2], 3)
    with pytest.raises(ValueError):
        synth_run.parse_shard("5/5")


def test_skipped_objects_leave_the_other_objects_in_their_shards(tmp_path: Path, monkeypatch) -> None:
    made: dict[int, list[str]] = {}

    def record(cfg, n, shards):
        made.update((i, [r.object_id for r in members]) for i, members in shards)

    monkeypatch.setattr(synth_run, "_make_shards", record)
    ids = [r.object_id for r in read_catalog(synth_run.DEFAULT_CATALOG_PATH)["val"]]
    cfg = synth_run.SynthConfig(split="val", shard="all/3", out=tmp_path, progress=False)
    synth_run.run_synth(cfg)
    full = dict(made)
    assert sorted(sum(full.values(), [])) == sorted(ids)
    made.clear()
    skip = (ids[0], ids[4], ids[5])
    synth_run.run_synth(dataclasses.replace(cfg, skip_object_ids=skip))
    assert made == {i: [o for o in full[i] if o not in skip] for i in full}
    assert synth_run.content_config(dataclasses.replace(cfg, skip_object_ids=skip)) == synth_run.content_config(cfg)
    with pytest.raises(ValueError, match="not among the val objects"):
        synth_run.run_synth(dataclasses.replace(cfg, skip_object_ids=("no_such_object",)))


# ----------------------------------------------------------------------------- end to end (smoke preset)
def _small_test_objects(n: int) -> tuple[str, ...]:
    entries = [e for e in read_catalog_entries(synth_run.DEFAULT_CATALOG_PATH) if e.split == "test"]
    entries.sort(key=lambda e: (e.num_faces, e.recipe.object_id))
    return tuple(sorted(e.recipe.object_id for e in entries[:n]))


@pytest.fixture(scope="module")
def smoke_cfg() -> synth_run.SynthConfig:
    return dataclasses.replace(SYNTH_PRESETS["smoke"][1], split="test", object_ids=_small_test_objects(2),
                               shard="0/1", progress=False)  # fmt: skip


@pytest.fixture(scope="module")
def smoke_shard(tmp_path_factory, smoke_cfg) -> Path:
    out = tmp_path_factory.mktemp("grasps")
    paths = synth_run.run_synth(dataclasses.replace(smoke_cfg, out=out))
    assert paths == [gs.shard_path(out, "test", 0, 1)]
    return paths[0]


def test_smoke_writes_a_valid_shard(smoke_shard: Path, smoke_cfg) -> None:
    arr = gs.read_npz(smoke_shard)
    k = len(arr["object_id"])
    assert k >= 1
    for name, (dt, shape) in gs.GRASP_COLUMNS.items():
        assert arr[name].shape == (k, *shape), name
        assert arr[name].dtype == np.dtype(dt), name
    meta = gs.read_meta(arr)
    assert meta["seed"] == smoke_cfg.seed and meta["version"] == synth_run.SYNTH_VERSION
    assert set(arr["object_id"].tolist()) <= set(smoke_cfg.object_ids)
    assert set(arr["hand_model"].tolist()) == {"default"}
    assert not (smoke_shard.parent.parent / ".partial" / "test" / "shard_000_of_001").exists()


def test_smoke_rerun_skips_and_regenerates_bit_for_bit(
    smoke_shard: Path, smoke_cfg, tmp_path: Path, monkeypatch
) -> None:
    before = smoke_shard.stat().st_mtime_ns
    calls: list[str] = []
    real = synth_run.synthesize_object
    monkeypatch.setattr(synth_run, "synthesize_object", lambda r, c: calls.append(r.object_id) or real(r, c))
    synth_run.run_synth(dataclasses.replace(smoke_cfg, out=smoke_shard.parent.parent))
    assert calls == [] and smoke_shard.stat().st_mtime_ns == before
    fresh = synth_run.run_synth(dataclasses.replace(smoke_cfg, out=tmp_path))[0]
    assert fresh.read_bytes() == smoke_shard.read_bytes()


def test_smoke_resumes_after_interruption(smoke_shard: Path, smoke_cfg, tmp_path: Path, monkeypatch) -> None:
    real = synth_run.synthesize_object
    calls: list[str] = []

    def dies_on_second(recipe, cfg):
        calls.append(recipe.object_id)
        if len(calls) == 2:
            raise KeyboardInterrupt("simulated kill")
        return real(recipe, cfg)

    cfg = dataclasses.replace(smoke_cfg, out=tmp_path)
    monkeypatch.setattr(synth_run, "synthesize_object", dies_on_second)
    with pytest.raises(KeyboardInterrupt):
        synth_run.run_synth(cfg)
    pdir = gs.partial_dir(tmp_path, "test", 0, 1)
    assert len(list(pdir.glob("*.npz"))) == 1 and not gs.shard_path(tmp_path, "test", 0, 1).exists()
    calls.clear()
    monkeypatch.setattr(synth_run, "synthesize_object", lambda r, c: calls.append(r.object_id) or real(r, c))
    path = synth_run.run_synth(cfg)[0]
    assert len(calls) == 1
    assert path.read_bytes() == smoke_shard.read_bytes()
    # A resumed shard with other settings is refused instead of mixing checkpoints.
    pdir.mkdir(parents=True)
    (pdir / "config.json").write_text("{}")
    path.unlink()
    with pytest.raises(RuntimeError, match="other settings"):
        synth_run.run_synth(cfg)


def test_a_worker_pool_across_shards_makes_the_same_bytes(smoke_cfg, tmp_path: Path) -> None:
    ids = _small_test_objects(3)
    pooled = dataclasses.replace(smoke_cfg, object_ids=ids, shard="all/2", workers=2, out=tmp_path / "pool")
    paths = synth_run.run_synth(pooled)
    assert [p.name for p in paths] == ["shard_000_of_002.npz", "shard_001_of_002.npz"]
    assert not (tmp_path / "pool" / ".partial" / "test" / "shard_000_of_002").exists()
    assert not (tmp_path / "pool" / ".partial" / "test" / "shard_001_of_002").exists()
    for k, path in enumerate(paths):
        alone = dataclasses.replace(pooled, shard=f"{k}/2", workers=0, out=tmp_path / f"alone{k}")
        assert synth_run.run_synth(alone)[0].read_bytes() == path.read_bytes()
    assert sorted(sum((gs.read_meta(gs.read_npz(p))["objects"] for p in paths), [])) == sorted(ids)


def test_a_second_seed_is_a_second_pass_next_to_the_first(smoke_shard: Path, smoke_cfg, tmp_path: Path) -> None:
    from c2g_core.data.datasets import C2GSynthDataset
    from c2g_core.data.stats import summarize_split

    root = tmp_path / "grasps"
    (root / "test").mkdir(parents=True)
    first = root / "test" / smoke_shard.name
    first.write_bytes(smoke_shard.read_bytes())
    cfg = dataclasses.replace(smoke_cfg, out=root, seed=1)
    second = synth_run.run_synth(cfg)[0]
    assert second == gs.shard_path(root, "test", 0, 1, seed=1) and second.name == "shard_000_of_001_seed1.npz"
    assert first.read_bytes() == smoke_shard.read_bytes()  # the seed-0 pass is left alone
    a, b = gs.read_npz(first), gs.read_npz(second)
    assert gs.read_meta(b)["seed"] == 1 and len(b["object_id"]) >= 1
    assert not any(np.array_equal(x, y) for x in a["transl"] for y in b["transl"])  # other candidates, not copies
    assert gs.list_shards(root, "test") == [first, second]
    every = gs.load_split_grasps(root, "test", min_grasps=1)  # a smoke pass has fewer than 20 grasps per object
    assert len(every["object_id"]) == len(a["object_id"]) + len(b["object_id"])
    r = summarize_split(root, "test")
    assert r["passes"] == {"0": {"done": 1, "total": 1}, "1": {"done": 1, "total": 1}}
    ds = C2GSynthDataset("test", root=root, num_points=64, cache_dir=tmp_path / "cache", min_grasps_per_object=1)
    assert ds.shard_paths == [first, second] and len(ds) == len(a["object_id"]) + len(b["object_id"])
    assert synth_run.run_synth(cfg) == [second]  # rerunning the pass skips it


def test_verify_regenerates_a_shard_from_its_recorded_settings(smoke_shard: Path, tmp_path: Path, capsys) -> None:
    from c2g_core.scripts.data import VerifyCommand, verify

    assert synth_run.verify_shard(smoke_shard, workers=0, progress=False) == []
    arr = gs.read_npz(smoke_shard)
    arr["transl"] = arr["transl"] + np.float32(1e-6)  # a tampered copy, one column off by a micrometre
    bad = tmp_path / smoke_shard.name
    gs.write_npz_atomic(bad, arr)
    with pytest.raises(SystemExit) as exc:
        verify(VerifyCommand(shards=(smoke_shard, bad), workers=0))
    assert exc.value.code == 1
    out = capsys.readouterr().out
    assert f"{smoke_shard}: regenerated byte-identical" in out and f"{bad}: DIFFERS in transl\n" in out
    meta = gs.read_meta(arr)
    with pytest.raises(ValueError, match="made by synthesis version"):
        synth_run.config_from_meta({**meta, "version": "c2g-synth-0"})
    with pytest.raises(ValueError, match="no field"):
        synth_run.config_from_meta({**meta, "config": {**meta["config"], "brand_new_knob": 1}})
    # a single-run shard of a version that also recorded the (unused) robust settings still verifies
    assert "robust_runs" not in meta["config"]["filter"]  # a single-run filter records none of them
    older = {**meta["config"], "filter": {**meta["config"]["filter"], "robust_runs": 0, "robust_seed": 0,
                                          "min_hold_rate": 0.75}}  # fmt: skip
    assert synth_run.config_from_meta({**meta, "config": older}) == synth_run.config_from_meta(meta)


def test_export_format(smoke_shard: Path, hand, tmp_path: Path) -> None:
    folders = export_split(hand, smoke_shard.parent.parent, "test", tmp_path, limit=1, num_points=256, min_grasps=1)
    assert len(folders) == 1
    z = gs.read_npz(folders[0] / "grasps.npz")
    k = z["global_orient"].shape[0]
    assert z["hand_verts"].shape == (k, hand.num_verts, 3) and z["hand_faces"].shape == tuple(hand.faces.shape)
    assert z["points"].shape == (256, 3) and z["contact"].shape == (k, 256)
    assert 0.0 <= z["contact"].min() and z["contact"].max() <= 1.0
    t = {k: torch.as_tensor(z[k]) for k in ("global_orient", "hand_pose", "transl")}
    ref = hand(t["global_orient"], t["hand_pose"], transl=t["transl"])
    np.testing.assert_allclose(z["hand_verts"], ref.vertices.numpy(), atol=1e-6)
    mesh = trimesh.load(folders[0] / "object.obj", process=False)
    assert mesh.extents.max() < 0.3  # metres
    again = export_split(hand, smoke_shard.parent.parent, "test", tmp_path / "b", limit=1, num_points=256,
                         min_grasps=1)
    assert (again[0] / "grasps.npz").read_bytes() == (folders[0] / "grasps.npz").read_bytes()


def test_synth_help_runs() -> None:
    res = subprocess.run([sys.executable, "-m", "c2g_core.scripts.data", "synth", "default", "--help"],
                         capture_output=True, text=True, timeout=120, check=False)  # fmt: skip
    assert res.returncode == 0
    for opt in ("--split", "--shard", "--seed", "--grasps-per-object", "--hands-per-object", "--iterations",
                "--limit-objects", "--skip-object-ids", "--out", "--workers", "--filter.max-vol-cm3"):
        assert opt in res.stdout, opt


def test_catalog_has_the_split(smoke_cfg) -> None:
    assert set(smoke_cfg.object_ids) <= {r.object_id for r in read_catalog(synth_run.DEFAULT_CATALOG_PATH)["test"]}


def test_optim_config_defaults_follow_the_lessons() -> None:
    c = OptimConfig()
    assert c.temperature == 5.0 and c.contact_redraw <= 0.1 and synth_run.SynthConfig().iterations >= 800


def test_stats_summarise_the_smoke_shard(smoke_shard: Path, capsys) -> None:
    from c2g_core.data.stats import summarize_split
    from c2g_core.scripts.data import StatsCommand, print_stats

    cols = gs.read_npz(smoke_shard)
    root = smoke_shard.parents[1]
    split = smoke_shard.parent.name
    r = summarize_split(root, split)
    assert r["shards_done"] == 1 and r["grasps"] == len(cols["object_id"]) > 0
    assert r["objects"] == len(set(cols["object_id"].tolist()))
    assert sum(r["grasp_types"].values()) == r["grasps"]
    assert r["vol_cm3"]["mean"] == pytest.approx(float(np.mean(cols["vol_cm3"])))
    print_stats(StatsCommand(splits=(split,), root=root))
    out = capsys.readouterr().out
    assert f"{r['grasps']} grasps on {r['objects']} objects" in out
    n_test = len(read_catalog(synth_run.DEFAULT_CATALOG_PATH)["test"])
    assert f"of its {n_test} objects ≥ 10: " in out and "approach side % +x " in out
    assert sum(summarize_split(root, split, palmar_rest=np.array([0.0, 0, 1]))["approach_side_pct"].values()) == (
        pytest.approx(100.0)
    )


def test_approach_sides_and_their_spread() -> None:
    from c2g_core.data.stats import approach_sides, approach_summary

    palmar = np.array([0.0, 0.0, 1.0])  # palm faces +z at rest
    orient = np.array([[0.0, 0.0, 0.0], [np.pi, 0.0, 0.0], [0.0, np.pi / 2, 0.0]])
    sides = approach_sides(orient, palmar)
    np.testing.assert_allclose(sides, [[0, 0, -1], [0, 0, 1], [-1, 0, 0]], atol=1e-12)  # palm down: hand from above
    ids = np.array(["a"] * 3)
    r = approach_summary(ids, sides, min_grasps=3)
    assert r["approach_side_pct"]["-z"] == pytest.approx(100 / 3) and r["approach_side_pct"]["+y"] == 0.0
    assert r["approach_resultant_median"] == pytest.approx(np.linalg.norm(sides.mean(0)))
    same = approach_summary(np.array(["b"] * 5), np.tile([0.0, 0.0, 1.0], (5, 1)))
    opposite = approach_summary(np.array(["c"] * 6), np.array([[1.0, 0, 0], [-1.0, 0, 0]] * 3))
    assert same["approach_resultant_median"] == pytest.approx(1.0) and same["approach_side_pct"]["+z"] == 100.0
    assert opposite["approach_resultant_median"] == pytest.approx(0.0, abs=1e-12)
    assert approach_summary(np.array(["d"] * 2), sides[:2])["approach_objects_measured"] == 0  # too few grasps


def test_coverage_counts_objects_at_each_bar() -> None:
    from c2g_core.data.stats import coverage

    cols = {"object_id": np.array(["a"] * 25 + ["b"] * 12 + ["c"] * 3 + ["z"] * 40)}  # z: not in the split
    r = coverage(cols, ["a", "b", "c", "d"])
    assert r["catalog_objects"] == 4 and r["objects_with_at_least"] == {"10": 2, "20": 1}
    assert r["grasp_set"] == {"min_grasps": 1, "objects": 3, "grasps": 40, "left_out": {"d": 0}}
    held_out = coverage(cols, ["a", "b", "c", "d"], min_grasps=20)["grasp_set"]
    assert held_out == {"min_grasps": 20, "objects": 1, "grasps": 25, "left_out": {"b": 12, "c": 3, "d": 0}}
    assert coverage(None, ["a"], bars=(1,))["objects_with_at_least"] == {"1": 0}


def test_the_grasp_set_of_val_and_test_leaves_out_objects_under_20_grasps(tmp_path: Path) -> None:
    ids = np.array(["a"] * 20 + ["b"] * 19 + ["c"] * 1)
    keep, left_out = gs.grasp_set_mask(ids, 20)
    assert keep.tolist() == [True] * 20 + [False] * 20 and left_out == {"b": 19, "c": 1}
    assert gs.min_grasps_per_object("val") == gs.min_grasps_per_object("test") == 20
    assert gs.min_grasps_per_object("train") == 1
    rows = {k: np.zeros((len(ids), *shape), dtype=dt) for k, (dt, shape) in gs.GRASP_COLUMNS.items()}
    rows["object_id"] = ids
    rows["transl"][:, 0] = np.arange(len(ids))
    for split in ("train", "test"):
        gs.write_npz_atomic(gs.shard_path(tmp_path, split, 0, 1), {**rows, "meta_json": gs.meta_array({})})
    test = gs.load_split_grasps(tmp_path, "test")
    assert test["object_id"].tolist() == ["a"] * 20 and test["transl"][:, 0].tolist() == list(range(20))
    assert len(gs.load_split_grasps(tmp_path, "test", min_grasps=1)["object_id"]) == 40
    assert len(gs.load_split_grasps(tmp_path, "train")["object_id"]) == 40
