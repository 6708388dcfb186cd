"""Render the default hand (or a MANO file) in several MANO-convention poses to a PNG sheet.

    .venv/bin/python tools/render_hand_poses.py --out docs/images/default_hand_poses.png
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
import tyro  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

from c2g_core.hand import HandModel, default_hand, load_mano  # noqa: E402
from c2g_core.hand.topology import FINGER_PARTS, PART_JOINTS, THUMB, finger_pose_slice  # noqa: E402

PART_COLOURS = np.array([[0.85, 0.72, 0.62], [0.90, 0.45, 0.35], [0.95, 0.70, 0.30],
                         [0.55, 0.75, 0.40], [0.35, 0.60, 0.85], [0.65, 0.45, 0.80]])  # fmt: skip


def _flex(part: int, mcp: float, pip: float, dip: float, spread: float = 0.0) -> dict[int, torch.Tensor]:
    axis = torch.tensor([0.0, -1.0, 0.0]) if part == THUMB else torch.tensor([0.0, 0.0, 1.0])
    j = PART_JOINTS[part]
    out = {j[0]: axis * mcp + torch.tensor([0.0, spread, 0.0]), j[1]: axis * pip, j[2]: axis * dip}
    return out


def named_poses() -> dict[str, torch.Tensor]:
    """A few MANO-convention articulations (45-D axis-angle)."""
    poses: dict[str, torch.Tensor] = {}

    def build(spec: dict[int, tuple[float, ...]], thumb_cmc: tuple[float, float, float] = (0, 0, 0)) -> torch.Tensor:
        p = torch.zeros(45)
        for part, args in spec.items():
            for joint, aa in _flex(part, *args).items():
                p[3 * (joint - 1) : 3 * joint] = aa
        p[finger_pose_slice(THUMB)][:3] += torch.tensor(thumb_cmc)
        return p

    poses["flat (θ = 0)"] = torch.zeros(45)
    poses["spread"] = build({2: (0, 0, 0, 0.25), 4: (0, 0, 0, -0.2), 5: (0, 0, 0, -0.4)})
    poses["relaxed"] = build({p: (0.3, 0.4, 0.3) for p in FINGER_PARTS if p != THUMB} | {THUMB: (0.2, 0.2, 0.2)})
    poses["fist"] = build({p: (1.4, 1.6, 1.1) for p in FINGER_PARTS if p != THUMB} | {THUMB: (0.5, 0.6, 0.6)})
    poses["pinch"] = build({2: (0.8, 0.9, 0.5), 3: (0.3, 0.3, 0.2), 4: (0.3, 0.3, 0.2), 5: (0.3, 0.3, 0.2),
                            THUMB: (0.6, 0.4, 0.4)}, thumb_cmc=(0.6, 0.0, 0.0))  # fmt: skip
    poses["power wrap"] = build({p: (0.9, 1.0, 0.7) for p in FINGER_PARTS if p != THUMB} | {THUMB: (0.7, 0.5, 0.5)},
                                thumb_cmc=(0.8, 0.0, 0.0))  # fmt: skip
    return poses


def draw(ax, hand: HandModel, pose: torch.Tensor, title: str, elev: float, azim: float) -> None:
    with torch.no_grad():
        v = hand(torch.zeros(1, 3), pose[None]).vertices[0].numpy()
    f = hand.faces.numpy()
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True).clip(1e-12)
    eye = np.array([np.cos(np.radians(elev)) * np.cos(np.radians(azim)),
                    np.cos(np.radians(elev)) * np.sin(np.radians(azim)), np.sin(np.radians(elev))])
    light = np.clip(n @ eye * 0.6 + 0.45, 0.15, 1.0)
    part = hand.parts.numpy()[f[:, 0]]
    col = PART_COLOURS[part] * light[:, None]
    ax.add_collection3d(Poly3DCollection(tri, facecolors=col, edgecolors="none"))
    c, r = v.mean(0), (v.max(0) - v.min(0)).max() / 2
    ax.set(xlim=(c[0] - r, c[0] + r), ylim=(c[1] - r, c[1] + r), zlim=(c[2] - r, c[2] + r))
    ax.view_init(elev=elev, azim=azim, vertical_axis="z")
    ax.set_axis_off()
    ax.set_title(title, fontsize=11)


@dataclasses.dataclass(frozen=True)
class Args:
    out: Path = Path("docs/images/default_hand_poses.png")
    """Where to write the PNG."""
    hand: str = "default"
    """'default' or a path to a MANO pickle / converted npz."""


def main(args: Args) -> None:
    hand = default_hand() if args.hand == "default" else load_mano(args.hand, flat_hand_mean=True)
    poses = named_poses()
    fig = plt.figure(figsize=(18, 6.5), dpi=100)
    views = (("palm view", 0.0, -90.0), ("thumb side", 25.0, -150.0))
    for row, (view, elev, azim) in enumerate(views):
        for k, (name, pose) in enumerate(poses.items()):
            ax = fig.add_subplot(2, len(poses), row * len(poses) + k + 1, projection="3d")
            draw(ax, hand, pose, f"{name} — {view}", elev, azim)
    fig.suptitle(f"{hand.name} hand: {hand.num_verts} vertices, coloured by part (palm, thumb, index, middle, "
                 "ring, pinky)", fontsize=12)  # fmt: skip
    fig.tight_layout()
    args.out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out)


if __name__ == "__main__":
    main(tyro.cli(Args))
