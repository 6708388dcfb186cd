"""What the two penetration losses see: GT hands against GraspNet's hands from the GT maps, on a C2G-Synth split.

    .venv/bin/python tools/hand_depth_stats.py --split val --grasps 256 \
        --graspnet assets/checkpoints/graspnet.safetensors docs/results/finetune/grasp-ft-robust2/graspnet.safetensors

Prints, per GraspNet, the mean / median / 90th percentile over the grasps of the paper's L_ptr (mean distance of
the object points inside the hand to their nearest hand vertex, metres) and of the hand depth loss
(``c2g_core.losses.hand_depth``: summed depth of the hand's vertices inside the object, metres), for the GT hands
and for GraspNet fed the GT contact maps (before refinement). Evenly spaced grasps of the split, 2048 points.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import torch
import tyro

from c2g_core.checkpoint import load_model
from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.hand import default_hand
from c2g_core.losses import hand_depth_loss, penetration_loss


@dataclasses.dataclass(frozen=True)
class Args:
    graspnet: tuple[Path, ...] = (Path("assets/checkpoints/graspnet.safetensors"),)
    """GraspNet checkpoints to measure."""
    split: str = "val"
    """C2G-Synth split."""
    grasps: int = 256
    """Evenly spaced grasps of the split."""
    data: Path = Path("assets/data/grasps")
    """C2G-Synth root."""


def _row(name: str, values: list[float]) -> str:
    a = np.asarray(values)
    return f"| {name} | {a.mean():.4f} | {np.median(a):.4f} | {np.percentile(a, 90):.4f} |"


def main(args: Args) -> None:
    hand = default_hand()
    ds = C2GSynthDataset(args.split, root=args.data, hand=hand, num_points=2048, min_grasps_per_object=1)
    idx = np.linspace(0, len(ds) - 1, min(args.grasps, len(ds))).astype(int)
    samples = [ds[int(i)] for i in idx]
    nets = [load_model(p, hand=hand).eval() for p in args.graspnet]
    stats: dict[str, list[float]] = {}
    for c in range(0, len(samples), 32):
        s = samples[c : c + 32]
        pts, nrm, gt, gt_verts = (torch.as_tensor(np.stack([getattr(x, k) for x in s]))
                                  for k in ("points", "normals", "contact", "hand_verts"))  # fmt: skip
        hands = {"GT hands": gt_verts}
        with torch.no_grad():
            hands |= {f"GraspNet {p}": net(pts, gt).vertices for p, net in zip(args.graspnet, nets)}
            for name, verts in hands.items():
                stats.setdefault(f"L_ptr, {name}", []).extend(penetration_loss(pts, verts, hand.faces).tolist())
                stats.setdefault(f"hand depth, {name}", []).extend(hand_depth_loss(pts, nrm, verts).tolist())
    print(f"{args.split}, {len(samples)} grasps (metres)\n")
    print("| loss, hands | mean | median | p90 |\n|---|---:|---:|---:|")
    for name, values in sorted(stats.items()):
        print(_row(name, values))


if __name__ == "__main__":
    main(tyro.cli(Args))
