"""Does the synthesiser's close-until-contact step help the pipeline's hands? Extra `c2g eval` rows that close them.

    .venv/bin/python tools/close_probe.py --objects val --grasps-per-object 8 --out docs/results/close_probe_val

Runs `c2g eval --rows wo-pap pap` and adds one row per variant below: the hands of a source row (GraspNet's, or
after PAP) passed through ``c2g_core.synth.optimise.close_fingers`` with a ``CloseConfig`` (open fingers deeper than
``max_penetration``, then bend each finger onto the surface and squeeze by at most ``squeeze``; the fingers'
joint angles are clamped to the hand's limits, as in the synthesiser). The close step runs on the synthesiser's
SDF grid of the object (about 2.5 mm spacing). All rows share the latent codes and GraspNet hands, so
``tools/compare_rows.py OUT/results.json --a Ours --b 'Ours + close'`` gives paired differences. Not part of
c2g's pipeline: a measurement (README, "Refinement settings").
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np
import torch
import trimesh

from c2g_core.evaluation import EvalConfig, Row, RowContext, register_row, run_eval
from c2g_core.hand.anatomy import anatomical_angles
from c2g_core.pipeline import EngineConfig, GraspEngine
from c2g_core.structs import HandParams
from c2g_core.synth import optimise as synth

# (row name, source row, CloseConfig overrides)
VARIANTS: list[tuple[str, str, dict[str, float]]] = [
    ("Ours + close", "Ours", {}),
    ("Ours + close, squeeze 1 mm", "Ours", {"squeeze": 0.001}),
    ("Ours + close, squeeze 1.5 mm, revert past 3 mm", "Ours", {"squeeze": 0.0015, "max_penetration": 0.003}),
    ("Ours + close, squeeze 3 mm, revert past 4 mm", "Ours", {"squeeze": 0.003, "max_penetration": 0.004}),
    ("w/o PAP + close", "Ours w/o PAP", {}),
    ("w/o PAP + close, squeeze 1.5 mm, revert past 3 mm", "Ours w/o PAP", {"squeeze": 0.0015,
                                                                           "max_penetration": 0.003}),
]  # fmt: skip


def close_hands(
    engine: GraspEngine, mesh, params: HandParams, cfgs: list[synth.CloseConfig]
) -> list[HandParams]:  # fmt: skip
    """Close the fingers of absolute-pose hands on one object, once per config (one SDF grid for all)."""
    hand = engine.hand
    ocfg = synth.OptimConfig()
    sdf = _sdf(mesh.name, mesh)
    points = torch.tensor(np.array(mesh.points[: ocfg.inside_points], dtype=np.float32))  # unused by the close step
    energy = synth.GraspEnergy(hand, _context(hand), sdf, points, ocfg)
    angles = anatomical_angles(params.hand_pose.float(), hand.joint_frames).reshape(-1, 45)
    x = torch.cat([params.transl.float(), params.global_orient.float(), angles], dim=1)
    with torch.no_grad():
        return [HandParams(*energy.pose(synth.close_fingers(energy, x, cfg))) for cfg in cfgs]


@functools.cache
def _context(hand) -> synth.HandContext:
    return synth.hand_context(hand)


@functools.lru_cache(maxsize=4)
def _sdf(name: str, mesh) -> object:
    return synth.object_sdf(trimesh.Trimesh(mesh.vertices, mesh.faces, process=False), synth.OptimConfig())


def _register(name: str, source: str, overrides: dict[str, float], order: float) -> str:
    """Register one close variant as an evaluation row; returns its key."""

    def make(ctx: RowContext) -> HandParams:
        params = ctx.refined("pap") if source == "Ours" else ctx.prediction.params
        return close_hands(ctx.engine, ctx.obj.mesh, params, [synth.CloseConfig(**overrides)])[0]

    key = name.lower().replace(" ", "-").replace(",", "").replace("/", "")
    register_row(Row(key, name, f"{source}, then the synthesiser's close-until-contact step {overrides or ''}.",
                     make, order, in_paper=False))  # fmt: skip
    return key


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", nargs="+", default=["val"], help="as `c2g eval --objects` (default: val)")
    ap.add_argument("--grasps-per-object", type=int, default=8, help="hands per object and row (default: 8)")
    ap.add_argument("--workers", type=int, default=2, help="simulation processes (default: 2)")
    ap.add_argument("--checkpoint", type=Path, default=None, help="weights folder (default: the shipped ones)")
    ap.add_argument("--out", type=Path, default=Path("out/close_probe"), help="output folder (results.json, ...)")
    ap.add_argument("--robust-runs", type=int, default=8, help="perturbed simulations per grasp (0: the single run)")
    args = ap.parse_args()
    keys = [_register(name, source, kw, 10 + i) for i, (name, source, kw) in enumerate(VARIANTS)]
    cfg = EvalConfig(objects=tuple(args.objects), grasps_per_object=args.grasps_per_object,
                     rows=("wo-pap", "pap", *keys), workers=args.workers, out=args.out,
                     engine=EngineConfig(checkpoint=args.checkpoint), robust_runs=args.robust_runs)  # fmt: skip
    results = run_eval(cfg).to_dict()
    print("| row | Dep (cm) | Vol (cm³) | SD (cm) | CR (%) | GSR (%) |\n|---|---:|---:|---:|---:|---:|")
    for name, r in results["rows"].items():
        print(
            f"| {name} | {r['dep_cm']:.2f} | {r['vol_cm3']:.2f} | {r['sd_mean_cm']:.2f} | {r['cr_pct']:.0f} | "
            f"{r['gsr_pct']:.1f} |"
        )
    print(f"wrote {args.out}/results.json")


if __name__ == "__main__":
    main()
