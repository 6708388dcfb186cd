"""Importing the metrics must not import pybullet (it is imported inside simulation functions)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]


def test_import_metrics_does_not_import_pybullet():
    code = "import sys, c2g_core.metrics, c2g_core.metrics.simulation; assert 'pybullet' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True)
