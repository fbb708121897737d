"""The package's layers, read from its source with ``ast``: no import cycles among the modules of
qcar_env and agents (lazy imports inside functions count), and no private name of one module
used by another (``from x import _name``, ``module._name``)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("qcar_env", "agents")

# Exemptions: none. An entry needs a reason beside it (the tests below fail for an exemption that
# no longer matches anything).
#: files whose own private-name uses are not checked
PRIVATE_USE_EXEMPT_FILES: tuple[str, ...] = ()
#: (file, use) of private names allowed across modules
PRIVATE_USE_EXEMPT: set[tuple[str, str]] = set()
#: import edges left out of the cycle check
CYCLE_EXEMPT_EDGES: set[tuple[str, str]] = set()


def modules(root: Path, packages: tuple[str, ...]) -> dict[str, Path]:
    """Dotted module name -> file of every module under ``root``'s ``packages``; a package's
    ``__init__.py`` is the package's own name (a node of its own)."""
    out: dict[str, Path] = {}
    for package in packages:
        for path in sorted((root / package).rglob("*.py")):
            parts = list(path.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _nodes(tree: ast.AST):
    """Every node of ``tree`` except those under an ``if TYPE_CHECKING:`` (its ``else`` counts)."""
    stack = [tree]
    while stack:
        node = stack.pop()
        yield node
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            stack.append(node.test)
            continue
        stack.extend(ast.iter_child_nodes(node))


def _base(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    """The absolute module of a ``from ... import`` in ``module``."""
    if not node.level:
        return node.module or ""
    parts = module.split(".")
    if not is_package:
        parts = parts[:-1]
    if node.level > 1:
        parts = parts[:len(parts) - (node.level - 1)]
    return ".".join([*parts, *([node.module] if node.module else [])])


def imports(module: str, path: Path, known: dict[str, Path]) -> list[tuple[str, int]]:
    """(imported module, line) of every import in ``module`` of a module in ``known``:
    ``import a.b.c`` is a dependency on ``a.b.c``; ``from p import n`` on the submodule ``p.n``
    where that is a module, else on ``p``."""
    tree = ast.parse(path.read_text(), str(path))
    is_package = path.name == "__init__.py"
    out = []
    for node in _nodes(tree):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name in known]
        elif isinstance(node, ast.ImportFrom):
            base = _base(module, is_package, node)
            for a in node.names:
                target = f"{base}.{a.name}" if f"{base}.{a.name}" in known else base
                if target in known:
                    out.append((target, node.lineno))
    return out


def import_graph(root: Path, packages: tuple[str, ...]) -> dict[str, dict[str, int]]:
    """module -> {imported module: first line importing it} over ``root``'s ``packages``."""
    known = modules(root, packages)
    graph: dict[str, dict[str, int]] = {}
    for module, path in known.items():
        edges: dict[str, int] = {}
        for target, line in imports(module, path, known):
            if target != module:
                edges[target] = min(line, edges.get(target, line))
        graph[module] = edges
    return graph


def find_cycle(graph: dict[str, dict[str, int]]) -> list[str] | None:
    """One cycle of ``graph`` as [m0, m1, ..., m0], or None if it is acyclic (depth-first search)."""
    state: dict[str, int] = {}  # 1: on the stack, 2: done
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, {})):
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (cycle := visit(n)) is not None:
                return cycle
        stack.pop()
        state[m] = 2
        return None

    for m in sorted(graph):
        if m not in state and (cycle := visit(m)) is not None:
            return cycle
    return None


def describe(cycle: list[str], graph: dict[str, dict[str, int]]) -> str:
    """``a (line n) -> b (line m) -> a``: a cycle with the line of each import in it."""
    return " -> ".join(f"{a} (line {graph[a][b]})" for a, b in zip(cycle, cycle[1:])) + f" -> {cycle[-1]}"


def assert_acyclic(graph: dict[str, dict[str, int]]) -> None:
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle: {describe(cycle, graph)}"


def _private(name: str) -> bool:
    return name.startswith("_") and not (name.startswith("__") and name.endswith("__"))


