"""Command that rebuilds the object catalog: ``python -m c2g_core.data.make_catalog``.

A separate module so that ``-m`` does not re-run ``catalog``, which the package imports.
"""

from __future__ import annotations

from .catalog import main

if __name__ == "__main__":
    main()
