"""Architecture invariants: the core never pulls in the viewer or the simulator, and the CLI answers --help."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def test_core_imports_neither_viser_nor_pybullet() -> None:
    code = (
        "import sys, c2g_core, c2g_core.hand, c2g_core.geometry, c2g_core.data, c2g_core.structs;"
        "bad = [m for m in ('viser', 'pybullet') if m in sys.modules]; print(bad); sys.exit(bool(bad))"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_core_source_never_mentions_the_viewer() -> None:
    for path in (ROOT / "c2g_core").rglob("*.py"):
        text = path.read_text()
        assert "import viser" not in text and "from viser" not in text, path
        assert "c2g_viz" not in text, path


@pytest.mark.parametrize(
    "cmd",
    [["c2g", "--help"], ["c2g-viz", "--help"]]
    + [["c2g", sub, "--help"] for sub in ("data", "train", "generate", "eval", "bench", "convert-mano")]
    + [["c2g", "data", "synth", "--help"], ["c2g", "data", "export", "--help"], ["c2g", "train", "contact", "--help"]],
)
def test_cli_help(cmd: list[str]) -> None:
    exe = Path(sys.executable).parent / cmd[0]
    out = subprocess.run([str(exe), *cmd[1:]], check=True, capture_output=True, text=True)
    assert "usage" in out.stdout.lower()


def test_help_paragraphs_are_not_broken_at_the_docstrings_line_ends() -> None:
    """A field docstring spans several source lines; --help must get it as one paragraph (tyro 1.0.17 kept the
    breaks: see c2g_core/scripts/help_text.py)."""
    from tyro import _docstrings

    import c2g_core.scripts  # noqa: F401  (installs the fix, as every c2g command does)
    from c2g_core.pipeline import EngineConfig

    text = _docstrings.get_field_docstring(EngineConfig, "device", ())
    assert text is not None and "\n" not in text and "Inputs and outputs stay numpy" in text
    exe = Path(sys.executable).parent / "c2g"
    out = subprocess.run([str(exe), "generate", "--help"], check=True, capture_output=True, text=True,
                         env={**os.environ, "COLUMNS": "80"}).stdout  # fmt: skip
    block = out[out.index("--device") : out.index("(default: auto)")]
    lines = [ln.strip("│ ") for ln in block.splitlines()[1:]]
    assert not any(ln.endswith("Inputs and") for ln in lines), f"broken at the source line end: {lines}"


def test_no_field_docstring_line_starts_where_tyro_would_break_it() -> None:
    """tyro keeps a docstring's line break before a line that starts with something other than a letter (it reads
    that as a list or a code line), so a continuation line of a field docstring must start with a letter."""
    import dataclasses
    import importlib
    import inspect
    import pkgutil

    from tyro import _docstrings

    import c2g_core
    import c2g_viz

    bad = []
    for pkg in (c2g_core, c2g_viz):
        for info in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + "."):
            module = importlib.import_module(info.name)
            for name, obj in vars(module).items():
                if not (inspect.isclass(obj) and dataclasses.is_dataclass(obj) and obj.__module__ == module.__name__):
                    continue
                for field, doc in _docstrings.parse_docstring_from_object(obj).items():
                    bad += [f"{module.__name__}.{name}.{field}: {line.strip()[:50]!r}" for line in doc.split("\n")[1:]
                            if line.strip() and not line.strip()[0].isalpha()]  # fmt: skip
    assert not bad, "\n".join(bad)
