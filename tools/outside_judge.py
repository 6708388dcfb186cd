"""An outside judge of exported grasps: the peer simulation written without c2g's metrics code.

    .venv/bin/c2g data export --split test --out /tmp/export_test
    .venv/bin/python tools/outside_judge.py /tmp/export_test --out docs/results/outside_judge_test.json

For every ``<object_id>/object.obj`` + ``grasps.npz`` of a ``c2g data export`` (or ``c2g generate``) folder it
decomposes the exported object file with pybullet's V-HACD (the obman_train parameters, its own decomposition of
the file as written, not c2g's cached one), writes every hand to an OBJ file and loads it back as the whole static
concave mesh (no cropping), and runs the obman_train / GraspTTA test once: 35 steps of 1/240 s, 150 solver
iterations, friction 3 on both, restitution 0 (hand) and 0.5 (object), 1 kg, gravity −z, SD = distance the base
moved. Penetration volume is measured with trimesh alone: the object's voxels (0.5 cm pitch, filled) whose centres
lie inside the hand's mesh. A grasp holds when SD < 2 cm and that volume < 5 cm³ (the paper's rule).

Only numpy, trimesh and pybullet are used, so the verdicts share no code with ``c2g_core.metrics``.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np
import trimesh


@contextlib.contextmanager
def _quiet():
    """Silence C-level stdout (V-HACD prints its log)."""
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    try:
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def decompose(p, obj_path: Path, work: Path) -> tuple[str, np.ndarray]:
    """V-HACD of the centred exported mesh; returns the hull file and the centre (vertex mean)."""
    mesh = trimesh.load(obj_path, force="mesh", process=False)
    centre = np.asarray(mesh.vertices).mean(axis=0)
    src, out = work / "centred.obj", work / "hulls.obj"
    trimesh.Trimesh(np.asarray(mesh.vertices) - centre, mesh.faces, process=False).export(src)
    with _quiet():
        p.vhacd(str(src), str(out), str(work / "vhacd.log"), resolution=1000, concavity=0.001, planeDownsampling=4,
                convexhullDownsampling=4, alpha=0.05, beta=0.0, pca=0, mode=0, maxNumVerticesPerCH=64,
                minVolumePerCH=0.0001)  # fmt: skip
    return str(out), centre


def simulate(p, hulls: str, centre: np.ndarray, hand_obj: str) -> float:
    """The 35-step test; returns SD in cm."""
    cid = p.connect(p.DIRECT)
    try:
        p.setPhysicsEngineParameter(enableFileCaching=0, numSolverIterations=150, fixedTimeStep=1 / 240,
                                    physicsClientId=cid)  # fmt: skip
        p.setGravity(0, 0, -9.8, physicsClientId=cid)
        hand_shape = p.createCollisionShape(p.GEOM_MESH, fileName=hand_obj, flags=p.GEOM_FORCE_CONCAVE_TRIMESH,
                                            physicsClientId=cid)  # fmt: skip
        hand = p.createMultiBody(baseMass=0, baseCollisionShapeIndex=hand_shape, physicsClientId=cid)
        p.changeDynamics(hand, -1, lateralFriction=3, restitution=0, physicsClientId=cid)
        obj_shape = p.createCollisionShape(p.GEOM_MESH, fileName=hulls, physicsClientId=cid)
        obj = p.createMultiBody(baseMass=1, baseCollisionShapeIndex=obj_shape, basePosition=centre.tolist(),
                                physicsClientId=cid)  # fmt: skip
        p.changeDynamics(obj, -1, lateralFriction=3, restitution=0.5, physicsClientId=cid)
        for _ in range(35):
            p.stepSimulation(physicsClientId=cid)
        pos, _ = p.getBasePositionAndOrientation(obj, physicsClientId=cid)
        return 100.0 * float(np.linalg.norm(np.asarray(pos) - centre))
    finally:
        p.disconnect(physicsClientId=cid)


def penetration_cm3(obj: trimesh.Trimesh, hand: trimesh.Trimesh, pitch: float = 0.005) -> float:
    """Object voxels (filled, 0.5 cm) whose centres lie inside the hand, cm³."""
    centres = obj.voxelized(pitch).fill().points
    return float(hand.contains(centres).sum()) * (100 * pitch) ** 3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("folder", type=Path, help="a `c2g data export` folder (one sub-folder per object)")
    ap.add_argument("--out", type=Path, help="write per-grasp verdicts and the totals to this JSON file")
    ap.add_argument("--limit", type=int, default=None, help="judge at most this many grasps per object")
    args = ap.parse_args()
    with _quiet():
        import pybullet as p
    records = []
    for folder in sorted(d for d in args.folder.iterdir() if (d / "grasps.npz").is_file()):
        with np.load(folder / "grasps.npz", allow_pickle=False) as z:
            verts, faces = z["hand_verts"].astype(np.float64), z["hand_faces"]
        obj = trimesh.load(folder / "object.obj", force="mesh", process=False)
        with tempfile.TemporaryDirectory() as tmp:
            work = Path(tmp)
            hulls, centre = decompose(p, folder / "object.obj", work)
            for k, v in enumerate(verts[: args.limit]):
                hand = trimesh.Trimesh(v, faces, process=False)
                hand_obj = work / f"hand_{k}.obj"
                hand.export(hand_obj)
                hand = trimesh.load(hand_obj, force="mesh", process=False)
                sd = simulate(p, hulls, centre, str(hand_obj))
                vol = penetration_cm3(obj, hand)
                records.append({"object": folder.name, "grasp": k, "sd_cm": sd, "vol_cm3": vol,
                                "holds": bool(sd < 2.0 and vol < 5.0)})  # fmt: skip
        done = [r for r in records if r["object"] == folder.name]
        print(f"{folder.name}: {sum(r['holds'] for r in done)}/{len(done)} hold", flush=True)
    n = len(records)
    total = {"grasps": n, "objects": len({r["object"] for r in records}),
             "gsr_pct": 100.0 * sum(r["holds"] for r in records) / max(n, 1),
             "vol_cm3_mean": float(np.mean([r["vol_cm3"] for r in records])) if n else 0.0,
             "sd_cm_mean": float(np.mean([r["sd_cm"] for r in records])) if n else 0.0}  # fmt: skip
    print(json.dumps(total))
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps({"total": total, "grasps": records}, indent=1) + "\n")


if __name__ == "__main__":
    main()
