"""One default hand per test session (building it takes about a second)."""

from __future__ import annotations

import functools

from c2g_core.hand import default_hand
from c2g_core.hand.model import HandModel


@functools.lru_cache(maxsize=1)
def cached_default_hand() -> HandModel:
    return default_hand()
