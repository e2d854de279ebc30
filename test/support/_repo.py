"""Where the tests are: the repository root and the test tree (one place, not ``parents[n]``).

Every test module and helper takes the repository root from here, so moving a test file
between the directories of ``test/`` changes nothing in it.
"""

from __future__ import annotations

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
"""The repository root (``test/support/`` is two levels below it)."""
TEST = REPO / "test"
"""The test tree (``conftest.py`` at its top, helpers in ``support/``)."""
SUPPORT = TEST / "support"
