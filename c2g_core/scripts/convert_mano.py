"""``c2g convert-mano``: convert a user's MANO pickle into a pickle-free ``.npz`` once."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Annotated

import tyro

from c2g_core.hand import read_mano_dict, write_mano_npz

log = logging.getLogger(__name__)


def main(
    path: Annotated[Path, tyro.conf.Positional],
    out: Annotated[Path, tyro.conf.Positional],
) -> None:
    """Convert MANO_RIGHT.pkl (read without chumpy, refusing any foreign class) into a pickle-free .npz.

    The result carries the MANO licence: keep it on your machine and never commit or redistribute it.

    Args:
        path: the MANO pickle downloaded from mano.is.tue.mpg.de (e.g. models/MANO_RIGHT.pkl).
        out: where to write the .npz (e.g. ~/.cache/c2g/mano_right.npz); load it with --hand OUT.
    """
    data = read_mano_dict(path)
    written = write_mano_npz({k: v for k, v in data.items() if v.dtype != object}, out)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    log.info("wrote %s (%d vertices). It is MANO data: do not commit or share it.", written, len(data["v_template"]))
