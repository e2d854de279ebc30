"""Where a study's tasks run: this process, a local Dask cluster, or a running scheduler.

:class:`Backend` is the one place that talks to ``dask.distributed``:

* ``Backend(workers=0)``: every task in this process, one after the other (no Dask);
* ``Backend(workers=N)``: a :class:`distributed.LocalCluster` of N single-threaded worker
  processes on 127.0.0.1 (``None``: one per core), closed with the backend;
* ``Backend(scheduler="tcp://host:8786")``: the workers of a running cluster (each needs
  ``ums_control`` importable: ``pip install ums_control[studies]``).

:meth:`Backend.map` submits one task per item, shows a tqdm bar over the tasks as they
finish, and returns the results in the order of the items, so a study's numbers do not
depend on which worker ran what or when. Ctrl-C (``KeyboardInterrupt``) cancels the
tasks not yet finished and returns what finished, with ``interrupted`` set; an error in
a task cancels the rest and is raised here.
"""

from __future__ import annotations

import contextlib
import logging
import os
import uuid
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from typing import Any, Generic, TypeVar

T = TypeVar("T")
R = TypeVar("R")

PRE_SPAWN_KEY = "distributed.nanny.pre-spawn-environ"
WORKER_ENVIRON: dict[str, str] = {"MALLOC_MMAP_THRESHOLD_": str(32 * 1024 * 1024)}
"""Environment the local cluster's nannies give their workers, on top of Dask's own
(``distributed.nanny.pre-spawn-environ``; a value configured there or set in the
environment wins).

Why: Dask sets ``MALLOC_TRIM_THRESHOLD_=65536``, and setting any of glibc's malloc
thresholds switches off its dynamic mmap threshold, which stays at 128 KiB. Every
array above that (a batch's state, runs × 4 × 8 B: above about 4,000 FJM runs) is then
mmapped and unmapped on every step. Measured (one task of 6,500 FJM runs × 8 s, timed
inside a 1-worker LocalCluster, 2026-12-21): 45.3 s with Dask's environment, 14.0 s with
this threshold, 14.7 s with Dask's trim threshold unset. In a plain process,
``MALLOC_TRIM_THRESHOLD_=65536`` alone took the same task at 2 s runs from 3.2-3.5 s to
9.7-11.0 s. 32 MiB is the ceiling of glibc's own dynamic threshold on 64-bit, so
arrays are placed as in a process without Dask's setting, and the trim still returns
the top of the heap. Workers of a running cluster (``--scheduler``) get what their
own environment says (docs/studies.md)."""


@contextlib.contextmanager
def _environ_kept() -> Iterator[None]:
    """Restore ``os.environ`` on exit: a local cluster's nannies write their workers'
    environment (``MALLOC_TRIM_THRESHOLD_``, ``OMP_NUM_THREADS``, ``PYTHONHASHSEED``, ...)
    into the process that starts them, and every process it starts later would inherit it."""
    saved = dict(os.environ)
    try:
        yield
    finally:
        for k in set(os.environ) - set(saved):
            del os.environ[k]
        os.environ.update(saved)


@dataclass
class MapResult(Generic[R]):
    """Results of :meth:`Backend.map`, in the order of the tasks.

    Attributes
    ----------
    results : list
        One per task; ``None`` for a task that did not finish (interrupted).
    interrupted : bool
        Ctrl-C stopped the map.
    """

    results: list[R | None] = field(default_factory=list)
    interrupted: bool = False

    @property
    def finished(self) -> list[R]:
        """The results of the tasks that finished, in task order."""
        return [r for r in self.results if r is not None]


