"""The viewer under misuse: it listens on 127.0.0.1 unless told otherwise (and warns then), refuses oversized,
mistyped and disguised uploads, never uses an uploaded file's name as a path, and keeps serving after bad uploads."""

from __future__ import annotations

import dataclasses
import logging
import os
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
import trimesh
import tyro
import viser

from c2g_core.geometry import load_object
from c2g_core.refine import RefineConfig
from c2g_viz import cli
from c2g_viz import session as session_mod
from c2g_viz.app import ViewerApp
from c2g_viz.panels import PanelDefaults
from c2g_viz.session import ClientSession, SessionConfig
from c2g_viz.uploads import UploadError, load_uploaded_object
from tests.conftest import require_system
from tests.viz.conftest import NUM_POINTS, tiny_engine

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def engine():
    return tiny_engine()


@pytest.fixture(scope="module")
def mug():
    return load_object("mug", num_points=NUM_POINTS)


# ---------------------------------------------------------------------- where the server listens
def _listening_addresses(port: int) -> list[str]:
    """Local IPv4 addresses of LISTEN sockets on ``port`` (from /proc/net/tcp)."""
    out = []
    for line in Path("/proc/net/tcp").read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        addr, p = local.split(":")
        if state == "0A" and int(p, 16) == port:
            out.append(socket.inet_ntoa(bytes.fromhex(addr)[::-1]))
    return out


def _serve_once(monkeypatch, engine, mug, **overrides) -> tuple[viser.ViserServer, list[str]]:
    """Run ``cli.serve`` with the tiny engine until its first idle tick; returns the server and where it listened."""
    made: list[viser.ViserServer] = []
    seen: list[str] = []
    real_server = viser.ViserServer

    def record(*args, **kwargs):
        made.append(real_server(*args, **kwargs))
        return made[-1]

    def stop_after_first_tick(_: float) -> None:
        if Path("/proc/net/tcp").is_file():
            seen.extend(_listening_addresses(made[0].get_port()))
        raise KeyboardInterrupt

    monkeypatch.setattr(viser, "ViserServer", record)
    monkeypatch.setattr(cli, "_load_engine", lambda cfg: engine)
    monkeypatch.setattr(cli, "_load_object", lambda cfg: mug)
    monkeypatch.setattr(cli.time, "sleep", stop_after_first_tick)
    cli.serve(dataclasses.replace(tyro.cli(cli.VizConfig, args=[]), port=0, **overrides))
    return made[0], seen


def test_binds_to_loopback_by_default(monkeypatch, engine, mug) -> None:
    assert tyro.cli(cli.VizConfig, args=[]).host == "127.0.0.1"
    server, listening = _serve_once(monkeypatch, engine, mug)
    assert server.get_host() == "127.0.0.1"
    if Path("/proc/net/tcp").is_file():
        assert listening == ["127.0.0.1"], listening


def test_other_host_needs_the_flag_and_warns(monkeypatch, engine, mug, caplog) -> None:
    with caplog.at_level(logging.WARNING, logger="c2g_viz"):
        server, listening = _serve_once(monkeypatch, engine, mug, host="0.0.0.0")
    assert server.get_host() == "0.0.0.0"
    assert any("listening on 0.0.0.0" in r.getMessage() and "anyone" in r.getMessage() for r in caplog.records)
    if Path("/proc/net/tcp").is_file():
        assert listening == ["0.0.0.0"], listening


def test_host_warning_is_printed_by_the_command(tmp_path) -> None:
    """The real ``c2g-viz --host 0.0.0.0`` prints the warning (it then stops: no weights in the given folder)."""
    proc = subprocess.run([sys.executable, "-m", "c2g_viz.cli", "--host", "0.0.0.0", "--port", "0",
                           "--checkpoint", str(tmp_path / "none")], capture_output=True, text=True, timeout=120,
                          cwd=REPO, check=False)  # fmt: skip
    assert "listening on 0.0.0.0" in proc.stderr, proc.stderr[-2000:]
    assert proc.returncode == 2 and "c2g-viz: error: no trained weights" in proc.stderr


# ---------------------------------------------------------------------- uploads
def _obj_bytes() -> bytes:
    return trimesh.creation.box(extents=(0.04, 0.05, 0.06)).export(file_type="obj").encode()


def _pe_executable() -> bytes:
    """Bytes shaped like a Windows executable: MZ header, DOS stub, PE signature, NULs."""
    head = b"MZ\x90\x00\x03\x00\x00\x00\x04\x00\x00\x00\xff\xff\x00\x00" + b"\x00" * 44 + b"\x80\x00\x00\x00"
    stub = b"This program cannot be run in DOS mode.\r\r\n$" + b"\x00" * 20
    return (head + stub).ljust(0x80, b"\x00") + b"PE\x00\x00" + os.urandom(4096)


