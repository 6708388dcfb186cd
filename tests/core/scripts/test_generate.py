"""`c2g generate` end to end on a bundled object, with tiny untrained checkpoints."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import torch
import trimesh

from c2g_core.checkpoint import save_checkpoint
from c2g_core.geometry import load_object
from c2g_core.hand import default_hand
from c2g_core.networks import ContactCVAE, ContactCVAEConfig, GraspNet, GraspNetConfig
from tests.core.test_pipeline import tiny_encoder


def write_tiny_checkpoints(directory) -> None:
    torch.manual_seed(0)
    ccfg = ContactCVAEConfig(latent_dim=8, condition_encoder=tiny_encoder(3), posterior_encoder=tiny_encoder(4),
                             decoder_widths=(32, 16))  # fmt: skip
    gcfg = GraspNetConfig(encoder=tiny_encoder(4), hidden_widths=(64, 64, 32, 32))
    save_checkpoint(directory / "contact_cvae.safetensors", ContactCVAE(ccfg).eval(),
                    {"model": dataclasses.asdict(ccfg)})  # fmt: skip
    save_checkpoint(directory / "graspnet.safetensors", GraspNet(gcfg, default_hand()).eval(),
                    {"model": dataclasses.asdict(gcfg)})  # fmt: skip


def run_generate(tmp_path, *args: str):
    """Run `c2g generate` on the mug with tiny checkpoints and ``args``; its output folder."""
    ckpt = tmp_path / "ckpt"
    ckpt.mkdir()
    write_tiny_checkpoints(ckpt)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "c2g_core.scripts.main", "generate", "--object", "mug", "--num-points", "256",
           "--checkpoint", str(ckpt), *args, "--out", str(out)]  # fmt: skip
    subprocess.run(cmd, check=True)
    return out


def test_generate_writes_aligned_outputs(tmp_path) -> None:
    out = run_generate(tmp_path, "--num-grasps", "3", "--seed", "4", "--refine.mode", "pap", "--refine.steps", "5",
                       "--candidates", "2", "--simulate")  # fmt: skip
    z = np.load(out / "grasps.npz", allow_pickle=False)
    written = trimesh.load(out / "object.obj", force="mesh", process=False)  # the object in the grasps' frame
    assert np.allclose(written.bounds, trimesh.load(load_object("mug").source_path, force="mesh").bounds, atol=1e-6)
    hand = default_hand()
    assert z["hand_verts"].shape == (3, hand.num_verts, 3) and z["hand_verts"].dtype == np.float32
    assert z["global_orient"].shape == (3, 3) and z["hand_pose"].shape == (3, 45) and z["transl"].shape == (3, 3)
    assert z["contact"].shape == (3, 256) and z["points"].shape == (256, 3)
    # closed, watertight hand faces
    assert trimesh.Trimesh(z["hand_verts"][0], z["hand_faces"], process=False).is_watertight
    # everything is in the object file's own frame: the points lie on the unmodified mug file
    obj = load_object("mug")
    raw = trimesh.load(obj.source_path, force="mesh")
    _, dist, _ = trimesh.proximity.closest_point(raw, z["points"][:50])
    assert dist.max() < 1e-4
    # the parameters reproduce the vertices in that frame
    with torch.no_grad():
        v = hand(torch.as_tensor(z["global_orient"]), torch.as_tensor(z["hand_pose"]),
                 transl=torch.as_tensor(z["transl"])).vertices.numpy()  # fmt: skip
    np.testing.assert_allclose(v, z["hand_verts"], atol=1e-5)
    for k in range(3):
        assert trimesh.load(out / f"grasp_{k:03d}.ply").vertices.shape == (hand.num_verts, 3)
    scene = trimesh.load(out / "scene.glb")
    assert len(scene.geometry) == 4
    summary = json.loads((out / "summary.json").read_text())
    assert summary["num_grasps"] == 3 and len(summary["grasps"]) == 3 and summary["candidates"] == 2
    assert summary["ranked_by"] == "simulation" and summary["rank_runs"] == 4  # the default ranking
    for g in summary["grasps"]:  # the kept hands, best first, with the share of the ranking's runs they held in
        assert g["rank_hold_rate"] in (0.0, 0.25, 0.5, 0.75, 1.0) and isinstance(g["refined_blocks"], list)
    ranks = [g["rank_hold_rate"] for g in summary["grasps"] if g["vol_cm3"] < 5.0]
    assert ranks == sorted(ranks, reverse=True)
    assert {"contact_s", "graspnet_s", "refine_s", "rank_s", "total_s"} <= set(summary["timings_s"])  # 6 made, 3 kept
    assert {"vol_cm3", "depth_cm", "in_contact", "sd_cm", "success"} <= set(summary["grasps"][0])
    for g in summary["grasps"]:  # --simulate: the paper's rule on the measured figures
        assert g["success"] == (g["vol_cm3"] < 5.0 and g["sd_cm"] < 2.0) and g["sd_cm"] >= 0.0
    assert summary["gsr_pct"] == 100.0 * np.mean([g["success"] for g in summary["grasps"]])
    for g in summary["grasps"]:  # and the robust test's hold rate over 8 perturbed simulations
        assert 0.0 <= g["hold_rate"] <= 1.0 and g["hold_rate"] * 8 == round(g["hold_rate"] * 8)
        assert g["success_robust"] == (g["vol_cm3"] < 5.0 and g["hold_rate"] >= 0.5)
    vol = np.array([g["vol_cm3"] for g in summary["grasps"]])
    rate = np.array([g["hold_rate"] for g in summary["grasps"]])
    assert summary["egsr_pct"] == 100.0 * np.mean(np.where(vol < 5.0, rate, 0.0))
    assert summary["rgsr_pct"] == 100.0 * np.mean([g["success_robust"] for g in summary["grasps"]])


def test_generate_paper_makes_the_papers_pipeline_whatever_the_defaults(tmp_path) -> None:
    out = run_generate(tmp_path, "--num-grasps", "2", "--refine.steps", "3", "--no-metrics", "--refine.w-touch", "5",
                       "--candidates", "3", "--paper")  # fmt: skip
    summary = json.loads((out / "summary.json").read_text())
    assert summary["candidates"] == 1 and summary["ranked_by"] is None and summary["prior"] == "standard"
    assert summary["refine_extra_terms"] == {"w_touch": 0.0, "w_hand_sdf": 0.0, "w_grip": 0.0}
    assert summary["refine"] == "pap" and summary["steps"] == 3  # the rest of the settings stay
