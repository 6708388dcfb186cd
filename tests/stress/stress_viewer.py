"""Stress the viewer: N concurrent headless Chromium clients drag "A → B" and press "Run refinement" on one server.

Run (from the repository root; not part of the default pytest collection)::

    nice -n 19 .venv/bin/python -m tests.stress.stress_viewer --clients 8 --seconds 60

One c2g-viz server (``ViewerApp`` on 127.0.0.1, the shipped weights when ``assets/checkpoints`` has them, else the
tiny untrained engine of the viewer tests) serves N browser contexts of one headless Chromium (each a separate page
and websocket client). Each client first types its own seeds (Seed A = 100 + i, Seed B = 200 + i), then until the
time is up drags the slider with the mouse, types slider values and presses "Run refinement". Checks:

* no crash: the server still answers HTTP, no viewer callback logged an error, every client kept its session;
* no cross-talk: each session's seeds, latents, slider value and shown contact map are the ones its own client set
  (recomputed independently from its seeds and slider value);
* memory: the server process's RSS after every client disconnected is within ``--rss-slack-mb`` of the baseline
  measured after a warm-up client (glibc's ``malloc_trim`` runs first, so freed memory is returned to the OS).

Prints a JSON summary (clients held, duration, events processed, RSS before / peak / after) and exits non-zero when
a check fails.
"""

from __future__ import annotations

import argparse
import asyncio
import ctypes
import gc
import json
import logging
import random
import sys
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import viser

from c2g_core.geometry import load_object
from c2g_core.pipeline import CHECKPOINT_FILES, DEFAULT_CHECKPOINT_DIR, GraspEngine
from c2g_core.refine import RefineConfig
from c2g_viz.app import ViewerApp
from c2g_viz.colors import contact_to_rgb
from c2g_viz.session import ClientSession, SessionConfig

CHROMIUM = "/usr/bin/chromium"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--disable-dev-shm-usage"]  # fmt: skip
VIEWPORT = {"width": 800, "height": 560}


def rss_mb() -> float:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def trimmed_rss_mb() -> float:
    gc.collect()
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except OSError:
        pass
    return rss_mb()


class Counters:
    """Thread-safe event counters, filled by wrappers around the session methods."""

    def __init__(self) -> None:
        self.lock = threading.Lock()
        self.counts: dict[str, int] = {}

    def add(self, key: str) -> None:
        with self.lock:
            self.counts[key] = self.counts.get(key, 0) + 1


class ErrorLog(logging.Handler):
    def __init__(self) -> None:
        super().__init__(logging.ERROR)
        self.records: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(f"{record.name}: {record.getMessage()}")


def instrument(counters: Counters) -> None:
    """Count latent updates, refinements and uploads as the sessions run them."""
    for name in ("update_latent", "run_refinement", "sample"):
        real = getattr(ClientSession, name)

        def wrapped(self, *a, _real=real, _name=name, **k):
            counters.add(_name)
            return _real(self, *a, **k)

        setattr(ClientSession, name, wrapped)


def make_engine() -> tuple[GraspEngine, str]:
    if all((DEFAULT_CHECKPOINT_DIR / f).is_file() for k, f in CHECKPOINT_FILES.items() if k != "param2mesh"):
        return GraspEngine.from_pretrained(), "shipped weights"
    from tests.viz.conftest import tiny_engine  # noqa: PLC0415

    return tiny_engine(), "tiny untrained engine"


async def _set_number(page, uuid: str, value) -> None:
    box = page.locator(f'[id="{uuid}"]').locator("xpath=..").locator("input.mantine-NumberInput-input")
    await box.fill(str(value))
    await box.press("Enter")


async def _drag_slider(page, uuid: str, rng: random.Random) -> bool:
    """Drag the slider's thumb with the mouse from one random spot of the track to another."""
    track = page.locator(f'[id="{uuid}"]').locator("xpath=..").locator(".mantine-Slider-root").first
    box = await track.bounding_box()
    if box is None:
        return False
    y = box["y"] + box["height"] / 2
    x0, x1 = (box["x"] + box["width"] * rng.random() for _ in range(2))
    await page.mouse.move(x0, y)
    await page.mouse.down()
    for k in range(1, 6):
        await page.mouse.move(x0 + (x1 - x0) * k / 5, y)
        await asyncio.sleep(0.02)
    await page.mouse.up()
    return True


async def client_loop(i: int, page, session: ClientSession, until: float, stats: dict, rng: random.Random) -> None:
    p = session.panel
    await _set_number(page, p.gui_seed_a._impl.uuid, 100 + i)
    await _set_number(page, p.gui_seed_b._impl.uuid, 200 + i)
    while time.monotonic() < until:
        r = rng.random()
        if r < 0.45:
            stats["drags"] += int(await _drag_slider(page, p.gui_alpha._impl.uuid, rng))
        elif r < 0.85:
            await _set_number(page, p.gui_alpha._impl.uuid, round(rng.random(), 2))
            stats["typed"] += 1
        else:
            await page.locator(f'[id="{p.gui_run._impl.uuid}"]').click()
            stats["run_clicks"] += 1
        await asyncio.sleep(rng.uniform(0.05, 0.4))


