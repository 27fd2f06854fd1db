"""The ``blockflow`` command: simulate, check and inspect AMESim-style diagrams (YAML).

Errors print as one clean ``error: ...`` message with exit code 1 (Ctrl-C: 130); ``--debug``
shows the traceback.  Options are checked before a run starts; outputs are never an input of the
run, have their format's suffix and are written atomically.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .errors import BlockflowError

COMMANDS: dict[str, Callable[[argparse.Namespace], int]] = {}

#: command-line arguments of this invocation (to escape them where messages repeat them)
_ARGV: list[str] = []


def command(name: str):
    def deco(fn):
        COMMANDS[name] = fn
        return fn

    return deco


# ---- printing ------------------------------------------------------------------------------
def _escape_char(c: str) -> str:
    o = ord(c)
    if 0xDC80 <= o <= 0xDCFF:  # an undecodable byte of a file name (surrogateescape)
        return f"\\x{o - 0xDC00:02x}"
    if o < 0x100:
        return f"\\x{o:02x}"
    return f"\\u{o:04x}"


def escape(text: str, keep_newlines: bool = False) -> str:
    """Control characters (and undecodable bytes) as ``\\xNN``: input never drives the terminal."""
    out = []
    for c in str(text):
        o = ord(c)
        if (c == "\n" and keep_newlines) or not (
            o < 0x20 or o == 0x7F or 0x80 <= o < 0xA0 or 0xD800 <= o <= 0xDFFF
        ):
            out.append(c)
        else:
            out.append(_escape_char(c))
    return "".join(out)


def _message(text: str) -> str:
    """An error message for the terminal: arguments that carry control characters (a file name
    with a newline) escaped as a whole, then every other control character but the newlines
    that separate a diagram's problems."""
    for arg in sorted(set(_ARGV), key=len, reverse=True):
        if arg and escape(arg) != arg and len(arg) > 1:
            text = text.replace(arg, escape(arg))
    return escape(text, keep_newlines=True)


def say(*parts: Any, file=None) -> None:
    """print() that survives a closed pipe (``blockflow doc X | head``): the rest is dropped."""
    stream = file or sys.stdout
    try:
        print(*parts, file=stream)
        stream.flush()
    except BrokenPipeError:
        _drop_stdout()


def _drop_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass


# ---- option checks -------------------------------------------------------------------------
def parse_sets(items: Sequence[str] | None) -> dict[str, str]:
    out: dict[str, str] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip():
            raise BlockflowError(f"--set {item!r}: expected name=value (e.g. --set ps='7 MPa')")
        out[name.strip()] = value.strip()
    return out


def _with_backend(sets: dict[str, str], backend: str | None) -> dict[str, str]:
    """``--backend X`` is ``--set experiment.backend=X`` (checked and located like it)."""
    if backend is None:
        return sets
    if "experiment.backend" in sets:
        raise BlockflowError("--backend and --set experiment.backend: give one of them")
    return {**sets, "experiment.backend": backend}


def _diagram_file(path: str, what: str = "diagram") -> str:
    """A diagram (or sweep file) must be a regular file: a FIFO or /dev/zero never ends."""
    p = Path(path)
    if not path.strip():
        raise BlockflowError(f"empty {what} file name")
    if p.exists() and not p.is_file():
        kind = "a folder" if p.is_dir() else "not a regular file"
        raise BlockflowError(f"{path}: cannot read the {what}: {kind}")
    return path


def input_files(d: Any, overrides: dict[str, str] | None = None) -> list[Path]:
    """The files a run reads: the diagram and every file its values name (tables), relative to
    the diagram's folder, as written in the diagram or in ``--set``."""
    base = Path(d.file).parent
    found = [Path(d.file)]

    def walk(x: Any) -> None:
        if isinstance(x, dict):
            for v in x.values():
                walk(v)
        elif isinstance(x, list):
            for v in x:
                walk(v)
        elif isinstance(x, str) and x.strip() and len(x) < 4096:
            try:
                p = base / x
                if p.is_file():
                    found.append(p)
            except (OSError, ValueError):
                pass

    walk(d.source)
    walk(list((overrides or {}).values()))
    return found


