"""The tree is the architecture: each layer imports only what its docstring allows; no cycles.

A layer of ``ums_control`` is a subpackage (``core/``, ``bag/``, ``ros/`` ...) or one of
the top-level modules beside them (``config``, ``interface``, ``markers``). Its
docstring (the subpackage's ``__init__.py``, or the module's own) states the rule in
one sentence::

    Imports: ``core``, ``config``, ``interface``; never ``rclpy``, ``matplotlib``.

the layers it may import (besides itself), then, after ``never``, the third-party
packages none of its modules may import. Every module's imports are read with
``ast`` — at module level, inside functions and under ``TYPE_CHECKING`` alike (a lazy
import is still a dependency); only an ``if __name__ == "__main__":`` block is left
out, since it runs only when the module is the program — and checked against the rule
of the module's layer. The import graph between modules must have no cycle, ``__main__`` blocks
included (the nodes import their base class :mod:`ums_control.ros.runner`, which
imports none of them: composing them is :mod:`ums_control.ros.compose`, and the older
``python -m ums_control.ros.runner`` is the package's own ``__main__.py``). The checks are plain
functions, fed below with a made-up tree that breaks each rule, so they can fail.
"""

from __future__ import annotations

import ast
import re
from collections.abc import Iterable, Mapping
from pathlib import Path

import pytest

import ums_control

ROOT = Path(ums_control.__file__).resolve().parent
PACKAGE = "ums_control"

SHIMS: dict[str, str] = {"ums_control.bagio": "bag"}
"""Old module paths kept for what the README documented: module -> the layer it re-exports."""


# --------------------------------------------------------------------------- the checks


