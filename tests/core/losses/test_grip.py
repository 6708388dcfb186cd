"""The grip loss: balanced contacts score 0, one-sided or no contact 1, and its gradient balances them."""

from __future__ import annotations

import math

import pytest
import torch

from c2g_core.losses.grip import grip_loss


def _sphere(n: int = 2000, radius: float = 0.03) -> tuple[torch.Tensor, torch.Tensor]:
    """Fibonacci points on a sphere and their outward normals, (1, n, 3) each."""
    i = torch.arange(n, dtype=torch.float64) + 0.5
    z = 1 - 2 * i / n
    phi = math.pi * (1 + 5**0.5) * i
    r = (1 - z**2).sqrt()
    normals = torch.stack([r * phi.cos(), r * phi.sin(), z], -1).float()
    return (radius * normals)[None], normals[None]


def _probe(direction: list[float], radius: float = 0.03, gap: float = 0.001) -> torch.Tensor:
    """A small 'fingertip' (4 vertices) just outside the sphere along ``direction``."""
    d = torch.tensor(direction, dtype=torch.float32)
    d = d / d.norm()
    centre = d * (radius + gap)
    offsets = 0.001 * torch.tensor([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
    return centre + offsets


def test_opposing_contacts_balance_and_one_sided_contact_does_not() -> None:
    points, normals = _sphere()
    two = torch.cat([_probe([0, 0, 1]), _probe([0, 0, -1])])[None]
    one = _probe([0, 0, 1])[None]
    three = torch.cat([_probe([1, 0, 0]), _probe([-0.5, 0.866, 0]), _probe([-0.5, -0.866, 0])])[None]
    e_two, e_one, e_three = (float(grip_loss(points, normals, h)[0]) for h in (two, one, three))
    assert e_two < 0.02 and e_three < 0.02
    assert e_one > 0.7  # one contact patch on a sphere: its normals nearly all point one way


def test_no_contact_scores_one_not_zero() -> None:
    points, normals = _sphere()
    far = _probe([0, 0, 1], gap=0.05)[None]  # 5 cm away: past the noise floor
    assert float(grip_loss(points, normals, far)[0]) == pytest.approx(1.0)


def test_batch_and_vertex_ids() -> None:
    points, normals = _sphere()
    hand = torch.cat([_probe([0, 0, 1]), _probe([0, 0, -1])])
    batch = grip_loss(points.expand(2, -1, -1), normals.expand(2, -1, -1), torch.stack([hand, hand.flip(0)]))
    assert batch.shape == (2,) and torch.allclose(batch[0], batch[1], atol=1e-6)
    only_top = grip_loss(points, normals, hand[None], vert_ids=torch.arange(4))  # the bottom patch left out
    assert float(only_top[0]) > 0.7


def test_fast_search_gives_the_same_value_and_gradient() -> None:
    points, normals = _sphere()
    hand = torch.cat([_probe([0, 0, 1]), _probe([0.3, 0, -1])])[None].requires_grad_(True)
    slow = grip_loss(points, normals, hand)
    (g_slow,) = torch.autograd.grad(slow.sum(), hand)
    fast = grip_loss(points, normals, hand, fast_search=True)
    (g_fast,) = torch.autograd.grad(fast.sum(), hand)
    assert torch.allclose(slow, fast, atol=1e-6) and torch.allclose(g_slow, g_fast, atol=1e-6)


def test_descending_the_loss_moves_a_second_finger_opposite_the_first() -> None:
    """Fingertip A fixed on top; fingertip B starts on the side and slides (on the sphere) towards the bottom."""
    points, normals = _sphere()
    top = _probe([0, 0, 1])
    angle = torch.tensor(0.2, requires_grad=True)  # B's elevation below the equator, radians
    opt = torch.optim.Adam([angle], lr=0.05)
    start = None
    for _ in range(60):
        d = torch.stack([angle.cos(), torch.zeros(()), -angle.sin()])
        tip = d * 0.031 + 0.001 * torch.tensor([[1.0, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0]])
        loss = grip_loss(points, normals, torch.cat([top, tip])[None])[0]
        start = float(loss.detach()) if start is None else start
        opt.zero_grad()
        loss.backward()
        opt.step()
    assert float(loss.detach()) < 0.2 * start
    assert float(angle.detach()) > 1.2  # close to straight below (π/2)
