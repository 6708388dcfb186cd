"""Where the shipped assets live: the one place that knows the repository's ``assets/`` folder."""

from __future__ import annotations

from pathlib import Path

ASSETS = Path(__file__).resolve().parents[1] / "assets"
"""The ``assets/`` folder beside the package (default hand, objects, dataset, weights; see ``assets/NOTICE``)."""
DEFAULT_HAND_PATH = ASSETS / "hand" / "default_hand.npz"
"""The embedded CC0 hand in MANO layout."""
BUNDLED_OBJECTS_DIR = ASSETS / "objects"
"""The example object meshes (``mug``, ``duck``, ...)."""
DEFAULT_CATALOG_PATH = ASSETS / "data" / "objects.json"
"""The C2G-Synth object catalog."""
DEFAULT_GRASPS_ROOT = ASSETS / "data" / "grasps"
"""The C2G-Synth grasp shards (``<root>/<split>/shard_*.npz``)."""
DEFAULT_CHECKPOINT_DIR = ASSETS / "checkpoints"
"""The shipped weights."""
