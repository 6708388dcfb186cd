"""SdfGrid: trilinear query vs a naive loop, gradcheck, axis order, outside/scale, mug accuracy."""

from __future__ import annotations

import numpy as np
import pytest
import torch
import trimesh

from c2g_core.geometry import SdfGrid, build_sdf_grid, load_object, signed_distance_exact


def _random_grid(res: tuple[int, int, int] = (4, 5, 6)) -> SdfGrid:
    gen = torch.Generator().manual_seed(5)
    return SdfGrid(
        values=torch.randn(*res, generator=gen, dtype=torch.float64),
        bbox_min=torch.tensor([-0.1, 0.0, 0.2], dtype=torch.float64),
        bbox_max=torch.tensor([0.1, 0.3, 0.25], dtype=torch.float64),
    )


def _naive_trilinear(grid: SdfGrid, p: torch.Tensor) -> torch.Tensor:
    res = torch.tensor(grid.resolution, dtype=p.dtype)
    lo, hi = grid.bbox_min, grid.bbox_max
    q = torch.minimum(torch.maximum(p, lo), hi)
    out = (p - q).norm()
    f = (q - lo) / (hi - lo) * (res - 1)
    i0 = torch.clamp(f.detach().floor().long(), max=res.long() - 2)
    t = f - i0
    total = p.new_zeros(())
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                w = (t[0] if dx else 1 - t[0]) * (t[1] if dy else 1 - t[1]) * (t[2] if dz else 1 - t[2])
                total = total + w * grid.values[i0[0] + dx, i0[1] + dy, i0[2] + dz]
    return total + out


def _points(n: int = 12) -> torch.Tensor:
    gen = torch.Generator().manual_seed(6)
    lo = torch.tensor([-0.12, -0.02, 0.19], dtype=torch.float64)
    hi = torch.tensor([0.12, 0.32, 0.26], dtype=torch.float64)
    return lo + (hi - lo) * torch.rand(2, n, 3, generator=gen, dtype=torch.float64)  # some outside


def test_query_matches_naive_trilinear_forward_and_backward() -> None:
    grid = _random_grid()
    pts = _points().requires_grad_()
    fast = grid.query(pts)
    (g_fast,) = torch.autograd.grad(fast.sum(), pts)
    slow = torch.stack([torch.stack([_naive_trilinear(grid, p) for p in pts[b]]) for b in range(2)])
    (g_slow,) = torch.autograd.grad(slow.sum(), pts)
    torch.testing.assert_close(fast, slow)
    torch.testing.assert_close(g_fast, g_slow)


def test_query_gradcheck_float64() -> None:
    grid = _random_grid()
    pts = _points(6).requires_grad_()
    assert torch.autograd.gradcheck(grid.query, (pts,), eps=1e-7, atol=1e-5)
    scale = torch.tensor([[1.3], [0.8]], dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(grid.query, (pts, scale), eps=1e-7, atol=1e-5)


def test_axis_order_with_a_linear_field() -> None:
    # A linear field is reproduced exactly by trilinear interpolation; distinct axis weights and
    # an anisotropic box catch any x/y/z (D/H/W) mix-up.
    lo, hi, res = np.array([-0.1, 0.0, 0.2]), np.array([0.1, 0.3, 0.25]), (7, 9, 11)
    axes = [np.linspace(lo[d], hi[d], res[d]) for d in range(3)]
    X, Y, Z = np.meshgrid(*axes, indexing="ij")
    grid = SdfGrid(
        values=torch.from_numpy(X + 2 * Y + 3 * Z),
        bbox_min=torch.from_numpy(lo),
        bbox_max=torch.from_numpy(hi),
    )
    gen = torch.Generator().manual_seed(7)
    p = torch.from_numpy(lo) + torch.from_numpy(hi - lo) * torch.rand(3, 50, 3, generator=gen, dtype=torch.float64)
    torch.testing.assert_close(grid.query(p), p[..., 0] + 2 * p[..., 1] + 3 * p[..., 2])
    # Outside: value at the clamped point plus the distance to the box.
    q = torch.tensor([[0.3, 0.1, 0.22]], dtype=torch.float64)
    torch.testing.assert_close(grid.query(q), torch.tensor([0.1 + 0.2 + 0.66 + 0.2], dtype=torch.float64))
    torch.testing.assert_close(grid.spacing, torch.from_numpy((hi - lo) / (np.array(res) - 1)))


@pytest.fixture(scope="module")
def mug_grid():
    obj = load_object("mug")
    return obj, build_sdf_grid(obj, resolution=64, padding=0.03)


def test_mug_grid_matches_trimesh(mug_grid) -> None:
    obj, grid = mug_grid
    rng = np.random.default_rng(0)
    lo, hi = obj.vertices.min(0) - 0.03, obj.vertices.max(0) + 0.03
    pts = rng.uniform(lo, hi, (2000, 3))
    # Add points close to the surface, where errors matter most.
    near = obj.points[:1000].astype(np.float64) + rng.normal(0.0, 0.004, (1000, 3))
    pts = np.concatenate([pts, near])
    ref = -trimesh.proximity.signed_distance(obj.trimesh(), pts)  # trimesh: positive inside
    sdf = grid.query(torch.from_numpy(pts)[None]).numpy()[0]
    far = np.abs(ref) >= 0.002
    assert far.sum() > 1500
    assert (np.sign(sdf[far]) == np.sign(ref[far])).mean() >= 0.99
    assert np.abs(sdf - ref).max() < 0.002
    exact = signed_distance_exact(pts, obj.vertices, obj.faces)
    assert np.abs(exact - ref).max() < 5e-4
    assert grid.values.dtype == torch.float32 and grid.resolution == (64, 64, 64)


def test_scale_and_batch_shapes_on_sphere() -> None:
    obj = load_object("sphere")  # radius 3 cm
    grid = build_sdf_grid(obj, resolution=32, padding=0.03)
    dirs = torch.nn.functional.normalize(torch.randn(2, 40, 3, generator=torch.Generator().manual_seed(8)), dim=-1)
    at_5cm = 0.05 * dirs
    torch.testing.assert_close(grid.query(at_5cm), torch.full((2, 40), 0.02), atol=1.5e-3, rtol=0)
    scale = torch.tensor([[2.0], [1.0]])  # radius 6 cm for batch 0
    torch.testing.assert_close(grid.query(at_5cm, scale)[0], torch.full((40,), -0.01), atol=2e-3, rtol=0)
    assert grid.query(at_5cm[0, :7]).shape == (7,)
    assert grid.to(dtype=torch.float64).query(at_5cm.double()).dtype == torch.float64


def test_disk_cache_round_trip(tmp_path) -> None:
    obj = load_object("cube")
    a = build_sdf_grid(obj, resolution=12, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("*.npz"))) == 1
    b = build_sdf_grid(obj, resolution=12, cache_dir=tmp_path)
    assert torch.equal(a.values, b.values) and torch.equal(a.bbox_min, b.bbox_min)
    c = build_sdf_grid(obj, resolution=13, cache_dir=tmp_path)
    assert c.resolution == (13, 13, 13) and len(list(tmp_path.glob("*.npz"))) == 2
