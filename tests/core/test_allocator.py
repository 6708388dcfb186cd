"""glibc malloc settings (c2g_core.allocator)."""

from __future__ import annotations

import ctypes.util
import sys

import pytest
import torch

from c2g_core.allocator import ENV_VAR, describe, keep_freed_memory


def test_default_setting_leaves_glibc_alone(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv(ENV_VAR, "default")
    assert keep_freed_memory() is False


@pytest.mark.skipif(not sys.platform.startswith("linux") or ctypes.util.find_library("c") is None, reason="glibc only")
def test_applies_on_glibc_and_tensors_still_work(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv(ENV_VAR, raising=False)
    assert keep_freed_memory() is True
    assert describe() == "keep-freed"
    # Large blocks now come from the heap and are reused: allocate, free and reallocate one well over glibc's
    # default mmap threshold, and check the memory is usable and correct.
    for _ in range(3):
        x = torch.arange(16_000_000, dtype=torch.float32)
        assert float(x[-1]) == 15_999_999.0 and float(x.sum(dtype=torch.float64)) == 15_999_999 * 16_000_000 / 2
        del x
