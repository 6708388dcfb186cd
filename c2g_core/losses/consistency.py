"""Contact consistency loss L_cst = ||C' - C''||² (paper §3.2), per sample."""

from __future__ import annotations

from typing import Literal

from jaxtyping import Bool, Float, Int
from torch import Tensor

from c2g_core.geometry.contact import NOISE_FLOOR, hand_contact_map
from c2g_core.geometry.neighbour_list import NeighbourList


def contact_consistency_loss(
    contact: Float[Tensor, "batch num_points"],
    points: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    vert_ids: Int[Tensor, " num_selected"] | None = None,
    noise_floor: float = NOISE_FLOOR,
    reduction: Literal["sum", "mean"] = "sum",
    fast_search: bool = False,
    search: NeighbourList | None = None,
    maybe_near: Bool[Tensor, "batch num_points"] | None = None,
) -> Float[Tensor, " batch"]:
    """Squared difference between the input map C' and the map C'' the predicted hand induces.

    ``C'' = remove_noise(1 - tanh(100 d), noise_floor)`` with ``d`` the distance (metres) from each object point to
    its nearest selected hand vertex (the contact-prone "prior" vertices in the paper, all vertices if None).

    Args:
        contact: Input contact map C' in ``[0, 1]``.
        points: Object points, object frame, metres.
        hand_verts: Predicted hand vertices, same frame.
        vert_ids: Hand vertex ids to measure against (``HandModel.prior_ids``), or None for all.
        noise_floor: C'' values at or below it are zeroed.
        reduction: Over points: ``"sum"`` (the squared norm of the paper) or ``"mean"``.
        fast_search: Stop the nearest-vertex search at the distance where C'' falls to the noise floor (same
            value and gradient, several times faster when much of the object is far from the hand).
        search: A neighbour list over ``points`` against the selected vertices with that cut-off (the same answer;
            faster when the loss is evaluated again for a hand that moved a little, as in refinement).
        maybe_near: With ``fast_search``: the only points that may be within its cut-off (the others are not
            searched; see :func:`~c2g_core.geometry.contact.compute_contact_map`).

    Returns:
        Per-sample loss.
    """
    c2 = hand_contact_map(points, hand_verts, vert_ids, noise_floor, fast_search, search, maybe_near)
    sq = (contact.float() - c2) ** 2
    return sq.sum(-1) if reduction == "sum" else sq.mean(-1)
