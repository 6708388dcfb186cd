"""Screenshot the c2g-viz page with the shipped weights in headless Chromium (for the README).

    .venv/bin/python tools/screenshot_viewer.py --compare --alpha 1 --height 1700 --out docs/images/viewer.png  # README
    .venv/bin/python tools/screenshot_viewer.py --best --no-refine --height 1700 --out docs/images/viewer_best.png

Needs Debian's chromium and the playwright Python package (no browser download).
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import tyro
import viser

from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_viz.app import ViewerApp
from c2g_viz.session import SessionConfig

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader"]  # fmt: skip


@dataclasses.dataclass(frozen=True)
class Args:
    object: str = "mug"
    """Object to show."""
    out: Path = Path("docs/images/viewer.png")
    """Where to write the PNG."""
    alpha: float = 0.0
    """Position of the "A → B" slider in the shot."""
    width: int = 1280
    """Viewport width, pixels."""
    height: int = 800
    """Viewport height, pixels."""
    check: bool = False
    """Press "Check grasp" before the shot (its figures show in a notification and in the "Check" folder)."""
    refine: bool = True
    """Run the panel's default refinement before the shot (the refined hand, its part states and the plots)."""
    compare: bool = False
    """Press "Compare PAP and global" instead (both hands at the last iteration)."""
    iteration: int | None = None
    """Iteration to show (None: the last)."""
    best: bool = False
    """Press "Make best grasps" (c2g generate's default pipeline) and show its best grasp alone (GraspNet's hand
    hidden)."""


def main(args: Args) -> None:
    from playwright.sync_api import sync_playwright

    engine = GraspEngine.from_pretrained()
    obj = load_object(args.object)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = ViewerApp(server, engine, obj, obj.name, SessionConfig(prefetch=False), shadows=True)
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path="/usr/bin/chromium", headless=True, args=FLAGS)
        page = browser.new_context(viewport={"width": args.width, "height": args.height}).new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1")
        session = app.wait_for_session(timeout=120)
        page.locator(f'[id="{session.panel.gui_alpha._impl.uuid}"]').wait_for(timeout=60_000)
        session.panel.gui_alpha.value = args.alpha
        session.worker.wait(60)
        if args.refine or args.compare:
            session.run_refinement(compare=args.compare)
        if args.iteration is not None:
            session.panel.gui_iteration.value = args.iteration
        if args.best:
            session.panel.gui_show_raw.value = False
            session.make_best_grasps()
        if args.check:
            session.check_grasp()
        time.sleep(4.0)
        args.out.parent.mkdir(parents=True, exist_ok=True)
        page.screenshot(path=str(args.out))
        browser.close()
    server.stop()


if __name__ == "__main__":
    main(tyro.cli(Args))
