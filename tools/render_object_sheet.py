"""Render a picture sheet of catalog objects to ``docs/images/objects_sheet.png``.

One object per cell, labelled with its category, split and largest extent. Run from the
repository root with the project venv::

    .venv/bin/python tools/render_object_sheet.py
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from mpl_toolkits.mplot3d.art3d import Poly3DCollection  # noqa: E402

REPO_ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO_ROOT))

from c2g_core.objects import ObjectRecipe, build_recipe_mesh, read_catalog  # noqa: E402

logger = logging.getLogger(__name__)

_NAMED_SHOWN = ("mug", "duck", "bunny", "torus", "soccerball", "toy_prism")


def pick_objects(catalog: dict[str, list[ObjectRecipe]], num_blobs: int = 3) -> list[tuple[str, ObjectRecipe]]:
    """Pick one procedural object per category, a few named objects and blobs."""
    picked: list[tuple[str, ObjectRecipe]] = []
    seen: set[str] = set()
    for split in ("train", "test", "val"):
        for r in catalog[split]:
            if r.source == "procedural" and r.category not in seen:
                seen.add(r.category)
                picked.append((split, r))
    for split in ("test", "train"):
        picked += [(split, r) for r in catalog[split] if r.source == "pybullet" and r.category in _NAMED_SHOWN]
    picked += [("train", r) for r in catalog["train"] if r.category == "blob"][:num_blobs]
    return picked


def render_sheet(picked: list[tuple[str, ObjectRecipe]], out: Path, cols: int = 6) -> None:
    """Draw the meshes of ``picked`` in a grid and save the figure."""
    rows = int(np.ceil(len(picked) / cols))
    fig = plt.figure(figsize=(3.0 * cols, 3.0 * rows), dpi=90)
    light = np.array([0.4, -0.6, 0.7]) / np.linalg.norm([0.4, -0.6, 0.7])
    for k, (split, recipe) in enumerate(picked):
        mesh = build_recipe_mesh(recipe)
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        tris = mesh.vertices[mesh.faces]
        shade = 0.35 + 0.65 * np.clip(mesh.face_normals @ light, 0.0, 1.0)
        base = np.array([0.35, 0.55, 0.85]) if recipe.source == "procedural" else np.array([0.85, 0.55, 0.3])
        colors = np.clip(shade[:, None] * base[None], 0, 1)
        ax.add_collection3d(Poly3DCollection(tris, facecolors=colors, edgecolors="none", linewidths=0))
        half = 0.5 * mesh.extents.max()
        ax.set_xlim(-half, half)
        ax.set_ylim(-half, half)
        ax.set_zlim(-half, half)
        ax.set_box_aspect((1, 1, 1))
        ax.view_init(elev=22, azim=-60)
        ax.set_axis_off()
        ax.set_title(
            f"{recipe.category} ({split})\n{100 * mesh.extents.max():.1f} cm, {len(mesh.faces)} faces", fontsize=9
        )
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    logger.info("wrote %s", out)


def main() -> None:
    """Render the object sheet from the catalog JSON."""
    parser = argparse.ArgumentParser(description=main.__doc__)
    parser.add_argument("--catalog", type=Path, default=REPO_ROOT / "assets" / "data" / "objects.json")
    parser.add_argument("--out", type=Path, default=REPO_ROOT / "docs" / "images" / "objects_sheet.png")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO)
    picked = pick_objects(read_catalog(args.catalog))[:24]
    render_sheet(picked, args.out)


if __name__ == "__main__":
    main()
