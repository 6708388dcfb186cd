"""Soak and stress runs: never collected by the default ``pytest`` run (run the scripts here directly)."""

collect_ignore_glob = ["*.py"]
