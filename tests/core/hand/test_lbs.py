"""The skinning kernel's fast paths and hand-written backward, against plain autograd and each other."""

from __future__ import annotations

import torch

from c2g_core.hand import HandModel
from c2g_core.hand.lbs import _BlendSkin
from tests.mano_fixtures import dense, make_synthetic_mano


def test_blend_skin_gradcheck() -> None:
    g = torch.Generator().manual_seed(0)
    cols = torch.randn(2, 4, 3, 5, generator=g, dtype=torch.float64, requires_grad=True)
    verts = torch.randn(2, 3, 7, generator=g, dtype=torch.float64, requires_grad=True)
    weights = torch.rand(7, 5, generator=g, dtype=torch.float64)
    assert torch.autograd.gradcheck(_BlendSkin.apply, (cols, verts, weights))


def test_blend_skin_matches_the_formula() -> None:
    g = torch.Generator().manual_seed(1)
    cols = torch.randn(3, 4, 3, 16, generator=g, dtype=torch.float64)
    verts = torch.randn(3, 3, 9, generator=g, dtype=torch.float64)
    weights = torch.rand(9, 16, generator=g, dtype=torch.float64)
    # T_v = Σ_j w_vj [R_j | t_j]; v' = R_v · v + t_v, with cols[b, k, c, j] = A_j[c, k]
    a = cols.permute(0, 3, 2, 1)  # (B, J, 3, 4)
    t = torch.einsum("vj,bjck->bvck", weights, a)
    want = torch.einsum("bvck,bvk->bvc", t[..., :3], verts.transpose(1, 2)) + t[..., 3]
    torch.testing.assert_close(_BlendSkin.apply(cols, verts, weights).transpose(1, 2), want)


def test_mean_shape_and_no_posedirs_fast_paths() -> None:
    d = dense(make_synthetic_mano(seed=5))
    hand = HandModel(d, flat_hand_mean=True).double()
    g = torch.Generator().manual_seed(2)
    go, hp = (torch.randn(3, n, generator=g, dtype=torch.float64) * 0.5 for n in (3, 45))
    torch.testing.assert_close(hand(go, hp).vertices, hand(go, hp, betas=torch.zeros(3, 10).double()).vertices)
    d["posedirs"] = d["posedirs"] * 0.0
    flat = HandModel(d, flat_hand_mean=True).double()
    assert not flat.has_pose_blendshapes
    flat.has_pose_blendshapes = True  # the general path on all-zero blend shapes must agree
    general = flat(go, hp).vertices
    flat.has_pose_blendshapes = False
    torch.testing.assert_close(flat(go, hp).vertices, general)
