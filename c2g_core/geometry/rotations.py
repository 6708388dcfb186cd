"""Rotation conversions (torch, batched, differentiable).

Conventions, stated once for the whole project:
* Rotations act on column vectors: ``x' = R @ x``.
* Axis-angle vectors ``aa`` have direction = unit axis and norm = angle in radians (right-hand rule).
* The 6-D rotation representation (Zhou et al. 2019) is the first two *columns* of ``R`` stacked as
  ``(r00, r10, r20, r01, r11, r21)``; Gram-Schmidt recovers ``R`` (the Contact2Grasp decoder's form).
* Quaternions, where they appear, are ``wxyz``.
"""

from __future__ import annotations

import torch
from jaxtyping import Float
from torch import Tensor

_SMALL_ANGLE2 = 1e-8


def skew(v: Float[Tensor, "*batch 3"]) -> Float[Tensor, "*batch 3 3"]:
    """Return the cross-product matrix ``[v]_x`` so that ``[v]_x @ u == v × u``."""
    x, y, z = v.unbind(-1)
    o = torch.zeros_like(x)
    return torch.stack([o, -z, y, z, o, -x, -y, x, o], dim=-1).reshape(*v.shape[:-1], 3, 3)


def axis_angle_to_matrix(aa: Float[Tensor, "*batch 3"]) -> Float[Tensor, "*batch 3 3"]:
    """Rodrigues' formula, with a Taylor series near zero so gradients stay finite at ``aa = 0``."""
    theta2 = (aa * aa).sum(-1, keepdim=True)[..., None]  # (*, 1, 1)
    small = theta2 < _SMALL_ANGLE2
    theta2_safe = torch.where(small, torch.ones_like(theta2), theta2)
    theta = theta2_safe.sqrt()
    a = torch.where(small, 1.0 - theta2 / 6.0, torch.sin(theta) / theta)
    b = torch.where(small, 0.5 - theta2 / 24.0, (1.0 - torch.cos(theta)) / theta2_safe)
    # [aa]_x² = aa·aaᵀ − θ²·I, so R = (1 − b·θ²)·I + a·[aa]_x + b·aa·aaᵀ (no 3×3 matmul).
    eye = torch.eye(3, dtype=aa.dtype, device=aa.device)
    return (1.0 - b * theta2) * eye + a * skew(aa) + b * (aa[..., :, None] * aa[..., None, :])


def matrix_to_axis_angle(rot: Float[Tensor, "*batch 3 3"]) -> Float[Tensor, "*batch 3"]:
    """Inverse of :func:`axis_angle_to_matrix`, stable for every angle in [0, π] (via quaternions)."""
    return quaternion_to_axis_angle(matrix_to_quaternion(rot))


def matrix_to_quaternion(rot: Float[Tensor, "*batch 3 3"]) -> Float[Tensor, "*batch 4"]:
    """Convert rotation matrices to unit quaternions ``wxyz`` with ``w >= 0``."""
    m = rot
    m00, m11, m22 = m[..., 0, 0], m[..., 1, 1], m[..., 2, 2]
    # Four candidate magnitudes; pick the best-conditioned branch per element.
    q_abs = torch.stack(
        [1.0 + m00 + m11 + m22, 1.0 + m00 - m11 - m22, 1.0 - m00 + m11 - m22, 1.0 - m00 - m11 + m22],
        dim=-1,
    )
    q_abs = torch.sqrt(torch.clamp(q_abs, min=1e-12))
    m21_12 = m[..., 2, 1] - m[..., 1, 2]
    m02_20 = m[..., 0, 2] - m[..., 2, 0]
    m10_01 = m[..., 1, 0] - m[..., 0, 1]
    m10p01 = m[..., 1, 0] + m[..., 0, 1]
    m02p20 = m[..., 0, 2] + m[..., 2, 0]
    m12p21 = m[..., 1, 2] + m[..., 2, 1]
    cands = torch.stack(
        [
            torch.stack([q_abs[..., 0] ** 2, m21_12, m02_20, m10_01], -1),
            torch.stack([m21_12, q_abs[..., 1] ** 2, m10p01, m02p20], -1),
            torch.stack([m02_20, m10p01, q_abs[..., 2] ** 2, m12p21], -1),
            torch.stack([m10_01, m02p20, m12p21, q_abs[..., 3] ** 2], -1),
        ],
        dim=-2,
    ) / (2.0 * q_abs[..., None])
    best = q_abs.argmax(-1)
    q = torch.gather(cands, -2, best[..., None, None].expand(*best.shape, 1, 4)).squeeze(-2)
    q = q / q.norm(dim=-1, keepdim=True)
    return torch.where(q[..., :1] < 0, -q, q)


def quaternion_to_axis_angle(q: Float[Tensor, "*batch 4"]) -> Float[Tensor, "*batch 3"]:
    """Convert ``wxyz`` unit quaternions to axis-angle (angle in [0, π])."""
    q = torch.where(q[..., :1] < 0, -q, q)
    xyz = q[..., 1:]
    s = xyz.norm(dim=-1, keepdim=True)
    angle = 2.0 * torch.atan2(s, q[..., :1])
    small = s < 1e-6
    s_safe = torch.where(small, torch.ones_like(s), s)
    # Near zero, angle / sin(angle/2) -> 2 (first order): aa ≈ 2 xyz / w.
    scale = torch.where(small, 2.0 / q[..., :1].clamp(min=1e-6), angle / s_safe)
    return xyz * scale


def rot6d_to_matrix(x: Float[Tensor, "*batch 6"]) -> Float[Tensor, "*batch 3 3"]:
    """Gram-Schmidt a 6-D rotation (two stacked columns) into a rotation matrix."""
    a1, a2 = x[..., 0:3], x[..., 3:6]
    b1 = torch.nn.functional.normalize(a1, dim=-1, eps=1e-8)
    b2 = torch.nn.functional.normalize(a2 - (b1 * a2).sum(-1, keepdim=True) * b1, dim=-1, eps=1e-8)
    b3 = torch.cross(b1, b2, dim=-1)
    return torch.stack([b1, b2, b3], dim=-1)


def matrix_to_rot6d(rot: Float[Tensor, "*batch 3 3"]) -> Float[Tensor, "*batch 6"]:
    """Return the first two columns of ``rot`` as a 6-vector (inverse of :func:`rot6d_to_matrix`)."""
    return torch.cat([rot[..., :, 0], rot[..., :, 1]], dim=-1)


def geodesic_angle(r_a: Float[Tensor, "*batch 3 3"], r_b: Float[Tensor, "*batch 3 3"]) -> Float[Tensor, "*batch"]:
    """Angle (radians) of ``r_a @ r_bᵀ``, clamped so the gradient stays finite at 0 and π."""
    m = r_a @ r_b.transpose(-1, -2)
    cos = (m.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0
    return torch.acos(cos.clamp(-1.0 + 1e-6, 1.0 - 1e-6))
