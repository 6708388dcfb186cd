"""Which parts of a hand touch the object, and whether their pushes can balance: GT grasps against a pipeline's.

    .venv/bin/python tools/finger_contacts.py docs/results/finetune/shipped/val --with-gt [--touch-mm 2]

For every evaluated hand of the runs (each folder holds an evaluation's results.json and poses.npz) and, with
``--with-gt``, the GT grasps of the same objects (up to K per object, the evaluation's seeded subset), it measures,
from the exact signed distance of the hand's vertices to the object mesh:

* the parts (palm, thumb, index, middle, ring, pinky) with a vertex closer than ``--touch-mm`` to the surface, or
  inside it;
* the *balance residual*: each touching part pushes along the inward normal at its touching vertices (mean of the
  object normals there); the residual is the length of the shortest convex combination of those unit pushes, 0
  when the pushes can cancel (the object is caged against translation by frictionless contacts), 1 with a single
  contact direction;
* whether the thumb touches, and its opposition: the largest −n_thumb · n_part over the other touching parts (1 =
  pushing head-on against another part).

Hands are grouped by row, penetration volume (under / over ``--shallow-cm3``) and, where the run has robust hold
rates, held (hold rate ≥ 0.5) or not. GT hands of a split are grouped alone (they passed the grasp set's robust bar).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import scipy.optimize
import tyro
from scipy.spatial import cKDTree

from c2g_core.evaluation import resolve_objects
from c2g_core.evaluation.objects import config_of_run
from c2g_core.evaluation.rows import gt_subset, object_seed
from c2g_core.geometry.sdf import signed_distance_exact
from c2g_core.hand import default_hand
from c2g_core.hand.topology import PART_NAMES
from c2g_core.structs import HandParams


@dataclasses.dataclass(frozen=True)
class Args:
    runs: tyro.conf.Positional[tuple[Path, ...]]
    """Evaluation folders (results.json + poses.npz)."""
    with_gt: bool = False
    """Also measure the GT grasps of the first run's objects."""
    touch_mm: float = 2.0
    """A vertex touches when its signed distance is below this (millimetres; inside counts)."""
    shallow_cm3: float = 1.0
    """Penetration volume that splits shallow hands from deep ones (cm³)."""


@dataclasses.dataclass(frozen=True)
class Contacts:
    parts: np.ndarray  # (6,) bool: the part touches
    residual: float  # balance residual of the touching parts' unit pushes (0 = they can cancel)
    thumb_opposition: float  # largest −n_thumb · n_part over the other touching parts; nan without a thumb contact


def balance_residual(pushes: np.ndarray) -> float:
    """Length of the shortest convex combination of unit vectors ``pushes`` (K, 3); 1.0 for K ≤ 1."""
    if len(pushes) <= 1:
        return 1.0
    rho = 1e3  # the weights' sum-to-one row, weighted so that it holds to ~1e-6
    a = np.vstack([pushes.T, np.full((1, len(pushes)), rho)])
    w, _ = scipy.optimize.nnls(a, np.r_[0.0, 0.0, 0.0, rho])
    return float(np.linalg.norm(pushes.T @ w))


def hand_contacts(parts: np.ndarray, sdf: np.ndarray, normals_at: np.ndarray, touch_m: float) -> Contacts:
    """Contacts of one hand from its vertices' signed distances ``sdf`` (V,) and the object normals at them (V, 3)."""
    touching = sdf < touch_m
    pushes, touched = [], np.zeros(len(PART_NAMES), dtype=bool)
    for p in range(len(PART_NAMES)):
        sel = touching & (parts == p)
        if sel.any():
            n = normals_at[sel].mean(0)
            if np.linalg.norm(n) > 1e-9:
                touched[p] = True
                pushes.append(-n / np.linalg.norm(n))  # a part pushes into the object
    by_part = dict(zip(np.nonzero(touched)[0].tolist(), pushes))
    thumb = by_part.pop(1, None)
    opp = float(max(-thumb @ n for n in by_part.values())) if thumb is not None and by_part else float("nan")
    return Contacts(parts=touched, residual=balance_residual(np.asarray(pushes)), thumb_opposition=opp)


