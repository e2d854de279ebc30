"""Values and directories a test session computes once, whatever the xdist worker.

A module-scoped fixture is made once per *worker*: with ``pytest -n 2 --dist worksteal``
the tests of one module may run on both workers, and each then computes the fixture
(test_open_loop.py's 36 s linear programme ran twice per ``make test``). These helpers
keep the result in the session's shared directory (:func:`_demo_bags.shared_dir`, made
by test/conftest.py and inherited by the workers, removed at exit): the first process
computes it under a file lock, the others wait and read it.
"""

from __future__ import annotations

import pickle
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from _demo_bags import locked, shared_dir

T = TypeVar("T")


def _root() -> Path:
    root = shared_dir() / "shared"
    root.mkdir(exist_ok=True)
    return root


def shared_value(key: str, compute: Callable[[], T]) -> T:
    """``compute()`` once per session (pickled under ``key``), its copy in every process."""
    root = _root()
    path = root / f"{key}.pickle"
    with locked(root / f"{key}.lock"):
        if path.is_file():
            with path.open("rb") as f:
                value: T = pickle.load(f)
            return value
        value = compute()
        tmp = path.with_suffix(".partial")
        with tmp.open("wb") as f:
            pickle.dump(value, f)
        tmp.replace(path)
    return value


def shared_directory(key: str, fill: Callable[[Path], object]) -> Path:
    """A directory ``fill(directory)`` wrote once per session; a failed fill is redone."""
    root = _root()
    directory = root / key
    done = root / f"{key}.done"
    with locked(root / f"{key}.lock"):
        if not done.is_file():
            shutil.rmtree(directory, ignore_errors=True)
            directory.mkdir()
            fill(directory)
            done.touch()
    return directory
