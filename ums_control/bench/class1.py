"""``model: class1`` beside ``model: fjm``: the FJM as expressions against its own code.

``config/fjm_class1.yaml`` is Eq. 48 written as a system of class (1); it runs the same
closed loop as ``fjm_pbsmo_pbhsmc.yaml``. Two figures per model, measured one after the
other in this process:

* a single 30 s run (``simulate``, nominal disturbance), best of several: the scalar
  path (the expressions through :mod:`math`);
* one batch of :data:`BATCH_RUNS` runs (:func:`~ums_control.core.montecarlo.run_batch`,
  the kernel a study's task runs) with the plant's stiffness drawn per run, ±20 %
  (``--vary plant.K=±20%``: per-run constants, the expressions on numpy arrays), in
  µs per run-sample; and the largest relative difference of the two batches' IAE
  (the same drawn stiffnesses: the same closed loops).

Times are the process's CPU time (:func:`time.process_time`), not the wall clock: the
two models are compared on a machine other work shares, where the wall clock of one
run swung by 60 % with the load (the FJM: 30 to 48 µs per sample, 2026-12-24) and its
CPU time less (24 to 29 µs, docs/benchmarks.md).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

BATCH_RUNS = 1000
"""Runs in the batch figure."""
BATCH_DURATION = 3.0
"""Simulated time of each run of the batch [s] (0.5 s with ``--quick``)."""
SINGLE_DURATION = 30.0
FILES = (("fjm", "fjm_pbsmo_pbhsmc"), ("class1", "fjm_class1"))
"""(key, scenario) of the two rows of each figure."""


def _best_of(fn: Any, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.process_time()
        fn()
        best = min(best, time.process_time() - t0)
    return best


def class1_benchmark(quick: bool = False) -> dict[str, Any]:
    """The figures of the module doc, keyed ``class1_bench_<model>_...``."""
    from ..config import load_scenario
    from ..core.montecarlo import run_batch
    from ..core.simulate import simulate
    from ..studies.vary import design, parse_variations, run_spec

    single = 1.0 if quick else SINGLE_DURATION
    batch_t = 0.5 if quick else BATCH_DURATION
    out: dict[str, Any] = {}
    iae: list[Any] = []
    for key, name in FILES:
        sf = load_scenario(name)
        scn = sf.scenario

        def one_run(scn: Any = scn) -> None:
            simulate(scn, duration=single, disturbance="nominal")

        one_run()  # compiles the expressions once (cached), as a study's first task does
        t = _best_of(one_run, 2 if quick else 3)
        samples = int(round(single / scn.run.dt)) + 1
        out[f"class1_bench_{key}_single_{single:g}s_s"] = round(t, 3)
        out[f"class1_bench_{key}_single_us_per_sample"] = round(t / samples * 1e6, 1)
        var = parse_variations(sf, ["plant.K=±20%"])
        rows = design(var, "random", n=BATCH_RUNS, seed=0)
        specs = [run_spec(sf, var, row, i) for i, row in enumerate(rows)]
        t0 = time.process_time()
        res = run_batch(scn, specs, duration=batch_t, disturbance="nominal")
        tb = time.process_time() - t0
        n = BATCH_RUNS * (int(round(batch_t / scn.run.dt)) + 1)
        out[f"class1_bench_{key}_batch_{BATCH_RUNS}x{batch_t:g}s_s"] = round(tb, 2)
        out[f"class1_bench_{key}_batch_us_per_run_sample"] = round(tb / n * 1e6, 3)
        iae.append(res.metrics["iae"])
    # the same drawn stiffnesses (same design seed): the same closed loops
    out["class1_bench_batch_iae_max_rel_diff"] = float(np.max(np.abs(iae[1] - iae[0]) / iae[0]))
    return out


if __name__ == "__main__":  # python -m ums_control.bench.class1 [--quick]
    import json
    import sys

    print(json.dumps(class1_benchmark(quick="--quick" in sys.argv), indent=2))
