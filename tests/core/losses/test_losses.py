import math

import pytest
import torch

from c2g_core.geometry.rotations import axis_angle_to_matrix
from c2g_core.losses import (
    contact_bce_loss,
    contact_consistency_loss,
    contact_dice_loss,
    geodesic_rotation_loss,
    joint_limit_loss,
    kl_to_standard_normal,
    penetration_loss,
    penetration_loss_from_interior,
    total_loss,
    translation_loss,
    vertex_loss,
)
from tests.core.shared_hand import cached_default_hand


def test_bce_binarises_the_target_at_0_4():
    logits = torch.tensor([[0.0, 0.0]])
    # target 0.45 -> 1, 0.3 -> 0; both predictions are 0.5 -> each point costs log 2
    assert torch.allclose(contact_bce_loss(logits, torch.tensor([[0.45, 0.3]])), torch.tensor([math.log(2)]))
    confident = torch.tensor([[20.0, -20.0]])
    assert float(contact_bce_loss(confident, torch.tensor([[0.45, 0.3]]))) < 1e-6
    assert float(contact_bce_loss(confident, torch.tensor([[0.3, 0.45]]))) > 10


def test_dice_paper_form():
    y = torch.tensor([[0.9, 0.8, 0.0, 0.1]])  # binarised: 1 1 0 0
    assert float(contact_dice_loss(torch.tensor([[1.0, 1.0, 0.0, 0.0]]), y)) == pytest.approx(0.0, abs=1e-6)
    assert float(contact_dice_loss(torch.tensor([[0.0, 0.0, 1.0, 1.0]]), y)) == pytest.approx(1.0, abs=1e-6)
    # half right: 2*1 / (2 + 1) -> 1 - 2/3
    assert float(contact_dice_loss(torch.tensor([[1.0, 0.0, 0.0, 0.0]]), y)) == pytest.approx(1 / 3, abs=1e-6)
    # both empty: no loss
    assert float(contact_dice_loss(torch.zeros(1, 4), torch.zeros(1, 4))) == pytest.approx(0.0, abs=1e-6)


def test_dice_code_form_has_no_factor_two():
    y = torch.tensor([[1.0, 1.0, 0.0, 0.0]])
    perfect = contact_dice_loss(y.clone(), y, form="code")
    assert float(perfect) == pytest.approx(1 - (2 + 1e-3) / (4 + 1e-3), abs=1e-6)  # ≈ 0.5
    soft = torch.tensor([[0.5, 0.5, 0.0, 0.0]])
    assert float(contact_dice_loss(soft, y, form="code")) == pytest.approx(1 - (1 + 1e-3) / (0.5 + 2 + 1e-3), abs=1e-6)


def test_per_sample_values():
    y = torch.tensor([[1.0, 0.0], [1.0, 0.0]])
    p = torch.tensor([[1.0, 0.0], [0.0, 1.0]])
    d = contact_dice_loss(p, y)
    assert d.shape == (2,) and float(d[0]) < 1e-6 and float(d[1]) == pytest.approx(1.0)


def test_kl():
    assert torch.allclose(kl_to_standard_normal(torch.zeros(2, 4), torch.ones(2, 4)), torch.zeros(2))
    mu, std = torch.tensor([[1.0, 0.0]]), torch.tensor([[1.0, 2.0]])
    expected = 0.5 * (1.0) + 0.5 * (4.0 - 1.0 - 2 * math.log(2.0))
    assert float(kl_to_standard_normal(mu, std)) == pytest.approx(expected, rel=1e-6)


def test_vertex_and_translation_losses():
    a = torch.zeros(1, 2, 3)
    b = torch.tensor([[[3.0, 4.0, 0.0], [0.0, 0.0, 1.0]]])
    assert float(vertex_loss(b, a)) == pytest.approx(3.0)  # (5 + 1) / 2
    assert float(vertex_loss(b, a, "mse")) == pytest.approx((25 + 1) / 6)
    assert float(translation_loss(torch.tensor([[0.01, -0.02, 0.0]]), torch.zeros(1, 3))) == pytest.approx(0.01)


