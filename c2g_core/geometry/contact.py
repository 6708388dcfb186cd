"""Contact maps from hand–object distances (the paper's normalised distance, 1 − tanh(100 d)).

Contact2Grasp's "normalised distance" contact: with ``d`` the distance from an object point to its
nearest hand vertex, ``C = 1 - 2 (sigmoid(2 d_cm) - 0.5) = 1 - tanh(d_cm)``, ``d_cm = 100 d``.
So ``d = 0`` gives 1, 1 cm gives 0.238, 2 cm gives 0.036 and 3 cm gives 0.005.
"""

from __future__ import annotations

import math

import torch
from jaxtyping import Bool, Float, Int
from torch import Tensor

from c2g_core.geometry.neighbour_list import NeighbourList
from c2g_core.geometry.nn import DEFAULT_MAX_BLOCK, nearest_points

NOISE_FLOOR = 0.05
"""Contact values at or below this are zeroed by ``remove_noise`` (distance >= 1.83 cm)."""
BINARY_THRESHOLD = 0.4
"""The ContactCVAE trainer's binarisation threshold (distance <= 0.693 cm)."""


def contact_from_distance(dists: Float[Tensor, "*batch"]) -> Float[Tensor, "*batch"]:
    """Map distances in metres to contact values ``1 - tanh(100 * d)`` in ``(0, 1]``.

    Args:
        dists: Unsigned distances, metres.

    Returns:
        Contact values, 1 at zero distance.
    """
    return 1.0 - torch.tanh(100.0 * dists)


def remove_noise(contact: Float[Tensor, "*batch"], floor: float = NOISE_FLOOR) -> Float[Tensor, "*batch"]:
    """Zero contact values ``<= floor`` (the paper's ``remove_noise``).

    Args:
        contact: Contact values in ``[0, 1]``.
        floor: Values at or below it become 0.

    Returns:
        The filtered contact values (gradient passes where the value is kept).
    """
    return torch.where(contact > floor, contact, torch.zeros_like(contact))


def binarize_contact(contact: Float[Tensor, "*batch"], thr: float = BINARY_THRESHOLD) -> Bool[Tensor, "*batch"]:
    """Binarise contact values as ``contact >= thr``.

    Args:
        contact: Contact values in ``[0, 1]``.
        thr: Threshold; 0.4 (the trainer's targets) means distance <= 0.693 cm.

    Returns:
        Boolean contact mask.
    """
    return contact >= thr


def compute_contact_map(
    points: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    vert_ids: Int[Tensor, " num_selected"] | None = None,
    max_block: int = DEFAULT_MAX_BLOCK,
    cutoff_m: float | None = None,
    search: NeighbourList | None = None,
    maybe_near: Bool[Tensor, "batch num_points"] | None = None,
) -> Float[Tensor, "batch num_points"]:
    """Compute the contact value of each object point from its nearest hand vertex.

    Args:
        points: Object points in the object frame, metres.
        hand_verts: Hand vertices in the same frame, metres.
        vert_ids: Optional subset of hand vertex ids to measure against (e.g. the contact-prior
            vertices); all vertices when None.
        max_block: Memory bound of the nearest-neighbour search (see ``nearest_points``).
        cutoff_m: Points farther than this from the hand get contact exactly 0 (a faster search); e.g.
            :func:`contact_cutoff`, past which :func:`remove_noise` zeroes the value anyway.
        search: A neighbour list over ``points`` against the selected vertices (same answer, faster for a hand that
            moved a little since the last call); its cut-off replaces ``cutoff_m``.
        maybe_near: With ``cutoff_m``: the points that may be within it; the others get contact 0 without a
            search (e.g. the points whose nearest vertex of all the hand's is beyond it, when ``vert_ids`` selects
            a subset).

    Returns:
        ``1 - tanh(100 d)`` per object point, differentiable w.r.t. points and hand vertices.
    """
    ref = hand_verts if vert_ids is None else hand_verts.index_select(1, vert_ids.reshape(-1))
    if search is not None:
        return contact_from_distance(search.nearest(ref).dists)
    near = nearest_points(points, ref, max_block=max_block, max_distance=cutoff_m, query_mask=maybe_near)
    return contact_from_distance(near.dists)


def contact_cutoff(floor: float = NOISE_FLOOR) -> float:
    """Distance (metres) from which ``remove_noise(contact_from_distance(d), floor)`` is 0 (1.83 cm for 0.05).

    Padded by 2 µm so that float32 rounding near the threshold cannot keep a value the cut-off drops.
    """
    return math.atanh(1.0 - floor) / 100.0 + 2e-6


def hand_contact_map(
    points: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    vert_ids: Int[Tensor, " num_selected"] | None = None,
    noise_floor: float = NOISE_FLOOR,
    fast_search: bool = False,
    search: NeighbourList | None = None,
    maybe_near: Bool[Tensor, "batch num_points"] | None = None,
) -> Float[Tensor, "batch num_points"]:
    """The map C'' a hand induces: :func:`compute_contact_map` (float32) with values ``<= noise_floor`` zeroed.

    ``fast_search`` stops the nearest-vertex search at :func:`contact_cutoff` (same value and gradient, several
    times faster when much of the object is far from the hand); ``search``, a neighbour list with that cut-off
    (see :func:`compute_contact_map`), answers the same faster again; ``maybe_near`` (with ``fast_search``) limits
    the search to the points that may be within the cut-off.
    """
    if maybe_near is not None and not fast_search:
        raise ValueError("hand_contact_map: maybe_near needs fast_search (it names the points within its cut-off)")
    cutoff = contact_cutoff(noise_floor) if fast_search else None
    c = compute_contact_map(points.float(), hand_verts.float(), vert_ids, cutoff_m=cutoff, search=search,
                            maybe_near=maybe_near)  # fmt: skip
    return remove_noise(c, noise_floor)
