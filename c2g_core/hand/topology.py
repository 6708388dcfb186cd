"""Hand topology and conventions, stated once for every hand model in c2g.

* Right hand. Metres. MANO's canonical frame: fingers point to −x, the thumb side is +z (pinky −z), the palm
  faces −y. Finger flexion is a positive rotation about +z (tips move toward −y).
* 16 joints in MANO order: 0 wrist (root, ``global_orient``); 1–3 index MCP/PIP/DIP; 4–6 middle; 7–9 pinky;
  10–12 ring; 13–15 thumb CMC/MCP/IP. Parents ``[-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14]``.
* Each joint's rotation is axis-angle in its parent's frame; at rest all joint frames are aligned with the wrist.
* ``hand_pose`` (45) = 15 joints × 3 in joint order, so the 9-D finger blocks are index 0:9, middle 9:18,
  pinky 18:27, ring 27:36, thumb 36:45 (Contact2Grasp's ``pose_decompose``).
* Parts (per-vertex labels): 0 palm, 1 thumb, 2 index, 3 middle, 4 ring, 5 pinky.
* Tips are listed thumb, index, middle, ring, pinky. Keypoints (21) are the 16 joints followed by the 5 tips.
"""

from __future__ import annotations

import numpy as np

from c2g_core.geometry.repair import boundary_loops

NUM_JOINTS = 16
NUM_POSE_JOINTS = 15
PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 0, 4, 5, 0, 7, 8, 0, 10, 11, 0, 13, 14)
JOINT_NAMES: tuple[str, ...] = (
    "wrist",
    "index_mcp", "index_pip", "index_dip",
    "middle_mcp", "middle_pip", "middle_dip",
    "pinky_mcp", "pinky_pip", "pinky_dip",
    "ring_mcp", "ring_pip", "ring_dip",
    "thumb_cmc", "thumb_mcp", "thumb_ip",
)  # fmt: skip

PART_NAMES: tuple[str, ...] = ("palm", "thumb", "index", "middle", "ring", "pinky")
PALM, THUMB, INDEX, MIDDLE, RING, PINKY = range(6)
FINGER_PARTS: tuple[int, ...] = (THUMB, INDEX, MIDDLE, RING, PINKY)

# Joints of each finger part, proximal to distal.
PART_JOINTS: dict[int, tuple[int, int, int]] = {
    INDEX: (1, 2, 3),
    MIDDLE: (4, 5, 6),
    PINKY: (7, 8, 9),
    RING: (10, 11, 12),
    THUMB: (13, 14, 15),
}
JOINT_PART: tuple[int, ...] = tuple(
    [PALM] + [next(p for p, js in PART_JOINTS.items() if j in js) for j in range(1, NUM_JOINTS)]
)

TIP_ORDER: tuple[int, ...] = FINGER_PARTS  # thumb, index, middle, ring, pinky


def finger_pose_slice(part: int) -> slice:
    """Return the slice of the 45-D ``hand_pose`` that holds ``part``'s three joints."""
    first = PART_JOINTS[part][0]
    return slice(3 * (first - 1), 3 * (first - 1) + 9)


def kinematic_levels(parents: tuple[int, ...] | np.ndarray) -> list[list[int]]:
    """Group joints by depth in the tree so forward kinematics can run one level at a time."""
    depth = [0] * len(parents)
    for j, p in enumerate(parents):
        depth[j] = 0 if p < 0 else depth[p] + 1
    return [[j for j in range(len(parents)) if depth[j] == d] for d in range(max(depth) + 1)]


def close_boundary_loops(faces: np.ndarray) -> np.ndarray:
    """Cap every boundary loop of a triangle mesh with a fan from the loop's first vertex, keeping the winding.

    No vertex is added (the hand's vertex count is fixed by its skinning weights); the loops are
    :func:`~c2g_core.geometry.repair.boundary_loops`'.

    Args:
        faces: (F, 3) triangle indices of an oriented mesh whose only holes are simple loops (MANO's wrist).

    Returns:
        (F + k, 3) faces; the mesh is closed if the input was a manifold with boundary loops. Input that is not such a
        mesh (e.g. random test data) is returned unchanged.
    """
    faces = np.asarray(faces, dtype=np.int64)
    loops, num_boundary_edges = boundary_loops(faces)
    if num_boundary_edges == 0 or sum(len(loop) for loop in loops) != num_boundary_edges:
        return faces  # closed, or not a manifold with simple boundary loops: leave it as it is
    # Boundary edges run a->b inside the mesh; the cap must traverse them b->a.
    caps = [[loop[0], loop[i + 1], loop[i]] for loop in loops for i in range(1, len(loop) - 1)]
    return np.concatenate([faces, np.asarray(caps, dtype=np.int64).reshape(-1, 3)], axis=0)
