"""Export C2G-Synth grasps per object in the format ``c2g generate`` writes, with recomputed contact maps.

``DIR/<object_id>/object.obj`` (metres) and ``DIR/<object_id>/grasps.npz`` with ``hand_verts (K, V, 3)``,
``hand_faces (F, 3)``, ``global_orient``, ``hand_pose``, ``transl``, ``contact (K, N)``, ``points (N, 3)``,
``normals (N, 3)``, ``grasp_type`` and the recorded metric columns. Points are ``N`` seeded area-weighted surface
samples (seed derived from the object id), contact is the paper's ``1 − tanh(100 d)`` of the nearest hand vertex
(:func:`c2g_core.geometry.compute_contact_map`), so the export is deterministic.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import torch

from c2g_core.atomic import write_atomic
from c2g_core.data import store as gs
from c2g_core.geometry.contact import compute_contact_map
from c2g_core.geometry.sampling import sample_surface_points
from c2g_core.hand.model import HandModel
from c2g_core.objects.catalog import DEFAULT_CATALOG_PATH, read_catalog
from c2g_core.objects.recipes import build_recipe_mesh

METRIC_COLUMNS = ("grasp_type", "vol_cm3", "depth_cm", "sd_cm", "sd_palm_cm", "eps", "dirs_held")


def points_seed(object_id: str, seed: int = 0) -> int:
    """Seed of an object's surface samples."""
    return int.from_bytes(hashlib.sha256(f"points:{seed}:{object_id}".encode()).digest()[:4], "little")


def object_points(mesh, object_id: str, num_points: int = 2048, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Deterministic (N, 3) surface points and outward normals of an object, float32."""
    seed_ = points_seed(object_id, seed)
    s = sample_surface_points(np.asarray(mesh.vertices), np.asarray(mesh.faces), num_points, seed_)
    return s.points.astype(np.float32), s.normals.astype(np.float32)


def pose_hands(hand: HandModel, cols: dict[str, np.ndarray], idx: np.ndarray) -> torch.Tensor:
    """(K, V, 3) posed hands of rows ``idx`` of a column dict (object frame, metres).

    Shards store the absolute 45-D articulation (``hands_mean`` included), so it is turned into the hand layer's own
    pose parameters first (the identity for the default hand and any flat-mean hand)."""
    with torch.no_grad():
        hand_pose = hand.hand_pose_from_full(torch.as_tensor(cols["hand_pose"][idx], dtype=torch.float32))
        out = hand(torch.as_tensor(cols["global_orient"][idx], dtype=torch.float32), hand_pose,
                   transl=torch.as_tensor(cols["transl"][idx], dtype=torch.float32))  # fmt: skip
    return out.vertices


def export_split(
    hand: HandModel, root: Path, split: str, out: Path, limit: int | None = None,
    num_points: int = 2048, catalog: Path = DEFAULT_CATALOG_PATH, min_grasps: int | None = None,
    min_hold_rate: gs.SplitBar = "split",
) -> list[Path]:
    """Export the first ``limit`` objects of a split's grasp set; returns the written object folders.

    ``min_grasps`` leaves out objects with fewer grasps (default: the split's rule,
    :func:`~c2g_core.data.store.min_grasps_per_object`; 1 exports every object that has a grasp);
    ``min_hold_rate`` leaves out re-judged grasps below that robust hold rate (None keeps them; ``"split"``: the
    split's grasp-set bar, :func:`~c2g_core.data.store.grasp_set_min_hold_rate`).
    """
    cols = gs.load_split_grasps(root, split, min_grasps, min_hold_rate)
    recipes = {r.object_id: r for r in read_catalog(catalog)[split]}
    ids = list(dict.fromkeys(str(x) for x in cols["object_id"]))
    if limit is not None:
        ids = ids[:limit]
    written = []
    for oid in ids:
        mesh = build_recipe_mesh(recipes[oid])
        idx = np.nonzero(cols["object_id"] == oid)[0]
        verts = pose_hands(hand, cols, idx)
        pts, nrm = object_points(mesh, oid, num_points)
        contact = compute_contact_map(torch.as_tensor(pts)[None].expand(len(idx), -1, -1), verts)
        folder = Path(out) / oid
        folder.mkdir(parents=True, exist_ok=True)
        write_atomic(folder / "object.obj", lambda p, m=mesh: m.export(p, file_type="obj"))
        arrays = {
            "hand_verts": verts.numpy().astype(np.float32), "hand_faces": hand.faces.numpy().astype(np.int64),
            "global_orient": cols["global_orient"][idx], "hand_pose": cols["hand_pose"][idx],
            "transl": cols["transl"][idx], "contact": contact.numpy().astype(np.float32), "points": pts,
            "normals": nrm, **{k: cols[k][idx] for k in METRIC_COLUMNS},
        }  # fmt: skip
        gs.write_npz_atomic(folder / "grasps.npz", arrays)
        written.append(folder)
    return written
