"""Finished grasps for the explorer's "Results" folder; no viser.

Either what `c2g generate` wrote into a folder (``c2g-viz --grasps OUT_DIR``) or what "Make best grasps" made in
the viewer with the same default pipeline (:func:`made_grasps`). The folder holds ``object.obj`` and ``grasps.npz``
in the object file's frame, and ``summary.json`` with each grasp's metrics. The explorer centres the object
(``ObjectMesh.T_file_obj``), so the hands are shifted into that frame here.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from c2g_core.errors import UserInputError
from c2g_core.geometry import ObjectMesh, load_object
from c2g_core.pipeline import grasp_records
from c2g_core.structs import GraspResult

_METRICS = (("vol_cm3", "vol {:.2f} cm³"), ("depth_cm", "depth {:.2f} cm"), ("sd_cm", "SD {:.2f} cm"),
            ("hold_rate", "holds in {:.0%} of the perturbed simulations"), ("success", "success {}"),
            ("rank_hold_rate", "held in {:.0%} of the ranking's simulations"))  # fmt: skip


@dataclasses.dataclass(frozen=True)
class GeneratedGrasps:
    """The grasps of one `c2g generate` folder, in the frame of the object as the explorer loads it."""

    folder: Path | None
    """The `c2g generate` folder (None: made in the viewer)."""
    obj: ObjectMesh
    hand_verts: np.ndarray  # (K, V, 3), metres, the loaded object's frame
    hand_faces: np.ndarray  # (F, 3)
    metrics: list[dict]  # per grasp, from summary.json (empty dicts when it has none)
    summary: dict

    def __len__(self) -> int:
        return len(self.hand_verts)

    def describe(self, k: int) -> str:
        """One line of grasp ``k``'s metrics as summary.json has them."""
        m = self.metrics[k]
        parts = [fmt.format(m[key]) for key, fmt in _METRICS if m.get(key) is not None]
        if m.get("refined_blocks"):
            parts.append("refined: " + ", ".join(m["refined_blocks"]))
        return f"**grasp {k} of {len(self)}** · " + (" · ".join(parts) or "no metrics in summary.json")


def made_grasps(obj: ObjectMesh, result: GraspResult, seed: int) -> GeneratedGrasps:
    """The grasps ``GraspEngine.synthesize`` made for ``obj`` (its frame), as the "Results" folder shows them."""
    summary = {"object": obj.name, "num_grasps": len(result), "seed": seed, "ranked_by": result.ranked_by}
    return GeneratedGrasps(None, obj, np.asarray(result.hand_verts, np.float32), np.asarray(result.hand_faces),
                           grasp_records(result), summary)  # fmt: skip


def load_generated(folder: Path, num_points: int = 2048) -> GeneratedGrasps:
    """Read ``folder`` as `c2g generate` wrote it.

    Raises:
        UserInputError: naming the missing or broken file and how to make it.
    """
    folder = Path(folder)
    fix = f"make it with `c2g generate --object MESH --out {folder}`"
    if not folder.is_dir():
        raise UserInputError(f"--grasps {folder}: no such folder; {fix}")
    for name in ("object.obj", "grasps.npz"):
        if not (folder / name).is_file():
            raise UserInputError(f"--grasps {folder}: {name} is missing; {fix}")
    try:
        with np.load(folder / "grasps.npz", allow_pickle=False) as z:
            verts, faces = np.asarray(z["hand_verts"], np.float64), np.asarray(z["hand_faces"], np.int64)
    except (KeyError, ValueError, OSError) as err:
        raise UserInputError(f"{folder / 'grasps.npz'}: not a c2g generate output ({err}); {fix}") from err
    if verts.ndim != 3 or verts.shape[-1] != 3 or len(verts) == 0 or faces.ndim != 2 or faces.max() >= verts.shape[1]:
        raise UserInputError(f"{folder / 'grasps.npz'}: hand_verts {verts.shape} / hand_faces {faces.shape} are not "
                             f"K hands of one mesh; {fix}")  # fmt: skip
    obj = load_object(str(folder / "object.obj"), num_points=num_points)
    summary: dict = {}
    if (folder / "summary.json").is_file():
        try:
            summary = json.loads((folder / "summary.json").read_text())
        except json.JSONDecodeError as err:
            raise UserInputError(f"{folder / 'summary.json'}: not JSON ({err}); {fix}") from err
    per = list(summary.get("grasps", []))
    metrics = [per[k] if k < len(per) and isinstance(per[k], dict) else {} for k in range(len(verts))]
    offset = np.asarray(obj.T_file_obj, np.float64)[:3, 3]
    return GeneratedGrasps(folder, obj, (verts - offset).astype(np.float32), faces, metrics, summary)
