"""Per-vertex normals of batched triangle meshes (torch, differentiable)."""

from __future__ import annotations

import torch
from jaxtyping import Float, Int
from torch import Tensor

_EPS = 1e-12


def face_normals(
    verts: Float[Tensor, "batch num_verts 3"], faces: Int[Tensor, "num_faces 3"], unit: bool = True
) -> Float[Tensor, "batch num_faces 3"]:
    """Compute face normals by the right-hand rule on each face's vertex order.

    Args:
        verts: Vertex positions of ``batch`` meshes sharing one topology (any frame; metres).
        faces: Triangle vertex indices shared by all meshes.
        unit: If True return unit normals; otherwise the cross product, whose norm is twice the
            face area.

    Returns:
        Face normals, in the frame of ``verts``.
    """
    # index_select, not verts[:, idx]: advanced indexing of this size is far slower on the CPU.
    v0, v1, v2 = (verts.index_select(1, faces[:, k].contiguous()) for k in range(3))  # (B, F, 3)
    n = torch.linalg.cross(v1 - v0, v2 - v0, dim=-1)
    return torch.nn.functional.normalize(n, dim=-1, eps=_EPS) if unit else n


def vertex_normals(
    verts: Float[Tensor, "batch num_verts 3"], faces: Int[Tensor, "num_faces 3"]
) -> Float[Tensor, "batch num_verts 3"]:
    """Compute area-weighted unit vertex normals (the sum of adjacent face cross products).

    For an outward-wound closed mesh (counter-clockwise seen from outside) the normals point
    outward. This is the same weighting as pytorch3d's ``verts_normals_packed``.

    Args:
        verts: Vertex positions of ``batch`` meshes sharing one topology (any frame; metres).
        faces: Triangle vertex indices shared by all meshes.

    Returns:
        Unit vertex normals; vertices used by no face get a zero vector.
    """
    fn = face_normals(verts, faces, unit=False)  # (B, F, 3), |fn| = 2 * area
    b, f, _ = fn.shape
    # Scattered vertex-major, (V, B * 3): an index_add along the leading dimension is several times faster on the CPU
    # than along dim 1 of (B, V, 3), and it adds each vertex's faces in the same order (bit-identical sums).
    fn_vm = fn.transpose(0, 1).reshape(f, b * 3)
    out = fn_vm.new_zeros(verts.shape[1], b * 3)
    for k in range(3):
        out = out.index_add(0, faces[:, k], fn_vm)
    out = out.reshape(-1, b, 3).transpose(0, 1)
    return torch.nn.functional.normalize(out, dim=-1, eps=_EPS)
