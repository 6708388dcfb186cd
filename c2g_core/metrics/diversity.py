"""Grasp diversity "Div (cm)" (the paper gives no code, so the definition is ours).

For the ``K`` grasps of one object, with hand vertices ``v_k ∈ R^{V×3}``:

    Div = mean over unordered pairs i < j of  mean over vertices and x, y, z of |v_i − v_j|

in centimetres, i.e. the mean absolute coordinate difference between each grasp and every other
grasp. Average it over objects for a dataset figure. Fewer than two grasps give 0.
"""

from __future__ import annotations

import numpy as np
import torch
from jaxtyping import Float

from c2g_core.metrics.arrays import as_float64


def grasp_diversity(
    hand_verts: Float[np.ndarray, "num_grasps num_verts 3"] | torch.Tensor,
    block: int = 256,
) -> float:
    """Compute the diversity of one object's grasps, cm (see the module docstring).

    Args:
        hand_verts: Posed hand vertices of the grasps in the object frame, metres.
        block: Rows per block of the pairwise L1 distance computation (memory bound).

    Returns:
        The mean pairwise mean absolute vertex-coordinate difference, cm.
    """
    x = torch.from_numpy(as_float64(hand_verts))
    k = x.shape[0]
    if k < 2:
        return 0.0
    flat = x.reshape(k, -1)  # (K, V*3)
    total = 0.0
    for start in range(0, k, block):
        d = torch.cdist(flat[start : start + block], flat, p=1.0)  # (b, K), sums of |diff|
        total += float(d.sum())
    pairs = k * (k - 1)  # ordered pairs; the diagonal is 0
    return 100.0 * total / (pairs * flat.shape[1])
