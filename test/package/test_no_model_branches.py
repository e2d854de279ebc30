"""No module outside ``ums_control/systems/`` branches on a model's name.

Every layer asks the system's description (:func:`ums_control.systems.system_for`)
instead: ``system.has_observer``, ``system.node_roles``, ``system.metrics(...)``.
Adding a system then touches its own description only. Two detectors, each fed
below with made-up sources that break the rule, so they can fail:

- the regex of issue 27 on the text (``== "fjm"``, ``in ("usv", ...)``), plus the
  name on the left (``"fjm" == model``);
- the parse tree: a comparison with a name among its operands (also inside a tuple,
  list or set), ``match``/``case`` on a name, a dict literal keyed by a name, and a
  subscript by a name (``TABLE["usv"]``).
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

import ums_control

ROOT = Path(ums_control.__file__).resolve().parent
NAMES = frozenset({"fjm", "usv", "class1"})
EXEMPT = ROOT / "systems"

_REGEX = (
    re.compile(r"""(==|!=|\bin) *[(\[{]?["'](fjm|usv|class1)["']"""),
    re.compile(r"""["'](fjm|usv|class1)["'] *(==|!=)"""),
)


def _is_name(node: ast.AST) -> bool:
    return isinstance(node, ast.Constant) and node.value in NAMES


def _holds_name(node: ast.AST) -> bool:
    if _is_name(node):
        return True
    if isinstance(node, (ast.Tuple, ast.List, ast.Set)):
        return any(_is_name(e) for e in node.elts)
    return False


def branches(source: str) -> list[tuple[int, str]]:
    """``(line, what)`` of every place ``source`` branches on a model's name."""
    found: set[tuple[int, str]] = set()
    for i, line in enumerate(source.splitlines(), 1):
        code = line.split("#", 1)[0]
        if any(r.search(code) for r in _REGEX):
            found.add((i, "comparison"))
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Compare):
            if any(_holds_name(x) for x in (node.left, *node.comparators)):
                found.add((node.lineno, "comparison"))
        elif isinstance(node, ast.match_case):
            pats = [p for p in ast.walk(node.pattern) if isinstance(p, ast.MatchValue)]
            if any(_is_name(p.value) for p in pats):
                found.add((node.pattern.lineno, "case"))
        elif isinstance(node, ast.Dict):
            if any(k is not None and _is_name(k) for k in node.keys):
                found.add((node.lineno, "dict keyed by a name"))
        elif isinstance(node, ast.Subscript) and _is_name(node.slice):
            found.add((node.lineno, "lookup by a name"))
    return sorted(found)


def test_no_module_outside_systems_branches_on_a_model_name() -> None:
    bad = []
    for path in sorted(ROOT.rglob("*.py")):
        if EXEMPT in path.parents:
            continue
        for line, what in branches(path.read_text(encoding="utf-8")):
            bad.append(f"{path.relative_to(ROOT.parent)}:{line}: {what}")
    assert bad == []


def test_the_systems_are_registered() -> None:
    from ums_control.systems import SYSTEMS, ConfigError, system_for

    assert {"fjm", "usv"} <= set(SYSTEMS)
    assert system_for("fjm").has_observer and not system_for("usv").has_observer
    with pytest.raises(
        ConfigError, match=r"unknown model 'robot'; registered systems: fjm, usv, class1"
    ):
        system_for("robot")


@pytest.mark.parametrize(
    ("source", "what"),
    [
        ('if model == "fjm":\n    pass\n', "comparison"),
        ('x = 2 if m != "usv" else 3\n', "comparison"),
        ('ok = model in ("fjm", "usv")\n', "comparison"),
        ('ok = model in {"usv"}\n', "comparison"),
        ('ok = "fjm" == model\n', "comparison"),
        ("ok = model == 'class1'\n", "comparison"),
        ('match model:\n    case "usv":\n        pass\n', "case"),
        ('KEYS = {"fjm": 1, "usv": 2}\n', "dict keyed by a name"),
        ('k = TABLE["usv"]\n', "lookup by a name"),
    ],
)
def test_the_detector_sees_each_kind_of_branch(source: str, what: str) -> None:
    assert what in {w for _, w in branches(source)}


def test_the_detector_lets_labels_and_questions_pass() -> None:
    ok = (
        'SimResult("fjm", sig, meta)\n'
        "if system_for(model).has_observer:\n    pass\n"
        "roles = system.node_roles  # the USV has no observer: == 'usv' in a comment\n"
    )
    assert branches(ok) == []
