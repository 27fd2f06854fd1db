"""``blockflow sweep D.yaml [--sweep-file S.yaml]``: the command (its options are declared in
``blockflow.cli``).

Options first (milliseconds), then the sweep section, then every run's values, trace size and
metrics, all before any run; then the runs (local processes, or a Dask cluster with
``--executor dask`` / ``--scheduler``), each written as it ends with a progress line, then the
summary (and for a sampled design its statistics, printed and in ``summary_stats.csv``, and
``summary.parquet``).
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from .cli import (
    _diagram_file,
    _max,
    _message,
    _with_backend,
    escape,
    input_files,
    say,
)
from .errors import BlockflowError

EXECUTORS = ("processes", "dask")


def _with_sets(
    specs: list[Any], sets: dict[str, str], origins: dict[str, Any] | None = None
) -> list[Any]:
    """``sweep --set`` and ``--set-file``: the overrides added to every run; a name the sweep
    varies is refused.  ``origins``: where a value file wrote each of its values (its problems
    are reported there)."""
    origins = origins or {}
    for name in sets:
        if any(name in s.overrides for s in specs):
            where = f"{origins[name]}: --set-file" if name in origins else "--set"
            raise BlockflowError(f"{where} {name}: the sweep varies it; remove one of the two")
    if not sets:
        return specs
    return [
        replace(s, overrides={**sets, **s.overrides}, where={**origins, **s.where}) for s in specs
    ]


def _executor(a: argparse.Namespace) -> str:
    executor = a.executor or ("dask" if a.scheduler else "processes")
    if executor not in EXECUTORS:
        raise BlockflowError(f"--executor {a.executor!r}: expected one of {', '.join(EXECUTORS)}")
    if a.scheduler is not None:
        if executor != "dask":
            raise BlockflowError("--scheduler runs on Dask: leave out --executor processes")
        if not a.scheduler.strip():
            raise BlockflowError("--scheduler: empty address; expected tcp://HOST:PORT")
        if a.jobs is not None:
            raise BlockflowError(
                "--jobs with --scheduler: the cluster's workers run the sweep (start them "
                "with 'dask worker ADDRESS --nworkers N --nthreads 1')"
            )
    if a.retries is not None:
        if executor != "dask":
            raise BlockflowError("--retries applies to Dask (--executor dask or --scheduler)")
        if a.retries < 0:
            raise BlockflowError(f"--retries {a.retries}: expected 0 or more")
    if a.runs_per_task is not None:
        if executor != "dask":
            raise BlockflowError("--runs-per-task applies to Dask (--executor dask or --scheduler)")
        if a.runs_per_task < 1:
            raise BlockflowError(f"--runs-per-task {a.runs_per_task}: expected 1 or more")
    return executor


def representatives(specs: list[Any]) -> list[int]:
    """The runs a sampled design is checked with before any run: the first and those holding
    each sampled global's smallest and largest value (the rest are checked by their task)."""
    chosen = {0}
    for name in specs[0].si:
        values = [s.si[name] for s in specs]
        chosen |= {values.index(min(values)), values.index(max(values))}
    return sorted(chosen)


class Progress:
    """``[done/total] label  (elapsed, failed, ETA)`` on stderr as each run ends: a line per run,
    or on a terminal one line rewritten in place (a failure keeps a line of its own)."""

    def __init__(self, total: int) -> None:
        self.total, self.done, self.failed = total, 0, 0
        self.t0 = time.perf_counter()
        self.first: float | None = None  # when the first run ended (workers started, warm)
        self.tty = sys.stderr.isatty()

    def __call__(self, label: str, error: str | None) -> None:
        self.done += 1
        self.failed += error is not None
        now = time.perf_counter()
        elapsed, left = now - self.t0, self.total - self.done
        if self.first is None:
            self.first = now
        head = f"[{self.done}/{self.total}] {escape(label)}"
        if error is not None:
            first = (error.strip().splitlines() or [""])[0]
            self._write(f"{head}  FAILED: {_message(first)}", end="\n")
            return
        failed = f", {self.failed} failed" if self.failed else ""
        # the rate since the first run ended: start-up (a cluster, imports) is not a run
        rate = (self.done - 1) / (now - self.first) if now > self.first else 0.0
        eta = f", ETA {left / rate:.0f} s" if left and rate > 0 else ""
        end = "" if self.tty and left else "\n"
        self._write(f"{head}  ({elapsed:.1f} s{failed}{eta})", end=end)

    def _write(self, text: str, end: str) -> None:
        try:
            sys.stderr.write(("\r\033[K" if self.tty else "") + text + end)
            sys.stderr.flush()
        except BrokenPipeError:
            pass


