"""The import graph of navtactic, lazy imports included: each package imports only the layers below it
(:data:`MAY_IMPORT`), and no module imports a module that imports it back."""

from __future__ import annotations

import ast
from pathlib import Path

import navtactic

PACKAGE = Path(navtactic.__file__).resolve().parent

CORE = frozenset({"errors", "artifacts", "options", "seeding", "stats", "level", "signals", "cpu"})
"""The core modules at the package's top level (``navtactic.errors`` ...): every layer may use them."""

MAY_IMPORT: dict[str, frozenset[str]] = {
    # layer      the layers its modules may import (its own always)
    "core": frozenset({"core"}),
    "nav": frozenset({"core"}),
    "learn": frozenset({"core"}),
    "grid": frozenset({"core", "learn"}),
    "highway": frozenset({"core", "learn", "nav"}),
    # registry: sumo/drivers.py loads a saved highway policy through the registry; neither the registry nor the
    # sumo level imports drivers.py, so the registry's import of the sumo level makes no circle
    "sumo": frozenset({"core", "nav", "highway", "registry"}),
    "registry": frozenset({"core", "nav", "grid", "highway", "sumo"}),  # core and the levels
    "batch": frozenset({"core", "registry"}),  # and navtactic.level, the levels' interface, which is core
    "cli": frozenset({"core", "nav", "learn", "grid", "highway", "sumo", "registry", "batch"}),  # anything
}
"""The package's layers: which layer may import which. A layer is a subpackage (``navtactic.nav`` ...), the
registry (``navtactic.registry``), or the core modules (:data:`CORE`, and the package itself); ``python -m
navtactic`` (``navtactic.__main__``) is the command line's."""


def layer(module: str) -> str:
    """The layer of a navtactic module (by its dotted name)."""
    parts = module.split(".")
    if len(parts) == 1 or parts[1] in CORE:
        return "core"
    return "cli" if parts[1] == "__main__" else parts[1]


def upward(graph: dict[str, set[str]]) -> list[str]:
    """Every import in ``graph`` (module -> the modules it imports) that :data:`MAY_IMPORT` does not allow, as
    ``importer (layer) imports imported (layer)``."""
    return sorted(
        f"{name} ({layer(name)}) imports {other} ({layer(other)})"
        for name, imported in graph.items()
        for other in imported
        if layer(other) != layer(name) and layer(other) not in MAY_IMPORT[layer(name)]
    )


def module_names() -> dict[str, Path]:
    """Every module of navtactic by its dotted name (a package by its own name)."""
    names = {}
    for file in PACKAGE.rglob("*.py"):
        parts = file.relative_to(PACKAGE.parent).with_suffix("").parts
        names[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = file
    return names


def imports(name: str, file: Path, names: dict[str, Path]) -> set[str]:
    """The navtactic modules that a module imports anywhere in its code (in functions too): for
    ``from package import name`` the submodule where there is one, else the package."""

    def known(dotted: str) -> str:
        while dotted not in names:
            dotted = dotted.rpartition(".")[0]
        return dotted

    package = name if file.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in ast.walk(ast.parse(file.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {known(a.name) for a in node.names if a.name.split(".")[0] == "navtactic"}
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")
                base = ".".join([*parts[: len(parts) - node.level + 1], *filter(None, [base])])
            if base.split(".")[0] == "navtactic":
                found |= {f"{base}.{a.name}" if f"{base}.{a.name}" in names else known(base) for a in node.names}
    return found - {name}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The graph's strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while not component or component[-1] != v:
                component.append(stack.pop())
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def import_graph() -> dict[str, set[str]]:
    """Every navtactic module and the navtactic modules it imports (in functions and under TYPE_CHECKING too)."""
    names = module_names()
    return {name: imports(name, file, names) for name, file in names.items()}


def test_each_package_imports_only_the_layers_below_it():
    graph = import_graph()
    assert {layer(name) for name in graph} <= set(MAY_IMPORT), "a module outside every layer: add it to MAY_IMPORT"
    assert "navtactic.registry" in graph["navtactic.sumo.drivers"]  # the graph sees the imports inside functions
    assert upward(graph) == []


def test_the_layer_check_reports_an_import_upward():
    assert upward({}) == []
    synthetic = {
        "navtactic.nav.router": {"navtactic.errors", "navtactic.highway.scenarios"},  # upward
        "navtactic.highway.corridor": {"navtactic.signals", "navtactic.nav.corridor"},  # down: allowed
        "navtactic.signals": {"navtactic.errors", "navtactic.nav.graph"},  # a core module using a level
        "navtactic.batch.runner": {"navtactic.registry", "navtactic.grid.level"},  # a level: through the registry
        "navtactic.__main__": {"navtactic.cli"},
    }
    assert upward(synthetic) == [
        "navtactic.batch.runner (batch) imports navtactic.grid.level (grid)",
        "navtactic.nav.router (nav) imports navtactic.highway.scenarios (highway)",
        "navtactic.signals (core) imports navtactic.nav.graph (nav)",
    ]
    # the real graph as it was while the SUMO drive lived in nav/: nav/drive.py drew a drive's pictures with
    # navtactic.sumo.picture, and the sumo level drove with navtactic.nav.drive
    graph = import_graph()
    before = {
        **graph,
        "navtactic.nav.drive": {
            "navtactic.artifacts",
            "navtactic.errors",
            "navtactic.nav.corridor",
            "navtactic.nav.export",
            "navtactic.nav.graph",
            "navtactic.nav.networks",
            "navtactic.nav.reference",
            "navtactic.nav.router",
            "navtactic.seeding",
            "navtactic.sumo.picture",
        },
        "navtactic.sumo.level": graph["navtactic.sumo.level"] - {"navtactic.sumo.drive"} | {"navtactic.nav.drive"},
    }
    del before["navtactic.sumo.drive"]
    assert upward(before) == ["navtactic.nav.drive (nav) imports navtactic.sumo.picture (sumo)"]


def test_no_module_imports_a_module_that_imports_it_back():
    graph = import_graph()
    assert "navtactic.grid.hyperneat" in graph["navtactic.grid.neat"]  # the graph sees imports
    assert "navtactic.learn.neat.genome_io" in graph["navtactic.grid.neat"]  # `from package import module`
    assert "navtactic.learn.neat.report" in graph["navtactic.grid.neat"]  # and imports inside functions
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles(graph) == []
