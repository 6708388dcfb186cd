"""Render the grasps written by ``c2g generate`` on their object (a PNG sheet, for the README).

    .venv/bin/c2g generate --object mug --num-grasps 6 --out out/mug
    .venv/bin/python tools/render_generated.py --run out/mug --object mug --out docs/images/generated_mug.png
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import numpy as np
import trimesh
import tyro

sys.path.insert(0, str(Path(__file__).resolve().parent))
from render_grasp_sheet import render_sheet  # noqa: E402

from c2g_core.geometry import load_object  # noqa: E402
from c2g_core.hand import default_hand  # noqa: E402


@dataclasses.dataclass(frozen=True)
class Args:
    run: Path = Path("out/mug")
    """Output folder of `c2g generate`."""
    object: str = "mug"
    """The object that run used (its file is drawn in the file's own frame)."""
    out: Path = Path("docs/images/generated_mug.png")
    """Where to write the PNG."""


def main(args: Args) -> None:
    z = np.load(args.run / "grasps.npz", allow_pickle=False)
    summary = json.loads((args.run / "summary.json").read_text())
    obj = load_object(args.object)
    mesh = trimesh.load(obj.source_path, force="mesh")
    parts = default_hand().parts.numpy()
    items = []
    for k, verts in enumerate(z["hand_verts"]):
        g = summary["grasps"][k]
        title = f"grasp {k}: vol {g.get('vol_cm3', float('nan')):.1f} cm³, depth {g.get('depth_cm', 0):.1f} cm"
        items.append((np.asarray(mesh.vertices), np.asarray(mesh.faces), verts, z["hand_faces"], parts, title))
    render_sheet(items, args.out, cols=min(3, len(items)))


if __name__ == "__main__":
    main(tyro.cli(Args))
