"""``ums-control tune``: CMA-ES over controller and observer gains, worst case over conditions.

Each generation CMA-ES (the ``cma`` package, in log coordinates between the bounds of
:data:`~ums_control.core.tuning.FJM_SPACE` / ``USV_SPACE``) proposes a population; every
candidate is checked against the docs/design.md §5 constraints (rejected ones are not simulated)
and the others are simulated on every condition at once — all candidates × conditions
of a generation are one set of batch tasks on the :class:`~ums_control.studies.Backend`.
A candidate's score is the worst case over its runs of the largest target ratio
(:mod:`ums_control.core.tuning_targets`); CMA-ES minimises it.

Screening runs are short (``screen_duration``; USV: a few seeds); at the end the best
distinct candidates are confirmed over the full duration on the full conditions (USV:
every seed), and the best confirmed one is the result. The start file's own gains are
confirmed with them; a result that ranks behind them is not written as a parameter file
unless forced (:func:`~ums_control.studies.tune_outputs.write_outputs`, which also
renders the summary). The same seed gives the same search on every backend (the
evaluations are bit-identical and CMA-ES is seeded).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..config import ScenarioFile
from ..core import tuning as tn
from ..core import tuning_checks as tc
from ..core import tuning_targets as tt
from ..core.montecarlo import BatchTask, RunSpec, run_task
from ..core.scenario import FJMScenario
from ..systems import TuningSpec, system_for
from .engine import Backend
from .study import default_chunk


@dataclass
class Evaluation:
    """A candidate's runs on a set of conditions.

    Attributes
    ----------
    score : float
        What CMA-ES minimises: ``targets`` plus the FJM's chattering preference
        (:func:`~ums_control.core.tuning_targets.chatter_penalty`); where a hard target is missed,
        :data:`~ums_control.core.tuning.HARD_MISSED` plus the worst hard ratio instead.
    targets : float
        Worst-case target ratio (≤ 1: every target met in every run).
    hard : float
        Worst-case ratio of the hard targets (0 without any; ≤ 1: all met).
    binding : str
        The target that sets the score; ``condition``: where.
    per_condition : list of dict
        Per condition: name, worst of each metric that has a target, the ratios.
    """

    score: float
    targets: float
    binding: str
    condition: str
    per_condition: list[dict[str, Any]]
    hard: float = 0.0


@dataclass
class TuneResult:
    """Outcome of :func:`tune` (see the module doc).

    ``confirmed`` is the evaluation that chose the result (full duration and conditions);
    ``start`` the start file's own gains on the same runs, to compare with
    (:attr:`worse_than_start`); the header and ``tune.json`` report these two.
    """

    model: str
    scenario: str
    space: list[str]
    controller: Any
    observer: Any
    gains: dict[str, float]
    constraints: dict[str, Any]
    screen: Evaluation
    confirmed: Evaluation
    confirmed_others: list[dict[str, Any]]
    history: list[dict[str, Any]]
    settings: dict[str, Any]
    elapsed_s: float
    evaluated: int
    pruned: int
    interrupted: bool = False
    notes: list[str] = field(default_factory=list)
    start: Evaluation | None = None

    @property
    def meets(self) -> bool:
        """Every target met in every condition (full duration)."""
        return self.confirmed.targets <= 1.0

    @property
    def worse_than_start(self) -> bool:
        """The result ranks behind the start's own gains on the confirmation conditions."""
        return self.start is not None and rank_key(self.confirmed) > rank_key(self.start)


def rank_key(ev: Evaluation) -> tuple[bool, float]:
    """How confirmed evaluations rank (smaller first): targets met, then the score."""
    return (ev.targets > 1.0, ev.score)


def _tuning_of(model: str) -> TuningSpec:
    """How ``model`` is tuned; a system without a tuner is one line."""
    make = system_for(model).tuning
    if make is None:
        raise ValueError(f"system {model!r} has no tuner")
    return make()


def _tuning_for(sf: ScenarioFile) -> TuningSpec:
    """How ``sf`` is tuned (its system's spec, bound to the file where it depends on it)."""
    spec = _tuning_of(sf.model)
    return spec.bind(sf.scenario) if spec.bind is not None else spec