def _summary(name: str, cs: list[Contacts]) -> str:
    if not cs:
        return f"| {name} | 0 | | | | | |"
    parts = np.stack([c.parts for c in cs])
    res = np.array([c.residual for c in cs])
    opp = np.array([c.thumb_opposition for c in cs])
    return (f"| {name} | {len(cs)} | {parts.sum(1).mean():.2f} | {100 * parts[:, 1].mean():.0f} | "
            f"{np.nanmedian(opp) if np.isfinite(opp).any() else float('nan'):.2f} | {np.median(res):.2f} | "
            f"{100 * (res < 0.1).mean():.0f} |")  # fmt: skip


def main(args: Args) -> None:
    hand = default_hand()
    parts = hand.parts.numpy()
    cfg = config_of_run(json.loads((args.runs[0] / "results.json").read_text())["config"])
    objects = {o.name: o for o in resolve_objects(cfg)}
    trees = {name: cKDTree(o.mesh.points) for name, o in objects.items()}
    touch_m = args.touch_mm / 1000

    def measure(obj_name: str, params: HandParams) -> list[Contacts]:
        mesh = objects[obj_name].mesh
        hp = hand.hand_pose_from_full(params.hand_pose)
        verts = hand(params.global_orient, hp, transl=params.transl).vertices.detach().numpy()
        out = []
        for v in verts:
            sdf = signed_distance_exact(v.astype(np.float64), mesh.vertices, mesh.faces)
            _, nearest = trees[obj_name].query(v)
            out.append(hand_contacts(parts, sdf, mesh.normals[nearest], touch_m))
        return out

    groups: dict[str, list[Contacts]] = {}
    for run in args.runs:
        grasps = json.loads((run / "results.json").read_text())["grasps"]
        poses = np.load(run / "poses.npz")
        key = {(str(r), str(o), int(i)): j for j, (r, o, i) in enumerate(zip(poses["row"], poses["object"],
                                                                              poses["index"]))}  # fmt: skip
        for obj_name in sorted({g["object"] for g in grasps}):
            mine = [g for g in grasps if g["object"] == obj_name]
            rows = [key[(g["row"], g["object"], g["index"])] for g in mine]
            params = HandParams.from_numpy(*(poses[n][rows] for n in ("global_orient", "hand_pose", "transl")))
            for g, c in zip(mine, measure(obj_name, params)):
                depth = "shallow" if g["vol_cm3"] < args.shallow_cm3 else "deep"
                held = "" if g.get("hold_rate") is None else (", held" if g["hold_rate"] >= 0.5 else ", not held")
                groups.setdefault(f"{run} {g['row']}, {depth}{held}", []).append(c)
    if args.with_gt:
        for obj in objects.values():
            if obj.gt is not None:  # the evaluation's seeded subset of up to K GT grasps (RowContext.gt)
                idx = gt_subset(len(obj.gt["transl"]), cfg.grasps_per_object, object_seed(cfg.seed, obj.name))
                params = HandParams.from_numpy(*(obj.gt[n][idx] for n in ("global_orient", "hand_pose", "transl")))
                groups.setdefault("GT grasps", []).extend(measure(obj.name, params))
    print(f"touch: signed distance < {args.touch_mm} mm; shallow: under {args.shallow_cm3} cm³\n")
    print("| hands | n | parts touching (mean) | thumb touches (%) | thumb opposition (median) | "
          "balance residual (median) | pushes can cancel, residual < 0.1 (%) |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name in sorted(groups):
        print(_summary(name, groups[name]))


if __name__ == "__main__":
    main(tyro.cli(Args))