def private_uses(root: Path, packages: tuple[str, ...]) -> list[tuple[str, int, str]]:
    """(file, line, use) of every use of another module's private name in ``root``'s
    ``packages``: ``from m import _name`` and ``alias._name`` where ``alias`` is an imported
    module (``from . import kernel as K; K._x``, ``pkg.mod._x``). Private modules (``_rng.py``)
    are package-internal and may be imported; their private names may not."""
    known = modules(root, packages)
    found = set()
    for module, path in known.items():
        tree = ast.parse(path.read_text(), str(path))
        is_package = path.name == "__init__.py"
        rel = path.relative_to(root).as_posix()
        bound: dict[str, str] = {}  # local name -> the internal module it is
        for node in _nodes(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.name in known:
                        bound[a.asname or a.name.split(".")[0]] = a.name if a.asname else a.name.split(".")[0]
            elif isinstance(node, ast.ImportFrom):
                base = _base(module, is_package, node)
                if base not in known:
                    continue
                for a in node.names:
                    if f"{base}.{a.name}" in known:
                        bound[a.asname or a.name] = f"{base}.{a.name}"
                    elif _private(a.name):
                        found.add((rel, node.lineno, f"from {base} import {a.name}"))
        for node in _nodes(tree):
            if isinstance(node, ast.Attribute) and _private(node.attr):
                target = _module_of(node.value, bound, known)
                if target is not None and target != module and f"{target}.{node.attr}" not in known:
                    found.add((rel, node.lineno, f"{target}.{node.attr}"))
    return sorted(found)


def _module_of(expr: ast.expr, bound: dict[str, str], known: dict[str, Path]) -> str | None:
    """The internal module that ``expr`` (a name or dotted attribute chain) denotes, if any."""
    if isinstance(expr, ast.Name):
        return bound.get(expr.id)
    if isinstance(expr, ast.Attribute):
        base = _module_of(expr.value, bound, known)
        if base is not None and f"{base}.{expr.attr}" in known:
            return f"{base}.{expr.attr}"
    return None


# ---------------------------------------------------------------------------------------- tests
def test_the_import_graph_is_acyclic():
    graph = import_graph(ROOT, PACKAGES)
    assert "qcar_env.env" in graph and "qcar_env.config" in graph["qcar_env.env"]
    for a, b in CYCLE_EXEMPT_EDGES:
        assert b in graph[a], f"the exempt import {a} -> {b} is gone: remove its exemption"
        del graph[a][b]
    assert_acyclic(graph)


def test_no_private_names_across_modules():
    uses = private_uses(ROOT, PACKAGES)
    left = [f"{f}:{line}: {use}" for f, line, use in uses
            if not f.startswith(PRIVATE_USE_EXEMPT_FILES) and (f, use) not in PRIVATE_USE_EXEMPT]
    assert not left, "private names used across modules:\n" + "\n".join(left)
    stale = PRIVATE_USE_EXEMPT - {(f, use) for f, _, use in uses}
    assert not stale, f"exempt private-name uses that are gone (remove their exemptions): {sorted(stale)}"


def _write(root: Path, files: dict[str, str]) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)


def test_the_checks_find_a_synthetic_cycle_and_private_uses(tmp_path):
    _write(tmp_path, {
        "pkg/__init__.py": "from .a import f\nfrom .sub import b\n",
        "pkg/a.py": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .c import T\n\n"
                    "def f():\n    from .sub.b import g\n    return g\n",
        "pkg/c.py": "from . import a\n",
        "pkg/_private.py": "X = 1\n_Y = 2\n",
        "pkg/sub/__init__.py": "from .b import g\n",
        "pkg/sub/b.py": "from ..a import f\nfrom .. import _private as P\nfrom .._private import X\n"
                        "import pkg.c\n\ndef g():\n    return P._Y + pkg.c._h + X\n",
        "pkg/sub/d.py": "from ..a import _f\n",
    })
    graph = import_graph(tmp_path, ("pkg",))
    # the package __init__s re-export their submodules: edges to them, and none back
    assert graph["pkg"] == {"pkg.a": 1, "pkg.sub.b": 2} and graph["pkg.sub"] == {"pkg.sub.b": 1}
    assert "pkg.c" not in graph["pkg.a"]  # under TYPE_CHECKING
    assert graph["pkg.a"] == {"pkg.sub.b": 6}  # the lazy import counts
    assert graph["pkg.sub.b"] == {"pkg.a": 1, "pkg._private": 2, "pkg.c": 4}
    cycle = find_cycle(graph)
    assert cycle is not None and cycle[0] == cycle[-1] and set(cycle) == {"pkg.a", "pkg.sub.b"}
    with pytest.raises(AssertionError, match=r"import cycle: pkg\.a \(line 6\) -> pkg\.sub\.b \(line 1\) -> pkg\.a\n"):
        assert_acyclic(graph)
    assert private_uses(tmp_path, ("pkg",)) == [
        ("pkg/sub/b.py", 7, "pkg._private._Y"), ("pkg/sub/b.py", 7, "pkg.c._h"), ("pkg/sub/d.py", 1, "from pkg.a import _f")]
    _write(tmp_path, {"pkg/a.py": "def f():\n    return 1\n"})  # the lazy import gone: no cycle
    assert_acyclic(import_graph(tmp_path, ("pkg",)))
