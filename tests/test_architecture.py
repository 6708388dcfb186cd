"""The layering rules, read off the source: no private names across modules, no mutual imports, the pipeline
below training, and the evaluation rows known only to ``c2g_core.evaluation``."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("c2g_core", "c2g_viz")


def _modules() -> dict[str, tuple[Path, ast.Module]]:
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = (path, ast.parse(path.read_text(), str(path)))
    return out


MODULES = _modules()


def _package_of(name: str) -> str:
    path = MODULES[name][0]
    return name if path.name == "__init__.py" else name.rpartition(".")[0]


def _imports(name: str) -> list[tuple[str, str | None, int]]:
    """(module, imported name or None, line) of every c2g import of a module, at any depth."""
    out = []
    for node in ast.walk(MODULES[name][1]):
        if isinstance(node, ast.Import):
            out += [(a.name, None, node.lineno) for a in node.names if a.name.split(".")[0] in PACKAGES]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative import
                pkg = _package_of(name).split(".")
                base = ".".join(pkg[: len(pkg) - node.level + 1] + ([base] if base else []))
            if base.split(".")[0] in PACKAGES:
                out += [(base, a.name, node.lineno) for a in node.names]
    return out


def test_no_module_imports_a_private_name_of_another() -> None:
    bad = [f"{MODULES[m][0].relative_to(ROOT)}:{line} imports {name} from {src}"
           for m in MODULES for src, name, line in _imports(m)
           if name is not None and name.startswith("_") and not name.startswith("__") and src != m]  # fmt: skip
    assert not bad, "\n".join(bad)


def _module_aliases(m: str) -> set[str]:
    """Local names that a module binds to c2g modules (``import c2g_core.x as y``, ``from c2g_core import x``)."""
    out = set()
    for node in ast.walk(MODULES[m][1]):
        if isinstance(node, ast.Import):
            out |= {a.asname or a.name.split(".")[0] for a in node.names if a.name.split(".")[0] in PACKAGES}
        elif isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0] in PACKAGES:
            out |= {a.asname or a.name for a in node.names if f"{node.module}.{a.name}" in MODULES}
    return out


def test_no_private_attribute_of_an_imported_module_is_used() -> None:
    bad = []
    for m, (path, tree) in MODULES.items():
        aliases = _module_aliases(m)
        for node in ast.walk(tree):
            if (isinstance(node, ast.Attribute) and isinstance(node.value, ast.Name) and node.value.id in aliases
                    and node.attr.startswith("_") and not node.attr.startswith("__")):  # fmt: skip
                bad.append(f"{path.relative_to(ROOT)}:{node.lineno} uses {node.value.id}.{node.attr}")
    assert not bad, "\n".join(bad)


def _depends_on(m: str) -> set[str]:
    deps = set()
    for src, name, _ in _imports(m):
        target = f"{src}.{name}" if name is not None and f"{src}.{name}" in MODULES else src
        if target in MODULES and target != m:
            deps.add(target)
    return deps


def test_no_two_modules_import_each_other() -> None:
    deps = {m: _depends_on(m) for m in MODULES}
    packages = {m for m in MODULES if MODULES[m][0].name == "__init__.py"}  # re-exports are not mutual imports
    pairs = sorted({tuple(sorted((a, b))) for a in deps for b in deps[a]
                    if a in deps.get(b, set()) and not {a, b} & packages})  # fmt: skip
    assert not pairs, pairs


def test_the_pipeline_imports_nothing_from_training() -> None:
    bad = [src for src, _, _ in _imports("c2g_core.pipeline") if src.startswith("c2g_core.train")]
    assert not bad, bad


def test_only_the_evaluation_package_names_the_rows() -> None:
    from c2g_core.evaluation import row_names

    names = {n for n in row_names().values() if " " in n}  # the distinctive ones: "Ours w/o PAP", ...
    assert len(names) >= 4
    bad = [f"{path.relative_to(ROOT)}:{node.lineno} {node.value!r}" for m, (path, tree) in MODULES.items()
           if not m.startswith("c2g_core.evaluation") for node in ast.walk(tree)
           if isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in names]  # fmt: skip
    assert not bad, "\n".join(bad)
