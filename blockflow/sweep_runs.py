"""One run of a sweep, as a worker executes it (a local process or a Dask worker).

A :class:`RunJob` says what to run; :func:`run_task` loads, compiles and simulates it and sends
back a :class:`RunRecord`: the run's metrics (resolved for its own globals), final values,
solver counts, units and, unless the sweep is metrics-only, its trace.  A run that fails sends
back its error text instead: exceptions with custom constructors do not survive pickling, and a
failed run must not take the sweep down.  Workers write nothing: the client writes every file,
so a run retried after its worker died cannot leave a second copy anywhere.

:func:`fingerprint` names the blockflow a process runs (version and a hash of its source):
a Dask worker refuses a job whose client runs another (``sweep_dask``).
"""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import BlockflowError
from .trace import MAX_TRACE_VALUES, Trace

if TYPE_CHECKING:
    from .loader import Node
    from .metrics import Metric


@dataclass(frozen=True)
class RunJob:
    """What one task runs: ``diagram`` (a path the worker can read) with ``overrides``.

    ``metrics``: the run's metrics resolved by the client, else (None) the worker resolves the
    diagram's plus ``metrics_node`` (a sweep file's section) for the run's own globals.
    ``backend``: the client's default backend (its ``$BLOCKFLOW_BACKEND``), used when the
    diagram's experiment names none, so that a run does not depend on the worker's
    environment.  ``fingerprint``: the client's :func:`fingerprint` (None: not checked)."""

    diagram: str
    overrides: dict[str, str]
    label: str = ""
    max_values: float | None = MAX_TRACE_VALUES
    metrics: list[Metric] | None = None
    metrics_node: Node | None = None
    send_trace: bool = True
    backend: str | None = None
    fingerprint: str | None = None
    #: the process exists for runs (a pool's or a LocalCluster's worker): after its first run,
    #: freeze what is alive (modules, caches) out of the garbage collector's scans
    dedicated: bool = False
    #: start from the run's plan where one was kept, keep one after a run that had none
    #: (``blockflow.plan``: a warm sweep loads no diagram)
    plans: bool = False
    #: send the trace back as the bytes of its ``.npz`` (compressed here, in parallel, instead
    #: of by the client one run after another) and not as a Trace; ``wall_time``: store it
    npz: bool = False
    wall_time: bool = False


@dataclass
class RunRecord:
    """What a finished run sends back: ``metrics`` by column header (``name [unit]``), the
    final value of every recorded variable, the solver counts, and the trace (None in a
    metrics-only sweep, or once the client has written and dropped it)."""

    names: list[str]
    units: dict[str, str]
    final: dict[str, float]
    stats: dict[str, Any]
    metrics: dict[str, float] = field(default_factory=dict)
    trace: Trace | None = None
    npz: bytes | None = None  # the trace as an .npz file (``RunJob.npz``)

    @classmethod
    def of(cls, trace: Trace, metrics: list[Metric] | None = None, keep: bool = True) -> RunRecord:
        from .metrics import metric_values

        values = metric_values(metrics, trace) if metrics else {}
        return cls(
            trace.names,
            dict(trace.units),
            {n: trace.final(n) for n in trace.names},
            dict(trace.stats),
            {m.header: values[m.name] for m in metrics or ()},
            trace if keep else None,
        )


class VersionMismatch(BlockflowError):
    """A worker runs another blockflow than the client that sent the job."""


def run_task(job: RunJob) -> RunRecord | str:
    """Run ``job``: a RunRecord, or the error text of a run that failed.  A MemoryError or an
    OSError (a worker short of memory, a file system that hiccuped) is raised, so that Dask
    retries the run (``retries=``); a job from another blockflow raises VersionMismatch."""
    if job.fingerprint is not None and job.fingerprint != fingerprint():
        raise VersionMismatch(mismatch_text(job.fingerprint, fingerprint(), "this worker"))
    try:
        return _run(job)
    except (MemoryError, OSError):
        raise
    except BlockflowError as exc:
        return str(exc)
    except Exception as exc:  # noqa: BLE001 - every other failure becomes that run's report
        return f"{type(exc).__name__}: {exc}"
    finally:
        if job.dedicated:
            _freeze_once()


