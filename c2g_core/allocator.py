"""Keep freed memory for reuse: glibc ``malloc`` settings for torch's CPU tensors.

torch allocates its CPU tensors with ``malloc``. glibc serves large blocks with ``mmap`` and hands freed memory at
the top of the heap back to the kernel, so a training step that frees and reallocates the same large tensors every
step takes fresh pages each time: a page fault and a zeroed page per 4 kB. On the 2-core CPU of
docs/performance.md this was about a quarter of a GraspNet training step's CPU time (system time), and keeping the
memory made the step 1.5x faster; refinement, whose tensors are small, does not change.
:func:`keep_freed_memory` tells glibc to serve every block from the heap and to keep what is freed, so the next
step reuses it. The price: the process keeps its peak memory until it exits.

The ``c2g`` and ``c2g-viz`` commands call it at start-up; ``C2G_MALLOC=default`` in the environment leaves glibc's
settings alone. Off glibc (macOS, Windows, musl) it does nothing.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import os
import sys

logger = logging.getLogger(__name__)

_M_TRIM_THRESHOLD = -1
_M_TOP_PAD = -2
_M_MMAP_MAX = -4
"""``mallopt`` parameter numbers (glibc's ``malloc.h``)."""

SETTINGS = {_M_MMAP_MAX: 0, _M_TRIM_THRESHOLD: 2**31 - 1, _M_TOP_PAD: 256 * 2**20}
"""No ``mmap`` blocks; never trim the heap (the largest ``int``); grow the heap 256 MB beyond each request."""

ENV_VAR = "C2G_MALLOC"
"""Set to ``default`` to keep glibc's own settings."""

_state = {"applied": False}


def describe() -> str:
    """How this process allocates: ``"keep-freed"`` after :func:`keep_freed_memory`, else ``"default"``."""
    return "keep-freed" if _state["applied"] else "default"


def keep_freed_memory() -> bool:
    """Apply :data:`SETTINGS` with glibc's ``mallopt``; True when they were applied.

    Does nothing (False) off Linux, without glibc, or when ``C2G_MALLOC=default``.
    """
    if os.environ.get(ENV_VAR, "").strip().lower() == "default" or not sys.platform.startswith("linux"):
        return False
    name = ctypes.util.find_library("c")
    if name is None:
        return False
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
    except (OSError, AttributeError):  # not glibc (musl has no mallopt)
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    ok = all(mallopt(param, value) == 1 for param, value in SETTINGS.items())
    _state["applied"] = _state["applied"] or ok
    if not ok:
        logger.debug("mallopt refused a setting; glibc's allocator keeps some of its defaults")
    return ok