def _evaluate(
    sf: ScenarioFile,
    cands: Sequence[tuple[Any, Any]],
    conditions: Sequence[tn.Condition],
    duration: float,
    backend: Backend,
    chunk: int | None,
    hard: Sequence[str] = (),
    spec: TuningSpec | None = None,
) -> tuple[list[Evaluation], bool]:
    """Simulate every candidate on every condition (as few batch tasks as fit)."""
    scn = sf.scenario
    spec = spec or _tuning_for(sf)
    runs_of = spec.condition_runs or tn.condition_runs
    groups: dict[str, list[tuple[int, int, RunSpec]]] = {}
    for ci, (ctl, obs) in enumerate(cands):
        kw: dict[str, Any] = {"controller": ctl}
        if obs is not None:
            kw["observer"] = obs
        for ki, cond in enumerate(conditions):
            for run in runs_of(scn, cond, **kw):
                groups.setdefault(cond.disturbance, []).append((ci, ki, run))
    total = sum(len(v) for v in groups.values())
    size = chunk or default_chunk(total, backend.n_workers)
    tasks: list[BatchTask] = []
    owners: list[list[tuple[int, int]]] = []
    for kind, runs in groups.items():
        for s in range(0, len(runs), size):
            part = runs[s : s + size]
            tasks.append(BatchTask(len(tasks), scn, tuple(r[2] for r in part), duration, kind))
            owners.append([(r[0], r[1]) for r in part])
    res = backend.map(run_task, tasks)
    metrics: list[list[list[dict[str, float]]]] = [[[] for _ in conditions] for _ in cands]
    for own, r in zip(owners, res.results):
        if r is None:
            continue
        m = r[1].metrics
        for j, (ci, ki) in enumerate(own):
            metrics[ci][ki].append({k: float(v[j]) for k, v in m.items()})
    dt = float(scn.run.dt)
    out = [_score(spec, conditions, per, duration, dt, hard) for per in metrics]
    return out, res.interrupted


def _score(
    model: str | TuningSpec,
    conditions: Sequence[tn.Condition],
    per: list[list[dict[str, float]]],
    duration: float,
    dt: float,
    hard: Sequence[str] = (),
) -> Evaluation:
    spec = _tuning_of(model) if isinstance(model, str) else model
    worst = (-math.inf, "", "")
    worst_hard = 0.0
    chatter = 0.0
    rows = []
    tv_limit = float(getattr(spec.targets(), "effort_tv_rate", tt.CHATTER_RATE))
    for cond, runs in zip(conditions, per):
        if not runs:  # interrupted
            return Evaluation(math.inf, math.inf, "", "", [], math.inf)
        m = {k: np.array([r[k] for r in runs]) for k in runs[0]}
        ratios = spec.ratios(m, duration, dt)
        score, target, i = tt.worst_case(ratios)
        for name in hard:
            worst_hard = max(worst_hard, float(np.max(ratios[name])))
        if spec.chatter:
            chatter = max(chatter, tt.chatter_penalty(m, duration, tv_limit))
        if score > worst[0]:
            worst = (score, target, cond.name)
        keys = spec.summary_keys
        row: dict[str, Any] = {"condition": cond.name, "runs": len(runs), "score": score,
                               "binding": target}  # fmt: skip
        for k in keys:
            v = m[k]
            row[k] = float(np.nan) if np.isnan(v).any() else float(v.max())
        row["ratios"] = {k: float(r.max()) for k, r in ratios.items()}
        rows.append(row)
    score = min(worst[0] + chatter, tt.DIVERGED)
    if worst_hard > 1.0:
        score = tn.HARD_MISSED + worst_hard
    return Evaluation(score, worst[0], worst[1], worst[2], rows, worst_hard)


def _constraints(
    sf: ScenarioFile, ctl: Any, obs: Any, first_command: bool = False
) -> dict[str, Any]:
    scn = sf.scenario
    check = _tuning_for(sf).constraints
    if check is not None:
        return check(scn, ctl, obs, first_command)
    if isinstance(scn, FJMScenario):
        return tc.fjm_constraints(scn, ctl, obs, first_command=first_command)
    return tc.usv_constraints(scn, ctl, first_command=first_command)


