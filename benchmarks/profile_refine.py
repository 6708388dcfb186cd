"""Where one PAP refinement step spends its time: wall time per step and the share of the KD-tree searches.

    python benchmarks/profile_refine.py --object mug --grasps 16 --steps 30 [--torch-threads] [--lists] [--torch-ops]
        [--breakdown]

Times ``GraspEngine.refine`` (shipped weights) once as is and once under cProfile, and prints the per-step time,
the share of the nearest-neighbour searches and the functions with the most own time. Not part of
``c2g bench``: this is for finding the next thing to optimise. ``--breakdown`` also times one more run (without
cProfile's overhead) split into the neighbour lists' rebuilds, their fresh searches (fast movers), the rest of the
nearest-vertex searches (answering from the lists), the vertex normals, and the rest of the step.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

from c2g_core.allocator import keep_freed_memory
from c2g_core.geometry import load_object
from c2g_core.pipeline import GraspEngine
from c2g_core.refine import RefineConfig


def main() -> None:
    keep_freed_memory()  # as the c2g commands do (C2G_MALLOC=default: glibc's own settings)
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--object", default="mug", help="bundled object name or mesh file (default: mug)")
    ap.add_argument("--grasps", type=int, default=16, help="grasps refined together (default: 16)")
    ap.add_argument("--steps", type=int, default=30, help="refinement steps to profile (default: 30)")
    ap.add_argument("--top", type=int, default=12, help="functions to list (default: 12)")
    ap.add_argument("--torch-ops", action="store_true", help="also list torch's own operators (torch.profiler)")
    ap.add_argument("--breakdown", action="store_true", help="also split one run's time by part of the step")
    ap.add_argument("--torch-threads", action="store_true", help="refine on torch's threads (cpu_threads=None)")
    ap.add_argument("--lists", action="store_true", help="answer the searches from neighbour lists")
    args = ap.parse_args()
    cfg = RefineConfig(mode="pap", cpu_threads=None if args.torch_threads else 1, neighbour_lists=args.lists)
    engine = GraspEngine.from_pretrained()
    obj = load_object(args.object)
    contact = engine.decode_contact(obj, engine.sample_latents(args.grasps, seed=2))
    pred = engine.predict_grasp(obj, contact)
    engine.refine(obj, contact, pred.params, steps=2, record=False, cfg=cfg)  # warm: SDF grid, lazy imports
    t = time.perf_counter()
    engine.refine(obj, contact, pred.params, steps=args.steps, record=False, cfg=cfg)
    wall = time.perf_counter() - t
    prof = cProfile.Profile()
    t = time.perf_counter()
    prof.runcall(engine.refine, obj, contact, pred.params, None, args.steps, False, cfg)
    wall_prof = time.perf_counter() - t
    stats = pstats.Stats(prof)
    kd = sum(v[3] for k, v in stats.stats.items() if k[2] in ("_kdtree_indices", "_rebuild"))  # cumulative time
    print(f"{args.grasps} grasps, {args.steps} steps: {1e3 * wall / args.steps:.1f} ms per step; under cProfile "
          f"{100 * kd / wall_prof:.0f} % of the time is in the KD-tree searches")
    out = io.StringIO()
    pstats.Stats(prof, stream=out).sort_stats("tottime").print_stats(args.top)
    print(out.getvalue())
    if args.torch_ops:
        from torch.profiler import ProfilerActivity, profile

        with profile(activities=[ProfilerActivity.CPU]) as tprof:
            t = time.perf_counter()
            engine.refine(obj, contact, pred.params, steps=args.steps, record=False, cfg=cfg)
            wall_t = time.perf_counter() - t
        ops = tprof.key_averages()
        own = sum(e.self_cpu_time_total for e in ops) / 1e3  # ms
        print(f"torch operators: {own / args.steps:.1f} ms of own time per step of {1e3 * wall_t / args.steps:.1f} ms "
              "(the rest: the KD-trees, Python)")
        print(ops.table(sort_by="self_cpu_time_total", row_limit=args.top))
    if args.breakdown:
        _breakdown(engine, obj, contact, pred, args.steps, cfg)


def _breakdown(engine: GraspEngine, obj, contact, pred, steps: int, cfg: RefineConfig) -> None:
    """Time one refinement with timers around the parts of a step (wrapped for this run only)."""
    import c2g_core.geometry.interior as interior
    import c2g_core.geometry.neighbour_list as lists
    import c2g_core.geometry.nn as nn

    spent: dict[str, float] = {}
    patches = [(lists.NeighbourList, "_rebuild", "list rebuilds"), (lists, "nearest_points", "fresh searches"),
               (lists.NeighbourList, "nearest", "nearest-vertex searches, all"),
               (interior, "vertex_normals", "vertex normals"), (nn, "_kdtree_indices", "tree searches")]  # fmt: skip
    originals = [getattr(owner, name) for owner, name, _ in patches]
    made: list[lists.NeighbourList] = []  # the run's lists, for their counters
    init = lists.NeighbourList.__init__

    def keep(self, *a, **k):
        init(self, *a, **k)
        made.append(self)

    def timed(fn, key):
        def run(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                spent[key] = spent.get(key, 0.0) + time.perf_counter() - t0

        return run

    for (owner, name, key), fn in zip(patches, originals):
        setattr(owner, name, timed(fn, key))
    lists.NeighbourList.__init__ = keep
    try:
        t = time.perf_counter()
        res = engine.refine(obj, contact, pred.params, steps=steps, record=False, cfg=cfg)
        wall = time.perf_counter() - t
    finally:
        for (owner, name, _), fn in zip(patches, originals):
            setattr(owner, name, fn)
        lists.NeighbourList.__init__ = init
    if cfg.neighbour_lists:
        searches = spent.get("nearest-vertex searches, all", 0.0)
        rows = {"list rebuilds": spent.get("list rebuilds", 0.0),
                "fresh searches (fast movers)": spent.get("fresh searches", 0.0)}
        rows["answers from the lists"] = searches - sum(rows.values())
    else:
        searches = spent.get("tree searches", 0.0)
        rows = {"KD-tree searches (both, every grasp)": searches}
    rows["vertex normals"] = spent.get("vertex normals", 0.0)
    rows["the rest (hand layer, losses, backward, Adam)"] = wall - searches - rows["vertex normals"]
    print(f"\n{steps} steps, {1e3 * wall / steps:.1f} ms per step:")
    for name, sec in rows.items():
        print(f"  {name:48s} {1e3 * sec / steps:6.1f} ms per step")
    whole = int(res.active_blocks[:, 0].sum())
    print(f"hands PAP frees whole (palm penetrating): {whole} of {len(res.active_blocks)}")
    for nl in made:
        calls = nl._calls * nl.query.shape[0]
        print(f"lists with cut-off {100 * nl.cutoff_m:.2f} cm: {calls} grasp-calls, {nl.rebuilds} rebuilt, "
              f"{nl.fresh_answers} answered by a fresh search ({100 * nl.fresh_answers / max(calls, 1):.0f} %)")


if __name__ == "__main__":
    main()
