"""`c2g-viz --grasps OUT_DIR` in headless Chromium on a fresh `c2g generate` output: every grasp selectable, in
the object's frame, with its metrics, and Check grasp measuring it."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import trimesh
import viser

from c2g_core.errors import UserInputError
from c2g_core.geometry import load_object
from c2g_viz.app import ViewerApp
from c2g_viz.results import load_generated
from c2g_viz.session import SessionConfig
from tests.conftest import require_system
from tests.core.scripts.test_generate import write_tiny_checkpoints
from tests.viz.test_browser import CHROMIUM, FLAGS, VIEWPORT, set_number, wait_for


@pytest.fixture(scope="module")
def generated(tmp_path_factory):
    root = tmp_path_factory.mktemp("generated")
    (root / "ckpt").mkdir()
    write_tiny_checkpoints(root / "ckpt")
    cmd = [sys.executable, "-m", "c2g_core.scripts.main", "generate", "--object", "duck", "--num-grasps", "3",
           "--seed", "2", "--refine.steps", "3", "--num-points", "256", "--checkpoint", str(root / "ckpt"),
           "--out", str(root / "out")]  # fmt: skip
    subprocess.run(cmd, check=True)
    return root / "out"


def test_the_folder_is_read_in_the_explorers_frame(generated) -> None:
    res = load_generated(generated, num_points=256)
    z = np.load(generated / "grasps.npz")
    assert len(res) == 3 and res.hand_verts.shape == z["hand_verts"].shape
    # the explorer centres the object; the hands move with it, so they keep their place on the object
    file_mesh = trimesh.load(generated / "object.obj", force="mesh", process=False)
    offset = res.obj.T_file_obj[:3, 3]
    np.testing.assert_allclose(res.hand_verts + offset, z["hand_verts"], atol=1e-6)
    np.testing.assert_allclose(np.asarray(res.obj.vertices) + offset, file_mesh.vertices, atol=1e-6)
    assert "vol" in res.describe(0) and res.describe(2).startswith("**grasp 2 of 3**")


@pytest.mark.parametrize("broken", ["missing_folder", "no_npz", "bad_npz"])
def test_a_broken_folder_is_one_clear_error(generated, tmp_path, broken: str) -> None:
    folder = tmp_path / "out"
    if broken != "missing_folder":
        folder.mkdir()
        (folder / "object.obj").write_bytes((generated / "object.obj").read_bytes())
    if broken == "bad_npz":
        np.savez(folder / "grasps.npz", something=np.zeros(3))
    with pytest.raises(UserInputError, match="c2g generate --object MESH --out"):
        load_generated(folder)


def test_each_grasp_can_be_shown_and_checked_in_the_page(generated, engine) -> None:
    require_system(module="playwright", why="browser tests drive the page with Playwright")
    require_system(binary=CHROMIUM, why="browser tests need Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 - optional: checked just above

    res = load_generated(generated, num_points=256)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = ViewerApp(server, engine, res.obj, "out/object.obj", SessionConfig(prefetch=False), shadows=False,
                    results=res)  # fmt: skip
    try:
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
            page = browser.new_context(viewport=VIEWPORT).new_page()
            page.goto(f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1")
            session = app.wait_for_session(timeout=90)
            panel = session.panel
            assert panel.gui_result is not None and panel.gui_result_info is not None
            page.locator(f'[id="{panel.gui_result._impl.uuid}"]').wait_for(timeout=60_000)
            np.testing.assert_allclose(session.result_nodes.vertices, res.hand_verts[0])
            assert session.result_nodes.visible and "grasp 0 of 3" in panel.gui_result_info.content
            set_number(page, panel.gui_result, 2)
            wait_for(lambda: "grasp 2 of 3" in panel.gui_result_info.content, timeout=30, what="grasp 2")
            np.testing.assert_allclose(session.result_nodes.vertices, res.hand_verts[2])
            page.locator(f'[id="{panel.gui_check._impl.uuid}"]').click()
            wait_for(lambda: "result grasp 2" in panel.gui_check_text.content, timeout=120,
                     what="the check of grasp 2")  # fmt: skip
            assert "holds" in panel.gui_check_text.content.lower()
            session.set_object(load_object("mug", num_points=256))  # another object: the folder's hands hide
            assert not session.result_nodes.visible
            with session.lock:
                assert session._shown_hand()[2]["stage"] == "graspnet"
            browser.close()
    finally:
        server.stop()
