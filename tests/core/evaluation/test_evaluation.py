"""`c2g eval` end to end on two bundled objects with tiny untrained checkpoints (one with GT grasps)."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest
import torch
import trimesh

from c2g_core.checkpoint import save_checkpoint
from c2g_core.data.store import GRASP_COLUMNS, shard_path, write_npz_atomic
from c2g_core.evaluation import (
    PAPER_ROWS,
    EvalConfig,
    Row,
    objects_of_run,
    register_row,
    registered_rows,
    resolve_objects,
    row_names,
)
from c2g_core.evaluation import run_eval as _run_eval
from c2g_core.evaluation.config import DEFAULT_CATALOG
from c2g_core.evaluation.report import PAPER_TABLE1, PAPER_TABLE2, embed_2d
from c2g_core.evaluation.rows import object_seed
from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.networks import Param2Mesh
from c2g_core.networks.param2mesh import Param2MeshConfig
from c2g_core.objects.catalog import read_catalog
from c2g_core.pipeline import EngineConfig
from c2g_core.refine import RefineConfig
from tests.core.scripts.test_generate import write_tiny_checkpoints
from tests.core.test_pipeline import tiny_encoder

pytest.importorskip("pybullet")

METRIC_KEYS = ("dep_cm", "vol_cm3", "sd_mean_cm", "sd_std_cm", "cr_pct", "div_cm", "gsr_pct", "egsr_pct", "rgsr_pct")
ALL_ROWS, ROW_NAMES = PAPER_ROWS, row_names()


def run_eval(cfg):
    """The results in their results.json form."""
    return _run_eval(cfg).to_dict()


def write_tiny_param2mesh(directory) -> None:
    torch.manual_seed(1)
    cfg = Param2MeshConfig(latent_dim=8, object_encoder=tiny_encoder(3), hidden=16)
    save_checkpoint(directory / "param2mesh.safetensors", Param2Mesh(cfg, default_hand()).eval(),
                    {"model": dataclasses.asdict(cfg)})  # fmt: skip


def write_export_dir(root) -> None:
    """Two objects in the `c2g data export` layout; the mug has three GT grasps (file frame, metres)."""
    hand = default_hand()
    for name, gt in (("mug", True), ("sphere", False)):
        obj = load_object(name)
        folder = root / name
        folder.mkdir(parents=True)
        # write the object off-centre, so the loader's re-centring of the GT grasps is exercised
        offset = np.array([0.01, -0.02, 0.03])
        trimesh.Trimesh(obj.vertices + offset, obj.faces, process=False).export(folder / "object.obj")
        if not gt:
            continue
        g = torch.Generator().manual_seed(3)
        orient = 0.5 * torch.randn(3, 3, generator=g)
        pose = 0.2 * torch.randn(3, 45, generator=g)
        with torch.no_grad():
            wrist = hand(orient, hand.hand_pose_from_full(pose)).vertices.mean(dim=1)
        # put the hand's centre just outside the mug's side
        transl = torch.tensor([[0.0, 0.0, 0.0]]) - wrist + torch.tensor([[0.06, 0.0, 0.0]]) + torch.as_tensor(offset)
        with torch.no_grad():
            verts = hand(orient, hand.hand_pose_from_full(pose), transl=transl.float()).vertices
        np.savez(folder / "grasps.npz", hand_verts=verts.numpy(), hand_faces=hand.faces.numpy(),
                 global_orient=orient.numpy(), hand_pose=pose.numpy(), transl=transl.float().numpy())  # fmt: skip


@pytest.fixture(scope="module")
def setup(tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    ckpt = root / "ckpt"
    ckpt.mkdir()
    write_tiny_checkpoints(ckpt)
    write_tiny_param2mesh(ckpt)
    objects = root / "objects"
    objects.mkdir()
    write_export_dir(objects)
    engine = EngineConfig(checkpoint=ckpt, num_points=256, sdf_resolution=24)
    cfg = EvalConfig(objects=(str(objects),), grasps_per_object=2, engine=engine, refine=RefineConfig(steps=3),
                     workers=1, progress=False, out=root / "run1", seed=5, robust_runs=2)  # fmt: skip
    return root, cfg, run_eval(cfg)


def test_objects_of_run_rebuilds_the_evaluated_objects(setup) -> None:
    _, cfg, _ = setup
    rebuilt = objects_of_run(json.loads((cfg.out / "results.json").read_text())["config"])
    evaluated = {o.name: o.mesh for o in resolve_objects(cfg)}
    assert sorted(rebuilt) == sorted(evaluated) and len(rebuilt) == 2
    for name, mesh in evaluated.items():  # same seed and point count: the same surface samples
        assert rebuilt[name].points.shape == (256, 3)
        np.testing.assert_array_equal(rebuilt[name].points, mesh.points)
        np.testing.assert_array_equal(rebuilt[name].vertices, mesh.vertices)


def test_outputs_and_schema(setup) -> None:
    _, cfg, results = setup
    for name in ("results.json", "table.md", "scatter_vol_sd.png", "tsne_pose.png", "poses.npz"):
        assert (cfg.out / name).is_file() and (cfg.out / name).stat().st_size > 0
    on_disk = json.loads((cfg.out / "results.json").read_text())
    assert set(on_disk) >= {"rows", "grasps", "config"}
    paper_rows = {ROW_NAMES[k] for k in ALL_ROWS}
    assert set(on_disk["rows"]) == paper_rows  # every paper row: the mug has GT, Param2Mesh weights exist
    for name, row in on_disk["rows"].items():
        assert set(METRIC_KEYS) <= set(row)
        assert all(np.isfinite(row[k]) for k in METRIC_KEYS)
        assert 0 <= row["cr_pct"] <= 100 and 0 <= row["gsr_pct"] <= 100 and row["sd_std_cm"] >= 0
        # GT rows only on the mug (3 GT grasps, K = 2), generated rows on both objects
        assert row["num_grasps"] == (2 if "GT" in name else 4)
    assert len(on_disk["grasps"]) == sum(r["num_grasps"] for r in on_disk["rows"].values())
    g = on_disk["grasps"][0]
    fields = {"row", "object", "index", "depth_cm", "vol_cm3", "vol_filled_cm3", "sd_cm", "in_contact", "success"}
    assert fields <= set(g)
    for r in on_disk["grasps"]:
        assert r["success"] == (r["vol_cm3"] < 5.0 and r["sd_cm"] < 2.0)
        assert r["vol_filled_cm3"] >= r["vol_cm3"] - 1e-9
        assert r["hold_rate"] in (0.0, 0.5, 1.0)  # 2 perturbed runs
        assert r["success_robust"] == (r["vol_cm3"] < 5.0 and r["hold_rate"] >= 0.5)
    for name, row in on_disk["rows"].items():
        rec = [r for r in on_disk["grasps"] if r["row"] == name]
        want = 100 * np.mean([r["hold_rate"] if r["vol_cm3"] < 5.0 else 0.0 for r in rec])
        assert row["egsr_pct"] == pytest.approx(want)
        assert row["rgsr_pct"] == pytest.approx(100 * np.mean([r["success_robust"] for r in rec]))
    assert on_disk["config"]["grasps_per_object"] == 2 and on_disk["config"]["seed"] == 5
    poses = np.load(cfg.out / "poses.npz")
    assert poses["hand_pose"].shape == (len(on_disk["grasps"]), 45)


def test_gt_rows_use_the_gt_hands(setup) -> None:
    _, cfg, results = setup
    objects = {o.name: o for o in resolve_objects(cfg)}
    assert objects["mug"].gt is not None and objects["sphere"].gt is None
    # the GT translation was moved into the (re-centred) object frame: the posed GT hand matches the file's
    mug = objects["mug"]
    hand = default_hand()
    raw = np.load(cfg.objects[0] + "/mug/grasps.npz")
    with torch.no_grad():
        pose = hand.hand_pose_from_full(torch.as_tensor(mug.gt["hand_pose"]))
        orient, transl = torch.as_tensor(mug.gt["global_orient"]), torch.as_tensor(mug.gt["transl"])
        v = hand(orient, pose, transl=transl).vertices.numpy()
    np.testing.assert_allclose(v + mug.mesh.T_file_obj[:3, 3], raw["hand_verts"], atol=1e-5)
    gt = [r for r in results["grasps"] if r["row"] == "GT"]
    assert {r["object"] for r in gt} == {"mug"}


def test_table_lists_rows_and_paper_numbers(setup) -> None:
    _, cfg, _ = setup
    text = (cfg.out / "table.md").read_text()
    for key in ALL_ROWS:
        assert f"| {ROW_NAMES[key]} | c2g, this run |" in text
    assert "Ours, ranked" not in text  # a row outside the paper appears only when it was run
    assert "paper, ContactPose (Tab. 2)" in text and "paper, ObMan (Tab. 1)" in text
    for values in [*PAPER_TABLE2.values(), *PAPER_TABLE1["ObMan"].values(), *PAPER_TABLE1["ContactPose"].values()]:
        assert f"{values['gsr_pct']:.2f}" in text if values["gsr_pct"] is not None else True
        assert f"{values['vol_cm3']:.2f}" in text
    assert "61.37" in text and "58.97" in text and "65.37" in text  # Ours ObMan, Ours CP, Ours (GT) CP


def test_rerun_is_deterministic_and_parallel_matches(setup) -> None:
    root, cfg, results = setup
    # a fresh engine, a subset of the rows and two spawned simulation workers: the same numbers
    again = run_eval(dataclasses.replace(cfg, out=root / "run2", workers=2, rows=("param2mesh", "pap", "pap-gt")))
    names = {"Param2Mesh", "Ours", "Ours (GT)"}
    assert set(again["rows"]) == names
    assert again["rows"] == {n: r for n, r in results["rows"].items() if n in names}
    assert again["grasps"] == [r for r in results["grasps"] if r["row"] in names]


def test_rows_subset_and_files_source(setup, tmp_path) -> None:
    root, cfg, _ = setup
    sub = dataclasses.replace(cfg, objects=("sphere",), rows=("wo-pap", "gt"), out=tmp_path / "sub")
    res = run_eval(sub)
    assert set(res["rows"]) == {"Ours w/o PAP"}  # no GT grasps for a bare file
    paper = {r.key for r in registered_rows() if r.in_paper}
    assert paper == set(ALL_ROWS) and "pap-ranked" in ROW_NAMES and "pap-ranked" not in paper
    assert "pap-sim-ranked" in ROW_NAMES and "pap-sim-ranked" not in paper


def test_ranked_row_keeps_the_best_of_the_candidates(setup, tmp_path) -> None:
    """``pap-ranked`` evaluates the hands ``GraspEngine.synthesize(..., candidates=M)`` keeps, K per object."""
    from c2g_core.pipeline import SamplingConfig, load_engine

    _, cfg, _ = setup
    ranked = dataclasses.replace(cfg, rows=("pap-ranked",), candidates=3, out=tmp_path / "ranked")
    res = run_eval(ranked)
    assert set(res["rows"]) == {"Ours, ranked"} and res["rows"]["Ours, ranked"]["num_grasps"] == 4
    table = (ranked.out / "table.md").read_text()
    assert "| Ours, ranked | c2g, this run |" in table and "M·K PAP hands (M = 3)" in table  # the run's M
    engine = load_engine(cfg.engine)
    mug = next(o for o in resolve_objects(cfg) if o.name == "mug")
    sampling = SamplingConfig(num_grasps=2, seed=object_seed(cfg.seed, "mug"), candidates=3, rank_by="proxy",
                              refine=dataclasses.replace(cfg.refine, mode="pap"))  # fmt: skip
    want = engine.synthesize(mug.mesh, sampling)
    poses = np.load(ranked.out / "poses.npz")
    got = poses["transl"][(poses["row"] == "Ours, ranked") & (poses["object"] == "mug")]
    np.testing.assert_allclose(got, want.transl, atol=1e-6)


def test_embedding_falls_back_for_tiny_sets() -> None:
    y, method = embed_2d(np.random.default_rng(0).normal(size=(3, 48)), seed=0)
    assert y.shape == (3, 2) and method == "PCA"
    y, method = embed_2d(np.random.default_rng(0).normal(size=(12, 48)), seed=0)
    assert y.shape == (12, 2)


def test_cli_help() -> None:
    out = subprocess.run([sys.executable, "-m", "c2g_core.scripts.evaluate", "--help"], capture_output=True, text=True,
                         check=True).stdout  # fmt: skip
    assert "--grasps-per-object" in out and "--objects" in out and "--strict" in out and "--robust-runs" in out


def test_a_registered_row_runs_like_a_built_in_one(setup, tmp_path) -> None:
    """Tools add rows by registering them (never by patching): here, GraspNet's hands shifted 1 m away."""
    _, cfg, results = setup

    def far(ctx):
        p = ctx.prediction.params
        return dataclasses.replace(p, transl=p.transl + torch.tensor([1.0, 0.0, 0.0]))

    if "far-away" not in row_names():
        register_row(Row("far-away", "Far away", "GraspNet's hands moved 1 m from the object.", far, 99,
                         in_paper=False))  # fmt: skip
    with pytest.raises(ValueError, match="already registered"):
        register_row(Row("far-away", "Far away", "again", far, 99, in_paper=False))
    res = run_eval(dataclasses.replace(cfg, rows=("wo-pap", "far-away"), out=tmp_path / "far"))
    assert list(res["rows"]) == ["Ours w/o PAP", "Far away"]
    far_rec = [r for r in res["grasps"] if r["row"] == "Far away"]
    assert len(far_rec) == 4 and not any(r["in_contact"] or r["success"] for r in far_rec)
    assert res["rows"]["Far away"]["egsr_pct"] == 0.0
    assert "| Far away | c2g, this run |" in (tmp_path / "far" / "table.md").read_text()
    with pytest.raises(ValueError, match="unknown row"):
        run_eval(dataclasses.replace(cfg, rows=("nope",), out=tmp_path / "nope"))


