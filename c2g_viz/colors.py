"""Colour mapping for the viewer: contact values to a heat map, hand parts to refinement states.

Pure numpy (plus a KD-tree built once per object to carry point contact onto mesh vertices); no viser.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Heat map stops (value, RGB): cool grey-blue for no contact through yellow to deep red for full contact.
_HEAT_STOPS = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
_HEAT_RGB = np.array([[70, 90, 160], [60, 170, 200], [250, 220, 60], [245, 120, 30], [200, 20, 30]], dtype=np.float64)

RAW_HAND_RGB = (235, 185, 150)
"""GraspNet's (unrefined) hand."""
REFINED_HAND_RGB = (120, 190, 235)
"""The refined hand when the per-part highlight is off."""
STATE_RGB: dict[str, tuple[int, int, int]] = {
    "penetrating": (225, 35, 35),
    "optimised": (250, 165, 20),
    "frozen": (150, 160, 180),
}
"""Per-part colours of the 'Highlight penetrating fingers' view (penetration wins over being optimised)."""


def contact_to_rgb(contact: np.ndarray) -> np.ndarray:
    """Map contact values in [0, 1] (any shape) to uint8 RGB with a trailing axis of 3."""
    c = np.clip(np.nan_to_num(np.asarray(contact, dtype=np.float64), nan=0.0), 0.0, 1.0)
    rgb = np.stack([np.interp(c, _HEAT_STOPS, _HEAT_RGB[:, i]) for i in range(3)], axis=-1)
    return np.rint(rgb).astype(np.uint8)


STATE_LABELS: dict[str, str] = {"penetrating": "penetrating", "optimised": "being optimised", "frozen": "frozen"}
"""Legend text of each part state."""


def _hex(rgb) -> str:
    return "#" + "".join(f"{int(c):02x}" for c in rgb)


def contact_colorbar_html() -> str:
    """A horizontal colour bar of :func:`contact_to_rgb` with its value ticks (HTML for the panel)."""
    stops = ", ".join(f"{_hex(c)} {100 * v:.0f}%" for v, c in zip(_HEAT_STOPS, _HEAT_RGB))
    ticks = "".join(f'<span>{v:g}</span>' for v in (0, 0.25, 0.5, 0.75, 1))
    return (
        '<div style="font-size:0.8em;line-height:1.3">'
        f'<div style="height:10px;border-radius:3px;background:linear-gradient(to right, {stops})"></div>'
        f'<div style="display:flex;justify-content:space-between">{ticks}</div>'
        "<div>contact value 1 − tanh(100 d): 1 touching the hand, 0.05 at 1.8 cm</div></div>"
    )


def state_legend_html() -> str:
    """The legend of the 'Highlight penetrating fingers' colours (HTML for the panel)."""
    items = "".join(
        f'<span style="margin-right:0.8em;white-space:nowrap"><span style="display:inline-block;width:0.8em;'
        f'height:0.8em;border-radius:2px;vertical-align:-0.1em;background:{_hex(STATE_RGB[s])}"></span> '
        f"{STATE_LABELS[s]}</span>"
        for s in STATE_RGB
    )
    return f'<div style="font-size:0.8em">{items}</div>'


class PointToVertexMap:
    """Carries per-point contact onto mesh vertices (nearest sampled point), built once per object."""

    def __init__(self, vertices: np.ndarray, points: np.ndarray) -> None:
        _, self.index = cKDTree(np.asarray(points, dtype=np.float64)).query(np.asarray(vertices, dtype=np.float64))

    def __call__(self, contact: np.ndarray) -> np.ndarray:
        """(..., N) point contact -> (..., V) vertex contact."""
        return np.asarray(contact)[..., self.index]


def part_states(
    part_counts: np.ndarray, active_blocks: np.ndarray, part_names: tuple[str, ...], block_names: tuple[str, ...]
) -> list[str]:
    """The state of each hand part at one refinement iteration.

    Args:
        part_counts: (P,) penetrating vertices per part (palm first, then the fingers, in ``part_names`` order).
        active_blocks: (B,) bool, the parameter blocks being optimised, in ``block_names`` order.
        part_names: Names of the parts (``PART_NAMES``).
        block_names: Names of the blocks; finger blocks carry the finger's part name, the palm moves with
            ``global_orient``/``transl``.

    Returns:
        One of ``"penetrating"``, ``"optimised"``, ``"frozen"`` per part.
    """
    active = {name for name, on in zip(block_names, np.asarray(active_blocks).tolist()) if on}
    states = []
    for p, name in enumerate(part_names):
        if int(part_counts[p]) > 0:
            states.append("penetrating")
        elif name in active or (name not in block_names and active & {"global_orient", "transl"}):
            states.append("optimised")
        else:
            states.append("frozen")
    return states
