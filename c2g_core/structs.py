"""Data types passed between c2g's stages (frozen dataclasses and NamedTuples; no dict blobs).

Frames: every grasp lives in its object's frame (the centred mesh of ``ObjectMesh``/``make_object_mesh``), in
metres. ``hand_pose`` is always the *absolute* 45-D axis-angle articulation (``hands_mean`` already added), so a
grasp means the same thing whatever ``flat_hand_mean`` a loader used.
"""

from __future__ import annotations

import dataclasses
from typing import NamedTuple

import numpy as np
import torch
from jaxtyping import Float
from torch import Tensor


@dataclasses.dataclass(frozen=True)
class HandParams:
    """A batch of hand poses in the object frame (torch)."""

    global_orient: Float[Tensor, "batch 3"]
    """Axis-angle of the wrist, object frame (rotates about the model's wrist joint J0)."""
    hand_pose: Float[Tensor, "batch 45"]
    """15 joints × axis-angle, MANO order, absolute articulation."""
    transl: Float[Tensor, "batch 3"]
    """Metres."""

    def detach(self) -> "HandParams":
        return HandParams(self.global_orient.detach(), self.hand_pose.detach(), self.transl.detach())

    def to(self, device: torch.device | str) -> "HandParams":
        """The same poses on ``device``."""
        return HandParams(self.global_orient.to(device), self.hand_pose.to(device), self.transl.to(device))

    def cpu(self) -> "HandParams":
        return self.to("cpu")

    def to_numpy(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k).detach().cpu().numpy() for k in ("global_orient", "hand_pose", "transl")}

    @staticmethod
    def from_numpy(global_orient: np.ndarray, hand_pose: np.ndarray, transl: np.ndarray) -> "HandParams":
        f = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))  # noqa: E731
        return HandParams(f(global_orient), f(hand_pose), f(transl))

    def __len__(self) -> int:
        return int(self.global_orient.shape[0])


class GraspSample(NamedTuple):
    """One training sample (numpy or, after collation, torch with a leading batch axis).

    Produced identically by C2G-Synth and by the ObMan / ContactPose readers.
    """

    points: np.ndarray  # (N, 3) float32, object surface points, object frame, metres
    normals: np.ndarray  # (N, 3) float32, outward unit normals
    contact: np.ndarray  # (N,) float32 in [0, 1], GT contact map (paper definition or thermal)
    global_orient: np.ndarray  # (3,) float32
    hand_pose: np.ndarray  # (45,) float32, absolute articulation
    transl: np.ndarray  # (3,) float32
    hand_verts: np.ndarray  # (V, 3) float32, the posed hand in the object frame


@dataclasses.dataclass(frozen=True)
class GraspResult:
    """K grasps of one object, numpy, object frame (metres); the arrays of ``grasps.npz``."""

    hand_verts: np.ndarray  # (K, V, 3) float32
    hand_faces: np.ndarray  # (F, 3) int64, closed and watertight
    global_orient: np.ndarray  # (K, 3) float32
    hand_pose: np.ndarray  # (K, 45) float32, absolute articulation
    transl: np.ndarray  # (K, 3) float32
    contact: np.ndarray  # (K, N) float32, the contact map each grasp was predicted from
    points: np.ndarray  # (N, 3) float32
    latents: np.ndarray | None = None  # (K, latent_dim), when sampled from the ContactCVAE
    refined_blocks: np.ndarray | None = None  # (K, 7) bool, the blocks the refinement optimised
    diverged: np.ndarray | None = None  # (K,) bool
    timings_s: dict[str, float] = dataclasses.field(default_factory=dict)
    ranked_by: str | None = None  # "simulation" or "proxy" when more hands were made than kept and ranked, else None
    rank_hold_rate: np.ndarray | None = None  # (K,) share of the ranking's simulations each hand held in (simulation)
    prior: str | None = None  # the latent prior the codes were drawn from ("standard", "neighbours", ...), when sampled

    def __len__(self) -> int:
        return int(self.hand_verts.shape[0])
