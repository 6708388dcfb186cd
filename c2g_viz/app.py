"""Viewer server: the object and the hand (the pipeline panels are added on top of this)."""

from __future__ import annotations

import logging
import time

import numpy as np
import torch
import viser

from c2g_core.geometry import load_object
from c2g_core.hand import default_hand, load_mano
from c2g_core.hand.topology import FINGER_PARTS, PART_JOINTS, THUMB

log = logging.getLogger(__name__)


def _grip_pose(amount: float) -> torch.Tensor:
    pose = torch.zeros(1, 45)
    for part in FINGER_PARTS:
        for j in PART_JOINTS[part]:
            axis = torch.tensor([0.0, -1.0, 0.0]) if part == THUMB else torch.tensor([0.0, 0.0, 1.0])
            pose[0, 3 * (j - 1) : 3 * j] = axis * amount * (0.6 if part == THUMB else 1.2)
    return pose


def run(cfg) -> None:
    """Serve the viewer until Ctrl-C."""
    obj = load_object(cfg.object)
    hand = default_hand() if cfg.hand == "default" else load_mano(cfg.hand, flat_hand_mean=True)
    server = viser.ViserServer(host=cfg.host, port=cfg.port, label="c2g-viz")
    server.gui.configure_theme(show_share_button=False)
    server.scene.set_up_direction("+z")
    server.scene.add_mesh_simple("/object", obj.vertices, obj.faces, color=(200, 200, 210))
    faces = hand.faces.numpy()
    offset = torch.tensor([[0.0, 0.0, 0.0]])

    def hand_verts(amount: float) -> np.ndarray:
        with torch.no_grad():
            out = hand(torch.zeros(1, 3), _grip_pose(amount))
        v = out.vertices[0] - out.joints[0, 0] + torch.tensor([obj.extents.max() * 0.5 + 0.12, 0.0, 0.0]) + offset
        return v.numpy()

    hand_handle = server.scene.add_mesh_simple("/hand", hand_verts(0.0), faces, color=(230, 180, 150))
    with server.gui.add_folder("Hand"):
        gui_grip = server.gui.add_slider("Grip", min=0.0, max=1.0, step=0.01, initial_value=0.0)

    @gui_grip.on_update
    def _(_: viser.GuiEvent) -> None:
        hand_handle.vertices = hand_verts(gui_grip.value)

    log.info("c2g-viz serving %s on http://%s:%d (Ctrl-C to stop)", obj.name, cfg.host, server.get_port())
    try:
        while True:
            time.sleep(1.0)
    except KeyboardInterrupt:
        server.stop()
