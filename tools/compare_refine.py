"""Compare refinement settings on the same objects, latent codes and GraspNet hands (`c2g eval` per variant).

    .venv/bin/python tools/compare_refine.py --objects mug duck bunny --grasps-per-object 8 --out out/compare_refine

Each variant is one `c2g eval --rows pap` run (``--rows global`` for a global variant) with a different
``RefineConfig``; the `Ours w/o PAP` row (no refinement) is run once as the baseline. ``--variants`` picks the group:
``reduction`` (the consistency reduction and the learning rate), ``weights`` (the loss weights, the selection
thresholds and the step count, each changed alone from the defaults) or ``grip`` (the grip loss added). Prints a
markdown table and writes ``<out>/compare.json``; each run's ``results.json`` is in ``<out>/<run>/`` for
``tools/compare_rows.py --against``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

from c2g_core.evaluation import EvalConfig, run_eval
from c2g_core.pipeline import EngineConfig, GraspEngine
from c2g_core.refine import RefineConfig, refine_preset

# Each variant pins its learning rate, so the table does not move when the default does (it was 2e-4, the paper's,
# when the README tables were measured; it is now 2e-3).
REDUCTION_VARIANTS: dict[str, RefineConfig] = {
    "paper (sum over points, lr 2e-4)": RefineConfig(consistency_reduction="sum", lr=2e-4),
    "mean over points, lr 2e-4": RefineConfig(lr=2e-4),
    "mean, lr 1e-3": RefineConfig(lr=1e-3),
    "mean, lr 2e-3 (official ObMan lr, the default)": RefineConfig(lr=2e-3),
}
# One setting changed at a time from the defaults (lr 2e-3, mean reduction, w 0.1 / 2 / 0.2, the paper's selection).
WEIGHT_VARIANTS: dict[str, RefineConfig] = {
    "defaults": RefineConfig(),
    "w_cst 1 (10x)": RefineConfig(w_cst=1.0),
    "w_cst 10 (100x)": RefineConfig(w_cst=10.0),
    "w_ptr 1 (half)": RefineConfig(w_ptr=1.0),
    "2 mm penetration tolerated by the selection": RefineConfig(inside_margin_m=0.002),
    "the official code's selection thresholds": refine_preset("official"),
    "100 steps": RefineConfig(steps=100),
}
# The grip loss (c2g_core.losses.grip) added to the defaults, in PAP and in the global refinement.
GRIP_VARIANTS: dict[str, RefineConfig] = {
    "w_grip 0.003": RefineConfig(w_grip=0.003),
    "w_grip 0.01": RefineConfig(w_grip=0.01),
    "w_grip 0.1": RefineConfig(w_grip=0.1),
}
VARIANT_GROUPS = {"reduction": REDUCTION_VARIANTS, "weights": WEIGHT_VARIANTS, "grip": GRIP_VARIANTS}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", nargs="+", default=["mug", "duck", "bunny"], help="as `c2g eval --objects`")
    ap.add_argument("--grasps-per-object", type=int, default=8)
    ap.add_argument("--limit-objects", type=int, default=None)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--out", type=Path, default=Path("out/compare_refine"))
    ap.add_argument("--variants", choices=sorted(VARIANT_GROUPS), default="reduction", help="the group of variants")
    ap.add_argument("--checkpoint", type=Path, default=None, help="as `c2g eval --checkpoint` (default: shipped)")
    args = ap.parse_args()
    engine = GraspEngine.from_pretrained(args.checkpoint)
    base = EvalConfig(objects=tuple(args.objects), grasps_per_object=args.grasps_per_object, seed=args.seed,
                      workers=args.workers, limit_objects=args.limit_objects,
                      engine=EngineConfig(checkpoint=args.checkpoint),
                      progress=False)  # fmt: skip
    runs = {"none (Ours w/o PAP)": dataclasses.replace(base, rows=("wo-pap",), out=args.out / "none")}
    for i, (name, ref) in enumerate(VARIANT_GROUPS[args.variants].items()):
        rows = ("global",) if ref.mode == "global" else ("pap",)  # the row sets the mode
        runs[name] = dataclasses.replace(base, rows=rows, refine=ref, out=args.out / f"variant_{i}")
    table = {}
    for name, cfg in runs.items():
        row = next(iter(run_eval(cfg, engine).to_dict()["rows"].values()))
        table[name] = row
        print(f"{name}: vol {row['vol_cm3']:.2f} cm³, GSR {row['gsr_pct']:.1f} %", flush=True)
    lines = ["| refinement | Dep (cm) | Vol (cm³) | Vol filled (cm³) | SD (cm) | CR (%) | GSR (%) |",
             "|---|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for name, r in table.items():
        lines.append(f"| {name} | {r['dep_cm']:.2f} | {r['vol_cm3']:.2f} | {r['vol_filled_cm3']:.2f} | "
                     f"{r['sd_mean_cm']:.2f} | {r['cr_pct']:.0f} | {r['gsr_pct']:.1f} |")  # fmt: skip
    print("\n".join(lines))
    (args.out / "compare.json").write_text(json.dumps({"args": {k: str(v) for k, v in vars(args).items()},
                                                        "rows": table}, indent=1))  # fmt: skip


if __name__ == "__main__":
    main()