def expected_names(model: Any) -> list[str]:
    """The names a run of ``model`` will record (``--show`` and views are checked against them
    before the run)."""
    d = model.diagram
    recorded = [f"{b}.{v}" for b, v in model.record_vars]
    states = model.state_names()
    if d.outputs is None:
        return list(dict.fromkeys(recorded + states))
    names: list[str] = []
    for name, _ in d.outputs:
        if name + "[0]" in states:
            names += [s for s in states if s.startswith(name + "[")]
        else:
            names.append(name)
    return list(dict.fromkeys(names))


def _check_views(d: Any, names: Sequence[str]) -> None:
    """The diagram's ``views:`` section against the names (and units) a run records (a
    DiagramError)."""
    if d.views is not None:
        from .views import expected_units, parse_views

        parse_views(d.views, names, units=expected_units(d, names))


def _check_metrics(model: Any, names: Sequence[str]) -> list[Any]:
    """The diagram's ``metrics:`` section against the names and units a run records (a located
    DiagramError); the metrics of this run."""
    from .metrics import diagram_metrics

    return diagram_metrics(model, names)


def _check_show(show: Sequence[str] | None, names: Sequence[str]) -> None:
    from .errors import suggest

    for n in show or []:
        if n == "all":
            continue
        if not n.strip():
            raise BlockflowError("--show: empty variable name; write block.variable")
        if n not in names:
            hint = suggest(n, names) or "write block.variable (see 'blockflow doc TYPE')"
            raise BlockflowError(f"--show {n!r}: not in the results; {hint}")


def _max(value: str, option: str) -> float | None:
    """``--max-values 1e9`` / ``--max-runs 1e6``; 'none' lifts the limit."""
    if value.strip().lower() in ("none", "inf", "unlimited"):
        return None
    try:
        x = float(value)
    except ValueError:
        raise BlockflowError(f"{option} {value!r}: expected a number or 'none'") from None
    if not x > 0:
        raise BlockflowError(f"{option} {value!r}: must be > 0")
    return x


# ---- commands ------------------------------------------------------------------------------
@command("run")
def _run(a: argparse.Namespace) -> int:
    from .trace import TRACE_SUFFIXES, check_output

    # everything that can be checked without the diagram, in milliseconds
    max_values = _max(a.max_values, "--max-values")
    out = check_output(a.output, TRACE_SUFFIXES, option="-o")
    rrd = check_output(a.rrd, (".rrd",), option="--rrd")
    sets = _with_backend(parse_sets(a.set), a.backend)
    if rrd is None and not a.spawn and _planned_run(a, sets, max_values, out):
        return 0
    from . import compile_diagram, load_diagram, simulate
    from .errors import Location
    from .trace import check_trace_size, same_as

    origins = {"experiment.backend": Location("--backend")} if a.backend else None
    d = load_diagram(_diagram_file(a.diagram), sets, origins)
    inputs = input_files(d, sets)
    for path, option in ((out, "-o"), (rrd, "--rrd")):
        if path is not None:
            same_as(path, inputs, option)
    spawn_rrd = None
    if a.spawn:
        from .rerun_export import default_rrd, has_display

        if not has_display() and rrd is None:
            spawn_rrd = check_output(default_rrd(d), (".rrd",), inputs, option="--spawn")
    model = compile_diagram(d)
    check_trace_size(model, max_values)
    names = expected_names(model)
    _check_show(a.show, names)
    _check_views(d, names)  # bad views before the run (with or without --rrd), not after it
    metrics = _check_metrics(model, names)
    t0 = time.perf_counter()
    trace = simulate(model)
    wall = time.perf_counter() - t0
    _check_show(a.show, trace.names)  # the estimate above should agree; be sure
    if rrd is None and not a.spawn:  # the next run with these inputs starts from its plan
        from . import plan

        plan.save(a.diagram, sets, model, names, metrics, inputs, trace)
    _report(a, d.name, d.experiment.solver, trace, wall, metrics, out)
    if rrd is not None or a.spawn:
        from .rerun_export import export_run

        export_run(trace, d, rrd=rrd or spawn_rrd, spawn=a.spawn)
    return 0


