"""One concept per module, about 500 lines at most: the modules still over are listed.

Every ``.py`` file of ``ums_control`` has at most :data:`LIMIT` lines, except the ones
on :data:`STILL_OVER`, whose split is under way (issue 27). The list only shrinks: a
module over the limit that is not on it fails, and so does a listed module that is no
longer over (or no longer exists) — take it off the list. The check is a plain
function, fed below with a made-up tree that breaks each rule, so it can fail.
"""

from __future__ import annotations

from collections.abc import Collection
from pathlib import Path

import pytest

import ums_control

ROOT = Path(ums_control.__file__).resolve().parent
LIMIT = 500
"""Lines a module may have (``wc -l``: newline-terminated lines)."""

STILL_OVER: frozenset[str] = frozenset()
"""Modules (paths relative to ``ums_control/``) over :data:`LIMIT` until their split."""


def line_counts(root: Path) -> dict[str, int]:
    """Path relative to ``root`` (POSIX) -> number of lines, for every ``.py`` file."""
    return {
        p.relative_to(root).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
        for p in sorted(root.rglob("*.py"))
    }


def size_problems(counts: dict[str, int], allowed: Collection[str], limit: int) -> list[str]:
    """One line per module over ``limit`` not in ``allowed``, and per stale entry."""
    out = [
        f"{path}: {n} lines > {limit}; split it by concept (or, while it is being split, "
        "list it in STILL_OVER)"
        for path, n in sorted(counts.items())
        if n > limit and path not in allowed
    ]
    for path in sorted(allowed):
        if path not in counts:
            out.append(f"{path}: on STILL_OVER but no such module; take it off the list")
        elif counts[path] <= limit:
            out.append(
                f"{path}: on STILL_OVER but {counts[path]} lines <= {limit}; take it off the list"
            )
    return out


def test_no_module_over_the_limit_unless_listed() -> None:
    assert size_problems(line_counts(ROOT), STILL_OVER, LIMIT) == []


def _tree(tmp_path: Path, sizes: dict[str, int]) -> Path:
    for rel, n in sizes.items():
        p = tmp_path / "pkg" / rel
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x = 1\n" * n, encoding="utf-8")
    return tmp_path / "pkg"


def test_the_check_counts_lines_of_every_module(tmp_path: Path) -> None:
    root = _tree(tmp_path, {"a.py": 3, "sub/b.py": 501, "sub/__init__.py": 0})
    assert line_counts(root) == {"a.py": 3, "sub/__init__.py": 0, "sub/b.py": 501}


@pytest.mark.parametrize(
    ("sizes", "allowed", "expected"),
    [
        ({"a.py": 500, "b.py": 10}, set(), []),
        ({"a.py": 501}, set(), ["a.py: 501 lines > 500"]),
        ({"a.py": 501}, {"a.py"}, []),
        ({"a.py": 500}, {"a.py"}, ["a.py: on STILL_OVER but 500 lines <= 500"]),
        ({"a.py": 10}, {"gone.py"}, ["gone.py: on STILL_OVER but no such module"]),
    ],
)
def test_the_check_fails_an_unlisted_big_module_and_a_stale_entry(
    tmp_path: Path, sizes: dict[str, int], allowed: set[str], expected: list[str]
) -> None:
    problems = size_problems(line_counts(_tree(tmp_path, sizes)), allowed, 500)
    assert len(problems) == len(expected)
    for line, start in zip(problems, expected):
        assert line.startswith(start)
