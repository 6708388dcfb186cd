"""Write the hands of a `c2g eval` run in the `c2g generate` layout, one folder per row, for an outside judge.

    .venv/bin/python tools/export_eval_hands.py docs/results/test_ranked4_robust --out /tmp/hands_ranked
    .venv/bin/python tools/outside_judge.py /tmp/hands_ranked/pap-ranked --out OUT.json

Reads ``RUN/results.json`` and ``RUN/poses.npz``, rebuilds the run's objects (its objects, seed and point count;
the bundled catalog and grasp shards), poses every evaluated hand with the default hand and writes
``OUT/<row>/<object>/object.obj`` (the object frame the hands are in, metres) and ``grasps.npz`` with
``hand_verts (K, V, 3)``, watertight ``hand_faces``, ``global_orient``, ``hand_pose``, ``transl`` and ``index``
(the grasp's index in the run's records). ``--rows`` picks rows by key (default: every row in ``poses.npz``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from c2g_core.atomic import write_atomic
from c2g_core.data import store as gs
from c2g_core.evaluation import objects_of_run
from c2g_core.evaluation.rows import row_names
from c2g_core.hand import default_hand


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("run", type=Path, help="a `c2g eval --out` folder (results.json, poses.npz)")
    ap.add_argument("--out", type=Path, required=True, help="output folder: OUT/<row>/<object>/{object.obj,grasps.npz}")
    ap.add_argument("--rows", nargs="*", default=None, help="row keys to write (default: every row of poses.npz)")
    args = ap.parse_args()
    res = json.loads((args.run / "results.json").read_text())
    c = res["config"]
    engine_cfg = c.get("engine", c)
    if engine_cfg.get("hand", "default") != "default":
        raise SystemExit(f"{args.run}: evaluated with hand {engine_cfg['hand']!r}; this tool poses the default hand")
    objects = objects_of_run(c)
    hand = default_hand()
    with np.load(args.run / "poses.npz", allow_pickle=False) as z:
        poses = {k: z[k] for k in z.files}
    names = row_names()  # poses.npz holds the rows' display names; folders are named by key
    keys = {name: key for key, name in names.items()}
    present = [keys.get(n, n) for n in dict.fromkeys(poses["row"].tolist())]
    for row in args.rows or present:
        sel_row = poses["row"] == names.get(row, row)
        if not sel_row.any():
            raise SystemExit(f"{args.run}/poses.npz: no row {row!r} (rows: {', '.join(present)})")
        for name in dict.fromkeys(poses["object"][sel_row].tolist()):
            idx = np.nonzero(sel_row & (poses["object"] == name))[0]
            mesh = objects[name]
            with torch.no_grad():
                go, hp, tr = (torch.as_tensor(poses[k][idx]) for k in ("global_orient", "hand_pose", "transl"))
                verts = hand(go, hand.hand_pose_from_full(hp), transl=tr).vertices
            folder = args.out / row / name
            folder.mkdir(parents=True, exist_ok=True)
            write_atomic(folder / "object.obj", lambda p, m=mesh: m.trimesh().export(p, file_type="obj"))
            gs.write_npz_atomic(folder / "grasps.npz", {
                "hand_verts": verts.numpy().astype(np.float32), "hand_faces": hand.faces.numpy().astype(np.int64),
                "global_orient": poses["global_orient"][idx], "hand_pose": poses["hand_pose"][idx],
                "transl": poses["transl"][idx], "index": poses["index"][idx],
            })  # fmt: skip
        num_objects = len(set(poses["object"][sel_row].tolist()))
        print(f"{row}: {int(sel_row.sum())} hands on {num_objects} objects → {args.out / row}")


if __name__ == "__main__":
    main()