def _planned_run(
    a: argparse.Namespace, sets: dict[str, str], max_values: float | None, out: Path | None
) -> bool:
    """``run`` from the run plan of a previous run with the same inputs (``blockflow.plan``):
    True when it ran; False (nothing written, nothing printed) when there is no plan, or it does
    not fit these options, or its compiled run did not end well: the full path then loads the
    diagram and reports anything wrong, located."""
    from . import plan as plans

    plan = plans.find(a.diagram, sets)
    if plan is None or (max_values is not None and plan.trace_values > max_values):
        return False
    if any(n != "all" and n not in plan.names for n in a.show or ()):
        return False  # the full path names the variable and suggests one
    if out is not None:
        from .trace import same_as

        same_as(out, [Path(a.diagram), *(Path(p) for p, _ in plan.inputs)], "-o")
    t0 = time.perf_counter()
    trace = plan.simulate()
    if trace is None:
        return False
    _report(a, plan.name, plan.solver, trace, time.perf_counter() - t0, plan.metrics, out)
    return True


def _report(
    a: argparse.Namespace,
    name: str,
    solver: str,
    trace: Any,
    wall: float,
    metrics: list[Any],
    out: Path | None,
) -> None:
    """What ``run`` prints (and writes with ``-o``) of a finished run."""
    from .unit_text import pretty

    if out is not None:
        trace.save(out, wall_time=a.wall_time)
    s = trace.stats
    say(
        f"{escape(name)}: t = {trace.t[0]:g} .. {trace.t[-1]:g} s, {len(trace.t)} samples, "
        f"solver {s.get('method', solver)} ({s.get('backend', 'python')} backend)"
    )
    say(
        f"  steps {s['steps']}, rhs evaluations {s['rhs_evaluations']}, "
        f"time events {s['time_events']}, state events {s['state_events']}, wall {wall:.3f} s"
    )
    shown = a.show or trace.names[: min(len(trace.names), 12)]
    if "all" in shown:  # --show all: every recorded variable, in order
        shown = list(dict.fromkeys(n for s in shown for n in (trace.names if s == "all" else [s])))
    width = max(len(n) for n in shown) if shown else 0
    for n in shown:
        unit = pretty(trace.units.get(n, ""))  # m³/s; a pure number (unit 1) shows none
        say(f"  {escape(n):<{width}} = {trace[n][-1]:.6g}" + (f" {unit}" if unit != "1" else ""))
    if len(shown) < len(trace.names) and not a.show:
        say(f"  ... {len(trace.names) - len(shown)} more (use --show NAME or -o FILE)")
    if metrics:
        from .metrics import metric_values

        say("metrics:")
        for m, v in zip(metrics, metric_values(metrics, trace).values(), strict=True):
            unit = f" {pretty(m.unit)}" if pretty(m.unit or "") != "1" else ""  # none for 1
            say(f"  {escape(m.name)} = {v:.6g}{unit}  ({escape(m.describe())})")
    if out is not None:
        say(f"wrote {escape(str(a.output))}")


@command("check")
def _check(a: argparse.Namespace) -> int:
    from . import compile_diagram, load_diagram
    from .trace import check_output, check_trace_size, trace_size

    max_values = _max(a.max_values, "--max-values")
    emit = check_output(a.emit, (".py",), option="--emit")
    d = load_diagram(_diagram_file(a.diagram), parse_sets(a.set))
    m = compile_diagram(d)
    check_trace_size(m, max_values)
    _check_views(d, expected_names(m))
    _check_metrics(m, expected_names(m))
    if d.sweep is not None:  # the diagram's own sweep: section, located like the rest
        from .sweep import check_sweep_values, sweep_specs

        check_sweep_values(d.file, sweep_specs(d.sweep, d.file), parse_sets(a.set))
    if emit is not None:
        _emit(m, emit, input_files(d))
    samples, values = trace_size(m)
    counts = [
        (len(d.instances), "block"),
        (len(d.connections), "connection"),
        (m.n_states, "state"),
        (len(m.time_events), "time event"),
        (len(m.event_owners), "zero-crossing function"),
    ]
    text = ", ".join(f"{n} {what}{'' if n == 1 else 's'}" for n, what in counts)
    say(f"{escape(a.diagram)}: ok ({text}; trace ~{samples:.3g} samples, {values:.3g} values)")
    return 0


