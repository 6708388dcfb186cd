"""The viewer server: one ``ViserServer``, one shared ``GraspEngine``, and a ``ClientSession`` per connected client."""

from __future__ import annotations

import logging
import threading
import time
from pathlib import Path

import viser

from c2g_core.geometry import ObjectMesh, list_bundled_objects
from c2g_core.pipeline import GraspEngine
from c2g_viz.panels import PanelDefaults, best_grasps_hint
from c2g_viz.results import GeneratedGrasps
from c2g_viz.session import ClientSession, SessionConfig

log = logging.getLogger(__name__)


def bundled_labels() -> dict[str, str]:
    """Dropdown label (file stem) -> bundled object name."""
    return {Path(n).stem: n for n in list_bundled_objects()}


class ViewerApp:
    """The client registry: builds a session when a browser connects and drops it when it leaves.

    Args:
        server: The viser server (its port may be 0 in tests).
        engine: Shared by all sessions (it serialises its own calls).
        obj: The object every new client starts with.
        object_label: Its label in the "Bundled object" dropdown.
        cfg: Session settings.
        defaults: Initial control values (seeds, steps, frames).
        shadows: Let the default lights cast shadows (slow in software-GL browsers).
        results: The grasps of a `c2g generate` folder to show (``c2g-viz --grasps``); ``obj`` is its object.
    """

    def __init__(
        self, server: viser.ViserServer, engine: GraspEngine, obj: ObjectMesh, object_label: str,
        cfg: SessionConfig | None = None, *, seed_a: int = 0, seed_b: int = 1, shadows: bool = True,
        object_source: str | None = None, results: GeneratedGrasps | None = None,
    ) -> None:  # fmt: skip
        cfg = cfg if cfg is not None else SessionConfig()
        self.server, self.engine, self.obj, self.cfg = server, engine, obj, cfg
        self.results = results
        self.sources = bundled_labels()
        if object_source is not None:
            self.sources[object_label] = object_source
        self.defaults = PanelDefaults(
            bundled_objects=tuple(self.sources),
            object_name=object_label,
            seed_a=seed_a,
            seed_b=seed_b,
            refine_steps=cfg.refine.steps,
            hand_in_object_weight=cfg.refine.w_hand_sdf,
            gif_frames=cfg.gif_frames,
            best_grasps=cfg.best.num_grasps,
            best_hint=best_grasps_hint(cfg.best),
        )
        self.sessions: dict[int, ClientSession] = {}
        self._cv = threading.Condition()
        server.gui.configure_theme(show_share_button=False, control_width="large", brand_color=(200, 60, 40))
        server.scene.set_up_direction("+z")
        server.scene.configure_default_lights(cast_shadow=shadows)
        server.on_client_connect(self._on_connect)
        server.on_client_disconnect(self._on_disconnect)

    def _on_connect(self, client: viser.ClientHandle) -> None:
        try:
            session = ClientSession(self.engine, client, self.obj, self.defaults, self.cfg, sources=self.sources,
                                    results=self.results)  # fmt: skip
        except Exception:
            log.exception("could not set up the page for client %d", client.client_id)
            client.add_notification("c2g-viz error", "could not build the page; see the server log", color="red")
            return
        with self._cv:
            self.sessions[client.client_id] = session
            self._cv.notify_all()

    def _on_disconnect(self, client: viser.ClientHandle) -> None:
        with self._cv:
            session = self.sessions.pop(client.client_id, None)
        if session is not None:
            session.close()

    def wait_for_session(self, timeout: float = 60.0) -> ClientSession:
        """Block until a client's session exists and return the newest one (tests)."""
        end = time.monotonic() + timeout
        with self._cv:
            while not self.sessions:
                if not self._cv.wait(max(0.0, end - time.monotonic())):
                    raise TimeoutError("no client connected")
            return list(self.sessions.values())[-1]
