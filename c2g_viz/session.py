"""Per-client state: the client's object, latents, GraspNet hand and refinement trajectory, and its callbacks.

The session's other concerns live beside it: :mod:`c2g_viz.worker` (the latest-only background worker),
:mod:`c2g_viz.refinement_view` (a recorded refinement ready to scrub) and :mod:`c2g_viz.actions` (the grasp check and
the exports, a mixin of the session).

Callbacks stay thin (read handles → call ``GraspEngine`` → write handles). They run on viser's thread pool, so
every state change happens under ``ClientSession.lock``. The latent slider goes through a one-thread
:class:`LatestWorker`: only the newest value is computed, and while idle the worker pre-computes the slider's
remaining stops so dragging becomes a lookup.
"""

from __future__ import annotations

import contextlib
import dataclasses
import logging
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from c2g_core.geometry import ObjectMesh, load_object
from c2g_core.hand.topology import PART_NAMES
from c2g_core.pipeline import COMMAND_SAMPLING, GraspEngine, SamplingConfig
from c2g_core.refine import RefineConfig
from c2g_core.refine.selection import SELECTION_PRESETS
from c2g_core.structs import HandParams
from c2g_viz import scene
from c2g_viz.actions import GraspActions
from c2g_viz.colors import REFINED_HAND_RGB, STATE_RGB, part_states
from c2g_viz.panels import BEST_HYPOTHESIS, ControlPanel, PanelDefaults, make_control_panel, make_loss_plot
from c2g_viz.refinement_view import BLOCK_NAMES, VIEWER_REFINE, RefinementView, parts_text, refinement_view
from c2g_viz.render import DEFAULT_FOV_RAD, VIEW_DIRECTION, Backend, camera_distance
from c2g_viz.results import GeneratedGrasps, made_grasps
from c2g_viz.uploads import UploadError, load_uploaded_object
from c2g_viz.worker import LatestWorker

log = logging.getLogger(__name__)

ALPHA_STOPS = 100  # the "A → B" slider has step 1 / ALPHA_STOPS


@dataclasses.dataclass(frozen=True)
class SessionConfig:
    """Settings shared by every client session."""

    refine: RefineConfig = VIEWER_REFINE
    """Refinement settings ("Run refinement" takes the mode, steps, selection rule and hand-in-object weight from
    the panel; these are their initial values)."""
    gif_frames: int = 24
    """Initial number of frames of "Export GIF"."""
    gif_size: int = 384
    """Side of the exported GIF, pixels."""
    gif_backend: Backend = "auto"
    """Offscreen renderer of the GIF export."""
    max_upload_bytes: int = 20_000_000
    """Largest accepted upload."""
    num_points: int = 2048
    """Surface points sampled on uploaded objects (the networks' N)."""
    prefetch: bool = True
    """Pre-compute the "A → B" stops in the background after sampling, so dragging is a lookup."""
    best: SamplingConfig = COMMAND_SAMPLING
    """What "Make best grasps" runs: c2g generate's default pipeline (its `num_grasps` is the initial "Grasps";
    each click takes the next seed, starting at `seed`)."""


def _step_progress(note: Any, steps: int, body: Callable[[int], str]) -> Callable[..., None]:
    """An ``on_step`` callback that writes ``body(step)`` into a loading notification (None: no browser) at most
    twice a second, and at the last step."""
    last = [time.monotonic()]

    def on_step(step: int, *_: Any) -> None:
        if note is not None and (step == steps or time.monotonic() - last[0] > 0.5):
            last[0] = time.monotonic()
            note.body = body(step)

    return on_step


@dataclasses.dataclass(frozen=True)
class GraspFrame:
    """A contact map and GraspNet's hand for it."""

    contact: np.ndarray  # (N,)
    vertices: np.ndarray  # (V, 3)
    params: dict[str, np.ndarray]  # global_orient (3,), hand_pose (45,), transl (3,), absolute
    options: tuple[tuple[np.ndarray, dict[str, np.ndarray]], ...] = ()  # every GraspNet hypothesis (when > 1)
    best: int = 0  # the hypothesis GraspNet picks (lowest consistency + penetration)


