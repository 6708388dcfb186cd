"""Linear blend skinning and forward kinematics, exactly as MANO (pure functions).

The arithmetic is MANO's; the layout is chosen for a CPU. Every per-vertex product is written element-wise
(never as millions of 3×3 batched matmuls), shape and pose blend shapes are single matrix products, the joint
regressor is applied to the blend-shape basis instead of the posed vertices (linear, so identical), and the
kinematic chain is composed one tree level at a time (three products for MANO's 15 finger joints).
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.geometry.normals import vertex_normals
from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.hand.topology import kinematic_levels


def _compose(r_a: Tensor, r_b: Tensor) -> Tensor:
    """``r_a @ r_b`` for stacks of 3×3 matrices, element-wise (faster than bmm for tiny matrices on CPU)."""
    return (r_a[..., :, :, None] * r_b[..., None, :, :]).sum(-2)


def _apply(r: Tensor, x: Tensor) -> Tensor:
    """``r @ x`` for stacks of 3×3 matrices and 3-vectors, element-wise."""
    return (r * x[..., None, :]).sum(-1)


def forward_kinematics_rt(
    rotmats: Float[Tensor, "batch joints 3 3"],
    joints_rest: Float[Tensor, "batch joints 3"],
    parents: tuple[int, ...],
) -> tuple[Float[Tensor, "batch joints 3 3"], Float[Tensor, "batch joints 3"]]:
    """World rotation and position of every joint: ``G_j = G_parent · [R_j | J_j − J_parent]``."""
    n = rotmats.shape[1]
    rot: list[Tensor | None] = [None] * n
    pos: list[Tensor | None] = [None] * n
    for level in kinematic_levels(parents):
        idx = torch.tensor(level, device=rotmats.device)
        if parents[level[0]] < 0:
            r, t = rotmats.index_select(1, idx), joints_rest.index_select(1, idx)
        else:
            pidx = [parents[j] for j in level]
            r_par = torch.stack([rot[p] for p in pidx], dim=1)  # type: ignore[misc]
            t_par = torch.stack([pos[p] for p in pidx], dim=1)  # type: ignore[misc]
            rel = joints_rest.index_select(1, idx) - joints_rest.index_select(1, torch.tensor(pidx, device=idx.device))
            r = _compose(r_par, rotmats.index_select(1, idx))
            t = _apply(r_par, rel) + t_par
        for k, j in enumerate(level):
            rot[j], pos[j] = r[:, k], t[:, k]
    return torch.stack(rot, dim=1), torch.stack(pos, dim=1)  # type: ignore[arg-type]


def to_homogeneous(rot: Float[Tensor, "*batch 3 3"], pos: Float[Tensor, "*batch 3"]) -> Float[Tensor, "*batch 4 4"]:
    """Stack a rotation and a translation into 4×4 rigid transforms."""
    top = torch.cat([rot, pos[..., None]], dim=-1)
    bottom = torch.zeros_like(top[..., :1, :])
    bottom[..., 0, 3] = 1.0
    return torch.cat([top, bottom], dim=-2)


def forward_kinematics(
    rotmats: Float[Tensor, "batch joints 3 3"],
    joints_rest: Float[Tensor, "batch joints 3"],
    parents: tuple[int, ...],
) -> Float[Tensor, "batch joints 4 4"]:
    """:func:`forward_kinematics_rt` as (B, J, 4, 4) transforms in the hand's (un-translated) frame."""
    return to_homogeneous(*forward_kinematics_rt(rotmats, joints_rest, parents))


def planar_blend_basis(
    shapedirs: Float[Tensor, "num_verts 3 num_betas"], posedirs: Float[Tensor, "pose_feats num_verts_x3"]
) -> Float[Tensor, "num_betas_plus_pose_feats three_num_verts"]:
    """Shape and pose blend shapes as one (L + 9·(J−1), 3·V) matrix acting on planar vertices (all x, all y, all z).

    Rows ``[:L]`` are the shape directions, rows ``[L:]`` the pose directions (from smplx's (P, V·3) layout).
    """
    num_verts = shapedirs.shape[0]
    s_rows = shapedirs.permute(2, 1, 0).reshape(shapedirs.shape[2], 3 * num_verts)
    p_rows = posedirs.reshape(posedirs.shape[0], num_verts, 3).transpose(1, 2).reshape(posedirs.shape[0], -1)
    return torch.cat([s_rows, p_rows]).contiguous()


