"""Interior test on a hand-made case (a cube as the "hand") and vs a naive loop."""

from __future__ import annotations

import numpy as np
import torch
import trimesh

from c2g_core.geometry import compute_interior, vertex_normals


def _cube() -> tuple[torch.Tensor, torch.Tensor]:
    mesh = trimesh.creation.box(extents=(0.02, 0.02, 0.02)).subdivide().subdivide()  # 2 cm cube
    verts = torch.from_numpy(np.array(mesh.vertices)).double()[None]
    faces = torch.from_numpy(np.array(mesh.faces, dtype=np.int64))
    return verts, faces


def test_cube_as_hand_classifies_inside_and_outside() -> None:
    verts, faces = _cube()
    inside = [[0.0, 0.0, 0.0], [0.005, -0.004, 0.003], [0.009, 0.0, 0.0]]
    outside = [[0.03, 0.0, 0.0], [0.0, 0.0, -0.015], [0.011, 0.002, 0.001], [0.02, 0.02, 0.02]]
    pts = torch.tensor([inside + outside], dtype=torch.float64)
    res = compute_interior(pts, verts, hand_faces=faces)
    assert res.interior.tolist() == [[True] * 3 + [False] * 4]
    assert (res.signed_dists[0, :3] < 0).all() and (res.signed_dists[0, 3:] > 0).all()
    # Distances are to the nearest vertex (vertex spacing 5 mm on the subdivided cube).
    nearest = (pts[0, :, None] - verts[0, None]).norm(dim=-1).min(dim=-1).values
    torch.testing.assert_close(res.signed_dists.abs()[0], nearest)
    # Given normals take precedence and give the same answer.
    res2 = compute_interior(pts, verts, hand_normals=vertex_normals(verts, faces))
    assert torch.equal(res.interior, res2.interior)


def test_interior_matches_naive_loop_forward_and_backward() -> None:
    verts, faces = _cube()
    gen = torch.Generator().manual_seed(4)
    hand = verts.repeat(2, 1, 1) + 0.001 * torch.randn(2, *verts.shape[1:], generator=gen, dtype=torch.float64)
    hand.requires_grad_()
    pts = (0.012 * torch.randn(2, 25, 3, generator=gen, dtype=torch.float64)).requires_grad_()
    res = compute_interior(pts, hand, hand_faces=faces)
    g_fast = torch.autograd.grad(res.signed_dists.sum(), (pts, hand))

    normals = vertex_normals(hand, faces)
    rows = []
    for b in range(2):
        row = []
        for i in range(25):
            d = (hand[b] - pts[b, i]).norm(dim=-1)
            j = int(d.detach().argmin())
            s = torch.sign(((pts[b, i] - hand[b, j]) * normals[b, j]).sum()).detach()
            row.append(s * d[j])
        rows.append(torch.stack(row))
    loop = torch.stack(rows)
    g_slow = torch.autograd.grad(loop.sum(), (pts, hand))
    torch.testing.assert_close(res.signed_dists, loop)
    assert torch.equal(res.interior, loop < 0)
    for a, b in zip(g_fast, g_slow, strict=True):
        torch.testing.assert_close(a, b)


def test_cutoff_keeps_near_points_and_calls_far_points_outside() -> None:
    verts, faces = _cube()
    gen = torch.Generator().manual_seed(0)
    pts = (torch.rand(1, 500, 3, generator=gen, dtype=torch.float64) - 0.5) * 0.08
    exact = compute_interior(pts, verts, hand_faces=faces)
    cut = compute_interior(pts, verts, hand_faces=faces, cutoff_m=0.012)
    near = exact.signed_dists.abs() <= 0.012
    assert exact.interior.any() and (~near).any()
    assert torch.equal(cut.interior[near], exact.interior[near])
    torch.testing.assert_close(cut.signed_dists[near], exact.signed_dists[near])
    assert not cut.interior[~near].any() and (cut.signed_dists[~near] == 0.012).all()
    assert not exact.interior[~near].any()  # nothing that far is inside a 2 cm cube
