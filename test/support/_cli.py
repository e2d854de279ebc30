"""What a CLI test asserts of a refusal: one ``error:`` line on stderr, no traceback."""

from __future__ import annotations


def one_line_error(err: str, *words: str) -> None:
    """Assert ``err`` is one ``error: ...`` line (warnings aside) containing every word."""
    lines = [ln for ln in err.splitlines() if not ln.startswith("warning:")]
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    for w in words:
        assert w in lines[0], (w, lines[0])