def test_geodesic_loss_over_joints():
    eye = torch.eye(3).expand(1, 16, 3, 3)
    rot = eye.clone()
    rot[0, 3] = axis_angle_to_matrix(torch.tensor([0.0, 0.0, 0.8]))
    assert float(geodesic_rotation_loss(rot, eye)) == pytest.approx(0.8 / 16, abs=2e-3)  # + the acos clamp floor
    assert float(geodesic_rotation_loss(eye, eye)) == pytest.approx(0.0, abs=2e-3)  # acos clamp


def test_penetration_from_interior_forms():
    d = torch.tensor([[0.01, 0.02, 0.5], [0.3, 0.3, 0.3]])
    inside = torch.tensor([[True, True, False], [False, False, False]])
    assert torch.allclose(penetration_loss_from_interior(d, inside), torch.tensor([0.015, 0.0]))
    assert torch.allclose(penetration_loss_from_interior(d, inside, "code"), torch.tensor([0.0005, 0.0]))


def test_penetration_of_a_box_hand():
    # A unit-cube "hand" (closed, outward faces): points inside penetrate, points outside do not.
    v = torch.tensor([[x, y, z] for x in (0.0, 1.0) for y in (0.0, 1.0) for z in (0.0, 1.0)])
    f = torch.tensor([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])  # fmt: skip
    pts = torch.tensor([[[0.9, 0.9, 0.9], [1.2, 1.2, 1.2]]])
    loss = penetration_loss(pts, v[None], f)
    assert float(loss) == pytest.approx(math.sqrt(3) * 0.1, rel=1e-4)
    assert float(penetration_loss(pts[:, 1:], v[None], f)) == 0.0


def test_consistency_loss():
    verts = torch.tensor([[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]])
    pts = torch.tensor([[[0.0, 0.0, 0.005], [0.0, 0.0, 0.5]]])
    c2 = torch.tensor([1 - math.tanh(0.5), 0.0])  # far point is below the 0.05 noise floor
    assert float(contact_consistency_loss(c2[None], pts, verts)) == pytest.approx(0.0, abs=1e-10)
    cp = torch.tensor([[1.0, 0.5]])
    expected = (1 - float(c2[0])) ** 2 + 0.25
    assert float(contact_consistency_loss(cp, pts, verts)) == pytest.approx(expected, rel=1e-5)
    assert float(contact_consistency_loss(cp, pts, verts, reduction="mean")) == pytest.approx(expected / 2, rel=1e-5)
    # Measured only to the selected vertices: vertex 1 is 1 m away from both points.
    assert float(contact_consistency_loss(cp, pts, verts, torch.tensor([1]))) == pytest.approx(1.25, rel=1e-5)


def test_joint_limit_loss_zero_at_rest_positive_when_bent_backwards():
    hand = cached_default_hand()
    assert float(joint_limit_loss(hand, torch.zeros(1, 45))) == pytest.approx(0.0, abs=1e-8)
    assert float(joint_limit_loss(hand, torch.full((1, 45), 3.0))) > 0.0


def test_total_loss():
    terms = {"a": torch.tensor([1.0, 3.0]), "b": torch.tensor(4.0)}
    loss, logs = total_loss(terms, {"a": 0.5, "b": 0.0})
    assert float(loss) == pytest.approx(1.0)
    assert float(logs["a"]) == 2.0 and float(logs["b"]) == 4.0 and float(logs["total"]) == 1.0
    with pytest.raises(KeyError):
        total_loss(terms, {"a": 1.0})
    with pytest.raises(KeyError):
        total_loss(terms, {"a": 1.0, "b": 1.0, "c": 1.0})


def test_consistency_fast_search_is_exact() -> None:
    gen = torch.Generator().manual_seed(5)
    points = torch.rand(3, 2500, 3, generator=gen) * 0.12
    verts = (torch.rand(3, 200, 3, generator=gen) * 0.12).requires_grad_(True)
    contact = torch.rand(3, 2500, generator=gen)
    exact = contact_consistency_loss(contact, points, verts)
    fast = contact_consistency_loss(contact, points, verts, fast_search=True)
    torch.testing.assert_close(fast, exact)
    g_exact, g_fast = (torch.autograd.grad(v.sum(), verts)[0] for v in (exact, fast))
    torch.testing.assert_close(g_fast, g_exact)
