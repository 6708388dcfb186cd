"""The contact frame and GraspNet in it: a proper rotation, and predictions that move with the object."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from c2g_core.geometry import compute_contact_map, load_object
from c2g_core.networks import GraspNet
from c2g_core.networks.contact_frame import contact_frame
from c2g_core.train.augment import random_rotations
from c2g_core.train.presets import GRASP_MODELS
from tests.core.shared_hand import cached_default_hand


def _scene():
    obj = load_object("mug", num_points=512)
    points = torch.tensor(obj.points)[None].expand(3, -1, -1).contiguous()
    # three made-up contact maps: around three different surface points
    centres = points[0, [0, 100, 300]]
    contact = compute_contact_map(points, centres[:, None, :] + 0.0) ** 0.05  # broad blobs in [0, 1]
    return points, contact


def test_frame_is_a_proper_rotation_at_the_contact_centroid() -> None:
    points, contact = _scene()
    frame = contact_frame(points, contact)
    eye = torch.eye(3).expand(3, -1, -1)
    torch.testing.assert_close(frame.rot.transpose(1, 2) @ frame.rot, eye, atol=1e-5, rtol=0)
    torch.testing.assert_close(torch.linalg.det(frame.rot), torch.ones(3), atol=1e-5, rtol=0)
    w = contact / contact.sum(-1, keepdim=True)
    torch.testing.assert_close(frame.origin, (w[..., None] * points).sum(1), atol=1e-6, rtol=0)
    # e3 points from the object centroid towards the contact
    assert ((frame.origin - points.mean(1)) * frame.rot[..., 2]).sum(-1).min() > 0


@pytest.mark.parametrize("hypotheses", [1, 3])
def test_frame_and_graspnet_are_equivariant(hypotheses: int) -> None:
    points, contact = _scene()
    rot = random_rotations(3, 180.0, torch.Generator().manual_seed(0))
    shift = torch.tensor([[0.01, -0.02, 0.03]]).expand(3, -1)
    moved = points @ rot.transpose(1, 2) + shift[:, None]
    f0, f1 = contact_frame(points, contact), contact_frame(moved, contact)
    torch.testing.assert_close(f1.rot, rot @ f0.rot, atol=1e-4, rtol=0)
    torch.testing.assert_close(f0.to_local(points), f1.to_local(moved), atol=1e-5, rtol=0)

    cfg = dataclasses.replace(GRASP_MODELS["smoke"], frame="contact", hypotheses=hypotheses)
    net = GraspNet(cfg, cached_default_hand()).eval()
    with torch.no_grad():
        a, b = net(points, contact), net(moved, contact)
    torch.testing.assert_close(b.vertices, a.vertices @ rot.transpose(1, 2) + shift[:, None], atol=1e-4, rtol=0)
    torch.testing.assert_close(b.params.hand_pose, a.params.hand_pose, atol=1e-4, rtol=0)
    # the object-frame network is not equivariant (what the frame buys)
    plain = GraspNet(GRASP_MODELS["smoke"], cached_default_hand()).eval()
    with torch.no_grad():
        pa, pb = plain(points, contact), plain(moved, contact)
    assert (pb.vertices - (pa.vertices @ rot.transpose(1, 2) + shift[:, None])).abs().max() > 1e-2


def test_empty_contact_map_gives_a_finite_frame() -> None:
    points, contact = _scene()
    frame = contact_frame(points, torch.zeros_like(contact))
    assert torch.isfinite(frame.rot).all() and torch.isfinite(frame.origin).all()
    torch.testing.assert_close(torch.linalg.det(frame.rot), torch.ones(3), atol=1e-5, rtol=0)