def test_default_upload_cap_refuses_60_mb_before_parsing() -> None:
    cap = SessionConfig().max_upload_bytes
    assert cap == int(cli.VizConfig().max_upload_mb * 1e6) and cap <= 50_000_000
    big = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n" * (60_000_000 // 32)
    assert len(big) > 59_000_000
    t0 = time.perf_counter()
    with pytest.raises(UploadError, match="limit"):
        load_uploaded_object("big.obj", big, max_bytes=cap, num_points=64)
    assert time.perf_counter() - t0 < 1.0  # refused on size, nothing parsed


@pytest.mark.parametrize("name", ["setup.obj", "setup.stl", "setup.ply", "setup.glb", "SETUP.OBJ"])
def test_executable_renamed_as_a_mesh_is_refused(name) -> None:
    with pytest.raises(UploadError, match="does not look like"):
        load_uploaded_object(name, _pe_executable(), max_bytes=10**7, num_points=64)
    elf = Path(sys.executable).resolve().read_bytes()[:200_000]
    with pytest.raises(UploadError, match="does not look like"):
        load_uploaded_object(name, elf, max_bytes=10**7, num_points=64)


@pytest.mark.parametrize("name", ["setup.exe", "mesh", "mesh.obj.exe", "mesh.pkl", "mesh.pt", "mesh.off.sh"])
def test_unlisted_types_are_refused(name) -> None:
    with pytest.raises(UploadError, match="unsupported file type"):
        load_uploaded_object(name, _obj_bytes(), max_bytes=10**7, num_points=64)


class _WriteRecorder:
    """Records every path opened for writing, created or renamed onto (a process-wide audit hook)."""

    _installed: _WriteRecorder | None = None
    _lock = threading.Lock()

    def __init__(self) -> None:
        self.paths: list[str] = []
        self.active = False

    @classmethod
    def get(cls) -> _WriteRecorder:
        with cls._lock:
            if cls._installed is None:
                cls._installed = cls()
                sys.addaudithook(cls._installed._hook)  # hooks cannot be removed; it records only while active
            return cls._installed

    def _hook(self, event: str, args: tuple) -> None:
        if not self.active:
            return
        if event == "open":
            path, mode, flags = args
            writes = (isinstance(mode, str) and any(c in mode for c in "wax+")) or (
                isinstance(flags, int) and flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT | os.O_APPEND)
            )
            if writes and isinstance(path, (str, bytes, os.PathLike)):
                self.paths.append(os.fsdecode(path))
        elif event in ("os.rename", "os.replace") and isinstance(args[1], (str, bytes, os.PathLike)):
            self.paths.append(os.fsdecode(args[1]))  # the destination
        elif event == "os.mkdir" and isinstance(args[0], (str, bytes, os.PathLike)) and args[-1] in (None, -1):
            self.paths.append(os.fsdecode(args[0]))  # (deletions, e.g. rmtree's dir_fd unlinks, are not recorded)


EVIL_NAMES = ["../../etc/passwd.obj", "/etc/passwd.obj", "..\\..\\windows\\win.obj", "~/.bashrc.obj",
              "a/../../../../tmp/x.obj", "con.obj", "n\x00ul.obj", "ü" * 300 + ".obj", "-rf .obj"]  # fmt: skip


def test_uploaded_names_are_never_paths(tmp_path, monkeypatch) -> None:
    tmp_root = tmp_path / "tmpdir"
    tmp_root.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_root))
    workdir = tmp_path / "cwd" / "a" / "b"
    workdir.mkdir(parents=True)
    monkeypatch.chdir(workdir)  # "../../etc/passwd.obj" relative to here would land in tmp_path/cwd/etc
    rec = _WriteRecorder.get()
    rec.paths.clear()
    rec.active = True
    try:
        for name in EVIL_NAMES:
            obj, _ = load_uploaded_object(name, _obj_bytes(), max_bytes=10**7, num_points=64)
            assert "/" not in obj.name and "\\" not in obj.name and ".." not in obj.name and len(obj.name) <= 40
            assert obj.source_path is None
    finally:
        rec.active = False
    assert rec.paths, "the recorder saw no write at all (the upload is written to a temporary file)"
    outside = [p for p in rec.paths if not os.path.realpath(p).startswith(os.path.realpath(tmp_root) + os.sep)]
    assert not outside, f"written outside the temporary folder: {outside}"
    assert all(Path(p).name == f"upload{Path(p).suffix}" or Path(p).name.startswith("c2g-viz-upload-")
               for p in rec.paths), rec.paths  # fmt: skip
    assert not any(p.is_file() for p in (tmp_path / "cwd").rglob("*")), "a file appeared next to the working folder"
    assert not list(tmp_root.iterdir()), "the temporary upload folder was not removed"


