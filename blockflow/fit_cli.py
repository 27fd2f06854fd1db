"""The ``fit`` command (``blockflow.fit`` does the work): its options, the files it reads (the
target table, ``--set-file``), the text report and the files it writes; and ``--set-file`` for
``run``.

    blockflow fit D.yaml --sweep-file S.yaml --target T.csv --free c=2um..10um [--log | --abs]

Writes into ``--out`` (default ``./<diagram>_fit/``): ``fit.csv`` (name, value, unit, stderr,
low, high), ``residuals.csv`` (row, metric, unit, target, model, residual), ``predicted.csv``
(every row's metrics at the fitted values), ``fitted.yaml`` (the fitted globals as a value
file: ``blockflow run D.yaml --set-file fitted.yaml``) and ``fit.json`` (what ``--json``
prints).  Nothing heavy is imported at module level (``blockflow fit --help`` loads no numpy).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import BlockflowError, DiagramError, Location, Problem

if TYPE_CHECKING:
    from .fit import FitResult

OUTPUT_FILES = ("fit.csv", "residuals.csv", "predicted.csv", "fitted.yaml", "fit.json")
SET_FILE_HELP = (
    "a YAML file of NAME: VALUE overrides ({c: 4.93 um, lag.tau: 2 ms}; e.g. a fit's "
    "fitted.yaml); --set wins over it"
)
BACKENDS = ("auto", "python", "compiled")
FREE_METAVAR = "NAME=LOW..HIGH[@START]"


def add_cli(sub: argparse._SubParsersAction) -> None:
    help_ = "calibrate globals: least squares of a sweep's metrics against a target table"
    f = sub.add_parser("fit", help=help_)
    f.add_argument("diagram")
    f.add_argument("--sweep-file", help="the runs (sweep:) and metrics (default: the diagram's)")
    target = "a column 'row' (run labels), one per metric 'name [unit]'; empty: no target"
    f.add_argument("--target", required=True, metavar="T.csv", help=target)
    free = "a global within bounds, with units (c=2um..10um, dL=60..120 mm@80 mm); repeatable"
    f.add_argument("--free", action="append", required=True, metavar=FREE_METAVAR, help=free)
    kind = f.add_mutually_exclusive_group()
    kind.add_argument("--log", action="store_true", help="residuals ln(model/target)")
    absolute = "residuals model - target in the target column's unit (default: relative)"
    kind.add_argument("--abs", action="store_true", help=absolute)
    sets = "override a global, block parameter, fluid property or experiment setting"
    f.add_argument("--set", action="append", metavar="NAME=VALUE", help=sets + "; repeatable")
    f.add_argument("--set-file", metavar="FILE.yaml", help=SET_FILE_HELP)
    backend = "auto (the default: compiled where numba is installed), python or compiled"
    f.add_argument("--backend", metavar="auto|python|compiled", help=backend)
    f.add_argument("--out", help="output folder (default: ./<diagram file name>_fit/ here)")
    f.add_argument("--json", action="store_true", help="print one JSON object")
    step = "finite-difference step, a fraction of each range (default 1e-3)"
    f.add_argument("--diff-step", type=float, default=1e-3, metavar="H", help=step)
    most = "least_squares' max_nfev (default 100 per free parameter; Jacobians not counted)"
    f.add_argument("--max-evaluations", type=int, metavar="N", help=most)
    run = sub.choices.get("run")
    if run is not None:  # blockflow run D.yaml --set-file fitted.yaml
        run.add_argument("--set-file", metavar="FILE.yaml", help=SET_FILE_HELP)


# ---- --set-file ------------------------------------------------------------------------------
def read_set_file(path: str | Path) -> tuple[dict[str, str], dict[str, Location]]:
    """A value file: a YAML mapping ``NAME: VALUE`` (globals, ``block.param``,
    ``fluid.property``, ``experiment.key``); the values as text and where each is written."""
    from .loader import load_file

    root = load_file(path)
    form = "a mapping NAME: VALUE ({c: 4.93 um, lag.tau: 2 ms})"
    if not root.is_map or not root.value:
        got = "an empty file" if root.value is None else type(root.value).__name__
        problem = Problem("fit.bad-set-file", str(path), "not a value file", root.loc, form, got)
        raise DiagramError([problem])
    problems, values, where = [], {}, {}
    for key, node in root.value.items():
        scalar = not (node.is_map or node.is_list) and node.value is not None
        if not scalar or isinstance(node.value, bool):
            msg, got = "a value is a number or a quantity", repr(node.plain())
            problems.append(Problem("fit.bad-set-file", key, msg, node.loc, "4.93 um", got))
            continue
        values[key], where[key] = str(node.value), node.loc
    if problems:
        raise DiagramError(problems)
    return values, where


def merged_sets(a: argparse.Namespace) -> tuple[dict[str, str], dict[str, Location]]:
    """``--set-file`` then ``--set`` (which wins); where each file value is written."""
    from .cli import _diagram_file, parse_sets

    cli = parse_sets(a.set)
    if not a.set_file:
        return cli, {}
    values, where = read_set_file(_diagram_file(a.set_file, "value file"))
    return {**values, **cli}, {k: v for k, v in where.items() if k not in cli}


def with_set_file(command: Callable[[argparse.Namespace], int]) -> Callable[..., int]:
    """``run`` with ``--set-file``: the file's values checked at their lines, then given to the
    command as ``--set`` options before those of the command line (which win)."""

    def run_with_set_file(a: argparse.Namespace) -> int:
        if getattr(a, "set_file", None):
            from .cli import _diagram_file
            from .diagram import load_diagram
            from .trace import same_as

            sets, origins = merged_sets(a)
            load_diagram(_diagram_file(a.diagram), sets, origins)  # errors at the file's lines
            for option, out in (("-o", a.output), ("--rrd", a.rrd)):
                if out:
                    same_as(Path(out), [a.set_file], option)
            a.set = [f"{k}={v}" for k, v in sets.items() if k in origins] + list(a.set or [])
        return command(a)

    return run_with_set_file


# ---- the command ---------------------------------------------------------------------------
def cli_fit(a: argparse.Namespace) -> int:
    import json
    import sys

    from .cli import _diagram_file, escape, say
    from .fit import fit
    from .trace import same_as

    if a.backend is not None and a.backend not in BACKENDS:
        raise BlockflowError(f"--backend {a.backend!r}: expected one of {', '.join(BACKENDS)}")
    if a.max_evaluations is not None and a.max_evaluations < 1:
        raise BlockflowError(f"--max-evaluations {a.max_evaluations}: expected at least 1")
    if a.out is not None and not a.out.strip():
        raise BlockflowError("--out: empty folder name")
    # by default under the current directory, never beside the diagram (a clone's diagrams/)
    out_dir = Path(a.out or f"{Path(a.diagram).stem}_fit")
    if out_dir.exists() and not out_dir.is_dir():
        raise BlockflowError(f"--out {out_dir}: exists and is not a folder")
    diagram = _diagram_file(a.diagram)
    sweep = _diagram_file(a.sweep_file, "sweep file") if a.sweep_file else None
    target = _diagram_file(a.target, "target file")
    sets, origins = merged_sets(a)
    inputs = [p for p in (diagram, sweep, target, a.set_file) if p]
    for name in OUTPUT_FILES:
        same_as(out_dir / name, inputs, "--out")
    mode = "log" if a.log else "absolute" if a.abs else "relative"

    def progress(k: int, cost: float, at: str) -> None:
        say(f"[{k}] cost {cost:.6g}  {escape(at)}", file=sys.stderr)

    result = fit(
        diagram,
        a.free,
        target,
        sweep,
        sets,
        origins,
        mode=mode,
        backend=a.backend,
        diff_step=a.diff_step,
        max_evaluations=a.max_evaluations,
        progress=progress,
    )
    out_dir.mkdir(parents=True, exist_ok=True)
    written = write_outputs(result, out_dir)
    if a.json:
        say(json.dumps(result_json(result, written), indent=1, allow_nan=False))
    else:
        say(escape(report(result, written), keep_newlines=True))
    return 0


# ---- what a fit gives ------------------------------------------------------------------------
def _num(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


def _parameters(r: FitResult) -> list[dict[str, Any]]:
    """Each parameter in its unit: fit.csv's columns (name, value, unit, stderr, low, high),
    then start, identifiable, note and the value and stderr in SI."""
    out = []
    for k, p in enumerate(r.free):
        f, si = p.factor, {"value": r.x[k], "stderr": r.stats.stderr[k], "unit": p.si_unit or "1"}
        row = {
            "name": p.name,
            "value": r.x[k] / f,
            "unit": p.pretty,
            "stderr": r.stats.stderr[k] / f,
        }
        row |= {"low": p.low / f, "high": p.high / f, "start": p.start / f}
        out.append(
            row | {"identifiable": p.name not in r.stats.notes, "note": r.stats.notes.get(p.name)}
        )
        out[-1]["si"] = si
    return out


def _residuals(r: FitResult) -> list[dict[str, Any]]:
    """residuals.csv's columns: row, metric, unit (the target column's), target, model,
    residual."""
    from .unit_text import pretty

    return [
        {"row": e.row, "metric": e.metric, "unit": pretty(e.unit), "target": e.target / e.factor}
        | {"model": e.model / e.factor, "residual": e.residual}
        for e in r.residuals
    ]


def _predicted(r: FitResult) -> dict[str, dict[str, float]]:
    """Every row's metrics at the fitted values, each in its unit (``r.units``)."""
    return {row: {m: v / r.units[m][1] for m, v in vs.items()} for row, vs in r.predicted.items()}


