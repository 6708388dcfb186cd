"""A rigid frame attached to a contact map, so that a network can predict a hand pose independent of the object's pose.

GraspNet must infer the hand's global rotation and position from a point cloud in arbitrary orientation. Learning
that equivariance from SO(3) augmentation takes far more data and steps than a CPU budget allows. Expressing the
input in a frame built from the object points and the contact map makes the prediction equivariant by construction:
rotate and translate the object with its contact map, and the frame moves with it, so the network sees the same
input and the predicted hand moves with the object.

The frame (columns ``e1, e2, e3`` of ``rot``, origin ``origin``; object frame ``p = rot @ q + origin``):

* ``origin``: the contact-weighted centroid ``c`` of the points (the plain centroid when the map is empty);
* ``e3``: from the object's centroid ``o`` towards ``c`` (the side the hand is on); where ``c`` and ``o`` nearly
  coincide, the least-spread axis of the contact-weighted covariance, oriented towards ``c − o``;
* ``e1``: the main axis of the contact spread in the plane orthogonal to ``e3``, signed so that the contact
  distribution's third moment along it is non-negative;
* ``e2 = e3 × e1``.

All of it is computed without gradient (a pre-processing step), in float64 for the eigen-decomposition.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor

_MIN_APPROACH_M = 1e-3
"""Below this distance between the contact centroid and the object centroid, e3 comes from the covariance."""


class ContactFrame(NamedTuple):
    rot: Float[Tensor, "batch 3 3"]
    """Columns e1, e2, e3 in object coordinates (a proper rotation)."""
    origin: Float[Tensor, "batch 3"]
    """Frame origin in the object frame, metres."""

    def to_local(self, points: Float[Tensor, "batch num_points 3"]) -> Float[Tensor, "batch num_points 3"]:
        """Object-frame points → frame coordinates ``q = rotᵀ (p − origin)``."""
        return (points - self.origin[:, None]) @ self.rot


def _unit(v: Tensor) -> Tensor:
    return v / v.norm(dim=-1, keepdim=True).clamp_min(1e-12)


@torch.no_grad()
def contact_frame(
    points: Float[Tensor, "batch num_points 3"], contact: Float[Tensor, "batch num_points"]
) -> ContactFrame:
    """The frame of each (object cloud, contact map); see the module docstring."""
    p = points.double()
    w = contact.double().clamp_min(0.0)
    total = w.sum(-1, keepdim=True)
    empty = total[:, 0] < 1e-6
    w = torch.where(empty[:, None], torch.ones_like(w), w) / torch.where(empty[:, None], w.shape[1], total)
    o = p.mean(1)
    c = (w[..., None] * p).sum(1)
    d = p - c[:, None]
    cov = torch.einsum("bn,bni,bnj->bij", w, d, d)
    approach = c - o
    far = approach.norm(dim=-1) > _MIN_APPROACH_M
    _, vecs = torch.linalg.eigh(cov)  # ascending eigenvalues
    least = vecs[..., 0]
    least = torch.where(((least * approach).sum(-1) < 0)[:, None], -least, least)
    e3 = _unit(torch.where(far[:, None], approach, least))
    proj = torch.eye(3, dtype=p.dtype, device=p.device) - e3[:, :, None] * e3[:, None, :]
    _, pvecs = torch.linalg.eigh(proj @ cov @ proj)
    e1 = pvecs[..., 2] - (pvecs[..., 2] * e3).sum(-1, keepdim=True) * e3
    # Contact spread only along e3 (or a single point): any direction orthogonal to e3 will do.
    helper = torch.where((e3[:, :1].abs() < 0.9), torch.tensor([1.0, 0, 0], dtype=p.dtype, device=p.device),
                         torch.tensor([0, 1.0, 0], dtype=p.dtype, device=p.device))  # fmt: skip
    e1 = torch.where((e1.norm(dim=-1) < 1e-6)[:, None], torch.cross(e3, helper, dim=-1), e1)
    e1 = _unit(e1)
    skew = (w * (d @ e1[..., None])[..., 0] ** 3).sum(-1)
    e1 = torch.where((skew < 0)[:, None], -e1, e1)
    e2 = torch.cross(e3, e1, dim=-1)
    rot = torch.stack([e1, e2, e3], dim=-1)
    return ContactFrame(rot.to(points.dtype), c.to(points.dtype))
