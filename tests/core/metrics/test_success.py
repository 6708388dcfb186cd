"""Grasp success (volume < 5 cm³ and SD < 2 cm) and GSR."""

from __future__ import annotations

import numpy as np
import pytest

from c2g_core.metrics import grasp_success, success_rate


def test_success_thresholds_are_exclusive():
    vol = np.array([0.0, 4.99, 5.0, 1.0, 1.0])
    sd = np.array([0.0, 1.99, 1.0, 2.0, 10.0])
    np.testing.assert_array_equal(grasp_success(vol, sd), [True, True, False, False, False])
    assert success_rate(vol, sd) == pytest.approx(40.0)
    assert success_rate(np.zeros(0), np.zeros(0)) == 0.0
    with pytest.raises((ValueError, TypeError)):  # TypeError: the runtime shape check of the test suite
        grasp_success(vol, sd[:2])