def check_session(engine: GraspEngine, session: ClientSession, i: int, page_alpha: float) -> list[str]:
    """Problems with one session's state (empty when it holds exactly what its own client set)."""
    bad = []
    if (session.seed_a, session.seed_b) != (100 + i, 200 + i):
        bad.append(f"client {i}: seeds {(session.seed_a, session.seed_b)} != {(100 + i, 200 + i)}")
    za, zb = engine.sample_latents(1, 100 + i)[0], engine.sample_latents(1, 200 + i)[0]
    if not (np.array_equal(session.z_a, za) and np.array_equal(session.z_b, zb)):
        bad.append(f"client {i}: latents are not those of its seeds")
    alpha = float(session.panel.gui_alpha.value)
    if abs(alpha - page_alpha) > 1e-6:
        bad.append(f"client {i}: server alpha {alpha} != its page's {page_alpha}")
    z = engine.interpolate(za, zb, np.array([alpha]), method=str(session.panel.gui_interp.value))
    expected = engine.decode_contact(session.obj, z)[0]
    if not np.allclose(session.frame.contact, expected, atol=1e-5):
        bad.append(f"client {i}: the shown contact map is not the one of its own latents and slider")
    if not np.array_equal(np.asarray(session.nodes.contact_points.colors), contact_to_rgb(session.frame.contact)):
        bad.append(f"client {i}: the scene colours are not its contact map")
    return bad


async def run(args: argparse.Namespace) -> dict:
    from playwright.async_api import async_playwright  # noqa: PLC0415

    errors = ErrorLog()
    logging.getLogger().addHandler(errors)
    counters = Counters()
    instrument(counters)
    engine, engine_kind = make_engine()
    obj = load_object("mug", num_points=args.num_points)
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    scfg = SessionConfig(refine=RefineConfig(steps=args.refine_steps), prefetch=False)
    app = ViewerApp(server, engine, obj, "mug", scfg,
                    shadows=False)  # fmt: skip
    url = f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1"
    result: dict = {"engine": engine_kind, "clients": args.clients, "seconds": args.seconds}
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)

        async def connect() -> tuple:
            known = set(app.sessions)
            ctx = await browser.new_context(viewport=VIEWPORT)
            page = await ctx.new_page()
            await page.goto(url)
            end = time.monotonic() + 120
            while not (set(app.sessions) - known):
                assert time.monotonic() < end, "a client never got a session"
                await asyncio.sleep(0.05)
            cid = (set(app.sessions) - known).pop()
            session = app.sessions[cid]
            await page.locator(f'[id="{session.panel.gui_alpha._impl.uuid}"]').wait_for(timeout=120_000)
            return ctx, page, cid, session

        # warm-up client: the first connection fills one-off caches (engine, object SDF, viser assets)
        ctx, page, _, s = await connect()
        await _set_number(page, s.panel.gui_alpha._impl.uuid, 0.5)
        await page.locator(f'[id="{s.panel.gui_run._impl.uuid}"]').click()
        await asyncio.sleep(3.0)
        await ctx.close()
        while app.sessions:
            await asyncio.sleep(0.1)
        await asyncio.sleep(2.0)
        result["rss_baseline_mb"] = round(trimmed_rss_mb(), 1)

        clients = [await connect() for _ in range(args.clients)]
        result["clients_held"] = len(app.sessions)
        peak = [rss_mb()]
        stop = False

        async def sample_rss() -> None:
            while not stop:
                peak[0] = max(peak[0], rss_mb())
                await asyncio.sleep(0.25)

        sampler = asyncio.create_task(sample_rss())
        stats = [{"drags": 0, "typed": 0, "run_clicks": 0} for _ in clients]
        until = time.monotonic() + args.seconds
        t0 = time.monotonic()
        await asyncio.gather(*(client_loop(i, c[1], c[3], until, stats[i], random.Random(1000 + i))
                               for i, c in enumerate(clients)))  # fmt: skip
        result["load_seconds"] = round(time.monotonic() - t0, 1)
        for _, _, _, s in clients:  # let every queued job finish
            s.worker.wait(120)
            with s._task_lock:
                pass
            s.worker.wait(120)
        problems = []
        for i, (_, page, cid, s) in enumerate(clients):
            if app.sessions.get(cid) is not s:
                problems.append(f"client {i}: lost its session")
            box = page.locator(f'[id="{s.panel.gui_alpha._impl.uuid}"]').locator("xpath=..").locator(
                "input.mantine-NumberInput-input")  # fmt: skip
            problems += check_session(engine, s, i, float(await box.input_value()))
        with urllib.request.urlopen(url, timeout=10) as r:
            if r.status != 200:
                problems.append(f"HTTP status {r.status}")
        stop = True
        await sampler
        result["rss_peak_mb"] = round(peak[0], 1)
        for ctx, *_ in clients:
            await ctx.close()
        end = time.monotonic() + 60
        while app.sessions and time.monotonic() < end:
            await asyncio.sleep(0.1)
        if app.sessions:
            problems.append(f"{len(app.sessions)} sessions were not dropped after the clients left")
        await asyncio.sleep(3.0)
        result["rss_after_mb"] = round(trimmed_rss_mb(), 1)
        await browser.close()
    server.stop()
    result["client_actions"] = {k: sum(s[k] for s in stats) for k in stats[0]}
    result["server_events"] = dict(counters.counts)
    result["errors_logged"] = errors.records[:20]
    grew = result["rss_after_mb"] - result["rss_baseline_mb"]
    if grew > args.rss_slack_mb:
        problems.append(f"RSS after the clients left is {grew:.0f} MB above the baseline (> {args.rss_slack_mb} MB)")
    if errors.records:
        problems.append(f"{len(errors.records)} errors logged")
    if counters.counts.get("run_refinement", 0) == 0 or counters.counts.get("update_latent", 0) == 0:
        problems.append("no refinement or no slider update ran")
    result["problems"] = problems
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--refine-steps", type=int, default=40)
    ap.add_argument("--num-points", type=int, default=512)
    ap.add_argument("--rss-slack-mb", type=float, default=64.0)
    ap.add_argument("--out", type=Path, default=None, help="also write the JSON summary here")
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    result = asyncio.run(run(args))
    text = json.dumps(result, indent=1)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    sys.exit(1 if result["problems"] else 0)


if __name__ == "__main__":
    main()
