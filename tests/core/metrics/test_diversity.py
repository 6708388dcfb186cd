"""Diversity vs a double loop over grasp pairs."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from c2g_core.metrics import grasp_diversity


def _loop(v: np.ndarray) -> float:
    k = len(v)
    vals = [np.abs(v[i] - v[j]).mean() for i in range(k) for j in range(i + 1, k)]
    return 100.0 * float(np.mean(vals))


@pytest.mark.parametrize("block", [1, 3, 256])
def test_diversity_vs_double_loop(block):
    v = np.random.default_rng(0).normal(scale=0.05, size=(7, 50, 3))
    assert grasp_diversity(v, block=block) == pytest.approx(_loop(v), rel=1e-10)
    assert grasp_diversity(torch.from_numpy(v)) == pytest.approx(_loop(v), rel=1e-10)


def test_diversity_analytic():
    v = np.zeros((2, 10, 3))
    v[1] += 0.01  # every coordinate differs by 1 cm
    assert grasp_diversity(v) == pytest.approx(1.0)
    assert grasp_diversity(np.repeat(v[:1], 5, axis=0)) == 0.0
    assert grasp_diversity(v[:1]) == 0.0
