"""Linear blend skinning and forward kinematics, exactly as MANO (pure functions)."""

from __future__ import annotations

import torch
from jaxtyping import Float
from torch import Tensor

from c2g_core.hand.topology import kinematic_levels


def forward_kinematics(
    rotmats: Float[Tensor, "batch joints 3 3"],
    joints_rest: Float[Tensor, "batch joints 3"],
    parents: tuple[int, ...],
) -> Float[Tensor, "batch joints 4 4"]:
    """Compose local joint rotations into world transforms ``G_j = G_parent · [R_j | J_j − J_parent]``.

    Returns:
        (B, J, 4, 4) transforms of each joint frame in the hand's (un-translated) frame.
    """
    b, n = rotmats.shape[:2]
    rel = joints_rest.clone()
    par = torch.tensor([max(p, 0) for p in parents], device=rel.device)
    rel[:, 1:] = joints_rest[:, 1:] - joints_rest[:, par[1:]]
    local = torch.zeros(b, n, 4, 4, dtype=rotmats.dtype, device=rotmats.device)
    local[..., :3, :3] = rotmats
    local[..., :3, 3] = rel
    local[..., 3, 3] = 1.0
    out: list[Tensor | None] = [None] * n
    for level in kinematic_levels(parents):
        idx = torch.tensor(level, device=rel.device)
        if parents[level[0]] < 0:
            g = local[:, idx]
        else:
            pidx = [parents[j] for j in level]
            g = torch.stack([out[p] for p in pidx], dim=1) @ local[:, idx]  # type: ignore[misc]
        for k, j in enumerate(level):
            out[j] = g[:, k]
    return torch.stack(out, dim=1)  # type: ignore[arg-type]


def linear_blend_skinning(
    rotmats: Float[Tensor, "batch joints 3 3"],
    betas: Float[Tensor, "batch num_betas"],
    v_template: Float[Tensor, "num_verts 3"],
    shapedirs: Float[Tensor, "num_verts 3 num_betas"],
    posedirs: Float[Tensor, "pose_feats num_verts_x3"],
    j_regressor: Float[Tensor, "joints num_verts"],
    weights: Float[Tensor, "num_verts joints"],
    parents: tuple[int, ...],
) -> tuple[Float[Tensor, "batch num_verts 3"], Float[Tensor, "batch joints 4 4"]]:
    """Pose and shape a MANO-layout model.

    Args:
        rotmats: local rotation of every joint (root first).
        posedirs: pose blend shapes as a (9·(J−1), V·3) matrix (smplx layout).

    Returns:
        vertices (B, V, 3) and the posed joint transforms G (B, J, 4, 4) (rotation and position of each joint).
    """
    b = rotmats.shape[0]
    # Eq. (shape blend shapes): v_shaped = T̄ + S·β.  (B, V, 3)
    v_shaped = v_template + torch.einsum("bl,vcl->bvc", betas, shapedirs)
    joints = torch.einsum("jv,bvc->bjc", j_regressor, v_shaped)  # (B, J, 3)
    # Pose blend shapes on vec(R_1..R_{J-1} − I).  (B, V, 3)
    eye = torch.eye(3, dtype=rotmats.dtype, device=rotmats.device)
    pose_feature = (rotmats[:, 1:] - eye).reshape(b, -1)
    v_posed = v_shaped + (pose_feature @ posedirs).reshape(b, -1, 3)
    g = forward_kinematics(rotmats, joints, parents)  # (B, J, 4, 4)
    # Remove the rest joint position: A_j = G_j · [I | −J_j].
    a = g.clone()
    a[..., :3, 3] = g[..., :3, 3] - (g[..., :3, :3] @ joints[..., None])[..., 0]
    t = torch.einsum("vj,bjrc->bvrc", weights, a)  # (B, V, 4, 4)
    verts = (t[..., :3, :3] @ v_posed[..., None])[..., 0] + t[..., :3, 3]
    return verts, g