def _emit(model: Any, out: Path, inputs: list[Path]) -> None:
    """``check --emit FILE``: the generated model code as a Python module."""
    from .info import emit_module
    from .trace import atomic_output, same_as

    same_as(out, inputs, "--emit")
    text, missing = emit_module(model)
    with atomic_output(out) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    say(f"wrote {escape(str(out))}")
    if missing:
        say(f"note: {len(missing)} values not written as source: {', '.join(missing)}")


@command("info")
def _info(a: argparse.Namespace) -> int:
    import json

    from . import load_diagram
    from .info import diagram_info, info_text

    sets = parse_sets(a.set)
    info = diagram_info(load_diagram(_diagram_file(a.diagram), sets), sets)
    say(json.dumps(info, indent=1, allow_nan=False) if a.json else escape(info_text(info), True))
    return 0


@command("blocks")
def _blocks(a: argparse.Namespace) -> int:
    from .registry import registry

    reg = registry()
    width = max(len(c) for c in reg)
    lines = []
    for code, cls in reg.items():
        doms = sorted({p.domain for p in cls.ports})
        lines.append(f"{code:<{width}}  {cls.library:<10} {'/'.join(doms):<22} {cls.description}")
    say("\n".join(lines))
    return 0


@command("doc")
def _doc(a: argparse.Namespace) -> int:
    from .docs import block_doc
    from .errors import suggest
    from .registry import registry

    cls = registry().get(a.type)
    if cls is None:
        shown = a.type if len(a.type) <= 80 else a.type[:77] + "..."
        raise BlockflowError(
            f"unknown block type {shown!r}; "
            f"{suggest(a.type[:80], registry()) or 'run blockflow blocks'}"
        )
    say(block_doc(cls))
    return 0


@command("sweep")
def _sweep(a: argparse.Namespace) -> int:
    from .sweep_cli import cli_sweep  # the command's body (options declared below)

    return cli_sweep(a)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("blockflow")
    except PackageNotFoundError:  # a source tree that is not installed
        from . import __version__

        return f"{__version__} (not installed)"


