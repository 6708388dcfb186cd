"""Grip loss: how far the contacts a hand makes are from balancing each other (not in the paper).

A static hand holds an object (in the evaluation's simulation, whichever way gravity points) when the forces its
contacts can push with balance: for every contact pushing one way there is one pushing back. With ``w_i`` the
contact value the hand induces at object point ``i`` (the paper's C'', ``1 - tanh(100 d)`` past the noise floor) and
``n_i`` the object's outward normal there, the loss is the normalised squared resultant of unit normal pushes,

    E = (‖Σ_i w_i n_i‖² + ε²) / ((Σ_i w_i)² + ε²),

the force part of the force-closure relaxation of Liu et al. (2021) over soft contacts. It is 0 when the contacts
cancel, 1 when they all push one way (a hand on one side of the object, or no contact at all: ``ε`` makes an empty
hand score 1, not 0). Its gradient moves hand vertices towards object points whose normals oppose the current
resultant, and away from the others.

On the shipped pipeline's test hands E separates hands that stay put in the simulation (SD ≤ 2 cm) from hands that
slip with an AUC of 0.88–0.91 (0.78–0.79 on val; ``tools/grip_separation.py``). Minimising it in the refinement
did not raise GSR on val, but ranking hands by penetration volume and then by it did (README, "Refinement
settings").
"""

from __future__ import annotations

from jaxtyping import Float, Int
from torch import Tensor

from c2g_core.geometry.contact import NOISE_FLOOR, hand_contact_map

EMPTY_CONTACT = 1.0
"""ε of the loss, in contact-value units (one fully touching point)."""


def grip_loss(
    points: Float[Tensor, "batch num_points 3"],
    normals: Float[Tensor, "batch num_points 3"],
    hand_verts: Float[Tensor, "batch num_verts 3"],
    vert_ids: Int[Tensor, " num_selected"] | None = None,
    noise_floor: float = NOISE_FLOOR,
    fast_search: bool = False,
) -> Float[Tensor, " batch"]:
    """Normalised resultant of the contacts' unit normal pushes, in ``[0, 1]`` (0: balanced).

    Args:
        points: Object points, object frame, metres.
        normals: Their outward unit normals.
        hand_verts: Hand vertices, same frame.
        vert_ids: Hand vertex ids that make contact (``HandModel.prior_ids``), or None for all.
        noise_floor: Contact values at or below it count as no contact.
        fast_search: Stop the nearest-vertex search where the contact falls to the noise floor (same value and
            gradient, faster).

    Returns:
        Per-sample loss.
    """
    w = hand_contact_map(points, hand_verts, vert_ids, noise_floor, fast_search)
    force = (w[..., None] * normals.float()).sum(-2)  # (B, 3)
    eps2 = EMPTY_CONTACT**2
    return (force.square().sum(-1) + eps2) / (w.sum(-1).square() + eps2)
