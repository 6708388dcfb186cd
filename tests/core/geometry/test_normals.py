"""vertex_normals vs a naive per-face loop, forward and backward."""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from c2g_core.geometry import face_normals, vertex_normals


def _naive_vertex_normals(verts: torch.Tensor, faces: torch.Tensor) -> torch.Tensor:
    out = []
    for b in range(verts.shape[0]):
        acc = [torch.zeros(3, dtype=verts.dtype) for _ in range(verts.shape[1])]
        for f in faces.tolist():
            a, c, d = verts[b, f[0]], verts[b, f[1]], verts[b, f[2]]
            n = torch.linalg.cross(c - a, d - a)
            for v in f:
                acc[v] = acc[v] + n
        out.append(torch.stack([x / x.norm() for x in acc]))
    return torch.stack(out)


def test_vertex_normals_match_naive_loop_forward_and_backward() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=1)
    faces = torch.from_numpy(np.asarray(mesh.faces, dtype=np.int64))
    gen = torch.Generator().manual_seed(0)
    base = torch.from_numpy(np.asarray(mesh.vertices)).double()
    verts = (base[None] + 0.05 * torch.randn(2, *base.shape, generator=gen, dtype=torch.float64)).requires_grad_()
    weights = torch.randn(2, base.shape[0], 3, generator=gen, dtype=torch.float64)

    fast = vertex_normals(verts, faces)
    (grad_fast,) = torch.autograd.grad((fast * weights).sum(), verts)
    slow = _naive_vertex_normals(verts, faces)
    (grad_slow,) = torch.autograd.grad((slow * weights).sum(), verts)

    torch.testing.assert_close(fast, slow)
    torch.testing.assert_close(grad_fast, grad_slow)
    torch.testing.assert_close(fast.norm(dim=-1), torch.ones(2, base.shape[0], dtype=torch.float64))


def test_normals_point_outward_on_a_sphere() -> None:
    mesh = trimesh.creation.icosphere(subdivisions=2)
    verts = torch.from_numpy(np.asarray(mesh.vertices)).float()[None]
    faces = torch.from_numpy(np.asarray(mesh.faces, dtype=np.int64))
    n = vertex_normals(verts, faces)
    cos = (n * verts / verts.norm(dim=-1, keepdim=True)).sum(-1)
    assert cos.min() > 0.99
    fn = face_normals(verts, faces)
    assert torch.allclose(fn.norm(dim=-1), torch.ones(1, len(faces)))
