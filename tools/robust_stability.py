"""How well the robust simulation test reproduces its verdict, beside today's single run (docs/robust_test.md).

    .venv/bin/python tools/robust_stability.py --out docs/results/robust_stability

Judges two grasp sets of the test split: the GT grasps (the first ``--gt-per-object`` of every test object with GT
grasps, before any robust filtering) and the shipped pipeline's hands (the first ``--pipeline-per-object`` of the
``Ours`` row of ``docs/results/test/poses.npz``). Every grasp is judged by the robust test twice, with two disjoint
perturbation sets (seeds 0 and 1), and by four single runs: the canonical one, the same with the whole hand mesh,
the same with V-HACD resolution 100 000, and one run with both changes. Prints and writes (``stability.json``,
``stability.md``): the share of grasps whose robust verdict (hold rate ≥ 0.5) is the same under both seeds, each
set's E-GSR and R-GSR under both seeds, and the verdict agreement of every pair of single runs.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np
import torch

from c2g_core.evaluation import EvalConfig, resolve_objects
from c2g_core.hand import default_hand
from c2g_core.metrics import SimConfig, VhacdConfig, measure_penetration, simulation_displacements
from c2g_core.metrics.robust import PerturbConfig, RobustJob, prepare_or_none, robust_batch
from c2g_core.metrics.success import MAX_SD_CM, expected_success_rate, robust_success

SINGLE_RUNS = {
    "canonical": SimConfig(),
    "whole hand": SimConfig(crop_hand_faces_m=None),
    "V-HACD 1e5": SimConfig(vhacd=VhacdConfig(resolution=100_000)),
    "both": SimConfig(crop_hand_faces_m=None, vhacd=VhacdConfig(resolution=100_000)),
}
"""The single-run variants compared with each other (today's test and three equally valid alternatives)."""


def _hands(hand, params: dict[str, np.ndarray]) -> np.ndarray:
    with torch.no_grad():
        out = hand(torch.as_tensor(params["global_orient"]), torch.as_tensor(params["hand_pose"]),
                   transl=torch.as_tensor(params["transl"]))  # fmt: skip
    return out.vertices.numpy().astype(np.float64)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=Path("docs/results/robust_stability"))
    ap.add_argument("--gt-per-object", type=int, default=5)
    ap.add_argument("--pipeline-per-object", type=int, default=4)
    ap.add_argument("--poses", type=Path, default=Path("docs/results/test/poses.npz"))
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    t0 = time.time()
    hand, faces = default_hand(), default_hand().faces.numpy()
    objects = resolve_objects(EvalConfig(objects=("test",), min_gt_grasps=1))
    poses = dict(np.load(args.poses, allow_pickle=False))
    sets: dict[str, list[tuple]] = {"GT": [], "Ours": []}
    for obj in objects:
        if obj.gt is not None:
            n = min(args.gt_per_object, len(obj.gt["transl"]))
            sets["GT"].append((obj, _hands(hand, {k: v[:n] for k, v in obj.gt.items()})))
        rows = np.nonzero((poses["row"] == "Ours") & (poses["object"] == obj.name))[0][: args.pipeline_per_object]
        if len(rows):
            sets["Ours"].append((obj, _hands(hand, {k: poses[k][rows] for k in ("global_orient", "hand_pose",
                                                                                  "transl")})))  # fmt: skip
    report: dict = {"sets": {}, "command": "python tools/robust_stability.py"}
    grasp_rows, agree, agree_vol_ok = [], [], []
    for name, items in sets.items():
        vol = np.concatenate([measure_penetration(o.mesh, v, faces).vol_cm3 for o, v in items])
        single = {k: np.concatenate([simulation_displacements(o.mesh, v, faces, cfg, workers=args.workers)
                                     for o, v in items]) for k, cfg in SINGLE_RUNS.items()}  # fmt: skip
        robust = {}
        for seed in (0, 1):
            perturb = PerturbConfig(seed=seed)
            jobs = [RobustJob(prepare_or_none(o.mesh, SimConfig(), perturb), v, faces) for o, v in items]
            res = robust_batch(jobs, perturb, workers=args.workers, progress=True)
            robust[seed] = np.concatenate([r.hold_rate for r in res])
        verdict = {s: robust_success(vol, robust[s]) for s in (0, 1)}
        agree.append(verdict[0] == verdict[1])
        agree_vol_ok.append((verdict[0] == verdict[1])[vol < 5.0])
        ok_single = {k: (vol < 5.0) & (sd < MAX_SD_CM) for k, sd in single.items()}
        pairs = {f"{a} vs {b}": 100.0 * float(np.mean(ok_single[a] == ok_single[b]))
                 for a, b in itertools.combinations(SINGLE_RUNS, 2)}  # fmt: skip
        report["sets"][name] = {
            "grasps": int(len(vol)), "objects": len(items),
            "robust_verdict_agreement_pct": 100.0 * float(np.mean(agree[-1])),
            "robust_verdict_agreement_vol_ok_pct": 100.0 * float(np.mean(agree_vol_ok[-1])),
            "grasps_vol_ok": int((vol < 5.0).sum()),
            "egsr_pct": {f"seed {s}": expected_success_rate(vol, robust[s]) for s in (0, 1)},
            "rgsr_pct": {f"seed {s}": 100.0 * float(verdict[s].mean()) for s in (0, 1)},
            "gsr_pct": {k: 100.0 * float(v.mean()) for k, v in ok_single.items()},
            "single_run_agreement_pct": pairs,
            "single_run_agreement_range_pct": [min(pairs.values()), max(pairs.values())],
        }
        grasp_rows += [{"set": name, "vol_cm3": float(vol[i]), **{f"sd_{k}": float(single[k][i]) for k in single},
                        "hold_rate_seed0": float(robust[0][i]), "hold_rate_seed1": float(robust[1][i])}
                       for i in range(len(vol))]  # fmt: skip
    report["all"] = {"grasps": len(grasp_rows),
                     "robust_verdict_agreement_pct": 100.0 * float(np.mean(np.concatenate(agree))),
                     "robust_verdict_agreement_vol_ok_pct": 100.0 * float(np.mean(np.concatenate(agree_vol_ok)))}
    report["seconds"] = time.time() - t0
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "stability.json").write_text(json.dumps({**report, "per_grasp": grasp_rows}, indent=1) + "\n")
    lines = ["| set | grasps (Vol < 5 cm³) | robust verdict, seed 0 = seed 1 (Vol < 5 cm³ only) | E-GSR seed 0 / 1 | "
             "R-GSR seed 0 / 1 | single-run verdict agreement (6 pairs) | single-run GSR (4 variants) |",
             "|---|---:|---:|---:|---:|---:|---:|"]
    for name, r in report["sets"].items():
        e, g = r["egsr_pct"], r["rgsr_pct"]
        lo, hi = r["single_run_agreement_range_pct"]
        gs_ = r["gsr_pct"].values()
        lines.append(f"| {name} | {r['grasps']} ({r['grasps_vol_ok']}) | {r['robust_verdict_agreement_pct']:.1f} % "
                     f"({r['robust_verdict_agreement_vol_ok_pct']:.1f} %) | "
                     f"{e['seed 0']:.1f} / {e['seed 1']:.1f} % | {g['seed 0']:.1f} / {g['seed 1']:.1f} % | "
                     f"{lo:.0f}–{hi:.0f} % | {min(gs_):.0f}–{max(gs_):.0f} % |")  # fmt: skip
    a = report["all"]
    lines.append(f"| all | {a['grasps']} | {a['robust_verdict_agreement_pct']:.1f} % "
                 f"({a['robust_verdict_agreement_vol_ok_pct']:.1f} %) | | | | |")
    (args.out / "stability.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"{report['seconds']:.0f} s")


if __name__ == "__main__":
    main()
