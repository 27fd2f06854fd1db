"""Running a sweep: every run as a task of a local process pool (the default: one worker per
core) or of a Dask cluster (``blockflow.sweep_dask``), each task a :class:`RunJob`
(``blockflow.sweep_runs``) whose :class:`RunRecord` streams back as it ends.  A run that fails
is reported with its label while the others complete; Ctrl-C (to the whole process group or to
the parent alone) stops the workers and keeps the runs that had finished.
"""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from .errors import BlockflowError
from .sweep_runs import RunJob, RunRecord, run_task
from .trace import MAX_TRACE_VALUES, Trace

if TYPE_CHECKING:
    from .loader import Node
    from .metrics import Metric
    from .sweep import RunSpec
    from .sweep_dask import DaskSettings


# ---- running -------------------------------------------------------------------------------
@dataclass
class SweepOutcome:
    """What a sweep produced: the record of each run that finished (its metrics, final values
    and counts, and its trace unless dropped), the error of those that failed (by index into
    ``specs``), and whether Ctrl-C stopped it."""

    specs: list[RunSpec]
    records: dict[int, RunRecord] = field(default_factory=dict)
    errors: dict[int, str] = field(default_factory=dict)
    interrupted: bool = False

    @property
    def traces(self) -> dict[int, Trace]:
        """The traces kept in memory, by run."""
        return {k: r.trace for k, r in self.records.items() if r.trace is not None}

    @property
    def runs(self) -> list[tuple[RunSpec, Trace]]:
        traces = self.traces
        return [(s, traces[k]) for k, s in enumerate(self.specs) if k in traces]


#: a sweep of more runs keeps no run plans (``plan.MAX_PLANS`` are kept: a large design would
#: push out every other plan, and its runs are rarely repeated as they are)
MAX_PLANNED_RUNS = 64


def _ignore_sigint() -> None:
    # Ctrl-C goes to the whole process group: the parent alone decides what happens
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def execute_sweep(
    diagram: str | Path,
    specs: list[RunSpec],
    jobs: int | None = None,
    progress: Callable[[int, int, RunSpec, float], None] | None = None,
    on_result: Callable[[int, RunSpec, RunRecord | str], None] | None = None,
    max_values: float | None = MAX_TRACE_VALUES,
    *,
    metrics: list[list[Metric]] | None = None,
    metrics_node: Node | None = None,
    send_traces: bool = True,
    keep_traces: bool = True,
    dask: DaskSettings | None = None,
    npz: bool = False,
    wall_time: bool = False,
) -> SweepOutcome:
    """Run every spec; failures and Ctrl-C are recorded in the outcome, not raised.

    ``on_result(index, spec, record or error text)`` is called as each run ends, in the order
    they end.  ``metrics``: each run's (from :func:`validate_sweep`), else every worker
    resolves the diagram's and ``metrics_node`` (a sweep file's section) for its run.
    ``send_traces``: runs send their traces back (False: metrics-only); ``keep_traces``: the
    outcome keeps them after ``on_result`` (False: memory for one trace at a time).  ``dask``:
    run on a Dask cluster (``blockflow.sweep_dask``) instead of local processes.  ``npz``: runs
    send their traces as ``.npz`` bytes (``RunRecord.npz``; ``wall_time``: with it) instead.

    Runs that write their traces start from their run plans where kept (``blockflow.plan``),
    and keep one after a run that had none; on this machine's pool the model they share is
    loaded here before the workers fork, so that no worker loads numba or the model again."""
    from .compiled.backend import BACKEND_ENV

    diagram = str(diagram)
    out = SweepOutcome(list(specs))
    t0 = time.perf_counter()
    backend = os.environ.get(BACKEND_ENV) or "auto"  # the client's default, not a worker's
    jobs = max(1, min(jobs or os.cpu_count() or 1, len(specs)))
    local = jobs > 1  # worker processes of our own (jobs 1: runs in this process)
    tasks = [
        RunJob(
            diagram,
            s.overrides,
            f"run {s.label!r}",
            max_values,
            metrics[k] if metrics is not None else None,
            metrics_node,
            send_traces,
            backend,
            dedicated=local if dask is None else dask.scheduler is None,
            plans=send_traces
            and len(specs) <= MAX_PLANNED_RUNS
            and (dask is None or dask.scheduler is None),
            npz=npz and send_traces,
            wall_time=wall_time,
        )
        for k, s in enumerate(specs)
    ]

    def done(k: int, result: RunRecord | str) -> None:
        if k in out.records or k in out.errors:
            return  # a result once: a retried run counts when it first ends
        if isinstance(result, RunRecord):
            out.records[k] = result
        else:
            out.errors[k] = result
        if on_result:
            on_result(k, specs[k], result)
        if isinstance(result, RunRecord) and not keep_traces:
            result.trace = None
        if progress:
            n = len(out.records) + len(out.errors)
            progress(n, len(specs), specs[k], time.perf_counter() - t0)

    if dask is not None:
        from .sweep_dask import run_on_dask

        run_on_dask(tasks, done, dask, out)
        return out
    if jobs == 1:
        try:
            for k, task in enumerate(tasks):
                try:
                    result = run_task(task)
                except (MemoryError, OSError) as exc:
                    result = f"{type(exc).__name__}: {exc}"
                done(k, result)
        except KeyboardInterrupt:
            out.interrupted = True
        return out
    if tasks[0].plans:
        _preload(diagram, tasks[0].overrides, backend)
    _freeze_for_fork()
    pool = ProcessPoolExecutor(max_workers=jobs, initializer=_ignore_sigint)
    futures: dict[Future, int] = {}
    try:
        futures = {pool.submit(run_task, task): k for k, task in enumerate(tasks)}
        pending = set(futures)
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for fut in finished:
                try:
                    result = fut.result()
                except BrokenProcessPool as exc:  # a worker died (killed, out of memory)
                    result = f"the worker process failed: {type(exc).__name__}: {exc}"
                except Exception as exc:  # noqa: BLE001 - out of memory, a file system error
                    result = f"{type(exc).__name__}: {exc}"
                done(futures[fut], result)
    except BaseException as exc:  # Ctrl-C, or writing a result failed: the workers stop now
        _stop(pool)
        pool.shutdown(wait=False, cancel_futures=True)
        if not isinstance(exc, KeyboardInterrupt):
            raise
        out.interrupted = True
    else:
        pool.shutdown(wait=True)
    return out


