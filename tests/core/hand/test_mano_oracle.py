"""Oracle: c2g's hand layer against smplx.MANO on the same synthetic MANO data."""

from __future__ import annotations

import os

import numpy as np
import pytest
import torch

from c2g_core.hand import HandModel, load_mano
from tests.mano_fixtures import dense, make_synthetic_mano, write_chumpy_style_pickle

smplx = pytest.importorskip("smplx", reason="smplx is a test-only oracle (pip install -e '.[dev]')") \
    if os.environ.get("CI") != "true" else __import__("smplx")


@pytest.mark.parametrize("use_pca", [False, True])
@pytest.mark.parametrize("flat_hand_mean", [False, True])
def test_matches_smplx(tmp_path, use_pca: bool, flat_hand_mean: bool) -> None:
    d = make_synthetic_mano(seed=3)
    pkl = tmp_path / "MANO_RIGHT.pkl"
    write_chumpy_style_pickle(d, pkl)
    ncomps = 12 if use_pca else 45
    ours = load_mano(pkl, flat_hand_mean=flat_hand_mean, use_pca=use_pca, num_pca_comps=ncomps).double()
    ref = smplx.MANO(
        model_path=str(tmp_path), data_struct=smplx.utils.Struct(**dense(d)), use_pca=use_pca,
        num_pca_comps=ncomps, flat_hand_mean=flat_hand_mean, batch_size=5, is_rhand=True, dtype=torch.float64,
    )  # fmt: skip
    g = torch.Generator().manual_seed(int(use_pca) * 2 + int(flat_hand_mean))
    go = torch.randn(5, 3, generator=g, dtype=torch.float64) * 0.8
    hp = torch.randn(5, ncomps, generator=g, dtype=torch.float64) * (1.0 if use_pca else 0.5)
    betas = torch.randn(5, 10, generator=g, dtype=torch.float64)
    transl = torch.randn(5, 3, generator=g, dtype=torch.float64) * 0.1
    out = ours(go, hp, betas=betas, transl=transl)
    r = ref(global_orient=go, hand_pose=hp, betas=betas, transl=transl)
    assert out.vertices.shape == (5, 778, 3)
    torch.testing.assert_close(out.vertices, r.vertices, atol=1e-5, rtol=0)
    torch.testing.assert_close(out.joints, r.joints, atol=1e-5, rtol=0)


def test_gradients_match_smplx(tmp_path) -> None:
    """The hand-written skinning backward gives smplx's gradients for every input."""
    d = dense(make_synthetic_mano(seed=4))
    ours = HandModel(d, flat_hand_mean=True).double()
    ref = smplx.MANO(model_path=str(tmp_path), data_struct=smplx.utils.Struct(**d), use_pca=False,
                     flat_hand_mean=True, batch_size=4, is_rhand=True, dtype=torch.float64)  # fmt: skip
    g = torch.Generator().manual_seed(7)
    inputs = [torch.randn(4, n, generator=g, dtype=torch.float64) * 0.6 for n in (3, 45, 10, 3)]
    weight = torch.randn(4, 778, 3, generator=g, dtype=torch.float64)

    def grads(forward) -> list[torch.Tensor]:
        xs = [x.clone().requires_grad_(True) for x in inputs]
        (forward(*xs) * weight).sum().backward()
        return [x.grad for x in xs]

    got = grads(lambda go, hp, b, t: ours(go, hp, betas=b, transl=t).vertices)
    want = grads(lambda go, hp, b, t: ref(global_orient=go, hand_pose=hp, betas=b, transl=t).vertices)
    for a, b in zip(got, want, strict=True):
        torch.testing.assert_close(a, b, atol=1e-8, rtol=1e-6)


def test_zero_pose_is_template() -> None:
    d = dense(make_synthetic_mano(seed=1))
    hand = HandModel(d, flat_hand_mean=True).double()
    out = hand(torch.zeros(2, 3, dtype=torch.float64), torch.zeros(2, 45, dtype=torch.float64))
    np.testing.assert_allclose(out.vertices[0].numpy(), d["v_template"], atol=1e-7)
    np.testing.assert_allclose(out.joints[0].numpy(), d["J_regressor"] @ d["v_template"], atol=1e-7)


def test_pca_equals_axis_angle() -> None:
    d = dense(make_synthetic_mano(seed=2))
    pca = HandModel(d, flat_hand_mean=False, use_pca=True, num_pca_comps=6).double()
    aa = HandModel(d, flat_hand_mean=False).double()
    c = torch.randn(3, 6, dtype=torch.float64)
    go = torch.randn(3, 3, dtype=torch.float64)
    v_pca = pca(go, c).vertices
    v_aa = aa(go, c @ torch.as_tensor(d["hands_components"][:6])).vertices
    torch.testing.assert_close(v_pca, v_aa, atol=1e-6, rtol=0)
    torch.testing.assert_close(pca.hand_pose_from_full(pca.full_hand_pose(c)), c, atol=1e-6, rtol=0)