class _VersionAction(argparse.Action):
    """``--version``, its text found only when asked for (importlib.metadata costs ~25 ms at
    every start otherwise)."""

    def __call__(self, parser: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> None:
        sys.stdout.write(f"blockflow {_version()}\n")  # stdout, as argparse's own
        parser.exit()


#: sweep.MAX_SWEEP_RUNS as --help shows it (tests/test_lazy_imports.py checks they agree)
SWEEP_RUNS_HELP = "1e+05"


def build_parser() -> argparse.ArgumentParser:
    from .trace import MAX_TRACE_VALUES

    limit_help = (
        f"refuse a run whose trace would exceed N values (samples x recorded variables; "
        f"default {MAX_TRACE_VALUES:.0e}, about {8 * MAX_TRACE_VALUES / 2**30:.2g} GiB; 'none')"
    )
    p = argparse.ArgumentParser(
        prog="blockflow",
        description="simulate, check and inspect AMESim-style diagrams written in YAML",
    )
    p.add_argument("--debug", action="store_true", help="show tracebacks")
    p.add_argument("--version", action=_VersionAction, nargs=0, help="show the version and exit")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="simulate a diagram and print a summary")
    r.add_argument("diagram")
    r.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a global (ps='7 MPa'), a block parameter (lag.tau=2ms), a fluid "
        "property (fluid.bulk_modulus=1.2GPa) or an experiment setting (experiment.t_end=1s); "
        "repeatable",
    )
    r.add_argument(
        "--backend",
        metavar="auto|python|compiled",
        help="what runs the model: auto (compiled where numba is installed and the model "
        "compiles, else Python; the default), python, or compiled (an error where it cannot)",
    )
    r.add_argument("-o", "--output", help="write the trace (.npz or .csv)")
    r.add_argument(
        "--show",
        action="append",
        metavar="VAR",
        help="a variable to print (block.variable; 'all' for every one); repeatable",
    )
    r.add_argument("--rrd", help="write a Rerun recording (.rrd)")
    r.add_argument("--spawn", action="store_true", help="open the Rerun viewer live")
    r.add_argument("--max-values", default=str(MAX_TRACE_VALUES), metavar="N", help=limit_help)
    r.add_argument(
        "--wall-time", action="store_true", help="store the wall time in the .npz (not by default)"
    )
    set_help = (
        "override a global (ps='7 MPa'), a block parameter (lag.tau=2ms), a fluid property "
        "(fluid.bulk_modulus=1.2GPa) or an experiment setting (experiment.t_end=1s); repeatable"
    )
    c = sub.add_parser("check", help="validate a diagram (exit code 0 or 1)")
    c.add_argument("diagram")
    c.add_argument("--set", action="append", metavar="NAME=VALUE", help=set_help)
    c.add_argument("--emit", metavar="FILE.py", help="write the generated model code (Python)")
    n = sub.add_parser("info", help="list globals, blocks, states, variables and schedule")
    n.add_argument("diagram")
    n.add_argument("--set", action="append", metavar="NAME=VALUE", help=set_help)
    n.add_argument("--json", action="store_true", help="print one JSON object")
    c.add_argument("--max-values", default=str(MAX_TRACE_VALUES), metavar="N", help=limit_help)
    w = sub.add_parser("sweep", help="run a diagram over sets of global values")
    w.add_argument("diagram")
    w.add_argument(
        "--set",
        action="append",
        metavar="NAME=VALUE",
        help="override a global, a block parameter, a fluid property or an experiment setting "
        "in every run "
        "(not a name the sweep varies); repeatable",
    )
    w.add_argument("--sweep-file", help="YAML file with a sweep: section (default: the diagram's)")
    from .fit_cli import SET_FILE_HELP  # (imported with this module: _register_fit)

    w.add_argument("--set-file", metavar="FILE.yaml", help=SET_FILE_HELP + " (every run)")
    w.add_argument(
        "--backend",
        metavar="auto|python|compiled",
        help="what runs the model: auto (compiled where numba is installed and the model "
        "compiles, else Python; the default), python, or compiled (an error where it cannot)",
    )
    w.add_argument("--jobs", type=int, help="worker processes (default: one per core)")
    w.add_argument("--out", help="output folder (default: ./<diagram name>_sweep/ here)")
    w.add_argument("--rrd", help="also write all runs overlaid in one Rerun recording")
    w.add_argument("--max-values", default=str(MAX_TRACE_VALUES), metavar="N", help=limit_help)
    w.add_argument(
        "--max-runs",
        metavar="N",  # default sweep.MAX_SWEEP_RUNS: importing sweep here loads yaml and numpy
        help=f"refuse a sweep of more than N runs (default {SWEEP_RUNS_HELP}; 'none')",
    )
    w.add_argument("--wall-time", action="store_true", help="store wall times (npz, summary.csv)")
    w.add_argument(
        "--no-traces",
        action="store_true",
        help="metrics only: write no .npz per run, only the summary (runs send back their "
        "metrics, final values and counts)",
    )
    w.add_argument(
        "--stats",
        action=argparse.BooleanOptionalAction,
        help="write summary_stats.csv (mean, sd, percentiles 5/50/95 of every metric and final "
        "value) and print it (default: for a sampled design)",
    )
    w.add_argument(
        "--parquet",
        action=argparse.BooleanOptionalAction,
        help="also write summary.parquet (pyarrow; default: for a sampled design, when pyarrow "
        "is installed)",
    )
    w.add_argument(
        "--executor",
        metavar="processes|dask",
        help="where the runs go: local processes (the default) or Dask (a LocalCluster here, "
        "one worker per core or --jobs, unless --scheduler names a cluster)",
    )
    w.add_argument(
        "--scheduler",
        metavar="tcp://HOST:PORT",
        help="run on the Dask cluster of this scheduler (the workers need this blockflow and "
        "read the diagram at its path)",
    )
    w.add_argument(
        "--retries",
        type=int,
        metavar="N",
        help="Dask: how often a run whose task raised runs again (default 2; a run whose "
        "worker died runs again on another anyway)",
    )
    w.add_argument(
        "--runs-per-task",
        type=int,
        metavar="N",
        help="Dask: runs one task runs in turn (default: 1 below 128 runs, else runs/64 up to "
        "8: runs of a few tens of ms would otherwise pay Dask's few ms per task)",
    )
    sub.add_parser("blocks", help="list the block library")
    d = sub.add_parser("doc", help="document one block type")
    d.add_argument("type")
    for extra in _EXTENSIONS:
        extra(sub)
    return p


