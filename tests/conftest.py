"""Shared test configuration.

Tests that need an optional system package call :func:`require_system`. On a developer machine a missing package
skips the test with the reason; under CI (``CI=true``) it fails instead, so CI can never go green by skipping.
"""

from __future__ import annotations

import importlib.util
import os
import shutil

import pytest

IN_CI = os.environ.get("CI", "").lower() == "true"


def require_system(*, module: str | None = None, binary: str | None = None, why: str) -> None:
    """Skip (locally) or fail (in CI) when ``module`` cannot be imported or ``binary`` is not on PATH."""
    missing = []
    if module is not None and importlib.util.find_spec(module) is None:
        missing.append(f"Python module '{module}'")
    if binary is not None and shutil.which(binary) is None and not os.path.exists(binary):
        missing.append(f"program '{binary}'")
    if missing:
        msg = f"{' and '.join(missing)} not available: {why}"
        if IN_CI:
            pytest.fail(f"{msg} (CI=true: .ci/run must install it)")
        pytest.skip(msg)
