"""Time PAP on K grasps of one object over a grid of the neighbour lists' settings, and check every setting gives
the same hands (the lists are exact, so only the time may change).

    .venv/bin/python benchmarks/sweep_lists.py --grasps 16 --skins-mm 2 3 4 --fresh-calls 5 10 20 --fast-calls 2 3

Settings: the skin (``RefineConfig.skin_m``), and the fast-mover rule of ``c2g_core.geometry.neighbour_list``
(``FAST_MOVER_CALLS``: a grasp whose lists go stale within that many calls of being built is searched afresh for the
next ``FRESH_CALLS`` calls). One run each (200 steps, shipped weights, warm engine); stop other jobs first, and read
differences under about 10 % as noise (repeat a setting to see it).
"""

from __future__ import annotations

import argparse
import time

import c2g_core.geometry.neighbour_list as lists
from c2g_core.allocator import keep_freed_memory
from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_core.refine.partial import RefineConfig


def main() -> None:
    keep_freed_memory()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="mug", help="bundled object name or mesh file (default: mug)")
    ap.add_argument("--grasps", type=int, default=16, help="grasps refined together (default: 16)")
    ap.add_argument("--skins-mm", type=float, nargs="+", default=[2, 3, 4], help="skins to try, mm")
    ap.add_argument("--fresh-calls", type=int, nargs="+", default=[5, 10, 20], help="FRESH_CALLS values to try")
    ap.add_argument("--fast-calls", type=int, nargs="+", default=[2, 3], help="FAST_MOVER_CALLS values to try")
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained()
    obj = load_object(args.object)
    contact = engine.decode_contact(obj, engine.sample_latents(args.grasps, seed=2))
    pred = engine.predict_grasp(obj, contact)
    engine.refine(obj, contact, pred.params, "pap", 2, record=False)  # warm
    ref = None
    print(f"| skin (mm) | FRESH_CALLS | FAST_MOVER_CALLS | PAP, {args.grasps} grasps, 200 steps (s) "
          "| largest pose difference |")
    print("|---:|---:|---:|---:|---:|")
    for skin in args.skins_mm:
        for fresh in args.fresh_calls:
            for fast in args.fast_calls:
                lists.FRESH_CALLS, lists.FAST_MOVER_CALLS = fresh, fast
                t = time.perf_counter()
                res = engine.refine(obj, contact, pred.params, cfg=RefineConfig(skin_m=skin / 1e3), record=False)
                wall = time.perf_counter() - t
                pose = res.params.hand_pose
                ref = pose if ref is None else ref
                diff = float((pose - ref).abs().max())
                print(f"| {skin:g} | {fresh} | {fast} | {wall:.2f} | {diff:.1e} |", flush=True)


if __name__ == "__main__":
    main()