class Backend:
    """A place to run tasks; use as a context manager (module doc).

    Parameters
    ----------
    workers : int or None
        0: in this process; N > 0: a LocalCluster of N worker processes; None: one per
        core (``os.cpu_count()``). Ignored with ``scheduler``.
    scheduler : str or None
        Address of a running Dask scheduler.
    """

    def __init__(self, workers: int | None = None, scheduler: str | None = None) -> None:
        if workers is not None and workers < 0:
            raise ValueError(f"--workers must be >= 0, got {workers}")
        self.workers = workers
        self.scheduler = scheduler
        self.client: Any = None
        self.cluster: Any = None

    @property
    def in_process(self) -> bool:
        """True when tasks run in this process."""
        return self.scheduler is None and self.workers == 0

    def describe(self) -> str:
        """One line for logs and JSON meta."""
        if self.in_process:
            return "in-process"
        if self.scheduler is not None:
            return f"dask scheduler {self.scheduler} ({self.n_workers} workers)"
        return f"dask LocalCluster ({self.n_workers} worker processes)"

    @property
    def n_workers(self) -> int:
        """Workers available (1 in process)."""
        if self.in_process:
            return 1
        if self.client is None:
            return int(self.workers or os.cpu_count() or 1)
        return max(1, len(self.client.scheduler_info().get("workers", {})))

    def __enter__(self) -> Backend:
        if self.in_process:
            return self
        try:
            import distributed
        except ImportError as exc:  # pragma: no cover - depends on the install
            raise RuntimeError(
                "dask.distributed is not installed: pip install 'ums_control[studies]' "
                "(or run with --workers 0)"
            ) from exc
        dd: Any = distributed
        if self.scheduler is not None:
            self.client = dd.Client(self.scheduler, set_as_default=False)
        else:
            import dask

            n = int(self.workers or os.cpu_count() or 1)
            environ = {**WORKER_ENVIRON, **dask.config.get(PRE_SPAWN_KEY, default={})}
            with dask.config.set({PRE_SPAWN_KEY: environ}), _environ_kept():
                self.cluster = dd.LocalCluster(
                    n_workers=n,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address="127.0.0.1:0",  # loopback only, any free port
                    silence_logs=logging.ERROR,
                )
            self.client = dd.Client(self.cluster, set_as_default=False)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Close the client and any cluster this backend started."""
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None

    def pids(self) -> list[int]:
        """Process ids of the workers (for memory figures; empty in process)."""
        if self.client is None:
            return []
        info = self.client.run(os.getpid)
        return [int(v) for v in info.values()]

    def map(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        *,
        progress: bool = False,
        desc: str = "tasks",
        on_result: Callable[[int, R], None] | None = None,
    ) -> MapResult[R]:
        """Run ``fn`` on every item; results in item order (module doc).

        ``on_result(i, result)`` is called as each task finishes (any order).
        """
        out: MapResult[R] = MapResult([None] * len(items))
        bar: Any = None
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=len(items), desc=desc, unit="task")
        try:
            if self.in_process:
                self._map_here(fn, items, out, bar, on_result)
            else:
                self._map_dask(fn, items, out, bar, on_result)
        finally:
            if bar is not None:
                bar.close()
        return out

    @staticmethod
    def _map_here(
        fn: Callable[[T], R],
        items: Sequence[T],
        out: MapResult[R],
        bar: Any,
        on_result: Callable[[int, R], None] | None,
    ) -> None:
        try:
            for i, item in enumerate(items):
                out.results[i] = r = fn(item)
                if on_result is not None:
                    on_result(i, r)
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:
            out.interrupted = True

    def _map_dask(
        self,
        fn: Callable[[T], R],
        items: Sequence[T],
        out: MapResult[R],
        bar: Any,
        on_result: Callable[[int, R], None] | None,
    ) -> None:
        import distributed

        as_completed: Any = distributed.as_completed
        tag = uuid.uuid4().hex[:8]
        futures = [
            self.client.submit(fn, item, key=f"{getattr(fn, '__name__', 'task')}-{tag}-{i}")
            for i, item in enumerate(items)
        ]
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut in as_completed(futures, loop=self.client.loop):
                i = index[fut.key]
                out.results[i] = r = fut.result()
                fut.release()
                if on_result is not None:
                    on_result(i, r)
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:
            out.interrupted = True
            self.client.cancel(futures)
        except BaseException:
            self.client.cancel(futures)
            raise
