"""`c2g-viz --export-gif`: offscreen, no server and no browser; and a clear error without weights."""

from __future__ import annotations

import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np

from c2g_viz.export import interpolation_gif
from tests.conftest import require_system
from tests.core.scripts.test_generate import write_tiny_checkpoints


def test_export_gif_writes_the_requested_frames(tmp_path) -> None:
    require_system(module="pyrender", why="--export-gif renders offscreen with pyrender")
    require_system(binary="/usr/lib/x86_64-linux-gnu/libEGL.so.1", why="pyrender renders through EGL (libegl1)")
    ckpt = tmp_path / "ckpt"
    ckpt.mkdir()
    write_tiny_checkpoints(ckpt)
    out = tmp_path / "latent.gif"
    cmd = [sys.executable, "-m", "c2g_viz.cli", "--object", "mug", "--checkpoint", str(ckpt), "--export-gif",
           str(out), "--frames", "6", "--size", "128", "--num-points", "256", "--seed-b", "5"]  # fmt: skip
    env = {**os.environ, "PYOPENGL_PLATFORM": "egl"}
    res = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env, timeout=300)
    assert "pyrender-egl" in res.stdout, res.stdout + res.stderr
    frames = iio.imread(out, index=None)[..., :3].astype(int)
    assert frames.shape == (6, 128, 128, 3)
    for f in frames:  # not blank: white background plus a drawn object and hand
        assert (np.abs(f - 255).max(-1) > 30).mean() > 0.03
    diffs = [np.abs(frames[i] - frames[i + 1]).max() for i in range(5)]
    assert min(diffs) > 0, diffs


def test_export_gif_falls_back_to_matplotlib(engine, mug) -> None:
    z = engine.sample_latents(2, 3)
    data, backend = interpolation_gif(engine, mug, z[0], z[1], 3, 64, backend="matplotlib")
    assert backend == "matplotlib" and iio.imread(data, index=None).shape[:3] == (3, 64, 64)


def test_missing_weights_is_a_clear_error(tmp_path) -> None:
    cmd = [sys.executable, "-m", "c2g_viz.cli", "--object", "mug", "--checkpoint", str(tmp_path),
           "--export-gif", str(tmp_path / "x.gif")]  # fmt: skip
    res = subprocess.run(cmd, check=False, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "c2g-viz: error: no trained weights" in res.stderr and "c2g train" in res.stderr
    assert "Traceback" not in res.stderr


def test_offscreen_frames_look_from_the_side_the_hands_are_on() -> None:
    from c2g_viz.render import VIEW_DIRECTION, hand_facing_direction, object_camera

    for side in ([0.0, 0.12, 0.0], [-0.1, -0.05, 0.02], [0.08, -0.1, 0.0]):
        hands = np.asarray(side) + np.random.default_rng(0).normal(0, 0.01, (500, 3))
        cam = object_camera(np.array([0.1, 0.1, 0.12]), hands, direction=hand_facing_direction(hands))
        eye_xy, hand_xy = cam.eye[:2], np.asarray(side[:2])
        cos = eye_xy @ hand_xy / (np.linalg.norm(eye_xy) * np.linalg.norm(hand_xy))
        assert np.isclose(cos, np.cos(np.deg2rad(35.0)), atol=0.05), side  # three-quarter view of the hands' side
        assert np.isclose(cam.eye[2] / np.linalg.norm(cam.eye), VIEW_DIRECTION[2] / np.linalg.norm(VIEW_DIRECTION))
    above = np.random.default_rng(1).normal(0, 0.005, (100, 3)) + [0, 0, 0.2]
    np.testing.assert_allclose(hand_facing_direction(above), VIEW_DIRECTION)
