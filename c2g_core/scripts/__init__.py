"""The ``c2g`` command and its subcommands (one module each)."""

from c2g_core.scripts import help_text

help_text.install()