def result_json(r: FitResult, files: Sequence[Path] = ()) -> dict[str, Any]:
    """Everything a fit gives, in the parameters' and the target columns' units; ``null`` where
    a figure has no value (the stderr of a parameter that is not identifiable)."""
    from .unit_text import pretty

    params = _parameters(r)
    for p in params:
        p["stderr"], p["si"]["stderr"] = _num(p["stderr"]), _num(p["si"]["stderr"])
    names = [p.name for p in r.free]
    matrix = [[_num(c) for c in row] for row in r.stats.correlation]
    keys = ("cost", "cost_start", "evaluations", "runs")
    predicted = {row: {m: _num(v) for m, v in vs.items()} for row, vs in _predicted(r).items()}
    return {
        "diagram": r.diagram,
        "sweep_file": r.sweep_file,
        "target_file": r.target_file,
        "residual": r.mode,
        "backend": r.backends,
        "parameters": params,
        "correlation": {"names": names, "matrix": matrix},
        "singular": r.stats.singular,
        "degrees_of_freedom": r.stats.dof,
        "residual_variance": _num(r.stats.variance),
        **{k: getattr(r, k) for k in keys},
        **r.solver,
        "wall_time": r.wall_time,
        "residuals": _residuals(r),
        "predicted": predicted,
        "units": {m: pretty(u) for m, (u, _) in r.units.items()},
        "files": [str(f) for f in files],
    }


