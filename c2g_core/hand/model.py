"""``HandModel``: one differentiable MANO-layout hand layer for MANO itself and the embedded default hand."""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping

import numpy as np
import torch
from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.hand import anatomy
from c2g_core.hand.lbs import linear_blend_skinning, planar_blend_basis, to_homogeneous
from c2g_core.hand.topology import (
    NUM_JOINTS,
    PARENTS,
    PART_NAMES,
    close_boundary_loops,
)

REQUIRED_KEYS = (
    "v_template", "f", "shapedirs", "posedirs", "J_regressor", "weights",
    "kintree_table", "hands_components", "hands_mean",
)  # fmt: skip


@dataclasses.dataclass(frozen=True)
class HandOutput:
    """Output of :class:`HandModel` (all metres, in the frame the hand was posed into)."""

    vertices: Float[Tensor, "batch num_verts 3"]
    joints: Float[Tensor, "batch 16 3"]
    keypoints: Float[Tensor, "batch 21 3"]
    """16 joints followed by the 5 tips (thumb, index, middle, ring, pinky)."""
    joint_transforms: Float[Tensor, "batch 16 4 4"]
    """Posed frame of every joint: rotation and position (translation included)."""


class HandModel(torch.nn.Module):
    """MANO-style linear blend skinning for any MANO-layout model (buffers only; no parameters).

    ``__call__(global_orient, hand_pose, betas=None, transl=None)`` poses the hand; ``hand_pose`` is 45-D axis-angle
    or, with ``use_pca``, ``num_pca_comps`` PCA coefficients. With ``flat_hand_mean=False`` the model's
    ``hands_mean`` is added to the articulation, as in MANO.

    Besides skinning, the model carries what the rest of c2g needs: ``faces`` (closed, watertight), per-vertex
    ``parts`` (see :mod:`c2g_core.hand.topology`), ``tip_ids``, contact-prone ``prior_ids``, anatomical
    ``joint_frames`` and ``joint_limits``.
    """

    v_template: Tensor
    shapedirs: Tensor
    posedirs: Tensor
    j_regressor: Tensor
    weights: Tensor
    hands_components: Tensor
    hands_mean: Tensor
    faces: Tensor
    parts: Tensor
    tip_ids: Tensor
    prior_ids: Tensor
    joint_frames: Tensor
    joint_limits: Tensor

    def __init__(
        self,
        data: Mapping[str, np.ndarray],
        *,
        flat_hand_mean: bool,
        use_pca: bool = False,
        num_pca_comps: int = 45,
        name: str = "hand",
    ) -> None:
        super().__init__()
        missing = [k for k in REQUIRED_KEYS if k not in data]
        if missing:
            raise ValueError(f"hand model '{name}' lacks the MANO keys {missing}")
        self.name = name
        self.flat_hand_mean = flat_hand_mean
        self.use_pca = use_pca
        self.num_pca_comps = num_pca_comps
        parents = np.asarray(data["kintree_table"], dtype=np.int64)[0].copy()
        parents[0] = -1
        if tuple(int(p) for p in parents) != PARENTS:
            raise ValueError(f"hand model '{name}' does not use MANO's 16-joint tree: parents {parents.tolist()}")
        self.parents: tuple[int, ...] = PARENTS

        f32 = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))  # noqa: E731
        v_template = np.asarray(data["v_template"], dtype=np.float64)
        num_verts = v_template.shape[0]
        shapedirs = np.asarray(data["shapedirs"], dtype=np.float64)[:, :, :10]
        if shapedirs.shape[2] < 10:  # always expose exactly ten betas
            shapedirs = np.concatenate([shapedirs, np.zeros((num_verts, 3, 10 - shapedirs.shape[2]))], axis=2)
        posedirs = np.asarray(data["posedirs"], dtype=np.float64).reshape(num_verts * 3, -1).T  # (135, V·3)
        j_regressor = np.asarray(data["J_regressor"], dtype=np.float64)
        weights = np.asarray(data["weights"], dtype=np.float64)
        if weights.shape != (num_verts, NUM_JOINTS) or j_regressor.shape != (NUM_JOINTS, num_verts):
            raise ValueError(f"hand model '{name}': weights {weights.shape} / J_regressor {j_regressor.shape} "
                             f"do not match {num_verts} vertices and {NUM_JOINTS} joints")
        self.register_buffer("v_template", f32(v_template))
        self.register_buffer("shapedirs", f32(shapedirs))
        self.register_buffer("posedirs", f32(posedirs))
        self.register_buffer("j_regressor", f32(j_regressor))
        self.register_buffer("weights", f32(weights))
        comps = np.asarray(data["hands_components"], dtype=np.float64)
        self.register_buffer("hands_components", f32(comps[:num_pca_comps]))
        # Least-squares inverse so axis-angle → PCA is right whether or not the components are orthonormal.
        self.register_buffer("hands_components_pinv", f32(np.linalg.pinv(comps[:num_pca_comps])))
        mean = np.zeros(45) if flat_hand_mean else np.asarray(data["hands_mean"], dtype=np.float64)
        self.register_buffer("hands_mean", f32(mean))
        self.has_pose_blendshapes = bool(np.any(posedirs != 0))
        # Derived layouts for the skinning kernel (not saved in state dicts; rebuilt from the buffers above).
        self.register_buffer("blend_basis", planar_blend_basis(self.shapedirs, self.posedirs), persistent=False)
        self.register_buffer("j_shapedirs", torch.einsum("jv,vcl->jcl", self.j_regressor, self.shapedirs),
                             persistent=False)  # fmt: skip

        faces = np.asarray(data["f"], dtype=np.int64)
        self.register_buffer("faces_open", torch.as_tensor(faces))
        self.register_buffer("faces", torch.as_tensor(close_boundary_loops(faces)))

        joints = j_regressor @ v_template
        extras = anatomy.derive_hand_extras(v_template, self.faces.numpy(), weights, joints)
        parts = np.asarray(data["parts"], dtype=np.int64) if "parts" in data else extras.parts
        tips = np.asarray(data["tip_vertex_ids"], dtype=np.int64) if "tip_vertex_ids" in data else extras.tip_ids
        prior = np.asarray(data["prior_vertex_ids"], dtype=np.int64) if "prior_vertex_ids" in data else None
        if prior is None:
            prior = anatomy.derive_prior_vertices(v_template, self.faces.numpy(), parts, joints)
        self.register_buffer("parts", torch.as_tensor(parts))
        self.register_buffer("tip_ids", torch.as_tensor(tips))
        self.register_buffer("prior_ids", torch.as_tensor(prior))
        self.register_buffer("joint_frames", f32(anatomy.joint_frames_from_rest(joints, v_template[tips])))
        self.register_buffer("joint_limits", f32(anatomy.default_joint_limits()))

    # ------------------------------------------------------------------ properties
    @property
    def num_verts(self) -> int:
        return int(self.v_template.shape[0])

    @property
    def rest_wrist(self) -> Float[Tensor, "3"]:
        """Rest position of the root joint J0 (mean shape): the pivot of ``global_orient``, so the posed wrist is at
        ``J0 + transl``."""
        return self.j_regressor[0] @ self.v_template

    @property
    def part_names(self) -> tuple[str, ...]:
        return PART_NAMES

    def part_vertex_ids(self, part: int) -> Int[Tensor, " n"]:
        """Indices of the vertices labelled ``part``."""
        return torch.nonzero(self.parts == part)[:, 0]

    # ------------------------------------------------------------------ pose conversions
    def full_hand_pose(self, hand_pose: Float[Tensor, "batch pose_dim"]) -> Float[Tensor, "batch 45"]:
        """Absolute 45-D articulation: PCA expanded (if used) and ``hands_mean`` added (if not flat)."""
        if self.use_pca:
            hand_pose = hand_pose @ self.hands_components
        return hand_pose + self.hands_mean

    def hand_pose_from_full(self, full_pose: Float[Tensor, "batch 45"]) -> Float[Tensor, "batch pose_dim"]:
        """Inverse of :meth:`full_hand_pose` (least squares for PCA)."""
        rel = full_pose - self.hands_mean
        return rel @ self.hands_components_pinv if self.use_pca else rel

    # ------------------------------------------------------------------ forward
    def forward(
        self,
        global_orient: Float[Tensor, "batch 3"],
        hand_pose: Float[Tensor, "batch pose_dim"],
        betas: Float[Tensor, "batch 10"] | None = None,
        transl: Float[Tensor, "batch 3"] | None = None,
    ) -> HandOutput:
        """Pose the hand from axis-angle parameters (``hand_pose`` as configured: 45-D or PCA)."""
        b = global_orient.shape[0]
        full = torch.cat([global_orient, self.full_hand_pose(hand_pose)], dim=1).reshape(b, NUM_JOINTS, 3)
        return self.forward_rotmats(axis_angle_to_matrix(full), betas=betas, transl=transl)

    def forward_rotmats(
        self,
        rotmats: Float[Tensor, "batch 16 3 3"],
        betas: Float[Tensor, "batch 10"] | None = None,
        transl: Float[Tensor, "batch 3"] | None = None,
    ) -> HandOutput:
        """Pose the hand from absolute local joint rotations (root first); ``hands_mean`` is not added."""
        dtype = self.v_template.dtype
        verts, rot, pos = linear_blend_skinning(
            rotmats.to(dtype), None if betas is None else betas.to(dtype),
            None if transl is None else transl.to(dtype), self.v_template, self.blend_basis, self.j_shapedirs,
            self.j_regressor, self.weights, self.parents, pose_blendshapes=self.has_pose_blendshapes,
        )  # fmt: skip
        keypoints = torch.cat([pos, verts.index_select(1, self.tip_ids)], dim=1)
        return HandOutput(vertices=verts, joints=pos, keypoints=keypoints, joint_transforms=to_homogeneous(rot, pos))

    def joint_limit_penalty(self, full_hand_pose: Float[Tensor, "batch 45"]) -> Float[Tensor, " batch"]:
        """Squared hinge penalty (rad²) of the absolute articulation outside the anatomical limits."""
        return anatomy.joint_limit_penalty(full_hand_pose, self.joint_frames, self.joint_limits)

    def extra_repr(self) -> str:
        return (f"name={self.name!r}, num_verts={self.num_verts}, faces={tuple(self.faces.shape)}, "
                f"flat_hand_mean={self.flat_hand_mean}, use_pca={self.use_pca}")
