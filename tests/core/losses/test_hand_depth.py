import torch

from c2g_core.losses import hand_depth_loss


def _plane(n: int = 21) -> tuple[torch.Tensor, torch.Tensor]:
    """Points on z = 0 over a 10 cm square (5 mm apart), normals +z."""
    g = torch.linspace(-0.05, 0.05, n)
    xy = torch.stack(torch.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    pts = torch.cat([xy, torch.zeros(len(xy), 1)], -1)
    return pts[None], torch.tensor([0.0, 0.0, 1.0]).expand_as(pts)[None]


def test_depth_is_the_summed_depth_of_the_vertices_below_the_surface() -> None:
    pts, nrm = _plane()
    verts = torch.tensor([[[0.0, 0.0, 0.01], [0.01, 0.0, -0.004], [0.0, 0.02, -0.002], [0.0, 0.0, -0.2]]])
    loss = hand_depth_loss(pts, nrm, verts)
    # above the surface: 0; below: 4 mm + 2 mm; 20 cm below (past the cut-off): outside
    assert torch.allclose(loss, torch.tensor([0.006]), atol=1e-7)


def test_gradient_pushes_inside_vertices_out_along_the_normal() -> None:
    pts, nrm = _plane()
    verts = torch.tensor([[[0.0, 0.0, -0.003], [0.02, 0.01, -0.001], [0.0, 0.0, 0.02]]], requires_grad=True)
    hand_depth_loss(pts, nrm, verts).sum().backward()
    g = verts.grad[0]
    assert torch.allclose(g[:2], torch.tensor([[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]))  # descent moves them up (+z)
    assert torch.equal(g[2], torch.zeros(3))  # outside: no pull


def test_outside_hand_costs_nothing() -> None:
    pts, nrm = _plane()
    verts = torch.rand(2, 50, 3) * torch.tensor([0.1, 0.1, 0.02]) + torch.tensor([-0.05, -0.05, 0.001])
    assert torch.equal(hand_depth_loss(pts.expand(2, -1, -1), nrm.expand(2, -1, -1), verts), torch.zeros(2))
