"""What a session does with the shown hand: check it as the evaluation does, and export it or the interpolation.

:class:`GraspActions` is a mixin of :class:`~c2g_viz.session.ClientSession`: it uses the session's engine, object,
frame, refinement, panel, lock and ``notify``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from c2g_core.metrics import check_grasps
from c2g_viz import export
from c2g_viz.panels import CHECK_HINT


class GraspActions:
    """The grasp check and the exports of a client session."""

    def export_gif(self) -> None:
        """Render the A → B interpolation offscreen and send it to the browser."""
        with self.lock:
            obj, z_a, z_b = self.obj, self.z_a.copy(), self.z_b.copy()
            method, frames = str(self.panel.gui_interp.value), int(self.panel.gui_gif_frames.value)
            name = f"c2g_{obj.name}_A{self.seed_a}_B{self.seed_b}_{method}.gif"
        note = self.notify("Export GIF", f"rendering {frames} frames", loading=True)
        try:
            data, backend = export.interpolation_gif(self.engine, obj, z_a, z_b, frames, self.cfg.gif_size,
                                                     method, self.cfg.gif_backend)  # fmt: skip
        finally:
            if note is not None:
                note.remove()
        self.last_export = (name, data)
        self.target.send_file_download(name, data, save_immediately=True)
        self.notify("Export GIF", f"{name} ({len(data) // 1024} KB, {backend})")

    def _shown_hand(self) -> tuple[np.ndarray, dict[str, np.ndarray], dict[str, Any]]:
        """Vertices, parameters and a description of the shown hand: the refined one at the current iteration when
        it is shown, else GraspNet's. Call under the lock."""
        view, t = self.refinement, self.iteration
        if self.results is not None and self.panel.gui_show_result.value and self.obj is self.results.obj:
            k = int(self.panel.gui_result.value)
            return self.results.hand_verts[k], {}, {"stage": "result", "grasp": k}
        if view is not None and bool(self.panel.gui_show_refined.value):
            info: dict[str, Any] = {"stage": "refined", "mode": view.mode, "iteration": t}
            return view.vertices[t], {k: v[t] for k, v in view.params.items()}, info
        return self.frame.vertices, self.frame.params, {"stage": "graspnet"}

    def _shown_key(self) -> tuple:
        _, _, info = self._shown_hand()
        return (self.generation, self.refinements if self.refinement is not None else -1, *info.values())

    def _refresh_check(self) -> None:
        """Keep the check's text only while it describes the shown hand. Call under the lock."""
        text = self.last_check[1] if self.last_check and self.last_check[0] == self._shown_key() else CHECK_HINT
        if self.panel.gui_check_text.content != text:
            self.panel.gui_check_text.content = text

    def check_grasp(self) -> None:
        """Measure the shown hand as the evaluation does: penetration, contact, the paper's single simulation and its
        verdict, and the robust test (how many of the perturbed simulations hold)."""
        with self.lock:
            obj = self.obj
            verts, _, info = self._shown_hand()
            key = self._shown_key()
        note = self.notify("Check grasp", "simulating in pybullet", loading=True)
        try:
            faces = self.results.hand_faces if info["stage"] == "result" else self.engine.hand.faces.numpy()
            checks = check_grasps(obj, verts[None], faces)
        finally:
            if note is not None:
                note.remove()
        which = {"graspnet": "GraspNet hand", "result": f"result grasp {info.get('grasp')}",
                 "refined": f"refined hand ({info.get('mode')}, iteration {info.get('iteration')})"}[info["stage"]]
        text = (f"**{which}**  \n{checks.describe(0)}  \n*Holds: Vol < 5 cm³ and SD < 2 cm (the paper's rule, one "
                f"simulation); robustly when it also holds in at least {checks.min_hold_rate:.0%} of the "
                f"{checks.runs} perturbed simulations.*")  # fmt: skip
        with self.lock:
            self.last_check = (key, text)
            self._refresh_check()
        self.notify("Check grasp", checks.describe(0))

    def export_grasp(self) -> None:
        """Send the shown grasp (refined at the current iteration if shown, else GraspNet's) as a zip."""
        with self.lock:
            obj, frame = self.obj, self.frame
            verts, params, info = self._shown_hand()
            info |= {"seed_a": self.seed_a, "seed_b": self.seed_b, "alpha": float(self.panel.gui_alpha.value),
                     "interpolation": str(self.panel.gui_interp.value)}  # fmt: skip
            z = self.engine.interpolate(self.z_a, self.z_b, np.array([info["alpha"]]), info["interpolation"])
        data = export.grasp_archive(obj, verts, self.engine.hand.faces.numpy(), params, frame.contact,
                                    extra={"latents": z}, info=info)  # fmt: skip
        name = f"c2g_grasp_{obj.name}.zip"
        self.last_export = (name, data)
        self.target.send_file_download(name, data, save_immediately=True)
        self.notify("Export grasp", f"{name} ({len(data) // 1024} KB)")
