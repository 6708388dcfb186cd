"""The ``c2g`` command: one entry point with a subcommand per task."""

from __future__ import annotations

import tyro

from c2g_core.scripts import bench, check, convert_mano, data, evaluate, generate, train


def _subcommands() -> dict:
    return {
        "data": data.main,
        "train": train.main,
        "generate": generate.main,
        "check": check.main,
        "eval": evaluate.main,
        "bench": bench.main,
        "convert-mano": convert_mano.main,
    }


def entrypoint() -> None:
    """Run the ``c2g`` command line."""
    tyro.extras.subcommand_cli_from_dict(_subcommands(), description="c2g: Contact2Grasp, runnable out of the box.")


if __name__ == "__main__":
    entrypoint()
