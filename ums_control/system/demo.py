"""``ums-control demo``: the paper's comparisons through the ROS 2 nodes, report included.

``demo fjm --out DIR``
    The paper's FJM baseline (``fjm_smo_hsmc``) and proposed scheme
    (``fjm_pbsmo_pbhsmc``) through the ROS nodes in lock-step, 30 s each
    (:func:`~ums_control.system.launcher.run_system`); both bags under ``DIR/bags/``,
    then :func:`ums_control.analysis.report.report` of the two bags into ``DIR``
    (``metrics.json``, ``table.md``, figures, ``report.md``), and a check that each
    bag's metrics equal the offline simulation of its scenario.
``demo usv --out DIR``
    ``usv_pbhsmc`` and ``usv_pbhsmc_sat`` the same way, 100 s each.
"""

from __future__ import annotations

import shutil
import sys
import time
from pathlib import Path
from typing import Any

from ..systems import SYSTEMS

__all__ = ["DEMOS", "run_demo"]

DEMOS: dict[str, tuple[tuple[str, ...], float]] = {
    s.name: s.demo for s in SYSTEMS.values() if s.demo is not None
}
"""Demo name (the system's) → (scenarios, duration [s]): each shipped system's ``demo``."""


def _is_bag(path: Path) -> bool:
    return path.is_dir() and ((path / "metadata.yaml").is_file() or any(path.glob("*.mcap")))


def _offline_check(bag: Path, metrics: dict[str, Any]) -> str:
    """One line comparing a bag's metrics with the offline simulation of its scenario."""
    import math

    from ..analysis.run_json import metrics_json
    from ..bag.signals import signals_from_bag
    from ..config import load_scenario
    from ..core.simulate import simulate

    res = signals_from_bag(bag)
    sf = load_scenario(res.meta["scenario"])
    off = metrics_json(
        simulate(
            sf.scenario,
            duration=res.meta["duration"],
            disturbance=res.meta["disturbance"],
            seed=res.meta["seed"],
        )
    )
    worst = 0.0

    def walk(a: Any, b: Any) -> None:
        nonlocal worst
        if isinstance(a, list) and isinstance(b, list):
            for x, y in zip(a, b):
                walk(x, y)
        elif isinstance(a, (int, float)) and isinstance(b, (int, float)):
            if not isinstance(a, bool):
                d = abs(float(a) - float(b)) / max(abs(float(a)), abs(float(b)), 1e-300)
                worst = max(worst, d if math.isfinite(d) else math.inf)
        elif a != b:
            worst = math.inf

    for k in metrics:
        walk(metrics[k], off.get(k))
    verdict = "equal" if worst <= 1e-9 else "DIFFERENT"
    return f"{verdict} to the offline simulation (max relative difference {worst:.3g})"


def run_demo(
    system: str,
    out_dir: str | Path | None = None,
    *,
    duration: float | None = None,
    domain_id: int | None = None,
    quiet: bool = False,
    compose: bool = False,
) -> int:
    """``ums-control demo SYSTEM``: both demo runs, their bags and the report (see above).

    Progress goes to stderr, the paths to stdout; returns the exit status (0 done,
    the failed run's status, 2 when a non-bag is in the way). ``compose``: the three
    nodes in one process (``ums-control run --compose``), the same nodes and bag.
    """
    from ..analysis.report import report
    from .launcher import EXIT_OK, run_system

    scenarios, default_duration = DEMOS[system]
    duration = default_duration if duration is None else float(duration)
    out = Path(out_dir or f"out/demo-{system}").resolve()
    bags_dir = out / "bags"
    bags_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    bags: list[Path] = []
    for i, name in enumerate(scenarios):
        bag = bags_dir / name
        if bag.exists():
            if not _is_bag(bag):
                print(f"error: {bag} exists and is not a bag; not overwriting", file=sys.stderr)
                return 2
            print(f"replacing the previous demo bag {bag}", file=sys.stderr)
            shutil.rmtree(bag)
        print(
            f"[{i + 1}/{len(scenarios)}] {name}: {duration:g} s in lock-step through the ROS "
            + ("nodes, composed in one process" if compose else "nodes"),
            file=sys.stderr,
        )
        res = run_system(
            name,
            mode="lockstep",
            duration=duration,
            bag=bag,
            domain_id=domain_id,
            progress=False if quiet else None,
            compose=compose,
        )
        if res.exit_code != EXIT_OK:
            print(f"error: demo run {name} failed: {res.message}", file=sys.stderr)
            print(f"bag: {res.bag}")
            return res.exit_code
        size = sum(f.stat().st_size for f in res.bag.rglob("*") if f.is_file())
        print(
            f"  bag {res.bag} ({size / 1e6:.1f} MB, {sum(res.counts.values())} messages, "
            f"{res.wall_time:.1f} s wall; processes: {', '.join(sorted(res.exit_codes))})",
            file=sys.stderr,
        )
        bags.append(res.bag)
    rep = report(bags, out, labels=list(scenarios))
    for name, bag in zip(scenarios, bags):
        try:
            line = _offline_check(bag, rep.metrics[name])
        except Exception as exc:  # noqa: BLE001 - a check, never fatal
            line = f"offline comparison failed: {exc}"
        print(f"  {name}: bag metrics {line}", file=sys.stderr)
    print(f"demo done in {time.monotonic() - t0:.1f} s wall")
    for b in bags:
        print(f"bag: {b}")
    print(f"report: {rep.report_md}")
    print(f"output: {out}")
    return 0