class ClientSession(GraspActions):
    """One connected client: its own object, latents, hand, trajectory, GUI and scene nodes.

    Args:
        engine: The shared engine (it serialises its own calls).
        target: Where the GUI and the scene live: a ``viser.ClientHandle`` (normal use) or the ``ViserServer``
            (tests without a browser).
        obj: The first object.
        defaults: Initial control values.
        cfg: Settings.
        sources: What each "Bundled object" label loads (a path or bundled name); a label maps to itself otherwise.
        results: A `c2g generate` folder's grasps (``c2g-viz --grasps``), shown first in the "Results" folder
            (where "Make best grasps" puts the grasps it makes).
    """

    def __init__(self, engine: GraspEngine, target: Any, obj: ObjectMesh, defaults: PanelDefaults,
                 cfg: SessionConfig | None = None, sources: dict[str, str] | None = None,
                 results: GeneratedGrasps | None = None) -> None:  # fmt: skip
        cfg = cfg if cfg is not None else SessionConfig()
        self.engine, self.target, self.cfg = engine, target, cfg
        self.client: viser.ClientHandle | None = target if isinstance(target, viser.ClientHandle) else None
        self.lock = threading.RLock()
        self._task_lock = threading.Lock()  # long button actions: one at a time, extra clicks dropped
        self._play_stop = threading.Event()
        self._play_thread: threading.Thread | None = None
        self.obj = obj
        self.object_label = defaults.object_name
        self.sources = dict(sources or {})  # dropdown label -> path or bundled name
        self.last_export: tuple[str, bytes] | None = None
        self.last_check: tuple[tuple, str] | None = None  # (which hand, its check text)
        self.seed_a, self.seed_b = defaults.seed_a, defaults.seed_b
        self.z_a = engine.sample_latents(1, self.seed_a)[0]
        self.z_b = engine.sample_latents(1, self.seed_b)[0]
        self.cache: dict[tuple[str, int, tuple[float, ...]], GraspFrame] = {}  # (method, stop, PC steps)
        self.generation = 0  # bumped whenever the contact map changes
        self.refinement: RefinementView | None = None
        self.comparison: RefinementView | None = None  # global optimisation of the same hand ("Compare")
        self.refinements = 0  # bumped whenever a refinement is installed
        self.iteration = 0
        self.part_faces = scene.split_faces_by_part(engine.hand.faces.numpy(), engine.hand.parts.numpy())
        self.results = results
        self.best_seed = cfg.best.seed  # the seed of the next "Make best grasps"
        directions = engine.latent_directions
        self.panel: ControlPanel = make_control_panel(target.gui, defaults, num_results=len(results or ()),
                                                      num_directions=0 if directions is None else len(directions.std),
                                                      num_hypotheses=engine.num_hypotheses)  # fmt: skip
        self.frame = self._compute(0.0, "linear")
        self.nodes = scene.create_scene(target.scene, obj, self.frame.vertices, self.part_faces)
        self._apply_frame(self.frame)
        self.result_nodes: viser.MeshHandle | None = None
        if results is not None:
            self.result_nodes = scene.add_result_hand(target.scene, results.hand_verts[0], results.hand_faces)
            self.show_result()
        self._show_object_info()
        self._fit_camera()
        self._loss_names: tuple[str, ...] = ("total",)
        self.worker = LatestWorker(f"c2g-viz-latent-{id(self)}", idle=self._prefetch if cfg.prefetch else None)
        self._connect()

    # ------------------------------------------------------------------ plumbing
    def notify(self, title: str, body: str = "", *, error: bool = False, loading: bool = False,
               auto_close: float | None = 4.0):  # fmt: skip
        """Show a notification on this client (log only when there is no browser client)."""
        (log.warning if error else log.info)("%s: %s", title, body)
        if self.client is None:
            return None
        return self.client.add_notification(title, body, loading=loading, with_close_button=not loading,
                                            auto_close_seconds=None if loading else auto_close,
                                            color="red" if error else None)  # fmt: skip

    def atomic(self):
        return self.target.atomic() if hasattr(self.target, "atomic") else contextlib.nullcontext()

    def close(self) -> None:
        self._play_stop.set()
        self.worker.stop()

    def _button_task(self, button: Any, fn: Callable[[], None]) -> None:
        """Run ``fn`` for a control (a button, dropdown or upload), one such task at a time, errors to the user."""
        if not self._task_lock.acquire(blocking=False):
            self.notify("Busy", "another action is still running", auto_close=2.0)
            return
        button.disabled = True
        try:
            fn()
        except Exception as err:  # errors go to the user, never up into viser
            log.exception("viewer action failed")
            self.notify("Error", f"{type(err).__name__}: {err}", error=True, auto_close=10.0)
        finally:
            button.disabled = False
            self._task_lock.release()

    def _connect(self) -> None:
        p = self.panel
        p.gui_alpha.on_update(lambda _: self.worker.submit(self.update_latent))
        p.gui_interp.on_update(lambda _: self.worker.submit(self.update_latent))
        if p.gui_hypothesis is not None:
            p.gui_hypothesis.on_update(lambda _: self.worker.submit(self.update_latent))
        for slider in p.gui_directions:
            slider.on_update(lambda _: self.worker.submit(self.update_latent))
        p.gui_sample_a.on_click(lambda _: self.sample("a"))
        p.gui_sample_b.on_click(lambda _: self.sample("b"))
        p.gui_seed_a.on_update(lambda _: self.sample("a", int(p.gui_seed_a.value)))
        p.gui_seed_b.on_update(lambda _: self.sample("b", int(p.gui_seed_b.value)))
        p.gui_bundled.on_update(lambda _: self._button_task(p.gui_bundled, self._load_bundled))
        p.gui_upload.on_upload(lambda _: self._button_task(p.gui_upload, self._load_upload))
        p.gui_show_raw.on_update(lambda _: self._show_visibility())
        p.gui_show_points.on_update(lambda _: self._show_visibility())
        p.gui_show_refined.on_update(lambda _: self._show_visibility())
        p.gui_translucent.on_update(lambda _: self._show_visibility())
        p.gui_run.on_click(lambda _: self._button_task(p.gui_run, self.run_refinement))
        p.gui_compare.on_click(lambda _: self._button_task(p.gui_compare, lambda: self.run_refinement(compare=True)))
        p.gui_iteration.on_update(lambda _: self.show_iteration())
        p.gui_highlight.on_update(lambda _: self.show_iteration())
        p.gui_play.on_click(lambda _: self.toggle_play())
        p.gui_export_gif.on_click(lambda _: self._button_task(p.gui_export_gif, self.export_gif))
        p.gui_export_grasp.on_click(lambda _: self._button_task(p.gui_export_grasp, self.export_grasp))
        p.gui_check.on_click(lambda _: self._button_task(p.gui_check, self.check_grasp))
        p.gui_reset_view.on_click(lambda _: self._fit_camera())
        p.gui_rule.on_update(lambda _: self._show_rule())
        p.gui_result.on_update(lambda _: self.show_result())
        p.gui_show_result.on_update(lambda _: self.show_result())
        p.gui_make_best.on_click(lambda _: self._button_task(p.gui_make_best, self.make_best_grasps))

    # ------------------------------------------------------------------ object
    def _fit_camera(self) -> None:
        """Look at the object from the front-right, above, so that it fills about half of the view's height."""
        cam = self.client.camera if self.client is not None else getattr(self.target, "initial_camera", None)
        if cam is None:
            return
        fov = float(getattr(cam, "fov", 0.0) or DEFAULT_FOV_RAD)  # vertical field of view, radians
        distance = camera_distance(np.asarray(self.obj.extents), fov)
        eye = VIEW_DIRECTION / np.linalg.norm(VIEW_DIRECTION) * distance
        cam.up_direction = (0.0, 0.0, 1.0)
        cam.position = tuple(float(v) for v in eye)
        cam.look_at = (0.0, 0.0, 0.0)

    def _show_object_info(self) -> None:
        e = np.asarray(self.obj.extents) * 100
        self.panel.gui_object_info.content = (
            f"**{self.obj.name}** · {e[0]:.1f} × {e[1]:.1f} × {e[2]:.1f} cm · {len(self.obj.points)} points"
            + ("" if self.obj.watertight else " · *not watertight*")
        )

    def set_object(self, obj: ObjectMesh) -> None:
        """Replace the object: new nodes for it, a new contact map and hand, the trajectory dropped."""
        with self.lock:
            self.cache.clear()
            frame = self._compute(float(self.panel.gui_alpha.value), str(self.panel.gui_interp.value), obj)
            with self.atomic():
                scene.replace_object(self.target.scene, self.nodes, obj)
                self.obj = obj
                self._apply_frame(frame)
                self._show_object_info()
            self._fit_camera()
            self.show_result()
        self.worker.wake()  # pre-compute the new object's slider stops (a pending slider move still runs)

    def _load_bundled(self) -> None:
        label = str(self.panel.gui_bundled.value)
        if label == self.object_label:
            return
        n = self.notify("Loading object", label, loading=True)
        try:
            self.set_object(load_object(self.sources.get(label, label), num_points=len(self.obj.points)))
            self.object_label = label
        finally:
            if n is not None:
                n.remove()

    def _load_upload(self) -> None:
        f = self.panel.gui_upload.value
        try:
            obj, warns = load_uploaded_object(f.name, f.content, max_bytes=self.cfg.max_upload_bytes,
                                              num_points=len(self.obj.points),
                                              units=str(self.panel.gui_upload_units.value))  # fmt: skip
        except UploadError as err:
            self.notify("Upload refused", str(err), error=True, auto_close=10.0)
            return
        for w in warns:
            self.notify("Object warning", w, auto_close=10.0)
        self.set_object(obj)
        self.object_label = f"upload:{obj.name}"
        self.notify("Object loaded", f"{obj.name}: {len(obj.faces)} faces")

    # ------------------------------------------------------------------ latent → contact → hand
    def _compute(self, alpha: float, method: str, obj: ObjectMesh | None = None) -> GraspFrame:
        """The frame for ``alpha`` (cached per slider stop for the current object and latents)."""
        steps = self._direction_steps()
        key = (method, int(round(alpha * ALPHA_STOPS)), steps)
        if any(k[2] != steps for k in self.cache):  # the PC sliders moved: the cached stops belong to other codes
            self.cache.clear()
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        obj = obj if obj is not None else self.obj
        z = self.engine.interpolate(self.z_a, self.z_b, np.array([alpha]), method=method)  # type: ignore[arg-type]
        if any(steps):
            assert self.engine.latent_directions is not None
            z = z + self.engine.latent_directions.offset(np.array(steps))[None]
        contact = self.engine.decode_contact(obj, z)
        pred, best = self.engine.predict_hypotheses(obj, contact)
        p = pred.params.to_numpy()
        options = tuple((pred.vertices[m], {k: v[m] for k, v in p.items()}) for m in range(len(pred.vertices)))
        b = int(best[0])
        frame = GraspFrame(contact[0], options[b][0], options[b][1], options if len(options) > 1 else (), b)
        self.cache[key] = frame
        return frame

    def _direction_steps(self) -> tuple[float, ...]:
        """The "PC" sliders' values (standard deviations along each latent direction)."""
        return tuple(round(float(s.value), 2) for s in self.panel.gui_directions)

    def _chosen(self, frame: GraspFrame) -> GraspFrame:
        """The frame with the GraspNet hypothesis the panel asks for (GraspNet's pick unless told otherwise)."""
        choice = self.panel.gui_hypothesis
        if not frame.options or choice is None or str(choice.value) == BEST_HYPOTHESIS:
            return frame
        m = min(int(str(choice.value).split()[-1]) - 1, len(frame.options) - 1)
        return dataclasses.replace(frame, vertices=frame.options[m][0], params=frame.options[m][1])

    def _apply_frame(self, frame: GraspFrame) -> None:
        frame = self._chosen(frame)
        self.frame = frame
        self.generation += 1
        scene.show_contact(self.nodes, frame.contact)
        self.nodes.raw_hand.set_vertices(frame.vertices)
        if self.refinement is not None:
            self.refinement = self.comparison = None  # they belonged to the previous contact map
            self.panel.gui_iteration.disabled = True
            self.panel.gui_play.disabled = True
            self.panel.gui_parts_text.content = "*The contact map changed: run the refinement again.*"
        self._show_visibility()
        c = frame.contact
        self.panel.gui_grasp_info.content = (
            f"z_A seed {self.seed_a} · z_B seed {self.seed_b} · α = {float(self.panel.gui_alpha.value):.2f} · "
            f"contact > 0.5 on {int((c > 0.5).sum())}/{len(c)} points"
            + (f" · GraspNet's pick: hypothesis {frame.best + 1} of {len(frame.options)}" if frame.options else "")
        )

    def update_latent(self) -> None:
        """Show the contact map and hand for the current "A → B" value (the newest one: read under the lock)."""
        with self.lock:
            frame = self._compute(float(self.panel.gui_alpha.value), str(self.panel.gui_interp.value))
            with self.atomic():
                self._apply_frame(frame)

    def _prefetch(self) -> bool:
        """Compute one missing slider stop nearest the current value; False when all are cached."""
        with self.lock:
            method = str(self.panel.gui_interp.value)
            here = int(round(float(self.panel.gui_alpha.value) * ALPHA_STOPS))
            steps = self._direction_steps()
            missing = [i for i in range(ALPHA_STOPS + 1) if (method, i, steps) not in self.cache]
            if not missing:
                return False
            i = min(missing, key=lambda j: abs(j - here))
            self._compute(i / ALPHA_STOPS, method)
            return True

    def sample(self, which: str, seed: int | None = None) -> None:
        """Draw a new z_A or z_B (a fresh seed unless ``seed`` is given) and show the result."""
        with self.lock:
            old = self.seed_a if which == "a" else self.seed_b
            if seed is None:
                seed = max(self.seed_a, self.seed_b) + 1
            elif seed == old:
                return
            z = self.engine.sample_latents(1, seed)[0]
            if which == "a":
                self.seed_a, self.z_a = seed, z
                self.panel.gui_seed_a.value = seed  # re-enters sample() with the same seed: a no-op
            else:
                self.seed_b, self.z_b = seed, z
                self.panel.gui_seed_b.value = seed
            self.cache.clear()
        self.worker.submit(self.update_latent)

    def _show_rule(self) -> None:
        """A new selection rule: its thresholds into the editable fields."""
        rule = SELECTION_PRESETS[str(self.panel.gui_rule.value)][1]
        self.panel.gui_finger_min.value = rule.finger_min
        self.panel.gui_palm_min.value = rule.palm_min

    # ------------------------------------------------------------------ grasp display
    def show_result(self) -> None:
        """Show the chosen grasp of the "Results" folder (``--grasps`` or "Make best grasps") with its metrics."""
        with self.lock:
            if self.results is None or self.result_nodes is None:
                return
            k = int(np.clip(int(self.panel.gui_result.value), 0, len(self.results) - 1))
            with self.atomic():
                self.result_nodes.vertices = self.results.hand_verts[k]
                # the grasps belong to their object: hidden while another object is loaded
                self.result_nodes.visible = bool(self.panel.gui_show_result.value) and self.obj is self.results.obj
                self.panel.gui_result_info.content = self.results.describe(k)
                self._refresh_check()

    def make_best_grasps(self) -> None:
        """Make "Grasps" grasps of the current object with c2g generate's default pipeline (`SessionConfig.best`:
        several PAP hands per grasp, ranked) and show them in the "Results" folder, best first."""
        with self.lock:
            obj, k, seed = self.obj, max(1, int(self.panel.gui_best_count.value)), self.best_seed
        cfg = dataclasses.replace(self.cfg.best, num_grasps=k, seed=seed)
        steps, made = cfg.refine.steps, k * cfg.candidates
        note = self.notify("Best grasps", f"refining {made} hands: 0/{steps}", loading=True)
        t0 = time.monotonic()
        then = " (then ranking them)" if made > k else ""
        on_step = _step_progress(note, steps, lambda step: f"refining {made} hands: {step}/{steps}"
                                 + (then if step == steps else ""))  # fmt: skip
        try:
            res = self.engine.synthesize(obj, cfg, on_step=on_step)
        finally:
            if note is not None:
                note.remove()
        with self.lock:
            if self.obj is not obj:
                self.notify("Best grasps discarded", "the object changed while they were made; make them again")
                return
            self.best_seed = seed + 1
            self.results = made_grasps(obj, res, seed)
            p = self.panel
            with self.atomic():
                if self.result_nodes is not None:
                    self.result_nodes.remove()
                self.result_nodes = scene.add_result_hand(self.target.scene, res.hand_verts[0], res.hand_faces)
                p.gui_result.max = max(1, k - 1)
                p.gui_result.disabled = k == 1
                p.gui_show_result.value = True
            p.gui_result.value = 0  # fires show_result
            self.show_result()
        kept = f"the {k} best of {made} hands, ranked by {res.ranked_by}" if res.ranked_by else f"{k} hands"
        self.notify("Best grasps", f"{obj.name}: {kept} (seed {seed}, {time.monotonic() - t0:.0f} s)")

    def _show_visibility(self) -> None:
        with self.lock:
            p = self.panel
            opacity = scene.TRANSLUCENT_OPACITY if p.gui_translucent.value else None
            with self.atomic():
                self.nodes.raw_hand.set_visible(bool(p.gui_show_raw.value))
                self.nodes.contact_points.visible = bool(p.gui_show_points.value)
                self.nodes.refined_hand.set_visible(bool(p.gui_show_refined.value) and self.refinement is not None)
                self.nodes.compare_hand.visible = bool(p.gui_show_refined.value) and self.comparison is not None
                self.nodes.raw_hand.set_opacity(opacity)
                self.nodes.refined_hand.set_opacity(opacity)
                self._refresh_check()

    # ------------------------------------------------------------------ refinement
    def _refine(self, mode: str) -> tuple[RefinementView, bool, int] | None:
        """Refine the current GraspNet hand in ``mode`` with the panel's settings, recording every iteration.
        Returns the view, whether it diverged and the contact generation it belongs to."""
        with self.lock:
            obj, frame, gen = self.obj, self.frame, self.generation
            steps = int(self.panel.gui_steps.value)
            selection = dataclasses.replace(SELECTION_PRESETS[str(self.panel.gui_rule.value)][1],
                                            finger_min=max(1, int(self.panel.gui_finger_min.value)),
                                            palm_min=max(1, int(self.panel.gui_palm_min.value)))  # fmt: skip
            w_hand = max(0.0, float(self.panel.gui_hand_weight.value))
        note = self.notify("Refinement", f"{mode}: 0/{steps}", loading=True)
        on_step = _step_progress(note, steps, lambda step: f"{mode}: {step}/{steps}")
        params = HandParams.from_numpy(*(frame.params[k][None] for k in ("global_orient", "hand_pose", "transl")))
        try:
            cfg = dataclasses.replace(self.cfg.refine, mode=mode, steps=steps, selection=selection,  # type: ignore
                                      w_hand_sdf=w_hand)  # fmt: skip
            res = self.engine.refine(obj, frame.contact[None], params, record=True, cfg=cfg, on_step=on_step)
        finally:
            if note is not None:
                note.remove()
        return refinement_view(self.engine, mode, res, selection), bool(np.asarray(res.diverged).any()), gen

    def run_refinement(self, compare: bool = False) -> None:
        """Refine the current GraspNet hand with the chosen "Mode" (``compare``: PAP, then global optimisation of
        the same hand, scrubbed together by "Iteration")."""
        self._play_stop.set()
        modes = ("pap", "global") if compare else (self.panel.mode,)
        views = [self._refine(m) for m in modes]
        view, diverged, gen = views[0]
        with self.lock:
            if any(g != self.generation for _, _, g in views):
                self.notify("Refinement discarded", "the contact map changed while it ran; run it again")
                return
            self.refinement = view
            self.comparison = views[1][0] if compare else None
            self.refinements += 1
            p = self.panel
            with self.atomic():
                p.gui_iteration.max = max(1, view.num_steps)
                p.gui_iteration.disabled = view.num_steps == 0
                p.gui_play.disabled = view.num_steps == 0
                self._update_plots(view)
            self._show_visibility()
            p.gui_iteration.value = view.num_steps  # fires show_iteration
            self.show_iteration()
        what = "PAP and global" if compare else view.mode
        self.notify("Refinement done", f"{what}, {view.num_steps} iterations" + (" (diverged: reset)" if diverged
                                                                                  else ""))  # fmt: skip

    def _update_plots(self, view: RefinementView) -> None:
        x = np.arange(view.num_steps + 1, dtype=np.float64)
        if view.num_steps == 0:
            x = np.array([0.0, 1.0])
        rep = (lambda a: np.repeat(a, 2)) if view.num_steps == 0 else (lambda a: a)
        names = tuple(view.losses)
        if names != self._loss_names:  # a new set of loss terms: rebuild the plot in place of the old one
            order = self.panel.gui_loss_plot.order
            self.panel.gui_loss_plot.remove()
            self.panel.gui_loss_plot = make_loss_plot(self.target.gui, names)
            self.panel.gui_loss_plot.order = order
            self._loss_names = names
        self.panel.gui_loss_plot.data = (x,) + tuple(
            rep(np.log10(np.maximum(np.abs(np.asarray(v, np.float64)), 1e-8))) for v in view.losses.values()
        )
        self.panel.gui_part_plot.data = (x,) + tuple(rep(view.part_counts[:, p].astype(np.float64))
                                                     for p in range(view.part_counts.shape[1]))  # fmt: skip

    def show_iteration(self) -> None:
        """Pose the refined hand at the current "Iteration" and colour its parts by state."""
        with self.lock:
            view = self.refinement
            if view is None:
                return
            t = int(np.clip(int(self.panel.gui_iteration.value), 0, view.num_steps))
            self.iteration = t
            states = part_states(view.part_counts[t], view.active_blocks[t], PART_NAMES, BLOCK_NAMES)
            with self.atomic():
                self.nodes.refined_hand.set_vertices(view.vertices[t])
                if self.panel.gui_highlight.value:
                    self.nodes.refined_hand.set_colors([STATE_RGB[s] for s in states])
                else:
                    self.nodes.refined_hand.set_colors([REFINED_HAND_RGB] * len(PART_NAMES))
                text = parts_text(view, t, states)
                other = self.comparison
                if other is not None:
                    u = min(t, other.num_steps)
                    self.nodes.compare_hand.vertices = other.vertices[u]
                    pap, glob = int(view.part_counts[t].sum()), int(other.part_counts[u].sum())
                    text = (f"**Compare at iteration {t}:** vertices in the object: PAP {pap} · global {glob} (the "
                            "lilac hand)\n\n" + text)
                self.panel.gui_parts_text.content = text
                self._refresh_check()

    def toggle_play(self, fps: float = 25.0) -> None:
        """Play the trajectory from the current iteration (from 0 at the end); a second click stops it."""
        if self._play_thread is not None and self._play_thread.is_alive():
            self._play_stop.set()
            return
        if self.refinement is None:
            return
        self._play_stop.clear()

        def play() -> None:
            view, slider = self.refinement, self.panel.gui_iteration
            if view is None:
                return
            t = 0 if int(slider.value) >= view.num_steps else int(slider.value)
            stride = max(1, view.num_steps // 100)  # about 4 s per run
            while t <= view.num_steps and not self._play_stop.is_set() and self.refinement is view:
                slider.value = t  # fires show_iteration in this thread
                time.sleep(1.0 / fps)
                t = view.num_steps if t < view.num_steps and t + stride > view.num_steps else t + stride

        self._play_thread = threading.Thread(target=play, name="c2g-viz-play", daemon=True)
        self._play_thread.start()