def linear_blend_skinning(
    rotmats: Float[Tensor, "batch joints 3 3"],
    betas: Float[Tensor, "batch num_betas"] | None,
    transl: Float[Tensor, "batch 3"] | None,
    v_template: Float[Tensor, "num_verts 3"],
    blend_basis: Float[Tensor, "num_betas_plus_pose_feats three_num_verts"],
    j_shapedirs: Float[Tensor, "joints 3 num_betas"],
    j_regressor: Float[Tensor, "joints num_verts"],
    weights: Float[Tensor, "num_verts joints"],
    parents: tuple[int, ...],
    *,
    pose_blendshapes: bool = True,
) -> tuple[Float[Tensor, "batch num_verts 3"], Float[Tensor, "batch joints 3 3"], Float[Tensor, "batch joints 3"]]:
    """Pose and shape a MANO-layout model.

    Args:
        rotmats: local rotation of every joint (root first).
        betas: shape coefficients; ``None`` is the mean shape (skips the shape blend shapes).
        transl: translation added to the result; ``None`` for none.
        blend_basis: :func:`planar_blend_basis` of the model's shape and pose blend shapes.
        j_shapedirs: ``J_regressor · shapedirs``, the joints' shape directions (linear, so exact).
        pose_blendshapes: ``False`` skips the pose blend shapes (for models whose ``posedirs`` are all zero).

    Returns:
        vertices (B, V, 3) and the posed rotation (B, J, 3, 3) and position (B, J, 3) of every joint.
    """
    b = rotmats.shape[0]
    num_verts = v_template.shape[0]
    num_betas = j_shapedirs.shape[2]
    # Vertices are kept planar, (B, 3·V): every per-vertex operation then runs over contiguous rows of V.
    # Shape blend shapes v_shaped = T̄ + S·β and joints J(β) = 𝒥·T̄ + (𝒥·S)·β; pose blend shapes on
    # vec(R_1..R_{J-1} − I); both as one matrix product.
    joints = (j_regressor @ v_template).expand(b, -1, -1)
    coeffs: list[Tensor] = []
    if betas is not None:
        coeffs.append(betas)
        joints = joints + torch.einsum("bl,jcl->bjc", betas, j_shapedirs)
    if pose_blendshapes:
        eye = torch.eye(3, dtype=rotmats.dtype, device=rotmats.device)
        coeffs.append((rotmats[:, 1:] - eye).reshape(b, -1))
    v_flat = v_template.T.reshape(1, -1).expand(b, -1)  # (B, 3·V)
    if coeffs:
        rows = slice(0 if betas is not None else num_betas, None if pose_blendshapes else num_betas)
        v_flat = torch.addmm(v_flat, torch.cat(coeffs, dim=1), blend_basis[rows])
    rot, pos = forward_kinematics_rt(rotmats, joints, parents)
    # Skinning transforms A_j = G_j · [I | −J_j], blended per vertex (T_v = Σ_j w_vj A_j) one column at a time.
    offset = pos - _apply(rot, joints)
    if transl is not None:
        offset = offset + transl[:, None]
        pos = pos + transl[:, None]
    cols = torch.cat([rot, offset[..., None]], dim=-1).permute(0, 3, 2, 1)  # (B, 4, 3, J): A's columns
    verts = _BlendSkin.apply(cols.contiguous(), v_flat.reshape(b, 3, num_verts), weights)  # (B, 3, V)
    return verts.transpose(1, 2).contiguous(), rot, pos