def test_split_objects_take_gt_from_shards(tmp_path) -> None:
    first = read_catalog(DEFAULT_CATALOG)["test"][0].object_id
    rng = np.random.default_rng(0)
    cols = {"object_id": np.array([first, first, "not_in_the_split"]), "object_scale": np.ones(3, np.float32),
            "global_orient": rng.normal(size=(3, 3)).astype(np.float32),
            "hand_pose": rng.normal(size=(3, 45)).astype(np.float32),
            "transl": rng.normal(size=(3, 3)).astype(np.float32)}  # fmt: skip
    full = {k: np.zeros((3, *shape), dtype=dtype) for k, (dtype, shape) in GRASP_COLUMNS.items()}
    write_npz_atomic(shard_path(tmp_path, "test", 0, 1), {**full, **cols})
    cfg = EvalConfig(objects=("test",), grasps_root=tmp_path, limit_objects=2, engine=EngineConfig(num_points=64))
    held_out = resolve_objects(cfg)  # 2 GT grasps: not in the test split's grasp set (>= 20 each), still scored
    assert [o.name for o in held_out][0] == first and len(held_out) == 2 and held_out[0].gt is None
    objs = resolve_objects(dataclasses.replace(cfg, min_gt_grasps=1))
    assert [o.name for o in objs][0] == first and len(objs) == 2
    assert objs[0].gt is not None and len(objs[0].gt["transl"]) == 2 and objs[1].gt is None
    np.testing.assert_allclose(objs[0].gt["hand_pose"], cols["hand_pose"][:2])


