"""How far PAP moves each hand, and whether the penetration it sees goes away.

    .venv/bin/python tools/pap_motion.py --object mug --grasps 16 [--w-reg 0.2] [--steps 200]

Samples ``--grasps`` contact maps of the object (shipped weights, seed 2), refines GraspNet's hands with PAP and
prints, per hand: the blocks PAP frees (G global orientation, T translation, then the fingers' initials), the object
points inside the hand (what L_ptr sees) at steps 0, 25, 50 and the last, the largest change of any hand-pose
parameter over the run (rad), and how far the hand moved (its translation, mm). ‖θ − θ0‖ pulls back with a
gradient of norm w_reg wherever θ ≠ θ0, so a block moves only where the other terms push harder than that;
``--w-reg`` shows how much of a hand's stillness is that pull (docs/results.md, "The regulariser's weight, tried").
"""

from __future__ import annotations

import argparse

import numpy as np
import torch

from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_core.refine import RefineConfig


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="mug", help="bundled object name or mesh file (default: mug)")
    ap.add_argument("--grasps", type=int, default=16)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--w-reg", type=float, default=RefineConfig.w_reg, help="weight of ‖θ − θ0‖ (default: 0.2)")
    ap.add_argument("--seed", type=int, default=2)
    args = ap.parse_args()
    torch.manual_seed(0)
    engine = GraspEngine.from_pretrained()
    obj = load_object(args.object)
    contact = engine.decode_contact(obj, engine.sample_latents(args.grasps, seed=args.seed))
    pred = engine.predict_grasp(obj, contact)
    cfg = RefineConfig(steps=args.steps, w_reg=args.w_reg)
    res = engine.refine(obj, contact, pred.params, cfg=cfg, record=True)
    traj = res.trajectory
    assert traj is not None
    inside = traj.part_points_inside.sum(-1).astype(int)  # (T+1, B)
    moved_pose = np.abs(traj.hand_pose[-1] - traj.hand_pose[0]).max(-1)
    moved_mm = 1000 * np.linalg.norm(traj.transl[-1] - traj.transl[0], axis=-1)
    names = "GTtimrp"
    marks = [0, 25, 50, args.steps]
    print(f"{args.object}, {args.grasps} hands, {args.steps} PAP steps, w_reg {args.w_reg}")
    print("hand | freed | object points inside the hand at steps " + " / ".join(map(str, marks)) +
          " | largest pose change (rad) | hand moved (mm)")  # fmt: skip
    for b in range(args.grasps):
        freed = "".join(n for n, on in zip(names, res.active_blocks[b].tolist()) if on) or "-"
        counts = " / ".join(str(inside[min(t, args.steps), b]) for t in marks)
        print(f"{b:4d} | {freed:7s} | {counts} | {moved_pose[b]:.4f} | {moved_mm[b]:.1f}")
    fingers_only = ~res.active_blocks[:, 0].numpy() & res.active_blocks[:, 2:].any(1).numpy()
    if fingers_only.any():
        print(f"fingers-only hands ({fingers_only.sum()}): median largest pose change "
              f"{np.median(moved_pose[fingers_only]):.4f} rad; points inside at the start / end: "
              f"{inside[0, fingers_only].sum()} / {inside[-1, fingers_only].sum()}")  # fmt: skip


if __name__ == "__main__":
    main()