class _BlendSkin(torch.autograd.Function):
    """``v' = Σ_k T_k · v_k + T_3`` with ``T = A · Wᵀ``: the per-vertex blend of the joints' 3×4 transforms.

    Written out by hand because autograd's version of these few lines allocates and copies several (B, 4, 3, V)
    temporaries; this one does one matrix product each way and otherwise works in place. Inputs: ``cols``
    (B, 4, 3, J), the columns of every joint's [R | t]; ``verts`` (B, 3, V), planar rest-pose vertices;
    ``weights`` (V, J), a constant.
    """

    @staticmethod
    def forward(ctx, cols: Tensor, verts: Tensor, weights: Tensor) -> Tensor:  # type: ignore[override]
        b, _, _, n_j = cols.shape
        t = (cols.reshape(-1, n_j) @ weights.T.contiguous()).reshape(b, 4, 3, -1)  # (B, 4, 3, V)
        out = t[:, 3].clone()
        for k in range(3):
            out.addcmul_(t[:, k], verts[:, k : k + 1])
        ctx.save_for_backward(t, verts, weights)
        return out

    @staticmethod
    @torch.autograd.function.once_differentiable
    def backward(ctx, grad: Tensor) -> tuple[Tensor | None, Tensor | None, None]:  # type: ignore[override]
        t, verts, weights = ctx.saved_tensors
        grad_cols = grad_verts = None
        if ctx.needs_input_grad[0]:
            grad_t = torch.empty_like(t)
            for k in range(3):
                torch.mul(grad, verts[:, k : k + 1], out=grad_t[:, k])
            grad_t[:, 3] = grad
            grad_cols = (grad_t.reshape(-1, t.shape[-1]) @ weights).reshape(*t.shape[:3], -1)
        if ctx.needs_input_grad[1]:
            grad_verts = torch.stack([(grad * t[:, k]).sum(1) for k in range(3)], dim=1)
        return grad_cols, grad_verts, None


class PosedSubset(NamedTuple):
    """What :class:`MeanShapeSkinning` returns."""

    vertices: Tensor
    """(B, V, 3) posed vertices."""
    keypoints: Tensor
    """(B, 21, 3) the 16 joints and the 5 fingertips."""
    sub_normals: Tensor
    """(B, S, 3) skinned rest normals of the subset `sub` of vertices (no gradient)."""


class MeanShapeSkinning:
    """Mean-shape skinning of a hand model as one matmul per batch (equal to ``hand(...)`` for ``betas = 0``).

    Faster than the general layer where the shape never changes (grasp synthesis): the rest joints are regressed
    once, and the skinned normals of a vertex subset come for free from the blended rotations.

    Args:
        hand: A :class:`~c2g_core.hand.model.HandModel`.
        sub: Indices of the vertices whose skinned rest normals are wanted.
    """

    def __init__(self, hand, sub: Tensor):
        self.hand = hand
        self.joints = hand.j_regressor @ hand.v_template  # (16, 3)
        self.sub = sub
        z = torch.zeros(1, 3)
        rest = hand(z, torch.zeros(1, 45), transl=z)
        self.rest_normals = vertex_normals(rest.vertices, hand.faces)[0, sub]  # (S, 3)

    def __call__(self, orient: Tensor, pose: Tensor, transl: Tensor) -> PosedSubset:
        """Pose the hand: global axis-angle (B, 3), absolute articulation (B, 45) and translation (B, 3)."""
        h = self.hand
        b = orient.shape[0]
        rot = axis_angle_to_matrix(torch.cat([orient, pose], dim=1).reshape(b, 16, 3))  # (B, 16, 3, 3)
        v_posed = h.v_template[None]
        if h.has_pose_blendshapes:
            eye = torch.eye(3, dtype=rot.dtype)
            v_posed = v_posed + ((rot[:, 1:] - eye).reshape(b, -1) @ h.posedirs).reshape(b, -1, 3)
        g = forward_kinematics(rot, self.joints[None].expand(b, -1, -1), h.parents)  # (B, 16, 4, 4)
        r = g[..., :3, :3]
        t = g[..., :3, 3] - (r @ self.joints[..., None])[..., 0]
        blend = h.weights @ torch.cat([r.reshape(b, 16, 9), t], dim=-1)  # (B, V, 12)
        rv = blend[..., :9].reshape(b, -1, 3, 3)
        verts = (rv * v_posed[:, :, None, :]).sum(-1) + blend[..., 9:] + transl[:, None]
        keypoints = torch.cat([g[..., :3, 3] + transl[:, None], verts[:, h.tip_ids]], dim=1)
        with torch.no_grad():
            n = (rv[:, self.sub].detach() @ self.rest_normals[None, :, :, None])[..., 0]
            n = torch.nn.functional.normalize(n, dim=-1)
        return PosedSubset(verts, keypoints, n)