def _freeze_for_fork() -> None:
    """Before forking the pool's workers: what this process holds leaves the garbage
    collector's generations, so that a worker's collections do not walk (and copy, page by
    page, from the parent) every inherited object."""
    import gc
    import multiprocessing

    if multiprocessing.get_start_method() == "fork":
        gc.freeze()


def _preload(diagram: str, overrides: dict[str, str], backend: str) -> None:
    """Load numba, the integrator and the compiled model of the first run's plan (if kept) in
    this process, so that the pool's workers inherit them when they fork (each would spend
    ~1 s of CPU loading them); a sweep's runs share one model (sets change values only)."""
    import multiprocessing

    if multiprocessing.get_start_method() != "fork":
        return  # spawned (or forkserver) workers inherit nothing
    from . import plan

    found = plan.find(diagram, overrides, backend)
    if found is None:
        return  # no compiled run known to end well: the workers decide what they load
    try:
        from .compiled import rosenbrock  # noqa: F401 - the integrator, loaded once for all

        found.functions()
    except Exception:  # noqa: BLE001 - the workers load them themselves (and report)
        pass


def _stop(pool: ProcessPoolExecutor) -> None:
    """Cancel what has not started and end the workers now (they ignore SIGINT)."""
    for fut in list(getattr(pool, "_pending_work_items", {}).values()):
        fut.future.cancel()
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        if proc.is_alive():
            proc.terminate()
    for proc in list((getattr(pool, "_processes", None) or {}).values()):
        proc.join(timeout=5)


def run_sweep(
    diagram: str | Path,
    specs: list[RunSpec] | None = None,
    jobs: int | None = None,
    progress: Callable[[int, int, RunSpec, float], None] | None = None,
    max_values: float | None = MAX_TRACE_VALUES,
    dask: DaskSettings | None = None,
) -> list[tuple[RunSpec, Trace]]:
    """Run every spec (default: the diagram's own sweep) and return (spec, trace) in order;
    raises BlockflowError naming every failed run (KeyboardInterrupt if interrupted)."""
    from .loader import load_file
    from .sweep import failure_report, sweep_specs, validate_sweep

    diagram = str(diagram)
    if specs is None:
        specs = sweep_specs(load_file(diagram).get("sweep"), diagram)
    metrics = validate_sweep(diagram, specs, max_values)
    out = execute_sweep(
        diagram, specs, jobs, progress, max_values=max_values, metrics=metrics, dask=dask
    )
    if out.interrupted:
        raise KeyboardInterrupt
    if out.errors:
        raise BlockflowError(failure_report(out))
    return out.runs
