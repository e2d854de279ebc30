"""Every ROS parameter is declared from the parameter table, at one call site.

A node's parameters are rows of :data:`ums_control.params.SCHEMA`, declared by
:func:`ums_control.ros.param_declare.declare_row` (with the row's descriptor). A
``declare_parameter(`` or ``declare_parameters(`` call anywhere else in the package
(an inline default, as the recorder once had) fails here; the in-process check that
each node's declared names are its rows is ``test/ros/test_param_table_nodes.py``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import ums_control

ROOT = Path(ums_control.__file__).resolve().parent
ALLOWED = {("ums_control/ros/param_declare.py", "declare_row")}
"""(file, enclosing function) of the one call site."""


def declaration_sites(source: str, path: str) -> set[tuple[str, str]]:
    """(path, enclosing function) of every ``.declare_parameter(s)(`` call in ``source``."""
    found: set[tuple[str, str]] = set()

    def visit(node: ast.AST, func: str) -> None:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            func = node.name
        if (
            isinstance(node, ast.Call)
            and isinstance(node.func, ast.Attribute)
            and node.func.attr in ("declare_parameter", "declare_parameters")
        ):
            found.add((path, func))
        for child in ast.iter_child_nodes(node):
            visit(child, func)

    visit(ast.parse(source), "<module>")
    return found


def test_the_package_declares_parameters_only_from_the_table() -> None:
    sites: set[tuple[str, str]] = set()
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).as_posix()
        sites |= declaration_sites(path.read_text(encoding="utf-8"), rel)
    assert sites == ALLOWED, sorted(sites - ALLOWED)


def test_the_check_finds_an_inline_declaration() -> None:
    """A made-up module that declares a parameter of its own is found."""
    src = (
        "class R:\n"
        "    def _param(self, name, default):\n"
        "        self.declare_parameter(name, default)\n"
    )
    assert declaration_sites(src, "x.py") == {("x.py", "_param")}
