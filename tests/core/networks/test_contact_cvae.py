import pytest
import torch

from c2g_core.networks.contact_cvae import ConditionFeatures, ContactCVAE
from c2g_core.structs import GraspSample
from c2g_core.train.presets import CONTACT_MODELS


def _model():
    torch.manual_seed(0)
    return ContactCVAE(CONTACT_MODELS["smoke"])


@pytest.mark.parametrize(("batch", "num_points"), [(2, 16), (3, 101), (6, 256)])
def test_shapes(batch, num_points):
    m = _model()
    pts, c = torch.randn(batch, num_points, 3) * 0.05, torch.rand(batch, num_points)
    mu, std = m.encode(pts, c)
    assert mu.shape == std.shape == (batch, 8) and bool((std > 0).all())
    out = m(pts, c)
    assert out.contact.shape == (batch, num_points) and bool(((out.contact >= 0) & (out.contact <= 1)).all())
    assert m.decode(pts, mu).shape == (batch, num_points)
    assert m.sample(pts, 4).shape == (batch, 4, num_points)


def test_cached_condition_decodes_identically_and_sampling_is_seeded():
    m = _model().eval()
    pts = torch.randn(2, 64, 3) * 0.05
    z = torch.randn(2, 8)
    cond = m.condition(pts)
    assert isinstance(cond, ConditionFeatures)
    assert torch.allclose(m.decode(cond, z), m.decode(pts, z), atol=1e-6)
    a = m.sample(cond, 3, torch.Generator().manual_seed(1))
    b = m.sample(pts, 3, torch.Generator().manual_seed(1))
    assert torch.allclose(a, b, atol=1e-6)
    assert not torch.allclose(a[:, 0], a[:, 1])
    # z ~ N(0, τ² I): τ scales the same draw; τ = 0 decodes z = 0 for every sample
    g = torch.Generator().manual_seed(1)
    hot = m.sample(cond, 3, g, temperature=2.0)
    z2 = 2.0 * torch.randn(6, 8, generator=torch.Generator().manual_seed(1))
    rep = ConditionFeatures(cond.local.repeat_interleave(3, 0), cond.global_feat.repeat_interleave(3, 0))
    assert torch.allclose(hot, m.decode(rep, z2).reshape(2, 3, -1), atol=1e-6)
    cold = m.sample(cond, 3, temperature=0.0)
    assert torch.allclose(cold, m.decode(cond, torch.zeros(2, 8))[:, None].expand_as(cold), atol=1e-6)


def test_decoder_split_first_layer_equals_a_linear_on_the_concatenation():
    m = _model().eval()
    pts, z = torch.randn(2, 10, 3), torch.randn(2, 8)
    cond = m.condition(pts)
    d = m.decoder
    feat = torch.cat([cond.global_feat[:, None].expand(-1, 10, -1), cond.local, z[:, None].expand(-1, 10, -1)], -1)
    w = torch.cat([d.object_in.weight[:, : cond.global_feat.shape[1]], d.local_in.weight,
                   d.object_in.weight[:, cond.global_feat.shape[1]:]], dim=1)  # fmt: skip
    ref = feat @ w.T + d.local_in.bias
    got = d.local_in(cond.local) + d.object_in(torch.cat([cond.global_feat, z], -1))[:, None]
    assert torch.allclose(ref, got, atol=1e-5)


def test_loss_dict_backward_and_metrics():
    m = _model()
    b, n = 3, 50
    batch = GraspSample(torch.randn(b, n, 3) * 0.05, torch.randn(b, n, 3), torch.rand(b, n), torch.zeros(b, 3),
                        torch.zeros(b, 45), torch.zeros(b, 3), torch.zeros(b, 5, 3))  # fmt: skip
    terms = m.loss_dict(batch)
    assert set(terms) == set(m.loss_weights()) == {"bce", "dice", "kl"}
    assert all(v.shape == (b,) for v in terms.values())
    sum(v.mean() for v in terms.values()).backward()
    assert all(p.grad is not None for p in m.parameters())
    metrics = m.eval().metrics_dict(batch)
    assert set(metrics) == {"rec_dice", "rec_iou", "sample_dice", "sample_iou"}
