"""Contact rate: the share of grasps touching the object (GraspTTA's definition).

A grasp is in contact iff any hand vertex is inside the object or within ``threshold_m`` (5 mm) of
its surface, i.e. iff the smallest signed distance (negative inside; exact distance,
winding-number sign) of its vertices is at most ``threshold_m``.
"""

from __future__ import annotations

import numpy as np
import torch
from jaxtyping import Bool, Float

from c2g_core.geometry.distance import signed_distance
from c2g_core.metrics.arrays import MeshLike, as_float64, mesh_arrays

CONTACT_THRESHOLD_M = 0.005
"""GraspTTA's contact tolerance, metres."""


def min_signed_distance(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
) -> Float[np.ndarray, " num_grasps"]:
    """Return each hand's smallest vertex signed distance to the object, metres (negative inside).

    Args:
        obj: The object in the object frame, metres (watertight for meaningful signs).
        hand_verts: Posed hand vertices in the object frame, metres.

    Returns:
        The minimum over vertices of the signed distance, per grasp.
    """
    vertices, faces = mesh_arrays(obj)
    hv = as_float64(hand_verts)
    if hv.shape[0] == 0:
        return np.zeros(0)
    sdf, _, _ = signed_distance(hv.reshape(-1, 3), vertices, faces)
    return np.asarray(sdf, dtype=np.float64).reshape(hv.shape[:-1]).min(axis=-1)


def grasps_in_contact(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    threshold_m: float = CONTACT_THRESHOLD_M,
) -> Bool[np.ndarray, " num_grasps"]:
    """Flag the grasps with a hand vertex inside the object or within ``threshold_m`` of it.

    Args:
        obj: The object, metres.
        hand_verts: Posed hand vertices in the object frame, metres.
        threshold_m: Contact tolerance, metres.

    Returns:
        True where the grasp is in contact.
    """
    return min_signed_distance(obj, hand_verts) <= threshold_m


def contact_rate(
    obj: MeshLike,
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    threshold_m: float = CONTACT_THRESHOLD_M,
) -> float:
    """Return the contact rate CR: the percentage of grasps in contact (0 for no grasps).

    Args:
        obj: The object, metres.
        hand_verts: Posed hand vertices in the object frame, metres.
        threshold_m: Contact tolerance, metres.

    Returns:
        CR in percent.
    """
    flags = grasps_in_contact(obj, hand_verts, threshold_m)
    return 100.0 * float(flags.mean()) if flags.size else 0.0
