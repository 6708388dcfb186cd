import dataclasses

import pytest
import torch

from c2g_core.networks.pointnet import PointNetEncoder, PointNetEncoderConfig

SMALL = PointNetEncoderConfig(in_channels=3, widths=(8, 16, 32), tnet_widths=(8, 16), tnet_fc_widths=(16,),
                              feature_transform=True)  # fmt: skip


@pytest.mark.parametrize("batch", [2, 5])
@pytest.mark.parametrize("num_points", [7, 130])
@pytest.mark.parametrize("tnets", [True, False])
def test_shapes_any_batch_and_point_count(batch, num_points, tnets):
    cfg = dataclasses.replace(SMALL, in_channels=4, input_transform=tnets, feature_transform=tnets)
    enc = PointNetEncoder(cfg)
    out = enc(torch.randn(batch, num_points, 4))
    assert out.local.shape == (batch, num_points, 8)
    assert out.global_feat.shape == (batch, 32)
    assert (out.input_transform is not None) == tnets
    if tnets:
        assert out.input_transform.shape == (batch, 3, 3) and out.feature_transform.shape == (batch, 8, 8)


def test_batch_of_one_in_eval_and_paper_widths():
    enc = PointNetEncoder(PointNetEncoderConfig(in_channels=3, feature_transform=True)).eval()
    out = enc(torch.randn(1, 50, 3))
    assert out.local.shape == (1, 50, 64) and out.global_feat.shape == (1, 1024)


def test_tnets_start_at_identity():
    enc = PointNetEncoder(SMALL)
    out = enc(torch.randn(3, 20, 3))
    assert torch.allclose(out.input_transform, torch.eye(3).expand(3, 3, 3))
    assert torch.allclose(out.feature_transform, torch.eye(8).expand(3, 8, 8))


def test_extra_channels_bypass_the_input_transform():
    enc = PointNetEncoder(dataclasses.replace(SMALL, in_channels=4, feature_transform=False)).eval()
    rot = torch.tensor([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    seen = {}
    enc.stn.forward = lambda xyz: (seen.setdefault("stn_in", xyz), rot.expand(xyz.shape[0], 3, 3))[1]
    first = enc.first.forward
    enc.first.forward = lambda x: (seen.setdefault("mlp_in", x), first(x))[1]
    x = torch.randn(2, 9, 4)
    enc(x)
    assert seen["stn_in"].shape[-1] == 3
    assert torch.allclose(seen["mlp_in"][..., :3], x[..., :3] @ rot)
    assert torch.equal(seen["mlp_in"][..., 3], x[..., 3])


def test_global_feature_is_permutation_invariant():
    enc = PointNetEncoder(SMALL).eval()
    x = torch.randn(2, 40, 3)
    perm = torch.randperm(40)
    a, b = enc(x), enc(x[:, perm])
    assert torch.allclose(a.global_feat, b.global_feat, atol=1e-5)
    assert torch.allclose(a.local[:, perm], b.local, atol=1e-5)


def test_wrong_channel_count_is_an_error():
    with pytest.raises(ValueError):
        PointNetEncoder(SMALL)(torch.randn(2, 5, 4))