def _table(rows: Sequence[Sequence[str]], indent: str = "  ") -> list[str]:
    widths = [max(len(row[k]) for row in rows) for k in range(len(rows[0]))]
    pad = [[c.ljust(w) for c, w in zip(row, widths, strict=True)] for row in rows]
    return [indent + "  ".join(cells).rstrip() for cells in pad]


def _stderr_text(r: FitResult, k: int) -> str:
    if r.free[k].name in r.stats.notes:
        return "not identifiable"
    if not math.isfinite(r.stats.stderr[k]):
        return "n/a (no degree of freedom)"
    return "± " + r.free[k].show(r.stats.stderr[k], 3)


MODE_TEXT = {"relative": "(model - target)/|target|", "absolute": "model - target"}
MODE_TEXT["log"] = "ln(model/target)"


def report(r: FitResult, files: Sequence[Path] = ()) -> str:
    """The text ``blockflow fit`` prints."""
    from .unit_text import pretty

    rows = sorted({e.row for e in r.residuals}, key=list(r.predicted).index)
    n, plural = len(r.free), "s" * (len(r.free) != 1)
    lines = [
        f"fit {Path(r.diagram).stem}: {n} free parameter{plural}, {len(r.residuals)} targets in "
        f"{len(rows)} runs ({', '.join(rows)}); residuals {MODE_TEXT[r.mode]}; "
        f"{' and '.join(r.backends)} backend"
    ]
    table = [["parameter", "value", "std. error", "start", "bounds"]]
    for k, p in enumerate(r.free):
        start = p.show(p.start) + (f" (clipped from {p.show(p.clipped)})" if p.clipped else "")
        bounds = f"{p.show(p.low)} .. {p.show(p.high)}"
        table.append([p.name, p.show(r.x[k]), _stderr_text(r, k), start, bounds])
    lines += _table(table, "") + [f"  {k}: not identifiable: {v}" for k, v in r.stats.notes.items()]
    if r.stats.singular:
        lines.append(
            "  the Jacobian is singular at the solution: not identifiable from these targets"
        )
    names = [p.name for p in r.free]
    corr = [["", *names]] + [
        [name] + ["-" if math.isnan(c) else f"{c:+.3f}" for c in row]
        for name, row in zip(names, r.stats.correlation, strict=True)
    ]
    lines += ["correlation (from the Jacobian at the solution):"] + _table(corr)
    res = [["row", "metric", "target", "model", "residual"]]
    for e in _residuals(r):
        unit = "" if e["unit"] == "1" else f" {e['unit']}"
        target, model = f"{e['target']:.6g}{unit}", f"{e['model']:.6g}{unit}"
        res.append([e["row"], e["metric"], target, model, f"{e['residual']:+.4g}"])
    lines += ["residuals:"] + _table(res)
    dof = f"{r.stats.dof} degree{'s' * (r.stats.dof != 1)} of freedom"
    variance = f", residual variance {r.stats.variance:.4g}" if r.stats.dof > 0 else ""
    lines.append(
        f"cost {r.cost:.6g} (start {r.cost_start:.6g}); {len(r.residuals)} residuals - "
        f"{n - len(r.stats.notes)} identifiable parameters = {dof}{variance}"
    )
    lines.append(
        f"{r.evaluations} evaluations ({r.runs} runs) in {r.wall_time:.1f} s; "
        f"least_squares trf: {r.solver['nfev']} steps, {r.solver['njev']} Jacobians: "
        f"{r.solver['message']}"
    )
    pred = [["row"] + [f"{m} [{pretty(u)}]" for m, (u, _) in r.units.items()]]
    pred += [[row] + [f"{v:.6g}" for v in vs.values()] for row, vs in _predicted(r).items()]
    lines += ["every run at the fitted values:"] + _table(pred)
    if files:
        lines.append(f"wrote {', '.join(str(f) for f in files)}")
    return "\n".join(lines)


