"""End to end in headless Chromium (Debian's, driven by Playwright; no browser download): the real page."""

from __future__ import annotations

import io
import time

import imageio.v3 as iio
import numpy as np
import pytest
import trimesh
import viser

from c2g_core.refine import RefineConfig
from c2g_viz.app import ViewerApp
from c2g_viz.session import SessionConfig
from tests.conftest import require_system

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]  # fmt: skip
VIEWPORT = {"width": 1100, "height": 760}


def wait_for(cond, timeout: float = 60.0, what: str = "condition") -> None:
    end = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > end:
            raise TimeoutError(f"timed out waiting for {what}")
        time.sleep(0.05)


def hsv(img: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rgb = img[..., :3].astype(np.float64) / 255.0
    mx, mn = rgb.max(-1), rgb.min(-1)
    d = np.where(mx - mn == 0, 1e-9, mx - mn)
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    h = np.where(mx == r, (g - b) / d % 6, np.where(mx == g, (b - r) / d + 2, (r - g) / d + 4)) * 60.0
    s = np.where(mx == 0, 0, (mx - mn) / np.maximum(mx, 1e-9))
    return h, s, mx


@pytest.fixture(scope="module")
def viewer(engine, mug):
    require_system(module="playwright", why="browser tests drive the page with Playwright")
    require_system(binary=CHROMIUM, why="browser tests need Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 - optional: checked just above

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = ViewerApp(server, engine, mug, "mug", SessionConfig(refine=RefineConfig(steps=12), gif_frames=5, gif_size=96,
                                                              prefetch=False), shadows=False)  # fmt: skip
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        context = browser.new_context(viewport=VIEWPORT, accept_downloads=True)
        page = context.new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1")
        session = app.wait_for_session(timeout=90)
        page.locator(f'[id="{session.panel.gui_alpha._impl.uuid}"]').wait_for(timeout=60_000)
        time.sleep(2.0)  # new nodes fade in
        yield app, session, page
        browser.close()
    server.stop()


def canvas_shot(page, save=None) -> np.ndarray:
    box = page.locator("canvas").first.bounding_box()
    assert box is not None
    # The left part of the canvas: the control panel floats over the right side.
    clip = {"x": box["x"], "y": box["y"] + 0.12 * box["height"], "width": 0.6 * box["width"],
            "height": 0.88 * box["height"]}  # fmt: skip
    png = page.screenshot(clip=clip)
    if save is not None:
        save.write_bytes(png)
    return iio.imread(io.BytesIO(png))[..., :3]


def set_number(page, handle, value) -> None:
    """Type into a slider's number box (or a number input) and press Enter."""
    root = page.locator(f'[id="{handle._impl.uuid}"]')
    box = root.locator("xpath=..").locator("input.mantine-NumberInput-input")
    box.fill(str(value))
    box.press("Enter")


def scrub_to(page, session, t: int) -> None:
    """Type iteration ``t`` into the page's slider until the session shows it. The slider's new range reaches the page
    a moment after a refinement; an entry typed before that is dropped, so type again."""
    end = time.monotonic() + 60.0
    while session.iteration != t:
        if time.monotonic() > end:
            raise TimeoutError("timed out waiting for the iteration slider")
        set_number(page, session.panel.gui_iteration, t)
        try:
            wait_for(lambda: session.iteration == t, timeout=3.0, what="the iteration slider")
        except TimeoutError:
            continue


def test_page_shows_the_mug_and_the_hand(viewer, tmp_path) -> None:
    _, session, page = viewer
    img = canvas_shot(page, tmp_path / "page.png")
    h, s, v = hsv(img)
    skin = (h > 8) & (h < 40) & (s > 0.18) & (s < 0.65) & (v > 0.35)  # the GraspNet hand
    heat = (s > 0.45) & (v > 0.3) & ((h < 40) | (h > 180))  # the object's surface in heat-map colours
    assert skin.sum() > 300, f"hand not visible ({skin.sum()} px)"
    assert heat.sum() > 300, f"contact heat map on the object not visible ({heat.sum()} px)"


def test_alpha_slider_changes_the_contact_colours(viewer) -> None:
    _, session, page = viewer
    before_colors = np.array(session.nodes.contact_points.colors)  # updated with the surface, hidden or not
    before = canvas_shot(page)
    set_number(page, session.panel.gui_alpha, 1)
    wait_for(lambda: session.panel.gui_alpha.value == 1.0, what="the slider event")
    # viser runs the slider's callback on its thread pool after it stores the value, so the worker may not have the
    # job yet: wait for the colours themselves.
    wait_for(lambda: not np.array_equal(np.array(session.nodes.contact_points.colors), before_colors), timeout=60,
             what="the new contact colours")  # fmt: skip
    assert session.worker.wait(60)
    time.sleep(1.5)
    after = canvas_shot(page)
    changed = (np.abs(after.astype(int) - before.astype(int)).max(-1) > 40).sum()
    assert changed > 50, f"the page did not change ({changed} px)"


def test_refinement_then_iteration_changes_the_hand(viewer) -> None:
    _, session, page = viewer
    page.locator(f'[id="{session.panel.gui_run._impl.uuid}"]').click()
    wait_for(lambda: session.refinement is not None, timeout=120, what="the refinement")
    wait_for(lambda: session.iteration == session.refinement.num_steps, what="the last iteration")
    with session.lock:  # the session has finished applying the result
        pass
    last = np.array(session.nodes.refined_hand.vertices)
    assert session.nodes.refined_hand.visible
    scrub_to(page, session, 0)
    first = np.array(session.nodes.refined_hand.vertices)
    assert np.abs(first - last).max() > 1e-5
    np.testing.assert_allclose(first, session.refinement.vertices[0], atol=1e-6)
    assert "Iteration 0 /" in session.panel.gui_parts_text.content


def test_upload_replaces_the_object(viewer, tmp_path) -> None:
    _, session, page = viewer
    box = trimesh.creation.box(extents=(0.05, 0.07, 0.09))
    path = tmp_path / "my box.obj"
    box.export(path)
    page.set_input_files(f'[id="file_upload_{session.panel.gui_upload._impl.uuid}"]', str(path))
    wait_for(lambda: session.obj.name == "my_box", timeout=60, what="the uploaded object")
    np.testing.assert_allclose(session.obj.extents, (0.05, 0.07, 0.09), atol=1e-6)
    assert len(session.nodes.object_heat.vertices) == len(session.obj.vertices)


def test_export_gif_downloads_a_gif(viewer, tmp_path) -> None:
    _, session, page = viewer
    with page.expect_download(timeout=120_000) as dl:
        page.locator(f'[id="{session.panel.gui_export_gif._impl.uuid}"]').click()
    out = tmp_path / "latent.gif"
    dl.value.save_as(out)
    assert dl.value.suggested_filename.endswith(".gif")
    frames = iio.imread(out, index=None)
    assert frames.shape[0] == 5 and frames.shape[1:3] == (96, 96)


def test_compare_scrubs_pap_and_global_with_one_slider(viewer) -> None:
    _, session, page = viewer
    page.locator(f'[id="{session.panel.gui_compare._impl.uuid}"]').click()
    wait_for(lambda: session.comparison is not None, timeout=180, what="the comparison")
    wait_for(lambda: session.iteration == session.refinement.num_steps, what="the last iteration")
    # Under the session's lock: the refinement thread sets the comparison and then poses its hand inside one locked
    # block, and the waits above can pass in between (the iteration is already the last one of an earlier run).
    with session.lock:
        pap, glob = session.refinement, session.comparison
        assert (pap.mode, glob.mode) == ("pap", "global") and session.nodes.compare_hand.visible
        np.testing.assert_allclose(session.nodes.compare_hand.vertices, glob.vertices[-1], atol=1e-6)
    scrub_to(page, session, 0)
    with session.lock:
        np.testing.assert_allclose(session.nodes.compare_hand.vertices, glob.vertices[0], atol=1e-6)
        np.testing.assert_allclose(session.nodes.refined_hand.vertices, pap.vertices[0], atol=1e-6)
        assert "Compare at iteration 0" in session.panel.gui_parts_text.content


def _ink_bands(gray: np.ndarray) -> list[tuple[int, int]]:
    """Row ranges [start, end) that hold dark pixels, top to bottom."""
    rows = (gray < 140).any(1)
    edges = np.flatnonzero(np.diff(np.concatenate([[0], rows.astype(int), [0]])))
    return list(zip(edges[::2], edges[1::2]))


def _ink_runs(band: np.ndarray) -> list[int]:
    """Widths (px) of the runs of inked columns of a band, runs closer than 6 px merged (one label each)."""
    xs = np.flatnonzero((band < 140).any(0))
    return [int(g[-1] - g[0] + 1) for g in np.split(xs, np.flatnonzero(np.diff(xs) > 5) + 1)] if len(xs) else []


def test_the_plots_x_axis_reads_as_iteration_numbers(viewer) -> None:
    """The rendered axis, read off a screenshot: the x tick labels are short numbers (uPlot's default time axis
    would draw "12:00am"-style labels several times wider) and the axis title says "iteration"."""
    _, session, page = viewer
    if session.refinement is None:
        page.locator(f'[id="{session.panel.gui_run._impl.uuid}"]').click()
        wait_for(lambda: session.refinement is not None, timeout=120, what="the refinement")
    time.sleep(1.0)
    for title in ("Penetrating vertices per part", "Loss terms"):
        plot = page.locator("div.uplot", has_text=title)
        assert "iteration" in plot.inner_text()
        img = iio.imread(io.BytesIO(plot.locator("canvas").first.screenshot()))[..., :3]
        gray = img.astype(np.float64).mean(-1)
        runs = [_ink_runs(gray[top:bottom]) for top, bottom in _ink_bands(gray)]
        # the x axis title ("iteration") is the lowest band holding one word; the tick labels are the band above it
        titles = [i for i, r in enumerate(runs) if len(r) == 1 and 35 <= r[0] <= 80 and i > 0]
        assert titles, f"{title}: no x axis title found (ink runs per band: {runs})"
        widths = runs[titles[-1] - 1]
        assert len(widths) >= 3 and max(widths) <= 30, f"{title}: x tick labels of widths {widths} px"
