import torch

from c2g_core.networks.hand_head import params_to_rotmats
from c2g_core.structs import GraspSample
from c2g_core.train.augment import (
    AugmentConfig,
    augment_batch,
    random_rotations,
    thin_contact,
    transform_grasps,
    wrist_position,
)
from tests.core.shared_hand import cached_default_hand


def _posed_batch(hand, b=4, n=30):
    g = torch.Generator().manual_seed(3)
    go = torch.randn(b, 3, generator=g)
    hp = torch.randn(b, 45, generator=g) * 0.3
    t = torch.randn(b, 3, generator=g) * 0.1
    verts = hand.forward_rotmats(params_to_rotmats(go, hp), transl=t).vertices
    pts = torch.randn(b, n, 3, generator=g) * 0.05
    nrm = torch.nn.functional.normalize(torch.randn(b, n, 3, generator=g), dim=-1)
    return GraspSample(pts, nrm, torch.rand(b, n, generator=g), go, hp, t, verts)


def test_augmented_parameters_repose_to_the_moved_hand():
    hand = cached_default_hand()
    batch = _posed_batch(hand)
    rot = random_rotations(4, 180.0, torch.Generator().manual_seed(0))
    shift = torch.tensor([[0.01, -0.01, 0.005]]).expand(4, 3)
    moved = transform_grasps(batch, rot, shift, wrist_position(hand))
    reposed = hand.forward_rotmats(params_to_rotmats(moved.global_orient, moved.hand_pose), transl=moved.transl)
    expected = batch.hand_verts @ rot.transpose(1, 2) + shift[:, None]
    assert torch.allclose(reposed.vertices, expected, atol=2e-6)
    assert torch.allclose(moved.hand_verts, expected, atol=1e-7)
    assert torch.allclose(moved.points, batch.points @ rot.transpose(1, 2) + shift[:, None])
    assert torch.allclose(moved.normals.norm(dim=-1), torch.ones(4, 30), atol=1e-6)
    assert torch.equal(moved.hand_pose, batch.hand_pose) and torch.equal(moved.contact, batch.contact)


def test_random_rotations_are_rotations_and_bounded():
    r = random_rotations(64, 180.0, torch.Generator().manual_seed(1))
    assert torch.allclose(r @ r.transpose(1, 2), torch.eye(3).expand(64, 3, 3), atol=1e-5)
    assert torch.allclose(torch.linalg.det(r), torch.ones(64), atol=1e-5)
    small = random_rotations(64, 10.0, torch.Generator().manual_seed(1))
    cos = (small.diagonal(dim1=1, dim2=2).sum(-1) - 1) / 2
    assert bool((torch.rad2deg(torch.acos(cos.clamp(-1, 1))) <= 10.0 + 1e-3).all())


def test_augment_batch_is_seeded_and_translation_bounded():
    hand = cached_default_hand()
    batch = _posed_batch(hand)
    cfg = AugmentConfig(rotation_deg=0.0, translation=0.01)
    a = augment_batch(batch, wrist_position(hand), cfg, torch.Generator().manual_seed(5))
    b = augment_batch(batch, wrist_position(hand), cfg, torch.Generator().manual_seed(5))
    assert torch.equal(a.points, b.points)
    delta = a.points - batch.points
    assert float(delta.abs().max()) <= 0.01 + 1e-6
    assert augment_batch(batch, wrist_position(hand), AugmentConfig(enabled=False)) is batch


def test_thinning_keeps_the_highest_share_of_the_contact_points():
    contact = torch.tensor([
        [0.9, 0.1, 0.6, 0.8, 0.5, 0.0, 0.7, 0.3],  # 5 points >= 0.5
        [0.2, 0.1, 0.0, 0.4, 0.3, 0.0, 0.1, 0.3],  # none: unchanged
        [1.0, 1.0, 1.0, 0.2, 0.0, 0.0, 0.0, 0.0],  # a tie at the cut keeps all three
    ])  # fmt: skip
    out = thin_contact(contact, torch.tensor([0.4, 0.4, 0.4]))
    assert torch.equal(out[0], contact[0] * torch.tensor([1.0, 0, 0, 1, 0, 0, 0, 0]))  # round(0.4 * 5) = 2 highest
    assert torch.equal(out[1], contact[1])
    assert torch.equal(out[2], contact[2] * (contact[2] >= 1.0))
    assert torch.equal(thin_contact(contact, torch.ones(3)), contact * ((contact >= 0.5) | (contact[:, :1] < 0.5)))
    assert int((thin_contact(contact, torch.full((3,), 0.01))[0] > 0).sum()) == 1  # at least one point
