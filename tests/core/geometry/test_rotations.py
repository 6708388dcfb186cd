"""Rotation conversions against scipy, round trips and finite gradients at the identity."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from c2g_core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle


def test_rodrigues_matches_scipy() -> None:
    rng = np.random.default_rng(0)
    aa = rng.normal(size=(200, 3)) * rng.uniform(0, np.pi, (200, 1)) / np.sqrt(3)
    aa[:3] = [[0, 0, 0], [1e-6, 0, 0], [0, 0, np.pi - 1e-9]]
    got = axis_angle_to_matrix(torch.as_tensor(aa)).numpy()
    np.testing.assert_allclose(got, Rotation.from_rotvec(aa).as_matrix(), atol=1e-12)


def test_round_trip_and_identity_gradient() -> None:
    g = torch.Generator().manual_seed(0)
    aa = torch.nn.functional.normalize(torch.randn(100, 3, generator=g, dtype=torch.float64), dim=-1)
    aa = aa * torch.rand(100, 1, generator=g, dtype=torch.float64) * 3.0
    torch.testing.assert_close(matrix_to_axis_angle(axis_angle_to_matrix(aa)), aa, atol=1e-7, rtol=0)
    zero = torch.zeros(1, 3, dtype=torch.float64, requires_grad=True)
    axis_angle_to_matrix(zero).sum().backward()
    assert torch.isfinite(zero.grad).all()
    assert torch.autograd.gradcheck(axis_angle_to_matrix, (aa[:4].clone().requires_grad_(True),))