def test_60_mb_upload_through_the_button_is_refused_and_the_session_lives(engine, mug) -> None:
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    s = ClientSession(engine, server, mug, PanelDefaults(("mug",), "mug", refine_steps=4, gif_frames=4),
                      SessionConfig(refine=RefineConfig(steps=4), gif_frames=4, gif_size=64,
                                    prefetch=False))  # fmt: skip
    try:
        for name, content in [("big.obj", b"v 0 0 0\n" * 7_500_001), ("setup.obj", _pe_executable()),
                              ("../../etc/passwd.obj", b"\x00garbage")]:  # fmt: skip
            s.panel.gui_upload._impl.value = viser.UploadedFile(name, content)
            s._load_upload()
            assert s.obj is mug
        before = s.frame.contact.copy()
        s.panel.gui_alpha.value = 1.0  # the session still computes
        assert s.worker.wait(60)
        assert not np.array_equal(s.frame.contact, before)
    finally:
        s.close()
        server.stop()


# ---------------------------------------------------------------------- a real browser
@pytest.fixture(scope="module")
def browser_viewer(engine, mug):
    from tests.viz.test_browser import CHROMIUM, FLAGS, VIEWPORT  # noqa: PLC0415

    require_system(module="playwright", why="browser tests drive the page with Playwright")
    require_system(binary=CHROMIUM, why="browser tests need Debian's chromium (apt-get install chromium)")
    from playwright.sync_api import sync_playwright  # noqa: PLC0415 - optional: checked just above

    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    app = ViewerApp(server, engine, mug, "mug", SessionConfig(refine=RefineConfig(steps=6), gif_frames=4, gif_size=64,
                                                              prefetch=False), shadows=False)  # fmt: skip
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, headless=True, args=FLAGS)
        page = browser.new_context(viewport=VIEWPORT).new_page()
        page.goto(f"http://127.0.0.1:{server.get_port()}/?fixedDpr=1")
        session = app.wait_for_session(timeout=90)
        page.locator(f'[id="file_upload_{session.panel.gui_upload._impl.uuid}"]').wait_for(
            state="attached", timeout=60_000
        )
        yield server, app, session, page
        browser.close()
    server.stop()


def test_bad_uploads_from_a_browser_never_kill_the_server(browser_viewer, monkeypatch) -> None:
    from tests.viz.test_browser import wait_for  # noqa: PLC0415

    server, app, session, page = browser_viewer
    calls: list[tuple[str, str]] = []
    real = session_mod.load_uploaded_object

    def spy(name, content, **kw):
        try:
            out = real(name, content, **kw)
        except Exception as err:
            calls.append((name, type(err).__name__))
            raise
        calls.append((name, "ok"))
        return out

    monkeypatch.setattr(session_mod, "load_uploaded_object", spy)
    selector = f'[id="file_upload_{session.panel.gui_upload._impl.uuid}"]'
    uploads = [("setup.obj", _pe_executable(), "UploadError"), ("garbage.stl", os.urandom(3000), "UploadError"),
               ("trunc.ply", b"ply\nformat ascii 1.0\nelement vertex 3\n", "UploadError"),
               ("../../etc/passwd.obj", _obj_bytes(), "ok")]  # fmt: skip
    for i, (name, content, expected) in enumerate(uploads):
        page.set_input_files(selector, files=[{"name": name, "mimeType": "application/octet-stream",
                                               "buffer": content}])  # fmt: skip
        wait_for(lambda i=i: len(calls) > i, timeout=60, what=f"upload {name!r}")
        assert calls[i] == (name, expected)
        with urllib.request.urlopen(f"http://127.0.0.1:{server.get_port()}/", timeout=10) as r:
            assert r.status == 200  # the HTTP side still answers
    wait_for(lambda: session.obj.name == "passwd", timeout=60, what="the uploaded object")
    with session.lock:  # the upload's frame is on screen once set_object lets go of the lock
        pass
    assert session.obj.source_path is None
    assert len(app.sessions) == 1 and session.client is not None
    assert session.worker.wait(60)
    before = np.array(session.nodes.contact_points.colors)
    session.panel.gui_alpha.value = 1.0 - float(session.panel.gui_alpha.value)  # the session still updates the scene
    assert session.worker.wait(60)
    assert not np.array_equal(np.array(session.nodes.contact_points.colors), before)