def module_sources(root: Path = ROOT) -> dict[str, str]:
    """Module name -> source of every ``.py`` file of the package."""
    out = {}
    for path in sorted(root.rglob("*.py")):
        parts = list(path.relative_to(root.parent).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path.read_text(encoding="utf-8")
    return out


def _is_main_guard(node: ast.If) -> bool:
    text = ast.unparse(node.test)
    return "__name__" in text and "__main__" in text


def imports_of(module: str, source: str, is_package: bool, main_blocks: bool = False) -> list[str]:
    """Absolute names of everything ``module`` imports (``from a import b``: ``a.b``).

    ``main_blocks``: also the imports of an ``if __name__ == "__main__":`` block (left
    out of the layer rules, kept in the cycle check).
    """
    found: list[str] = []

    def visit(node: ast.AST) -> None:
        if isinstance(node, ast.If) and _is_main_guard(node) and not main_blocks:
            return
        if isinstance(node, ast.Import):
            found.extend(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                if not is_package:
                    base = base[:-1]
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            found.extend(f"{target}.{alias.name}" for alias in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(ast.parse(source))
    return found


def resolve(name: str, modules: Iterable[str]) -> str | None:
    """The longest known module that ``name`` is or lies in (``a.b.c`` -> ``a.b``)."""
    known = set(modules)
    parts = name.split(".")
    for n in range(len(parts), 0, -1):
        candidate = ".".join(parts[:n])
        if candidate in known:
            return candidate
    return None


def layer_of(module: str) -> str | None:
    """``ums_control.bag.reader`` -> ``bag``; ``ums_control.config`` -> ``config``."""
    parts = module.split(".")
    if module in SHIMS:
        return SHIMS[module]
    return parts[1] if len(parts) > 1 else None


_RULE = re.compile(r"Imports:(.*?)(?:\.\s*\n|\.\s*$|\Z)", re.S)


def parse_rule(doc: str) -> tuple[frozenset[str], frozenset[str]] | None:
    """(layers allowed, third-party packages never) of an ``Imports:`` sentence."""
    match = _RULE.search(doc)
    if match is None:
        return None
    text = match.group(1)
    allowed, _, never = text.partition("never")
    names = re.compile(r"``([A-Za-z_][\w.]*)``")
    return frozenset(names.findall(allowed)), frozenset(names.findall(never))


def rules(sources: Mapping[str, str]) -> dict[str, tuple[frozenset[str], frozenset[str]]]:
    """The rule of every layer, from its docstring."""
    out: dict[str, tuple[frozenset[str], frozenset[str]]] = {}
    for module, source in sources.items():
        parts = module.split(".")
        if len(parts) != 2 or module in SHIMS:
            continue
        doc = ast.get_docstring(ast.parse(source)) or ""
        rule = parse_rule(doc)
        if rule is not None:
            out[parts[1]] = rule
    return out


def violations(sources: Mapping[str, str], init_modules: Iterable[str] = ()) -> list[str]:
    """Every import that breaks its layer's rule, one line each."""
    packages = set(init_modules)
    layer_rules = rules(sources)
    problems = []
    for module, source in sorted(sources.items()):
        layer = layer_of(module)
        if layer is None:  # the package's own __init__: the version, nothing else
            continue
        if layer not in layer_rules:
            problems.append(f"{module}: layer {layer!r} states no 'Imports:' rule")
            continue
        allowed, never = layer_rules[layer]
        for name in imports_of(module, source, module in packages):
            top = name.split(".")[0]
            if top == PACKAGE:
                target = resolve(name, sources)
                other = layer_of(target) if target else None
                if other is None or other == layer:
                    continue
                if other not in allowed:
                    problems.append(f"{module} ({layer}) imports {target} ({other})")
            elif top in never:
                problems.append(f"{module} ({layer}) imports {name}, never allowed there")
    return problems


def import_graph(
    sources: Mapping[str, str], init_modules: Iterable[str] = ()
) -> dict[str, set[str]]:
    """Module -> the package modules it imports, ``__main__`` blocks included."""
    packages = set(init_modules)
    graph: dict[str, set[str]] = {}
    for module, source in sources.items():
        names = imports_of(module, source, module in packages, main_blocks=True)
        targets = {resolve(n, sources) for n in names}
        graph[module] = {t for t in targets if t is not None and t != module}
    return graph


def cycles(graph: Mapping[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def connect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph.get(v, ())):
            if w not in index:
                connect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            connect(v)
    return found


def _init_modules(root: Path = ROOT) -> list[str]:
    inits = sorted(root.rglob("__init__.py"))
    return [".".join(p.relative_to(root.parent).parent.parts) for p in inits]


# --------------------------------------------------------------------------- the tree


def test_every_layer_states_its_rule() -> None:
    sources = module_sources()
    layers = {layer_of(m) for m in sources} - {None}
    have = rules(sources)
    assert sorted(layers - set(have)) == []
    for name in (
        "core",
        "systems",
        "config",
        "interface",
        "bag",
        "analysis",
        "studies",
        "system",
        "ros",
    ):
        assert name in have, name
    assert "rclpy" in have["core"][1] and "rclpy" in have["bag"][1]
    assert have["system"][0] == {"core", "systems", "config", "interface", "bag", "analysis"}
    assert {"bench", "cli"} <= set(have)


def test_imports_follow_the_layer_rules() -> None:
    assert violations(module_sources(), _init_modules()) == []


def test_no_import_cycles() -> None:
    graph = import_graph(module_sources(), _init_modules())
    assert "ums_control.ros.runner" in graph
    assert "ums_control.ros.plant_node" not in graph["ums_control.ros.runner"]
    assert "ums_control.ros.runner" in graph["ums_control.ros.plant_node"]
    assert cycles(graph) == []


def test_root_docstring_lists_every_layer() -> None:
    doc = ums_control.__doc__ or ""
    for module in module_sources():
        layer = layer_of(module)
        if layer is not None and module not in SHIMS:
            assert f"``{layer}" in doc, layer


# --------------------------------------------------------------------------- the checks fail


FAKE = {
    "ums_control": '"""Root."""\n',
    "ums_control.core": '"""Core.\n\nImports: no other layer; never ``rclpy``.\n"""\n',
    "ums_control.core.a": "import numpy\n",
    "ums_control.bag": '"""Bags.\n\nImports: ``core``; never ``rclpy``, ``matplotlib``.\n"""\n',
    "ums_control.bag.w": (
        "from ..core import a\n"
        "def f():\n    import rclpy\n"  # a lazy import counts
        "if __name__ == '__main__':\n    import matplotlib\n"  # a __main__ block does not
    ),
    "ums_control.bag.r": "from ..ros import node\nfrom .w import f\n",
    "ums_control.ros": '"""Nodes.\n\nImports: ``core``, ``bag``; ``rclpy``.\n"""\n',
    "ums_control.ros.node": "import rclpy\nfrom . import base\n",
    "ums_control.ros.base": "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
    "    from .node import Node\n",
}


def test_the_rule_check_finds_violations() -> None:
    inits = ["ums_control", "ums_control.core", "ums_control.bag", "ums_control.ros"]
    assert violations(FAKE, inits) == [
        "ums_control.bag.r (bag) imports ums_control.ros.node (ros)",
        "ums_control.bag.w (bag) imports rclpy, never allowed there",
    ]
    unruled = violations({**FAKE, "ums_control.core": '"""No rule."""\n'}, inits)
    assert "ums_control.core.a: layer 'core' states no 'Imports:' rule" in unruled


def test_the_cycle_check_finds_cycles() -> None:
    inits = ["ums_control", "ums_control.core", "ums_control.bag", "ums_control.ros"]
    graph = import_graph(FAKE, inits)
    assert graph["ums_control.bag.w"] == {"ums_control.core.a"}
    assert cycles(graph) == [["ums_control.ros.base", "ums_control.ros.node"]]


def test_the_cycle_check_reads_main_blocks() -> None:
    """A ``__main__`` block that imports a module importing back is a cycle (the old runner)."""
    tree = {
        **FAKE,
        "ums_control.ros.base": "if __name__ == '__main__':\n    from .node import main\n",
    }
    inits = ["ums_control", "ums_control.core", "ums_control.bag", "ums_control.ros"]
    assert cycles(import_graph(tree, inits)) == [["ums_control.ros.base", "ums_control.ros.node"]]
    assert violations(tree, inits) == violations(FAKE, inits)  # the layer rules skip it


@pytest.mark.parametrize(
    ("doc", "allowed", "never"),
    [
        ("x\n\nImports: ``core``, ``bag``; never ``rclpy``.\n", {"core", "bag"}, {"rclpy"}),
        ("Imports: no other layer; never ``rclpy``, ``mcap``.", set(), {"rclpy", "mcap"}),
        ("Imports: ``core``,\n``bag``.\n\nLater ``never`` ``x``.", {"core", "bag"}, set()),
    ],
)
def test_parse_rule(doc: str, allowed: set[str], never: set[str]) -> None:
    assert parse_rule(doc) == (allowed, never)
