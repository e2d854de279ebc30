"""``make figures`` writes exactly the committed ``resource/figures/fig*.png``.

The target is run as a user runs it, with short runs (``FIGURES_SIM="--duration 1"``) into
a temporary directory; the names it writes, with the one PNG ``make bench-load`` writes,
must be the PNGs committed under ``resource/figures/``. Pixels are not compared.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

from _repo import REPO

FIGURES = "resource/figures"


def _committed() -> set[str]:
    out = subprocess.run(
        ["git", "-C", str(REPO), "ls-files", "--", f"{FIGURES}/*.png"],
        capture_output=True, text=True, check=True,
    ).stdout  # fmt: skip
    return {Path(line).name for line in out.splitlines() if line}


def _bench_load_figures() -> set[str]:
    """The PNGs of ``resource/figures`` that ``make bench-load`` writes (its --figure)."""
    text = (REPO / "Makefile").read_text(encoding="utf-8")
    return set(re.findall(rf"--figure {re.escape(FIGURES)}/(\S+\.png)", text))


def test_make_figures_writes_the_committed_figures(tmp_path: Path) -> None:
    out, work = tmp_path / "figures", tmp_path / "work"
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(REPO), env.get("PYTHONPATH")]))
    cmd = [
        "make", "-s", "-C", str(REPO), "-o", ".venv/.installed", "figures",
        f"PY={sys.executable}", f"FIGURES_DIR={out}", f"FIGURES_WORK={work}",
        "FIGURES_SIM=--duration 1",
    ]  # fmt: skip
    p = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600, check=False)
    assert p.returncode == 0, p.stdout + p.stderr
    written = {f.name for f in out.iterdir()}
    assert written and all(name.endswith(".png") for name in written), written
    bench = _bench_load_figures()
    assert bench == {"soak_1khz.png"}
    assert _committed() == written | bench
    assert not written & bench
