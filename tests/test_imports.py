"""The import graph of navtactic has no circles, lazy imports included."""

from __future__ import annotations

import ast
from pathlib import Path

import navtactic

PACKAGE = Path(navtactic.__file__).resolve().parent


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


def test_no_module_imports_a_module_that_imports_it_back():
    names = module_names()
    graph = {name: imports(name, file, names) for name, file in names.items()}
    assert "navtactic.grid.hyperneat" in graph["navtactic.grid.neat"]  # the graph sees imports
    assert "navtactic.learn.neat.genome_io" in graph["navtactic.grid.neat"]  # `from package import module`
    assert "navtactic.learn.neat.report" in graph["navtactic.grid.neat"]  # and imports inside functions
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles(graph) == []
