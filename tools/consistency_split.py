"""Which half of GraspNet's contact-consistency loss is large: the contacts its hand misses, or the ones it adds?

    .venv/bin/python tools/consistency_split.py --split val --grasps 128

L_cst = Σ (C' − C'')² over the object points (paper §3.2; C' the input map, C'' the map the hand induces on its
contact-prone vertices). Split by sign: *missed* sums the points where C' > C'' (the map asks for contact the hand
does not give; the gradient pulls the hand on), *added* the points where C'' > C' (the hand touches where the map
does not; the gradient pushes it off). Printed for the GT hands and for each GraspNet fed the GT maps, as training
sees them (``--points`` object points, 1024 in the cpu preset), mean over evenly spaced grasps of the split. A
measurement for choosing GraspNet's loss, not part of c2g's pipeline.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from c2g_core.checkpoint import load_model
from c2g_core.data.datasets import C2GSynthDataset
from c2g_core.geometry.contact import hand_contact_map
from c2g_core.hand import default_hand


def main(args: argparse.Namespace) -> None:
    hand = default_hand()
    ds = C2GSynthDataset(args.split, root=args.data, hand=hand, num_points=args.points, min_grasps_per_object=1)
    idx = np.linspace(0, len(ds) - 1, min(args.grasps, len(ds))).astype(int)
    samples = [ds[int(i)] for i in idx]
    pts, gt, gt_verts = (torch.as_tensor(np.stack([getattr(s, k) for s in samples]))
                         for k in ("points", "contact", "hand_verts"))  # fmt: skip
    hands = {"GT hands": gt_verts.float()}
    with torch.no_grad():
        for p in args.graspnet:
            hands[f"GraspNet {p}"] = load_model(p, hand=hand).eval()(pts, gt).vertices
        print(f"{args.split}, {len(samples)} grasps, {args.points} points; C' sums to {gt.float().sum(-1).mean():.1f}"
              " per map on average\n")
        print("| hands | L_cst | missed (C' > C'') | added (C'' > C') | Σ C'' |\n|---|---:|---:|---:|---:|")
        for name, verts in hands.items():
            c2 = hand_contact_map(pts, verts, hand.prior_ids)
            diff = gt.float() - c2
            missed, added = (diff.clamp_min(0) ** 2).sum(-1).mean(), (diff.clamp_max(0) ** 2).sum(-1).mean()
            print(f"| {name} | {(diff**2).sum(-1).mean():.2f} | {missed:.2f} | {added:.2f} | {c2.sum(-1).mean():.1f} |")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--graspnet", type=Path, nargs="+", default=[Path("assets/checkpoints/graspnet.safetensors")],
                    help="GraspNet checkpoints (default the shipped one)")
    ap.add_argument("--split", default="val", help="C2G-Synth split (default val)")
    ap.add_argument("--grasps", type=int, default=128, help="evenly spaced grasps of the split (default 128)")
    ap.add_argument("--points", type=int, default=1024, help="object points per grasp (default 1024, as training)")
    ap.add_argument("--data", type=Path, default=Path("assets/data/grasps"), help="C2G-Synth root")
    main(ap.parse_args())
