"""Each hypothesis of a multi-hypothesis GraspNet on its own, as extra `c2g eval` rows (PAP-refined).

    .venv/bin/python tools/hypothesis_probe.py --checkpoint DIR --objects val --grasps-per-object 8 --out OUT

``DIR`` holds a GraspNet trained with ``--model.hypotheses M`` (M > 1). Runs `c2g eval --rows pap` (the hypothesis
that ``GraspNet.hypothesis_scores`` picks) and adds one row per hypothesis m, "hypothesis m": the same contact maps,
GraspNet's m-th hand, refined by PAP. All rows share the latent codes, so the rows differ only in the choice of
hypothesis; ``tools/compare_rows.py OUT/results.json --a Ours --b 'hypothesis 0'`` gives paired differences, and the
printed "any hypothesis" line is the GSR a perfect chooser would reach (an upper bound, not a method).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from c2g_core.evaluation import EvalConfig, Row, RowContext, register_row, run_eval
from c2g_core.networks.graspnet import take_hands
from c2g_core.pipeline import EngineConfig, GraspEngine, GraspPrediction


def _hypotheses(engine: GraspEngine, obj, contact: np.ndarray) -> list[GraspPrediction]:
    """GraspNet's hands for each map, one prediction per hypothesis m."""
    net = engine.graspnet
    m, k = net.cfg.hypotheses, len(contact)
    with torch.no_grad():
        points = torch.as_tensor(np.array(obj.points, dtype=np.float32))[None].expand(k, -1, -1)
        every = net.forward_all(points, torch.as_tensor(np.asarray(contact, dtype=np.float32)))
        hands = [take_hands(every, torch.arange(k) * m + i) for i in range(m)]
    return [GraspPrediction(params=h.params, vertices=h.vertices.numpy()) for h in hands]


def _register(m: int) -> str:
    """Register hypothesis ``m`` of the engine's GraspNet, refined by PAP, as an evaluation row; returns its key."""

    def make(ctx: RowContext):
        pred = _hypotheses(ctx.engine, ctx.obj.mesh, ctx.contact)[m]  # the maps of the base rows (same seed)
        return ctx.refine(ctx.contact, pred.params, "pap")

    register_row(Row(f"hypothesis-{m}", f"hypothesis {m}", f"GraspNet's hypothesis {m} for each sampled map, then PAP.",
                     make, 10 + m, in_paper=False))  # fmt: skip
    return f"hypothesis-{m}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--checkpoint", type=Path, required=True, help="weights folder with a multi-hypothesis GraspNet")
    ap.add_argument("--objects", nargs="+", default=["val"], help="as `c2g eval --objects` (default: val)")
    ap.add_argument("--grasps-per-object", type=int, default=8, help="hands per object and row (default: 8)")
    ap.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2)")
    ap.add_argument("--out", type=Path, default=Path("out/hypothesis_probe"), help="output folder")
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained(args.checkpoint)
    m = engine.graspnet.cfg.hypotheses
    if m < 2:
        raise SystemExit(f"{args.checkpoint}: GraspNet has {m} hypothesis; train one with --model.hypotheses M > 1")
    keys = [_register(i) for i in range(m)]
    cfg = EvalConfig(objects=tuple(args.objects), grasps_per_object=args.grasps_per_object, rows=("pap", *keys),
                     workers=args.workers, engine=EngineConfig(checkpoint=args.checkpoint), out=args.out)  # fmt: skip
    results = run_eval(cfg, engine).to_dict()
    print("| row | Dep (cm) | Vol (cm³) | SD (cm) | CR (%) | GSR (%) |\n|---|---:|---:|---:|---:|---:|")
    for name, r in results["rows"].items():
        print(f"| {name} | {r['dep_cm']:.2f} | {r['vol_cm3']:.2f} | {r['sd_mean_cm']:.2f} | {r['cr_pct']:.0f} | "
              f"{r['gsr_pct']:.1f} |")  # fmt: skip
    ok: dict[tuple[str, int], bool] = {}
    for r in results["grasps"]:
        if r["row"].startswith("hypothesis"):
            key = (r["object"], r["index"])
            ok[key] = ok.get(key, False) or r["success"]
    print(f"any hypothesis succeeds: {100 * np.mean(list(ok.values())):.1f} % of {len(ok)} maps")
    print(f"wrote {args.out}/results.json")


if __name__ == "__main__":
    main()
