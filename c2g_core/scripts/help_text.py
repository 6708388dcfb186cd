"""Help texts that read as paragraphs: tyro 1.0.17 keeps the line breaks of every multi-line field docstring.

tyro joins a docstring's lines unless a line starts with something other than a letter (a list item, a code line),
but it checks the first character before removing the indentation, and the continuation lines of an attribute
docstring are indented. So every line break of c2g's docstrings came out in ``--help``, and rich then wrapped each
line on its own: ragged paragraphs at 80 columns. :func:`install` strips that indentation first and leaves tyro's
rule as it is. Every c2g command imports this module (through ``c2g_core.scripts``); tyro is pinned, and
``tests/test_boundaries.py`` checks the result in a real ``--help``.
"""

from __future__ import annotations

from tyro import _strings

_TYRO_JOIN = _strings.remove_single_line_breaks


def _join_indented_lines(helptext: str) -> str:
    return _TYRO_JOIN("\n".join(line.strip() for line in helptext.split("\n")))


def install() -> None:
    """Make tyro join the indented lines of docstrings (idempotent)."""
    _strings.remove_single_line_breaks = _join_indented_lines
