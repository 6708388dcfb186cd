"""The PAP part-selection rule, every branch, for both presets."""

from __future__ import annotations

import torch

from c2g_core.hand.topology import FINGER_PARTS, finger_pose_slice
from c2g_core.refine import BLOCK_NAMES, SELECTION_PRESETS, parameter_masks, select_blocks

PAPER = SELECTION_PRESETS["paper"][1]
OFFICIAL = SELECTION_PRESETS["official"][1]


def counts(palm=0, thumb=0, index=0, middle=0, ring=0, pinky=0) -> torch.Tensor:
    return torch.tensor([[palm, thumb, index, middle, ring, pinky]])


def names(mask: torch.Tensor) -> set[str]:
    return {n for n, m in zip(BLOCK_NAMES, mask[0].tolist()) if m}


def test_paper_rule() -> None:
    assert names(select_blocks(counts(), PAPER)) == set()  # nothing penetrates: nothing to refine
    assert names(select_blocks(counts(index=4, thumb=1), PAPER)) == {"index", "thumb"}  # fingers only
    assert names(select_blocks(counts(palm=1, index=3), PAPER)) == set(BLOCK_NAMES)  # palm frees everything


def test_official_rule() -> None:
    # No penetration at all (palm == 0): the official code optimises everything.
    assert names(select_blocks(counts(), OFFICIAL)) == set(BLOCK_NAMES)
    # 3..14 penetrating vertices: skipped.
    assert names(select_blocks(counts(palm=5, index=5), OFFICIAL)) == set()
    assert names(select_blocks(counts(index=3), OFFICIAL)) == set()
    # Finger-only penetration (palm == 0, n >= 15): everything.
    assert names(select_blocks(counts(index=20), OFFICIAL)) == set(BLOCK_NAMES)
    # 1..69 palm vertices: only fingers with >= 10.
    assert names(select_blocks(counts(palm=10, index=12, middle=9), OFFICIAL)) == {"index"}
    # ... and none qualifies: skip.
    assert names(select_blocks(counts(palm=10, index=9, middle=9), OFFICIAL)) == set()
    # palm >= 70: everything.
    assert names(select_blocks(counts(palm=70), OFFICIAL)) == set(BLOCK_NAMES)
    # Exactly 2 penetrating vertices is below the skip window; palm == 0 so everything.
    assert names(select_blocks(counts(index=2), OFFICIAL)) == set(BLOCK_NAMES)


def test_batched_rule_is_per_grasp() -> None:
    c = torch.cat([counts(), counts(index=4), counts(palm=2)])
    m = select_blocks(c, PAPER)
    assert m.shape == (3, len(BLOCK_NAMES))
    assert m[0].sum() == 0 and m[1].sum() == 1 and m[2].all()


def test_parameter_masks_cover_the_finger_blocks() -> None:
    for k, part in enumerate(FINGER_PARTS):
        blocks = torch.zeros(1, 7, dtype=torch.bool)
        blocks[0, 2 + k] = True
        go, tr, hp = parameter_masks(blocks)
        assert not go.any() and not tr.any()
        expected = torch.zeros(45, dtype=torch.bool)
        expected[finger_pose_slice(part)] = True
        assert torch.equal(hp[0], expected)
