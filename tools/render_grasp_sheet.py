"""Render a picture sheet of C2G-Synth grasps (matplotlib, no GPU): object grey, hand coloured by part.

    .venv/bin/python tools/render_grasp_sheet.py --split test --num 24 --out docs/images/grasps_sheet.png
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np
import torch
from matplotlib.colors import to_rgb
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from c2g_core.data.store import load_split_grasps
from c2g_core.hand import default_hand
from c2g_core.objects import build_recipe_mesh, read_catalog

matplotlib.use("Agg")

PART_COLOURS = np.array([[0.85, 0.7, 0.55], [0.9, 0.2, 0.2], [0.2, 0.7, 0.2], [0.2, 0.3, 0.9],
                         [0.85, 0.75, 0.1], [0.6, 0.2, 0.7]])  # fmt: skip


def _shade(normals: np.ndarray, base: np.ndarray, light: np.ndarray) -> np.ndarray:
    lam = np.clip(normals @ light, 0, 1)[:, None]
    return np.clip(base * (0.35 + 0.65 * lam), 0, 1)


def draw_grasp(ax, obj_v, obj_f, hand_v, hand_f, parts, title="", elev=20.0, azim=-60.0) -> None:
    """Draw one object + hand on a 3-D axis."""
    el, az = np.deg2rad(elev), np.deg2rad(azim)
    view = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    for v, f, base in ((obj_v, obj_f, None), (hand_v, hand_f, parts)):
        tri = v[f]
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
        cols = np.tile(np.array(to_rgb("#9aa4b0")), (len(f), 1)) if base is None else PART_COLOURS[base[f[:, 0]]]
        ax.add_collection3d(Poly3DCollection(tri, facecolors=_shade(n, cols, view), edgecolor="none"))
    allv = np.concatenate([obj_v, hand_v])
    c = 0.5 * (allv.min(0) + allv.max(0))
    r = 0.5 * (allv.max(0) - allv.min(0)).max()
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.set_box_aspect((1, 1, 1))
    ax.view_init(elev, azim)
    ax.set_title(title, fontsize=7)
    ax.axis("off")


def render_sheet(items, out: Path, cols: int = 6, size: float = 2.6) -> None:
    """items: list of (obj_v, obj_f, hand_v, hand_f, parts, title); each drawn from two views."""
    rows = int(np.ceil(len(items) / cols))
    fig = plt.figure(figsize=(cols * size, rows * size))
    for i, (ov, of, hv, hf, parts, title) in enumerate(items):
        ax = fig.add_subplot(rows, cols, i + 1, projection="3d")
        # View from the side the hand is on, a little above.
        d = hv.mean(0) - ov.mean(0)
        azim = float(np.rad2deg(np.arctan2(d[1], d[0]))) + 35.0
        draw_grasp(ax, ov, of, hv, hf, parts, title, elev=25.0, azim=azim)
    plt.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--split", default="test")
    ap.add_argument("--root", default="assets/data/grasps")
    ap.add_argument("--num", type=int, default=24)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="docs/images/grasps_sheet.png")
    args = ap.parse_args()
    hand = default_hand()
    recipes = {r.object_id: r for rs in read_catalog("assets/data/objects.json").values() for r in rs}
    g = load_split_grasps(Path(args.root), args.split, min_grasps=1)  # every kept grasp
    rng = np.random.default_rng(args.seed)
    pick = rng.choice(len(g["object_id"]), size=min(args.num, len(g["object_id"])), replace=False)
    items = []
    f = hand.faces.numpy()
    parts = hand.parts.numpy()
    for k in sorted(pick):
        mesh = build_recipe_mesh(recipes[str(g["object_id"][k])])
        out = hand(torch.as_tensor(g["global_orient"][k : k + 1]), torch.as_tensor(g["hand_pose"][k : k + 1]),
                   transl=torch.as_tensor(g["transl"][k : k + 1]))  # fmt: skip
        title = (f"{g['object_id'][k]} {g['grasp_type'][k]}\n"
                 f"vol {g['vol_cm3'][k]:.1f} sd {g['sd_cm'][k]:.1f} eps {g['eps'][k]:.2f}")  # fmt: skip
        items.append((np.asarray(mesh.vertices), np.asarray(mesh.faces), out.vertices[0].numpy(), f, parts, title))
    render_sheet(items, Path(args.out))


if __name__ == "__main__":
    main()
