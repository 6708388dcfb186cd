"""Errors a user can cause (a bad file, wrong units, a bad argument): the command line prints them as one line.

Everything that reads a user's input raises a subclass of :class:`UserInputError` with a message that names the
file or option and the fix. The ``c2g`` and ``c2g-viz`` entry points print such an error as one line and exit with
status 2 (``C2G_DEBUG=1`` shows the traceback); any other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator

DEBUG_ENV = "C2G_DEBUG"
"""Set this environment variable to 1 to see the traceback of a user error."""


class UserInputError(ValueError):
    """A problem with what the user gave (file, units, argument); the message says what and how to fix it."""


class HandFileError(UserInputError):
    """A hand model file that cannot be used: missing, not a MANO pickle, or lacking MANO's arrays."""


class ArgumentError(UserInputError):
    """A command-line value that cannot work (a count below 1, an output path that is a file, ...)."""


class MissingExtraError(UserInputError):
    """An optional dependency (a pip extra) that the asked-for feature needs is not installed."""


@contextlib.contextmanager
def user_errors_as_one_line(program: str) -> Iterator[None]:
    """Print a :class:`UserInputError` raised inside as ``PROGRAM: error: MESSAGE`` and exit with status 2, and
    warnings as ``PROGRAM: warning: MESSAGE`` (no source line)."""
    import warnings  # noqa: PLC0415

    def one_line(message, category, filename, lineno, line=None) -> str:  # noqa: ANN001 (warnings' signature)
        return f"{program}: warning: {' '.join(str(message).split())}\n"

    previous, warnings.formatwarning = warnings.formatwarning, one_line
    try:
        yield
    except UserInputError as err:
        if os.environ.get(DEBUG_ENV, "") not in ("", "0"):
            raise
        message = " ".join(str(err).split())  # one line
        print(f"{program}: error: {message}", file=sys.stderr)
        raise SystemExit(2) from None
    finally:
        warnings.formatwarning = previous