def write_outputs(r: FitResult, out_dir: Path) -> list[Path]:
    """fit.csv, residuals.csv, predicted.csv, fitted.yaml, fit.json (each written atomically)."""
    import csv
    import io
    import json

    from .trace import atomic_output
    from .unit_text import pretty

    def line(values: Any) -> list[str]:
        return [v if isinstance(v, str) else f"{v:.10g}" for v in values]

    keys = ("name", "value", "unit", "stderr", "low", "high")
    residuals = _residuals(r)
    tables = {
        "fit.csv": [keys] + [line(p[k] for k in keys) for p in _parameters(r)],
        "residuals.csv": [list(residuals[0])] + [line(e.values()) for e in residuals],
        "predicted.csv": [["row"] + [f"{m} [{pretty(u)}]" for m, (u, _) in r.units.items()]]
        + [[row, *line(vs.values())] for row, vs in _predicted(r).items()],
    }
    texts = {}
    for name, table in tables.items():
        buf = io.StringIO()
        csv.writer(buf, lineterminator="\n").writerows(table)
        texts[name] = buf.getvalue()
    head = [f"# blockflow fit {r.diagram}: runs {r.sweep_file}, targets {r.target_file}"]
    head += [f"# cost {r.cost:.6g}; blockflow run {r.diagram} --set-file {out_dir / 'fitted.yaml'}"]
    body = [f"{p.name}: {p.value_text(x)}  # {_stderr_text(r, k)}" for k, (p, x) in _pairs(r)]
    texts["fitted.yaml"] = "\n".join(head + body) + "\n"
    texts["fit.json"] = json.dumps(result_json(r), indent=1, allow_nan=False) + "\n"
    out = []
    for name in OUTPUT_FILES:
        with atomic_output(out_dir / name) as tmp:
            Path(tmp).write_text(texts[name], encoding="utf-8")
        out.append(out_dir / name)
    return out


def _pairs(r: FitResult) -> Any:
    return enumerate(zip(r.free, r.x, strict=True))
