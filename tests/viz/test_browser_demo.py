"""The default demo in headless Chromium with the shipped weights: `c2g-viz --object mug.obj` as a user opens it,
then "Run refinement" with the panel's defaults. PAP must visibly lower the penetration the panel reports."""

from __future__ import annotations

import re
import time

import numpy as np
import pytest
import viser

from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_viz.app import ViewerApp
from c2g_viz.session import SessionConfig
from tests.conftest import require_system
from tests.viz.test_browser import CHROMIUM, FLAGS, VIEWPORT, wait_for


@pytest.fixture(scope="module")
def demo():
    require_system(module="playwright", why="browser tests drive the page with Playwright")
    require_system(binary=CHROMIUM, why="browser tests need Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 - optional: checked just above

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = ViewerApp(server, GraspEngine.from_pretrained(), load_object("mug"), "mug", SessionConfig(prefetch=False),
                    shadows=False)  # fmt: skip
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        page = browser.new_context(viewport=VIEWPORT).new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1")
        session = app.wait_for_session(timeout=90)
        page.locator(f'[id="{session.panel.gui_run._impl.uuid}"]').wait_for(timeout=60_000)
        yield session, page
        browser.close()
    server.stop()


def test_default_refinement_lowers_the_penetration_the_panel_reports(demo) -> None:
    session, page = demo
    assert session.panel.mode == "pap" and int(session.panel.gui_steps.value) == 200
    page.locator(f'[id="{session.panel.gui_run._impl.uuid}"]').click()
    wait_for(lambda: session.refinement is not None, timeout=240, what="the refinement")
    wait_for(lambda: session.iteration == session.refinement.num_steps, what="the last iteration")
    time.sleep(0.5)
    x, *per_part = session.panel.gui_part_plot.data  # what the "Penetrating vertices per part" plot shows
    total = np.sum(per_part, axis=0)
    assert x[-1] == 200 and total[0] > 0
    assert total[-1] < 0.8 * total[0], f"PAP did not lower the penetration: {total[0]} -> {total[-1]}"
    text = session.panel.gui_parts_text.content
    assert f"vertices in the object: {int(total[-1])} (start {int(total[0])})" in text
    # the panel says why the penetrating parts were freed: a finger over finger_min, or the palm over palm_min
    # (which frees every block, and the finger rows then say so)
    assert re.search(r"\d+ ≥ (finger|palm)_min", text), text
    if re.search(r"≥ palm_min", text):
        assert "freed with the palm" in text, text