def test_the_table_names_every_refinement_setting_outside_the_paper() -> None:
    from c2g_core.evaluation.report import _refine_summary
    from c2g_core.refine import RefineConfig

    paper = _refine_summary({"refine": dataclasses.asdict(RefineConfig(settle_stop=False))})
    assert paper == "200 Adam steps, lr 0.002, weights 0.1·L_cst (mean over points) + 2·L_ptr + 0.2·‖θ − θ0‖"
    touch = _refine_summary({"refine": dataclasses.asdict(RefineConfig(w_touch=2, w_hand_sdf=0.4,
                                                                       lr_schedule="cosine"))})  # fmt: skip
    assert touch.startswith(paper + " + 0.4·hand-in-object + 2·touch; cosine learning rate")
    assert touch.endswith("a grasp stops once its hand moved ≤ 0.1 mm in 10 steps")
    clear = _refine_summary({"refine": dataclasses.asdict(RefineConfig(clear_stop=True))})
    assert clear.endswith("in 10 steps or no object point was inside it for 10 steps")
    old = dataclasses.asdict(RefineConfig())
    for key in ("settle_stop", "settle_m", "settle_window", "clear_stop", "lr_schedule", "w_touch"):
        del old[key]  # a results.json written before these settings existed
    assert _refine_summary({"refine": old}) == paper