_FROZEN: list[bool] = []


def _freeze_once() -> None:
    """In a worker process of runs, once, after its first run: the imports and caches it keeps
    (numpy, scipy, pint, numba, the compiled model) leave the collector's generations, which a
    run's many short-lived objects otherwise make it scan again and again (fig11 on the
    compiled backend: 46 ms a run before, 39 ms after, in a LocalCluster's worker)."""
    if not _FROZEN:
        import gc

        gc.collect()
        gc.freeze()
        _FROZEN.append(True)


def run_tasks(jobs: list[RunJob]) -> list[RunRecord | str]:
    """Several jobs in turn (one Dask task for several short runs); what :func:`run_task`
    raises ends them all (Dask runs the task again)."""
    return [run_task(job) for job in jobs]


def _run(job: RunJob) -> RunRecord:
    planned = _planned(job) if job.plans else None
    if planned is not None:
        return planned
    from .cli import expected_names, input_files
    from .compiled.backend import python_bodies
    from .diagram import load_diagram
    from .metrics import diagram_metrics
    from .model import compile_diagram
    from .solve import simulate
    from .trace import check_trace_size

    d = load_diagram(job.diagram, job.overrides)
    backend = None if d.experiment.backend else job.backend
    model = compile_diagram(d, inline=python_bodies(d.experiment, backend))
    check_trace_size(model, job.max_values)
    names = expected_names(model)
    metrics = job.metrics
    if metrics is None:  # this run's windows, from its own globals
        metrics = diagram_metrics(model, names, job.metrics_node, job.label)
    trace = simulate(model, backend=backend)
    if job.plans:  # with the diagram's own metrics (a sweep file may add some)
        from . import plan

        own = diagram_metrics(model, names)
        inputs = input_files(d, job.overrides)
        plan.save(job.diagram, job.overrides, model, names, own, inputs, trace, job.backend)
    return _record(job, trace, metrics)


def _planned(job: RunJob) -> RunRecord | None:
    """The run from its plan (None: no plan, or it does not fit the job, or its compiled run
    did not end well; the full path then runs it and reports what happened)."""
    from . import plan

    found = plan.find(job.diagram, job.overrides, job.backend)
    if found is None or (job.max_values is not None and found.trace_values > job.max_values):
        return None
    metrics = job.metrics
    if metrics is None:
        if job.metrics_node is not None:
            return None  # a sweep file's metrics: resolved by the full path
        metrics = found.metrics
    trace = found.simulate()
    return None if trace is None else _record(job, trace, metrics)


def _record(job: RunJob, trace: Trace, metrics: list[Metric] | None) -> RunRecord:
    record = RunRecord.of(trace, metrics, keep=job.send_trace and not job.npz)
    if job.send_trace and job.npz:
        import io

        buffer = io.BytesIO()
        trace.write_npz(buffer, wall_time=job.wall_time)
        record.npz = buffer.getvalue()
    return record


# ---- which blockflow ---------------------------------------------------------------------------
@functools.cache
def fingerprint() -> str:
    """``blockflow VERSION (source HASH)``: the installed version and a hash of the engine's
    and the block library's source files (two checkouts of one version differ)."""
    from . import __file__ as package_file
    from .cli import _version

    roots = [Path(package_file).parent]
    try:
        from . import libraries

        roots.append(Path(libraries.__file__).parent)
    except ImportError:  # pragma: no cover - the library is part of the package
        pass
    h = hashlib.sha256()
    for root in roots:
        for path in sorted(root.rglob("*.py")):
            h.update(path.relative_to(root).as_posix().encode())
            h.update(hashlib.sha256(path.read_bytes()).digest())
    return f"blockflow {_version()} (source {h.hexdigest()[:12]})"


def mismatch_text(client: str, worker: str, where: str) -> str:
    return (
        f"{where} runs {worker}, the client {client}: every worker needs the client's "
        "blockflow (the same release, or the same checkout installed with pip install -e); "
        "reinstall it there and restart the workers"
    )
