"""The ``c2g-viz`` command."""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import tyro

log = logging.getLogger(__name__)


@dataclasses.dataclass(frozen=True)
class VizConfig:
    """Open the c2g explorer in a browser: an object, the hand, and (as the pipeline lands) the grasp pipeline."""

    object: str = "mug.obj"
    """Object mesh (.obj .ply .stl .off .glb) or the bare name of a bundled object (mug, duck, bunny, ...)."""
    hand: str = "default"
    """'default' for the embedded CC0 hand, or a path to MANO_RIGHT.pkl / an .npz from `c2g convert-mano`."""
    host: str = "127.0.0.1"
    """Address to listen on. Anything but 127.0.0.1/localhost exposes the viewer to your network."""
    port: int = 8080
    """Port to listen on (viser tries the next ones if it is taken; the URL printed is the real one)."""


def entrypoint() -> None:
    """Run ``c2g-viz``."""
    cfg = tyro.cli(VizConfig)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    from c2g_viz.app import run

    if cfg.host not in ("127.0.0.1", "localhost", "::1"):
        log.warning("listening on %s: anyone who can reach this machine can open the viewer", cfg.host)
    run(cfg)


if __name__ == "__main__":
    entrypoint()


__all__ = ["VizConfig", "entrypoint", "Path"]
