import dataclasses

import pytest
import torch

from c2g_core.geometry.rotations import geodesic_angle
from c2g_core.losses import part_touch_loss
from c2g_core.networks.graspnet import GraspNet
from c2g_core.networks.hand_head import params_to_rotmats
from c2g_core.networks.param2mesh import Param2Mesh
from c2g_core.structs import GraspSample
from c2g_core.train.presets import GRASP_MODELS, PARAM2MESH_MODELS
from tests.core.shared_hand import cached_default_hand


def _batch(hand, b, n):
    torch.manual_seed(1)
    go, hp, t = torch.randn(b, 3) * 0.5, torch.randn(b, 45) * 0.2, torch.randn(b, 3) * 0.05
    verts = hand.forward_rotmats(params_to_rotmats(go, hp), transl=t).vertices
    return GraspSample(torch.randn(b, n, 3) * 0.05, torch.randn(b, n, 3), torch.rand(b, n), go, hp, t, verts)


@pytest.mark.parametrize(("batch", "num_points"), [(2, 32), (5, 77)])
def test_graspnet_shapes_and_consistent_outputs(batch, num_points):
    hand = cached_default_hand()
    net = GraspNet(GRASP_MODELS["smoke"], hand)
    pred = net(torch.randn(batch, num_points, 3) * 0.05, torch.rand(batch, num_points))
    assert pred.vertices.shape == (batch, hand.num_verts, 3) and pred.rotmats.shape == (batch, 16, 3, 3)
    assert pred.params.hand_pose.shape == (batch, 45) and pred.params.global_orient.shape == (batch, 3)
    # The axis-angle parameters re-pose to the same mesh.
    p = pred.params
    again = hand(p.global_orient, hand.hand_pose_from_full(p.hand_pose), transl=p.transl).vertices
    assert torch.allclose(again, pred.vertices, atol=1e-5)
    # Starts near the identity pose.
    assert float(geodesic_angle(pred.rotmats.detach(), torch.eye(3).expand_as(pred.rotmats)).max()) < 0.1


def test_hand_is_data_not_state():
    hand = cached_default_hand()
    net = GraspNet(GRASP_MODELS["smoke"], hand)
    keys = list(net.state_dict())
    assert not any(k.startswith("hand") or "v_template" in k for k in keys)
    assert "hand" not in dict(net.named_modules())
    net.to("cpu")
    assert net.hand is hand


def test_graspnet_loss_dict_backward():
    hand = cached_default_hand()
    net = GraspNet(GRASP_MODELS["smoke"], hand)
    batch = _batch(hand, 3, 64)
    terms = net.loss_dict(batch)
    assert set(terms) == set(net.loss_weights())
    assert all(v.shape == (3,) and bool(torch.isfinite(v).all()) for v in terms.values())
    sum(v.mean() for v in terms.values()).backward()
    assert all(p.grad is not None for p in net.parameters())
    assert set(net.eval().metrics_dict(batch)) >= {"vertex_err_cm", "touch_rate", "penetration_cm"}


def test_grip_term_only_when_weighted():
    hand = cached_default_hand()
    base = GRASP_MODELS["smoke"]
    batch = _batch(hand, 3, 64)
    batch = batch._replace(points=batch.points * 0 + hand.v_template.mean(0) + 0.01 * torch.nn.functional.normalize(
        batch.normals, dim=-1), normals=torch.nn.functional.normalize(batch.normals, dim=-1))  # points near the hand
    assert "grip" not in GraspNet(base, hand).loss_dict(batch)
    net = GraspNet(dataclasses.replace(base, weights=dataclasses.replace(base.weights, grip=0.5)), hand)
    terms = net.loss_dict(batch)
    assert set(terms) == set(net.loss_weights()) and "grip" in terms
    assert terms["grip"].shape == (3,) and bool(((terms["grip"] >= 0) & (terms["grip"] <= 1)).all())
    terms["grip"].sum().backward()
    assert net.transl_head.weight.grad is not None and float(net.transl_head.weight.grad.abs().sum()) > 0


def test_hand_depth_term_only_when_weighted():
    hand = cached_default_hand()
    base = GRASP_MODELS["smoke"]
    batch = _batch(hand, 3, 64)
    normals = torch.nn.functional.normalize(batch.normals, dim=-1)
    # object points just around the template hand's centre: some vertices of any predicted hand are inside
    batch = batch._replace(points=hand.v_template.mean(0) + 0.02 * normals, normals=normals)
    assert "hand_depth" not in GraspNet(base, hand).loss_dict(batch)
    net = GraspNet(dataclasses.replace(base, weights=dataclasses.replace(base.weights, hand_depth=1.0)), hand)
    terms = net.loss_dict(batch)
    assert set(terms) == set(net.loss_weights()) and "hand_depth" in terms
    assert terms["hand_depth"].shape == (3,) and bool((terms["hand_depth"] >= 0).all())
    terms["hand_depth"].sum().backward()
    assert net.transl_head.weight.grad is not None and float(net.transl_head.weight.grad.abs().sum()) > 0



