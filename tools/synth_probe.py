"""Probe the synthesiser on a few objects: how many candidates pass the filter under variants of its settings.

    .venv/bin/python tools/synth_probe.py                              # the four hard val objects and a control
    .venv/bin/python tools/synth_probe.py --objects proc_can_82735 --rounds 4 --json /tmp/probe.json

For each object and round this optimises one batch of 32 hands per init setting (the production seeds are not
reused: round r of object o uses ``object_seed(--seed, o, r)``), then closes the fingers and runs the physics filter
under each variant. The variants answer "would a deeper squeeze, other templates, a laxer penetration bound or a
local search around near misses get grasps on boxes, jars, cans and fruit?":

* ``baseline``: the production settings (400 steps, squeeze 0.5 mm);
* ``squeeze_<d>mm``: the close-until-contact step squeezes up to d mm instead of 0.5;
* ``power_only``: every hand starts from the power template (its own optimisation);
* ``vol_8cm3``: the penetration bound raised from 2.5 to 8 cm³ (shows what the wrap grasps do in the simulation);
* ``wrist_search``: candidates that failed on penetration or either SD test get 13 wrist perturbations (±1–2 mm
  shifts along the palm normal and across, ±0.05 rad rotations about the three palm axes), each followed by a
  fresh close-until-contact, and count as passed when any perturbation passes.

Counts are candidates that pass every filter test (before the per-object cap), out of 32 per round. For the baseline
the JSON also has the reject reasons and the range of volume and depth of the candidates rejected on penetration.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from collections import Counter
from pathlib import Path

import numpy as np
import torch

from c2g_core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle
from c2g_core.hand.mano import default_hand
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog
from c2g_core.objects.recipes import build_recipe_mesh
from c2g_core.synth.filter import REJECT_REASONS, FilterConfig, filter_grasps, palm_normals
from c2g_core.synth.init import InitConfig
from c2g_core.synth.optimise import (
    CloseConfig,
    OptimConfig,
    close_fingers,
    hand_context,
    object_sdf,
    optimise_hands,
    touching_parts,
)
from c2g_core.synth.run import object_seed

DEFAULT_OBJECTS = ("proc_jar_00995", "proc_can_82735", "proc_box_08680", "proc_fruit_97949", "proc_mug_30648")
"""The val jar, can, box and fruit (0–2 grasps after 192–384 production candidates) and the val mug as a control."""

SQUEEZES_MM = (1.0, 2.0, 3.0)
FILTER = FilterConfig(axis_test=False)


def _filter(ev, ctx, hand, mesh, x, contacts, template, cfg: FilterConfig = FILTER):
    with torch.no_grad():
        _, _, _, vsdf, verts = ev(x, contacts, template, grad=False)
    touching = touching_parts(vsdf, ctx, CloseConfig().touch_dist)
    palm = palm_normals(x[:, 3:6], ctx.palmar)
    return filter_grasps(mesh, hand, verts.numpy(), touching.numpy(), palm, cfg)


def _wrist_variants(x: torch.Tensor, palm: np.ndarray) -> tuple[torch.Tensor, int]:
    """(B·K, 51) wrist perturbations of B states: shifts along and across the palm normal, small rotations."""
    n = torch.as_tensor(palm, dtype=torch.float32)
    up = torch.tensor([0.0, 0.0, 1.0]).expand_as(n)
    a = torch.nn.functional.normalize(torch.cross(n, up, dim=1) + 1e-6, dim=1)
    c = torch.cross(n, a, dim=1)
    out = []
    for shift in (n * 0.001, n * 0.002, -n * 0.001, a * 0.002, -a * 0.002, c * 0.002, -c * 0.002):
        y = x.clone()
        y[:, :3] += shift
        out.append(y)
    for axis in (n, a, c):
        for angle in (0.05, -0.05):
            y = x.clone()
            y[:, 3:6] = matrix_to_axis_angle(axis_angle_to_matrix(axis * angle) @ axis_angle_to_matrix(x[:, 3:6]))
            out.append(y)
    return torch.stack(out, dim=1).reshape(-1, x.shape[1]), len(out)


def probe_object(recipe, rounds: int, seed: int, iterations: int) -> dict[str, int]:
    """Passed candidates per variant over ``rounds`` batches of 32 hands on one object."""
    hand = default_hand()
    ctx = hand_context(hand)
    mesh = build_recipe_mesh(recipe)
    optim = dataclasses.replace(OptimConfig(), iterations=iterations)
    sdf = object_sdf(mesh, optim)
    passed: Counter[str] = Counter()
    reasons: Counter[str] = Counter()
    pen_vol: list[float] = []
    pen_depth: list[float] = []
    for r in range(rounds):
        s = object_seed(seed, recipe.object_id, r)
        for init_name, init in (("baseline", InitConfig()), ("power_only", InitConfig(template_weights=(1, 0, 0, 0)))):
            ev, x0, contacts, template, _ = optimise_hands(hand, ctx, mesh, sdf, 32, init, optim, s)
            with torch.no_grad():
                x = close_fingers(ev, x0, CloseConfig())
            fr = _filter(ev, ctx, hand, mesh, x, contacts, template)
            passed[init_name] += int((fr.reason == 0).sum())
            if init_name == "power_only":
                continue
            reasons.update(REJECT_REASONS[i] for i in fr.reason)
            pen = fr.reason == REJECT_REASONS.index("penetration")
            pen_vol += fr.vol_cm3[pen].tolist()
            pen_depth += fr.depth_cm[pen].tolist()
            for mm in SQUEEZES_MM:
                with torch.no_grad():
                    xs = close_fingers(ev, x0, CloseConfig(squeeze=mm * 1e-3))
                fs = _filter(ev, ctx, hand, mesh, xs, contacts, template)
                passed[f"squeeze_{mm:g}mm"] += int((fs.reason == 0).sum())
            lax = dataclasses.replace(FILTER, max_vol_cm3=8.0)
            passed["vol_8cm3"] += int((_filter(ev, ctx, hand, mesh, x, contacts, template, lax).reason == 0).sum())
            near_codes = [REJECT_REASONS.index(k) for k in ("penetration", "sd", "sd_palm")]
            near = np.nonzero(np.isin(fr.reason, near_codes))[0]
            rescued = 0
            if len(near):
                xv, k = _wrist_variants(x[near], palm_normals(x[near, 3:6], ctx.palmar))
                with torch.no_grad():
                    xv = close_fingers(ev, xv, CloseConfig())
                fv = _filter(ev, ctx, hand, mesh, xv, contacts[near].repeat_interleave(k, 0),
                             template[near].repeat_interleave(k, 0))  # fmt: skip
                rescued = int((fv.reason == 0).reshape(len(near), k).any(axis=1).sum())
            passed["wrist_search"] += int((fr.reason == 0).sum()) + rescued
    pen_summary = {"count": len(pen_vol)}
    if pen_vol:
        pen_summary.update(vol_cm3_range=[min(pen_vol), max(pen_vol)], vol_cm3_median=float(np.median(pen_vol)),
                           depth_cm_range=[min(pen_depth), max(pen_depth)])  # fmt: skip
    return {"candidates_per_variant": 32 * rounds, **dict(passed), "baseline_reasons": dict(reasons),
            "baseline_penetration_rejects": pen_summary}  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--objects", nargs="+", default=list(DEFAULT_OBJECTS), help="catalog object ids")
    ap.add_argument("--rounds", type=int, default=2, help="batches of 32 hands per object and init setting")
    ap.add_argument("--seed", type=int, default=7, help="seed of the probe (production passes use 0 and 1)")
    ap.add_argument("--iterations", type=int, default=400, help="optimisation steps per batch")
    ap.add_argument("--catalog", type=Path, default=DEFAULT_CATALOG_PATH)
    ap.add_argument("--json", type=Path, default=None, help="also write the counts here")
    args = ap.parse_args()
    torch.set_num_threads(1)
    recipes = {r.object_id: r for rs in read_catalog(args.catalog).values() for r in rs}
    missing = [o for o in args.objects if o not in recipes]
    if missing:
        raise SystemExit(f"{args.catalog}: no object(s) {missing}")
    out = {}
    for oid in args.objects:
        t0 = time.time()
        out[oid] = probe_object(recipes[oid], args.rounds, args.seed, args.iterations)
        print(f"{oid}: {out[oid]} ({time.time() - t0:.0f} s)", flush=True)
    skip = ("candidates_per_variant", "baseline_reasons", "baseline_penetration_rejects")
    variants = [k for k in out[args.objects[0]] if k not in skip]
    print("\n| object | candidates | " + " | ".join(variants) + " |")
    print("|---|---:|" + "---:|" * len(variants))
    for oid, row in out.items():
        print(f"| {oid} | {row['candidates_per_variant']} | " + " | ".join(str(row.get(v, 0)) for v in variants) + " |")
    if args.json:
        args.json.write_text(json.dumps(out, indent=1) + "\n")


if __name__ == "__main__":
    main()
