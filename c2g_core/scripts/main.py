"""The ``c2g`` command: one entry point with a subcommand per task."""

from __future__ import annotations

import functools
from collections.abc import Callable

import tyro

from c2g_core.allocator import keep_freed_memory
from c2g_core.errors import user_errors_as_one_line
from c2g_core.scripts import bench, check, convert_mano, data, evaluate, generate, train


def _one_line_errors(name: str, fn: Callable) -> Callable:
    """``fn`` with the user errors it raises printed as one line (``c2g NAME: error: ...``, exit status 2)."""

    @functools.wraps(fn)
    def run(*args, **kwargs):
        with user_errors_as_one_line(f"c2g {name}"):
            return fn(*args, **kwargs)

    return run


def _subcommands() -> dict:
    commands = {
        "data": data.main,
        "train": train.main,
        "generate": generate.main,
        "check": check.main,
        "eval": evaluate.main,
        "bench": bench.main,
        "convert-mano": convert_mano.main,
    }
    return {name: _one_line_errors(name, fn) for name, fn in commands.items()}


def entrypoint() -> None:
    """Run the ``c2g`` command line."""
    keep_freed_memory()
    tyro.extras.subcommand_cli_from_dict(_subcommands(), description="c2g: Contact2Grasp, runnable out of the box.")


if __name__ == "__main__":
    entrypoint()
