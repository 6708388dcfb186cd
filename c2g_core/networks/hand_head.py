"""Shared pieces of the hand-predicting networks: 6-D rotations → hand mesh, and the hand-as-data base class."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from typing import NamedTuple

import torch
from jaxtyping import Float
from torch import Tensor, nn

from c2g_core.geometry.rotations import axis_angle_to_matrix, matrix_to_axis_angle, rot6d_to_matrix
from c2g_core.hand.model import HandModel
from c2g_core.networks.contact_frame import ContactFrame
from c2g_core.structs import HandParams

NUM_JOINTS = 16
IDENTITY_ROT6D = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0)


@contextlib.contextmanager
def full_precision(device: torch.device) -> Iterator[None]:
    """Disable autocast (geometry, the hand layer and the losses always run in float32)."""
    with torch.autocast(device_type=device.type, enabled=False):
        yield


class HandPrediction(NamedTuple):
    """A predicted batch of hands in the object frame."""

    params: HandParams
    """Axis-angle parameters; `hand_pose` is the absolute articulation (pose the hand with
    `hand.forward_rotmats(rotmats, transl=...)` or `hand(g, hand.hand_pose_from_full(p), transl=...)`)."""
    rotmats: Float[Tensor, "batch 16 3 3"]
    """Local joint rotations, root first (MANO order)."""
    vertices: Float[Tensor, "batch num_verts 3"]
    """Posed vertices, metres."""
    joints: Float[Tensor, "batch 16 3"]
    """Posed joint positions, metres."""


def params_to_rotmats(global_orient: Float[Tensor, "batch 3"], hand_pose: Float[Tensor, "batch 45"]) -> Tensor:
    """Absolute axis-angle (3 + 45) → local joint rotations ``(batch, 16, 3, 3)``."""
    b = global_orient.shape[0]
    aa = torch.cat([global_orient, hand_pose], dim=-1).reshape(b, NUM_JOINTS, 3)
    return axis_angle_to_matrix(aa.float())


def hand_from_rot6d(
    hand: HandModel, rot6d: Float[Tensor, "batch 96"], transl: Float[Tensor, "batch 3"],
    frame: ContactFrame | None = None,
) -> HandPrediction:
    """Decode 16 Gram–Schmidt 6-D rotations and a translation through the hand layer (float32, no autocast).

    With a ``frame``, the global rotation and the translation are in that frame's coordinates and are mapped to
    the object frame: ``R_g = rot · R_g'`` and ``transl = rot (J0 + transl') + origin − J0`` (J0: the rest wrist).
    """
    b = rot6d.shape[0]
    with full_precision(rot6d.device):
        rotmats = rot6d_to_matrix(rot6d.float().reshape(b, NUM_JOINTS, 6))
        transl = transl.float()
        if frame is not None:
            fr = frame.rot.float()
            rotmats = torch.cat([(fr @ rotmats[:, 0])[:, None], rotmats[:, 1:]], dim=1)
            j0 = hand.rest_wrist.to(transl)
            transl = ((fr @ (j0 + transl)[..., None])[..., 0] + frame.origin.float()) - j0
        out = hand.forward_rotmats(rotmats, transl=transl)
        aa = matrix_to_axis_angle(rotmats)  # (B, 16, 3)
    params = HandParams(global_orient=aa[:, 0], hand_pose=aa[:, 1:].reshape(b, 45), transl=transl)
    return HandPrediction(params=params, rotmats=rotmats, vertices=out.vertices, joints=out.joints)


def init_rot6d_head(linear: nn.Linear, num_joints: int = NUM_JOINTS) -> None:
    """Make a ``→ 96`` output layer start near identity rotations (small weights, identity bias)."""
    nn.init.normal_(linear.weight, std=1e-3)
    with torch.no_grad():
        linear.bias.copy_(torch.tensor(IDENTITY_ROT6D).repeat(num_joints))


class HandConditionedModule(nn.Module):
    """Base for networks that use a :class:`HandModel` as data.

    The hand is *not* a registered submodule: its buffers are not in ``state_dict()`` (checkpoints hold only the
    network) and DDP does not broadcast them. It follows the network's device on ``.to()``, but keeps its dtype.
    """

    hand: HandModel

    def __init__(self, hand: HandModel) -> None:
        super().__init__()
        self.__dict__["hand"] = hand

    def _apply(self, fn, recurse=True):  # type: ignore[override]
        out = super()._apply(fn, recurse)
        ref = next(self.parameters(), None)
        if ref is not None and self.hand.v_template.device != ref.device:
            self.hand.to(ref.device)
        return out

    def param_groups(self) -> list[dict]:
        """Parameter groups for the optimiser (one group; the trainer sets lr and weight decay)."""
        return [{"name": "all", "params": [p for p in self.parameters() if p.requires_grad]}]
