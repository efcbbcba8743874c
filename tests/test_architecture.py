"""The package's layers (docs/architecture.md): every import of every module of utube,
at the top of a file or inside a function, must be one the layer table allows. The
table here is the one the document prints; a test below checks that they agree."""

from __future__ import annotations

import ast
import pathlib
import re

import pytest

REPO = pathlib.Path(__file__).resolve().parents[1]
PACKAGE = REPO / "python" / "utube"  # the source the installed package is built from

# layer -> the layers it may import (itself included). Order: bottom to top.
ALLOWED = {
    "core": {"core"},
    "facade": {"core", "facade"},
    "io": {"core", "facade", "io"},
    "analysis": {"core", "facade", "io", "analysis"},
    "sweeps": {"core", "facade", "io", "analysis", "sweeps"},
    "paper": {"core", "facade", "io", "analysis", "sweeps", "paper"},
    "cli": {"core", "facade", "io", "analysis", "sweeps", "paper", "cli", "face"},
    "face": {"core", "facade", "io", "analysis", "sweeps", "paper", "cli", "face"},
}
FACE = {"utube", "utube.scenes", "utube.__main__"}
CORE = {"utube._core", "utube._build_info"}


def layer(module: str) -> str:
    """The layer of a module of utube, by its dotted name."""
    if module in FACE:
        return "face"
    if module in CORE:
        return "core"
    sub = module.split(".")[1]
    return sub if sub in ("io", "analysis", "sweeps", "paper", "cli") else "facade"


def module_name(path: pathlib.Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def is_module(name: str) -> bool:
    base = PACKAGE.parent.joinpath(*name.split("."))
    return base.with_suffix(".py").exists() or (base / "__init__.py").exists() or name in CORE


def imports_of(path: pathlib.Path) -> list[tuple[int, str]]:
    return imports_in(
        path.read_text(encoding="utf-8"), module_name(path), path.name == "__init__.py"
    )


def imports_in(source: str, name: str, is_package: bool) -> list[tuple[int, str]]:
    """(line, module of utube) of every import in the source of module ``name``, resolved
    to the module it loads (``from . import io`` is utube.io; ``from .scene import
    Scene`` is utube.scene)."""
    package = name if is_package else name.rsplit(".", 1)[0]
    out = []
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "utube"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "utube":
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((node.lineno, sub if is_module(sub) else target))
    return out


MODULES = sorted(PACKAGE.rglob("*.py"))


def test_the_walk_sees_the_package():
    names = {module_name(p) for p in MODULES}
    assert {"utube", "utube.simulation", "utube.io.runfile", "utube.sweeps.executor"} <= names
    assert {layer(n) for n in names} | {"core"} == set(ALLOWED)  # _core is compiled


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_imports_follow_the_layer_table(path):
    me = module_name(path)
    bad = [
        f"{path.relative_to(PACKAGE.parent)}:{line}: {me} ({layer(me)}) imports {target} "
        f"({layer(target)})"
        for line, target in imports_of(path)
        if layer(target) not in ALLOWED[layer(me)]
    ]
    assert not bad, "imports against docs/architecture.md's table:\n" + "\n".join(bad)


def test_the_check_catches_an_upward_import():
    """The walk resolves relative imports, at any depth: an upward one is caught (so the
    test above can fail)."""
    source = (
        "from ..paper import presets\nfrom .. import scenes\n\ndef f():\n    import utube.cli\n"
    )
    got = [t for _, t in imports_in(source, "utube.sweeps.jobs", False)]
    assert got == ["utube.paper.presets", "utube.scenes", "utube.cli"]
    assert all(layer(t) not in ALLOWED["sweeps"] for t in got)


def test_the_document_prints_this_table():
    """docs/architecture.md's table of which layer may import which is this one."""
    doc = REPO / "docs" / "architecture.md"
    rows = {}
    for line in doc.read_text(encoding="utf-8").splitlines():
        m = re.match(r"\|\s*`?(\w+)`?\s*\|(.*)\|\s*$", line)
        if m and m.group(1) in ALLOWED:
            cells = [c.strip() for c in m.group(2).split("|")]
            rows[m.group(1)] = cells
    assert set(rows) == set(ALLOWED), "the table's rows are the layers"
    order = list(ALLOWED)
    for me, cells in rows.items():
        allowed = {order[k] for k, c in enumerate(cells[: len(order)]) if c == "yes"}
        assert allowed == ALLOWED[me], f"row {me}: {sorted(allowed)} vs {sorted(ALLOWED[me])}"


MAX_FUNCTION_LINES = 120  # docs/architecture.md: a function longer is split


def test_no_function_of_the_package_is_longer_than_the_layout_allows():
    """Every function and method of python/utube, decorators excluded, is at most
    MAX_FUNCTION_LINES long (an AST walk)."""
    long = []
    for path in sorted((REPO / "python" / "utube").rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > MAX_FUNCTION_LINES:
                    long.append(f"{path.relative_to(REPO)}:{node.lineno} {node.name}: {n} lines")
    assert not long, "\n".join(long)