def cli_sweep(a: argparse.Namespace) -> int:
    from . import plan
    from .loader import load_file
    from .sweep import (
        MAX_SWEEP_RUNS,
        check_sweep_values,
        execute_sweep,
        failure_report,
        run_files,
        sweep_file,
        sweep_specs,
        validate_sweep,
        write_summary,
    )
    from .trace import atomic_output, check_output, same_as

    # options first (milliseconds), then the sweep section, then every set: before any run
    max_values = _max(a.max_values, "--max-values")
    runs_text = str(MAX_SWEEP_RUNS) if a.max_runs is None else a.max_runs
    max_runs = _max(runs_text, "--max-runs")
    if a.jobs is not None and a.jobs < 1:
        raise BlockflowError(f"--jobs {a.jobs}: expected at least 1 worker")
    executor = _executor(a)
    rrd = check_output(a.rrd, (".rrd",), option="--rrd")
    if rrd is not None and a.no_traces:
        raise BlockflowError("--rrd draws the runs' traces: leave out --no-traces")
    if a.out is not None and not a.out.strip():
        raise BlockflowError("--out: empty folder name")
    # by default under the current directory, never beside the diagram (a clone's diagrams/)
    out_dir = Path(a.out or f"{Path(a.diagram).stem}_sweep")
    if out_dir.exists() and not out_dir.is_dir():
        raise BlockflowError(f"--out {a.out or out_dir}: exists and is not a folder")
    diagram = _diagram_file(a.diagram)
    source = _diagram_file(a.sweep_file, "sweep file") if a.sweep_file else diagram
    # a separate sweep file: its sweep: and metrics: sections (other keys are refused)
    node, extra = sweep_file(source) if a.sweep_file else (load_file(source).get("sweep"), None)
    specs = sweep_specs(node, source, max_runs=max_runs if max_runs else 2**63)
    from .fit_cli import merged_sets

    sets, origins = merged_sets(a)  # --set-file, then --set (which wins)
    specs = _with_sets(specs, _with_backend(sets, a.backend), origins)
    sampled = bool(specs[0].si)
    stats = sampled if a.stats is None else a.stats
    parquet = (sampled and _has_pyarrow()) if a.parquet is None else a.parquet
    files = run_files(specs)
    # each run's metrics, windows resolved from its globals; of a sampled design (every run
    # its own values) the extremes here, and every run's in its task
    checked = representatives(specs) if sampled else list(range(len(specs)))
    # what the checks below found for exactly these inputs before (blockflow.plan): a warm
    # sweep loads no diagram; a sweep that fails its checks is never kept
    key = plan.check_key(diagram, source, specs, checked, [max_values])
    known = plan.find_check(key)
    if known is None:
        from .diagram import load_diagram

        check_sweep_values(diagram, specs, {})  # every bad value of every run, at its line
        # the files the runs read (sets override globals, not file names: the first set tells)
        inputs = [Path(source), *input_files(load_diagram(diagram, specs[0].overrides))]
    else:
        inputs = [Path(p) for p, _ in known.inputs]
    read = inputs + ([Path(a.set_file)] if a.set_file else [])  # never an output either
    outputs = [] if a.no_traces else [out_dir / f for f in files]
    outputs += [out_dir / "summary.csv"]
    outputs += [out_dir / "summary.parquet"] if parquet else []
    outputs += [out_dir / "summary_stats.csv"] if stats else []
    for path in outputs:
        same_as(path, read, "--out")
    if rrd is not None:
        same_as(rrd, read, "--rrd")
    if known is None:
        metrics = validate_sweep(diagram, [specs[k] for k in checked], max_values, extra)
        plan.save_check(key, metrics, inputs)
    else:
        metrics = known.metrics
    dask = None
    if executor == "dask":
        from .sweep_dask import DaskSettings

        dask = DaskSettings(
            a.scheduler,
            a.jobs,
            2 if a.retries is None else a.retries,
            tuple(str(p) for p in inputs),
            lambda text: say(text, file=sys.stderr),
            a.runs_per_task or default_runs_per_task(len(specs)),
        )
    out_dir.mkdir(parents=True, exist_ok=True)
    progress = Progress(len(specs))

    def on_result(k: int, spec: Any, result: Any) -> None:
        if not isinstance(result, str) and result.npz is not None:
            with atomic_output(out_dir / files[k]) as tmp:
                tmp.write_bytes(result.npz)  # compressed by the worker
            result.npz = None
        elif not isinstance(result, str) and not a.no_traces:
            result.trace.to_npz(out_dir / files[k], wall_time=a.wall_time)
        progress(spec.label, result if isinstance(result, str) else None)

    outcome = execute_sweep(
        diagram,
        specs,
        a.jobs,
        on_result=on_result,
        max_values=max_values,
        metrics=None if sampled else metrics,
        metrics_node=extra,
        send_traces=not a.no_traces,
        keep_traces=rrd is not None,
        dask=dask,
        npz=rrd is None,  # --rrd draws the traces: they come back as Traces
        wall_time=a.wall_time,
    )
    summary = write_summary(
        outcome,
        out_dir,
        wall_time=a.wall_time,
        metrics=metrics,
        traces_written=not a.no_traces,
        parquet=parquet,
        stats=stats,
    )
    if outcome.interrupted:
        say(
            f"interrupted: {len(outcome.records)} of {len(specs)} runs finished, kept in "
            f"{escape(str(summary))}",
            file=sys.stderr,
        )
        return 130
    n = len(outcome.records)
    say(f"{n if n == len(specs) else f'{n} of {len(specs)}'} runs -> {escape(str(summary))}")
    if stats:
        _print_stats(outcome, metrics, a.wall_time, out_dir)
    if rrd is not None and outcome.traces:
        from .rerun_export import runs_to_rerun

        runs_to_rerun([(s.label, t) for s, t in outcome.runs], rrd)
        say(f"wrote {escape(str(rrd))}")
    if outcome.errors:
        raise BlockflowError(failure_report(outcome))
    return 0


def _print_stats(outcome: Any, metrics: Any, wall_time: bool, out_dir: Path) -> None:
    from .sweep_summary import format_stats, statistics, summary_table

    table = format_stats(statistics(summary_table(outcome, wall_time, metrics)), len(outcome.specs))
    if table:
        say(
            f"statistics over the finished runs (all: {escape(str(out_dir / 'summary_stats.csv'))})"
        )
        say(table)


def _has_pyarrow() -> bool:
    import importlib.util

    return importlib.util.find_spec("pyarrow") is not None


#: Dask's own cost is a few ms per task, a fig11 run ~50 ms: batching the runs of a large sweep
#: keeps it under a few per cent (1000-run Monte Carlo: 1 run per task 230 % overhead, 8: 6 %),
#: while a small sweep keeps a task per run (finer progress, a failure costs one run)
MAX_DEFAULT_RUNS_PER_TASK = 8
RUNS_PER_DEFAULT_BATCH = 64


def default_runs_per_task(n_runs: int) -> int:
    """``--runs-per-task`` when not given: 1 below 128 runs, then n/64, at most 8."""
    return max(1, min(MAX_DEFAULT_RUNS_PER_TASK, n_runs // RUNS_PER_DEFAULT_BATCH))