def evaluate(
    sf: ScenarioFile,
    *,
    backend: Backend,
    duration: float | None = None,
    conditions: Sequence[str] = (),
    seeds: int = 100,
    chunk: int | None = None,
) -> tuple[Evaluation, float]:
    """The file's own gains on the tuner's conditions (``tune --evaluate``): no search, no
    docs/design.md §5 constraints (so a file they cannot check, e.g. with the integral
    extension, is measured all the same).

    Returns
    -------
    Evaluation, float
        Its figures per condition; the simulated duration T [s].

    Raises
    ------
    ValueError
        A condition name the system's tuner has not.
    """
    spec = _tuning_for(sf)
    t_full = float(duration or spec.duration)
    conds = spec.conditions(range(seeds))
    if conditions:
        names = [c.name for c in conds]
        wrong = [c for c in conditions if c not in names]
        if wrong:
            raise ValueError(f"--condition {', '.join(wrong)}: one of {', '.join(names)}")
        conds = tuple(c for c in conds if c.name in conditions)
    start = (sf.scenario.controller, getattr(sf.scenario, "observer", None))
    (ev,), _ = _evaluate(sf, [start], conds, t_full, backend, chunk, (), spec)
    return ev, t_full


def tune(
    sf: ScenarioFile,
    *,
    backend: Backend,
    generations: int = 60,
    popsize: int | None = None,
    seed: int = 1,
    sigma0: float = 1.0,
    screen_duration: float | None = None,
    duration: float | None = None,
    screen_seeds: int = 8,
    seeds: int = 100,
    confirm: int = 4,
    chunk: int | None = None,
    progress: bool = False,
    prune_first_command: bool = False,
    hard: Sequence[str] = (),
    conditions: Sequence[str] = (),
) -> TuneResult:
    """Robust gains for ``sf``'s scheme by CMA-ES (module doc).

    Parameters
    ----------
    sf : ScenarioFile
        Start point (its gains) and everything that is not searched.
    generations : int
        CMA-ES iterations.
    popsize : int, optional
        Candidates per generation (default CMA-ES's 4 + 3 ln n).
    seed : int
        Seed of CMA-ES (>= 1).
    sigma0 : float
        Initial step in log coordinates (1: a factor e).
    screen_duration, duration : float, optional
        Screening and confirmation run lengths [s] (FJM defaults 11 s, covering both
        extremes of x3d at 2.09 s and 10.47 s, and 30 s; USV 40 s and 100 s).
    screen_seeds, seeds : int
        USV: disturbance seeds 0.. of screening and confirmation.
    confirm : int
        Distinct best screened candidates confirmed over the full conditions.
    prune_first_command : bool
        Also prune a candidate whose first command (the same in every condition) already
        exceeds a peak-effort target: the search then stays where that target can hold.
    hard : sequence of str
        Targets met first (the system's ``TuningSpec.target_names``): a candidate
        that misses one ranks behind every candidate that meets them all, whatever its
        other ratios; among those, the worst ratio over every target decides. For a
        target that no gain set can meet (docs/studies.md), this keeps the search from
        trading the ones that can be met against it.
    conditions : sequence of str
        FJM: evaluate only these of the conditions (their names, e.g. ``no
        disturbance``; default all eight). A question, not a tuning: do the targets
        hold on the nominal plant alone (docs/studies.md)?
    """
    import cma

    if seed < 1:
        raise ValueError("--seed must be >= 1 (CMA-ES reads 0 as 'from the clock')")
    model = sf.model
    spec = _tuning_for(sf)
    unknown = sorted(set(hard) - set(spec.target_names))
    if unknown:
        raise ValueError(
            f"--hard {', '.join(unknown)}: not a target of the {model} "
            f"(one of {', '.join(spec.target_names)})"
        )
    hard = tuple(dict.fromkeys(hard))
    space = spec.space()
    t_screen = float(screen_duration or spec.screen_duration)
    t_full = float(duration or spec.duration)
    cond_screen = spec.conditions(range(screen_seeds))
    cond_full = spec.conditions(range(seeds))
    if conditions:
        names = [c.name for c in cond_full]
        wrong = [c for c in conditions if not spec.named_conditions or c not in names]
        if wrong:
            raise ValueError(
                f"--condition {', '.join(wrong)}: not a condition of the {model} tuner"
                + (f" (one of {', '.join(names)})" if spec.named_conditions else " (FJM only)")
            )
        cond_screen = tuple(c for c in cond_screen if c.name in conditions)
        cond_full = tuple(c for c in cond_full if c.name in conditions)
    lo, hi = tn.bounds(space)
    x0 = np.clip(tn.encode(sf.scenario, space), np.array(lo) + 1e-9, np.array(hi) - 1e-9)
    opts: dict[str, Any] = {"seed": int(seed), "bounds": [lo, hi], "verbose": -9, "verb_log": 0}
    if popsize:
        opts["popsize"] = int(popsize)
    es = cma.CMAEvolutionStrategy(x0.tolist(), sigma0, opts)
    t0 = time.perf_counter()
    history: list[dict[str, Any]] = []
    seen: dict[tuple[float, ...], tuple[float, Any, Any, Evaluation]] = {}
    evaluated = pruned = 0
    interrupted = False
    bar: Any = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=generations, desc=f"tune {sf.name}", unit="gen")
    try:
        for gen in range(generations):
            xs = es.ask()
            cands = [tn.decode(sf.scenario, space, x) for x in xs]
            checks = [_constraints(sf, c, o, prune_first_command) for c, o in cands]
            ok = [i for i, c in enumerate(checks) if c["passed"]]
            evals, interrupted = _evaluate(
                sf, [cands[i] for i in ok], cond_screen, t_screen, backend, chunk, hard, spec
            )
            if interrupted:
                break
            scores = [tn.PRUNED + float(c["violation"]) for c in checks]
            for i, ev in zip(ok, evals):
                scores[i] = ev.score
                key = tuple(tn.gains_dict(space, *cands[i]).values())
                if key not in seen or ev.score < seen[key][0]:
                    seen[key] = (ev.score, cands[i][0], cands[i][1], ev)
            evaluated += len(ok)
            pruned += len(xs) - len(ok)
            es.tell(xs, scores)
            finite = [s for s in scores if s < tn.PRUNED]
            history.append(
                {
                    "generation": gen,
                    "best": min(scores),
                    "median_evaluated": float(np.median(finite)) if finite else None,
                    "pruned": len(xs) - len(ok),
                    "sigma": float(es.sigma),
                }
            )
            if bar is not None:
                best = min(v[0] for v in seen.values()) if seen else math.inf
                bar.set_postfix(best=f"{best:.4g}", pruned=pruned)
                bar.update(1)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if bar is not None:
            bar.close()
    if not seen:
        start = _constraints(sf, *tn.decode(sf.scenario, space, x0), prune_first_command)
        why = (
            f"the start point ({sf.name}'s gains) fails {' and '.join(start['failed'])}; "
            "CMA-ES moves toward the constraints only generation by generation: run more "
            "generations, or start from gains that pass (ums-control check-gains FILE)"
            if start["failed"]
            else "the start point passes, so the candidates around it stepped out of the "
            "constraints: lower --sigma0"
        )
        raise ValueError(
            f"no candidate passed the design.md §5 constraints in {len(history)} generation(s) "
            f"({pruned} pruned): {why}"
        )
    ranked = sorted(seen.values(), key=lambda v: v[0])[: max(1, confirm)]
    start_gains = (sf.scenario.controller, getattr(sf.scenario, "observer", None))
    full, _ = _evaluate(  # the start's gains too, on the same conditions, to compare with
        sf, [*((c, o) for _, c, o, _ in ranked), start_gains], cond_full, t_full, backend, chunk,
        hard, spec,
    )  # fmt: skip
    *full, start_ev = full
    order = sorted(range(len(ranked)), key=lambda i: rank_key(full[i]))
    best = order[0]
    _, ctl, obs, screen_ev = ranked[best]
    others = [
        {"gains": tn.gains_dict(space, ranked[i][1], ranked[i][2]), "screen": ranked[i][0],
         "confirmed": full[i].score}
        for i in order[1:]
    ]  # fmt: skip
    return TuneResult(
        model=model,
        scenario=sf.name,
        space=[g.key for g in space],
        controller=ctl,
        observer=obs,
        gains=tn.gains_dict(space, ctl, obs),
        constraints=_constraints(sf, ctl, obs, prune_first_command),
        screen=screen_ev,
        confirmed=full[best],
        confirmed_others=others,
        start=start_ev,
        history=history,
        settings={
            "generations": generations,
            "popsize": int(es.popsize),
            "seed": int(seed),
            "sigma0": sigma0,
            "screen_duration": t_screen,
            "duration": t_full,
            "screen_conditions": [c.name for c in cond_screen],
            "conditions": [c.name for c in cond_full],
            "confirm": confirm,
            "prune_first_command": prune_first_command,
            "hard": list(hard),
            "backend": backend.describe(),
        },
        elapsed_s=time.perf_counter() - t0,
        evaluated=evaluated,
        pruned=pruned,
        interrupted=interrupted,
    )
