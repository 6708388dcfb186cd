"""Which parameter blocks the penetration-aware partial (PAP) optimisation frees: a pure rule.

Blocks, in this order: ``global_orient``, ``transl`` and the five 9-D finger blocks of ``hand_pose``
(thumb, index, middle, ring, pinky; see :mod:`c2g_core.hand.topology`).
"""

from __future__ import annotations

import dataclasses

import torch
from jaxtyping import Bool, Int
from torch import Tensor

from c2g_core.hand.topology import FINGER_PARTS, PALM, PART_NAMES

BLOCK_NAMES: tuple[str, ...] = ("global_orient", "transl", *(PART_NAMES[p] for p in FINGER_PARTS))
NUM_BLOCKS = len(BLOCK_NAMES)


@dataclasses.dataclass(frozen=True)
class SelectionConfig:
    """Thresholds of the part-selection rule (counts of hand vertices inside the object)."""

    skip_min: int = 0
    """Skip refinement (free nothing) when `skip_min < n < skip_max` penetrating vertices in all (0, 0: never)."""
    skip_max: int = 0
    """See `skip_min`; the official code uses 3 ≤ n ≤ 14, i.e. skip_min 2, skip_max 15."""
    palm_min: int = 1
    """Palm vertices inside the object from which every block is freed (the paper: any)."""
    finger_min: int = 1
    """Vertices of one finger inside the object from which that finger's block is freed."""
    all_when_palm_clear: bool = False
    """Free every block when no palm vertex penetrates (the official code's branch; the paper frees the fingers)."""


SELECTION_PRESETS: dict[str, tuple[str, SelectionConfig]] = {
    "paper": ("As the paper states it: palm penetration frees all, finger penetration frees that finger.",
              SelectionConfig()),
    "official": ("The official code's thresholds: skip 3-14 penetrating vertices, palm >= 70 or palm == 0 frees "
                 "all, otherwise fingers with >= 10.",
                 SelectionConfig(skip_min=2, skip_max=15, palm_min=70, finger_min=10, all_when_palm_clear=True)),
}  # fmt: skip


def select_blocks(part_counts: Int[Tensor, "batch 6"], cfg: SelectionConfig) -> Bool[Tensor, "batch 7"]:
    """Decide per grasp which blocks to optimise from the per-part penetrating-vertex counts.

    Args:
        part_counts: number of hand vertices inside the object for each part (palm, thumb, index, middle, ring,
            pinky — the part order of :mod:`c2g_core.hand.topology`).
        cfg: the thresholds.

    Returns:
        (B, 7) mask over :data:`BLOCK_NAMES`.
    """
    total = part_counts.sum(-1)
    palm = part_counts[:, PALM]
    fingers = part_counts[:, list(FINGER_PARTS)]
    free_all = palm >= cfg.palm_min
    if cfg.all_when_palm_clear:
        free_all = free_all | (palm == 0)
    finger_free = fingers >= cfg.finger_min
    mask = torch.cat([free_all[:, None].expand(-1, 2), finger_free | free_all[:, None]], dim=1)
    skip = (total > cfg.skip_min) & (total < cfg.skip_max)
    return mask & ~skip[:, None]


def parameter_masks(blocks: Bool[Tensor, "batch 7"]) -> tuple[Tensor, Tensor, Tensor]:
    """Expand a block mask into element masks for (global_orient (B,3), transl (B,3), hand_pose (B,45))."""
    from c2g_core.hand.topology import finger_pose_slice

    b = blocks.shape[0]
    go = blocks[:, 0:1].expand(b, 3)
    tr = blocks[:, 1:2].expand(b, 3)
    hp = torch.zeros(b, 45, dtype=torch.bool, device=blocks.device)
    for k, part in enumerate(FINGER_PARTS):
        sl = finger_pose_slice(part)
        hp[:, sl] = blocks[:, 2 + k : 3 + k]
    return go, tr, hp