_EXTENSIONS: list[Callable[[argparse._SubParsersAction], None]] = []


def _register_rerun() -> None:
    # rerun_export imports rerun only inside its functions: the CLI stays quick to start
    from . import rerun_export

    _EXTENSIONS.append(rerun_export.add_cli)
    COMMANDS["view"] = rerun_export.cli_view


_register_rerun()


def _register_plot() -> None:
    from . import plot  # matplotlib is imported only when the command runs

    _EXTENSIONS.append(plot.add_cli)
    COMMANDS["plot"] = plot.cli_plot


_register_plot()


def _register_schema() -> None:
    from . import schema  # imports the library only when the command runs

    _EXTENSIONS.append(schema.add_cli)
    COMMANDS["schema"] = schema.cli_schema


_register_schema()


def _register_linear_analysis() -> None:
    from . import linear_cli  # numpy, scipy and matplotlib only when a command runs

    _EXTENSIONS.append(linear_cli.add_cli)
    COMMANDS["linearize"] = linear_cli.cli_linearize
    COMMANDS["steady"] = linear_cli.cli_steady


_register_linear_analysis()


def _register_fit() -> None:
    from . import fit_cli  # numpy and scipy only when the command runs

    _EXTENSIONS.append(fit_cli.add_cli)  # 'fit', and --set-file FILE for 'run'
    COMMANDS["fit"] = fit_cli.cli_fit
    COMMANDS["run"] = fit_cli.with_set_file(COMMANDS["run"])


_register_fit()


def _error(text: str) -> None:
    say(f"error: {_message(text)}", file=sys.stderr)


def main(argv: Sequence[str] | None = None) -> int:
    _ARGV[:] = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in _ARGV[:1]  # before parsing: an error while building the parser
    try:
        parser = build_parser()
        a = parser.parse_args(argv)
        debug = a.debug
        return COMMANDS[a.command](a)
    except SystemExit:
        raise  # argparse: usage errors (2), --help (0)
    except KeyboardInterrupt:
        if debug:
            raise
        say("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (| head): nothing left to say
        if debug:
            raise
        _drop_stdout()
        return 0
    except (BlockflowError, OSError, ValueError) as exc:
        if debug:
            raise
        _error(str(exc))
        return 1
    except MemoryError:
        if debug:
            raise
        _error("out of memory (a run too large for this machine? see --max-values)")
        return 1
    except Exception as exc:  # noqa: BLE001 - no traceback for any input without --debug
        if debug:
            raise
        _error(
            f"internal error: {type(exc).__name__}: {exc} "
            "(a bug in blockflow: rerun with --debug for the traceback and report it)"
        )
        return 1


if __name__ == "__main__":
    sys.exit(main())
