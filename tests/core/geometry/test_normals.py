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


def test_vertex_normals_sum_each_vertex_faces_in_the_order_of_a_per_mesh_scatter() -> None:
    # Refinement's interior test reads the sign of these normals, so the faster vertex-major scatter must give the
    # bit-identical sums of the plain (B, V, 3) scatter along dim 1, not merely close ones.
    from c2g_core.hand.mano import default_hand

    hand = default_hand()
    faces = hand.faces.long()
    gen = torch.Generator().manual_seed(1)
    verts = hand.v_template.float()[None] + 0.01 * torch.randn(5, *hand.v_template.shape, generator=gen)
    fn = face_normals(verts, faces, unit=False)
    plain = torch.zeros_like(verts)
    for k in range(3):
        plain = plain.index_add(1, faces[:, k], fn)
    assert torch.equal(vertex_normals(verts, faces), torch.nn.functional.normalize(plain, dim=-1, eps=1e-12))