def test_touch_term_only_when_weighted_and_measured_against_the_gt_hand():
    hand = cached_default_hand()
    base = GRASP_MODELS["smoke"]
    near = hand.v_template[::25]  # object points around the template hand: the prediction's parts are in reach
    batch = _batch(hand, 3, len(near))
    normals = torch.nn.functional.normalize(batch.normals, dim=-1)
    batch = batch._replace(points=near + 0.06 * batch.points, normals=normals)
    assert "touch" not in GraspNet(base, hand).loss_dict(batch)
    net = GraspNet(dataclasses.replace(base, weights=dataclasses.replace(base.weights, touch=1.0)), hand).eval()
    terms = net.loss_dict(batch)
    assert set(terms) == set(net.loss_weights()) and "touch" in terms
    assert terms["touch"].shape == (3,) and bool((terms["touch"] >= 0).all())
    with torch.no_grad():
        pred = net(batch.points, batch.contact).vertices
    args = (batch.points, batch.normals, pred)
    torch.testing.assert_close(terms["touch"], part_touch_loss(*args, batch.hand_verts, hand.parts, 6))
    # a GT hand where the prediction is asks for nothing
    assert torch.equal(net.loss_dict(batch._replace(hand_verts=pred))["touch"], torch.zeros(3))


def _multi(hypotheses: int, relax: float = 0.05) -> GraspNet:
    cfg = dataclasses.replace(GRASP_MODELS["smoke"], hypotheses=hypotheses, wta_relax=relax)
    torch.manual_seed(0)
    net = GraspNet(cfg, cached_default_hand())
    with torch.no_grad():  # spread the hypotheses apart, as training would
        net.rot_head.bias.add_(0.3 * torch.randn_like(net.rot_head.bias))
        net.transl_head.bias.add_(0.03 * torch.randn_like(net.transl_head.bias))
    return net


def test_one_hypothesis_keeps_the_paper_head():
    net = GraspNet(GRASP_MODELS["smoke"], cached_default_hand())
    assert net.rot_head.out_features == 96 and net.transl_head.out_features == 3
    with pytest.raises(ValueError, match="hypotheses"):
        GraspNet(dataclasses.replace(GRASP_MODELS["smoke"], hypotheses=0), cached_default_hand())


def test_forward_returns_the_best_scoring_hypothesis():
    net = _multi(4).eval()
    batch = _batch(net.hand, 3, 64)
    with torch.no_grad():
        every = net.forward_all(batch.points, batch.contact)
        scores = net.hypothesis_scores(batch.points, batch.contact, every)
        pred = net(batch.points, batch.contact)
    assert every.vertices.shape == (12, net.hand.num_verts, 3) and scores.shape == (3, 4)
    best = scores.argmin(1)
    assert len(set(best.tolist())) > 1 or scores.std(1).min() > 0  # the hypotheses differ
    expect = every.vertices.reshape(3, 4, -1, 3)[torch.arange(3), best]
    torch.testing.assert_close(pred.vertices, expect, atol=0, rtol=0)


def test_winner_takes_all_trains_only_the_winner():
    net = _multi(3, relax=0.0).eval()  # eval: batch norm with a single sample
    batch = _batch(net.hand, 1, 64)
    every = net.forward_all(batch.points, batch.contact)
    vertex = (every.vertices - batch.hand_verts).norm(dim=-1).mean(-1).detach()  # the "l2" form, per hypothesis
    terms = net.loss_dict(batch)
    assert float(terms["vertex"][0].detach()) in [pytest.approx(float(v), abs=1e-6) for v in vertex]
    terms["vertex"].sum().backward()
    grad = net.transl_head.weight.grad.reshape(3, 3, -1).abs().sum((1, 2))
    assert int((grad > 0).sum()) == 1  # only the winner learns from this sample
    relaxed = _multi(3, relax=0.05).eval()
    relaxed.loss_dict(batch)["vertex"].sum().backward()
    assert bool((relaxed.transl_head.weight.grad.reshape(3, 3, -1).abs().sum((1, 2)) > 0).all())


@pytest.mark.parametrize(("batch", "num_points"), [(2, 40), (4, 90)])
def test_param2mesh_shapes_and_backward(batch, num_points):
    hand = cached_default_hand()
    net = Param2Mesh(PARAM2MESH_MODELS["smoke"], hand)
    b = _batch(hand, batch, num_points)
    out = net(b.points, params_to_rotmats(b.global_orient, b.hand_pose), b.transl)
    assert out.hand.vertices.shape == (batch, hand.num_verts, 3) and out.mu.shape == (batch, 8)
    smp = net.eval().sample(b.points, 3, torch.Generator().manual_seed(0))
    assert smp.vertices.shape == (batch * 3, hand.num_verts, 3)
    net.train()
    terms = net.loss_dict(b)
    assert set(terms) == {"vertex", "transl", "pose", "kl"} == set(net.loss_weights())
    sum(v.mean() for v in terms.values()).backward()
    assert all(p.grad is not None for p in net.parameters())
