import torch

from c2g_core.losses import part_touch_loss
from c2g_core.losses.touch import part_gaps


def _plane(n: int = 21) -> tuple[torch.Tensor, torch.Tensor]:
    """Points on z = 0 over a 10 cm square (5 mm apart), normals +z."""
    g = torch.linspace(-0.05, 0.05, n)
    xy = torch.stack(torch.meshgrid(g, g, indexing="ij"), -1).reshape(-1, 2)
    pts = torch.cat([xy, torch.zeros(len(xy), 1)], -1)
    return pts[None], torch.tensor([0.0, 0.0, 1.0]).expand_as(pts)[None]


# three parts of two vertices each
PARTS = torch.tensor([0, 0, 1, 1, 2, 2])


def test_gaps_are_each_parts_least_signed_distance() -> None:
    pts, nrm = _plane()
    verts = torch.tensor([[[0.0, 0.0, 0.004], [0.01, 0.0, 0.007],  # part 0: 4 mm above
                           [0.0, 0.01, -0.003], [0.0, 0.02, 0.002],  # part 1: 3 mm inside
                           [0.0, 0.0, 0.5], [0.01, 0.0, 0.6]]])  # part 2: past the cut-off  # fmt: skip
    gaps = part_gaps(pts, nrm, verts, PARTS, 3)
    assert torch.allclose(gaps, torch.tensor([[0.004, -0.003, 0.03]]), atol=1e-7)


def test_only_the_parts_touching_in_the_target_are_pulled_and_only_as_close_as_the_target() -> None:
    pts, nrm = _plane()
    target = torch.tensor([[[0.0, 0.0, 0.001], [0.0, 0.0, 0.02],  # part 0 touches, 1 mm above
                            [0.0, 0.01, 0.0], [0.0, 0.0, 0.03],  # part 1 touches
                            [0.0, 0.0, 0.01], [0.0, 0.0, 0.02]]])  # part 2 does not (1 cm away)  # fmt: skip
    pred = torch.tensor([[[0.0, 0.0, 0.005], [0.0, 0.01, 0.009],  # part 0: 5 mm gap
                          [0.0, 0.01, -0.002], [0.0, 0.0, 0.01],  # part 1: inside, no gap
                          [0.0, 0.0, 0.015], [0.0, 0.0, 0.02]]], requires_grad=True)  # part 2: not asked  # fmt: skip
    loss = part_touch_loss(pts, nrm, pred, target, PARTS, 3)
    assert torch.allclose(loss, torch.tensor([0.004]), atol=1e-7)  # 5 mm against the target's 1 mm
    loss.sum().backward()
    g = pred.grad[0]
    assert torch.allclose(g[0], torch.tensor([0.0, 0.0, 1.0]))  # descent moves part 0's nearest vertex down
    assert torch.equal(g[1:], torch.zeros(5, 3))


def test_a_hand_touching_where_the_target_does_costs_nothing() -> None:
    pts, nrm = _plane()
    verts = torch.tensor([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.02], [0.01, 0.0, -0.001], [0.0, 0.0, 0.02],
                           [0.0, 0.0, 0.0015], [0.0, 0.0, 0.02]]])  # fmt: skip
    assert torch.equal(part_touch_loss(pts, nrm, verts, verts, PARTS, 3), torch.zeros(1))
