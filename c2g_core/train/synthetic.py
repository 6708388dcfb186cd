"""A tiny deterministic grasp dataset for smoke runs and tests (no dataset files needed).

Each sample poses the hand with a random wrist rotation and a mild random articulation, then translates it so the
centroid of its contact-prone vertices sits 1 cm above a random surface point of a bundled object. The GT contact is
the paper's map ``1 - tanh(100 d)`` of that hand. These are not physically valid grasps; they only exercise the code.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import torch
from torch.utils.data import Dataset

from c2g_core.geometry.contact import compute_contact_map
from c2g_core.geometry.objects import load_object
from c2g_core.hand.model import HandModel
from c2g_core.structs import GraspSample


@dataclasses.dataclass(frozen=True)
class SyntheticDataConfig:
    """The built-in synthetic data used when no dataset root is given."""

    num_train: int = 64
    """Training samples."""
    num_val: int = 16
    """Validation samples."""
    num_points: int = 1024
    """Points per object cloud."""
    objects: tuple[str, ...] = ("mug", "duck", "bunny", "cylinder")
    """Bundled objects to pose hands around."""
    seed: int = 0
    """Seed of the samples (validation uses seed + 1)."""


class SyntheticGraspDataset(Dataset):
    """Deterministic synthetic :class:`GraspSample` s posed near bundled objects (built once, in memory)."""

    def __init__(
        self,
        hand: HandModel,
        num_samples: int,
        num_points: int = 1024,
        objects: tuple[str, ...] = ("mug",),
        seed: int = 0,
    ) -> None:
        rng = np.random.default_rng(seed)
        meshes = [load_object(name) for name in objects]
        prior = hand.prior_ids
        samples: list[GraspSample] = []
        for i in range(num_samples):
            obj = meshes[i % len(meshes)]
            sel = rng.choice(obj.points.shape[0], num_points, replace=obj.points.shape[0] < num_points)
            pts = torch.as_tensor(obj.points[sel], dtype=torch.float32)
            nrm = torch.as_tensor(obj.normals[sel], dtype=torch.float32)
            axis = rng.normal(size=3)
            go = axis / np.linalg.norm(axis) * rng.uniform(0, np.pi)
            hp = np.abs(rng.normal(0.0, 0.3, 45)) * np.tile([0.0, 0.0, 1.0], 15) + rng.normal(0.0, 0.05, 45)
            go_t = torch.tensor(go[None], dtype=torch.float32)
            hp_t = torch.tensor(hp[None], dtype=torch.float32)
            with torch.no_grad():
                verts = hand(go_t, hand.hand_pose_from_full(hp_t)).vertices[0]
                k = int(rng.integers(pts.shape[0]))
                target = pts[k] + 0.01 * nrm[k]
                transl = target - verts[prior].mean(0)
                verts = verts + transl
                contact = compute_contact_map(pts[None], verts[None])[0]
            samples.append(GraspSample(
                points=pts.numpy(), normals=nrm.numpy(), contact=contact.numpy(),
                global_orient=go_t[0].numpy(), hand_pose=hp_t[0].numpy(), transl=transl.numpy(),
                hand_verts=verts.numpy(),
            ))  # fmt: skip
        self.samples = samples

    def __len__(self) -> int:
        return len(self.samples)

    def __getitem__(self, idx: int) -> GraspSample:
        return self.samples[idx]
