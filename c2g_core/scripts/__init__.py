"""The ``c2g`` command and its subcommands (one module each)."""
