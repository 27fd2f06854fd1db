"""Figures of results without the viewer: ``blockflow plot RESULT VAR [VAR...] -o fig.png``.

One panel per physical unit, each in an engineering display unit chosen from the data (m -> mm
or um, Pa -> bar or MPa, m**3/s -> L/min, s -> ms for a short run); several runs (a sweep
folder) are overlaid with a legend entry per run.  matplotlib is imported only here, inside the
functions (the ``[plot]`` extra); the figure is a plain ``matplotlib.figure.Figure`` (no pyplot,
no global state), returned so that callers and tests can read back what was drawn.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .errors import BlockflowError, suggest
from .trace import TRACE_SUFFIXES, Trace, atomic_output, check_output

#: figure formats by suffix
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
DIAGRAM_SUFFIXES = (".yaml", ".yml")

#: SI unit -> what it measures (the panel's axis label)
QUANTITY = {
    "m": "displacement",
    "m/s": "velocity",
    "m/s**2": "acceleration",
    "Pa": "pressure",
    "m**3/s": "flow rate",
    "m**2": "area",
    "m**3": "volume",
    "N": "force",
    "N*m": "torque",
    "rad": "angle",
    "rad/s": "angular velocity",
    "W": "power",
    "": "signal",
}


def display_unit(unit: str, values: Sequence[np.ndarray] | np.ndarray) -> tuple[str, float]:
    """``(label, factor)``: the display unit for an SI ``unit`` and the factor that converts
    SI values to it (``display = factor * si``), chosen from the largest magnitude shown."""
    arrays = [np.asarray(values)] if isinstance(values, np.ndarray) else list(values)
    finite = [np.abs(a[np.isfinite(a)]) for a in arrays if a.size]
    peak = max((float(a.max()) for a in finite if a.size), default=0.0)
    if unit == "m":
        if peak >= 1.0:
            return "m", 1.0
        return ("mm", 1e3) if peak >= 1e-3 or peak == 0.0 else ("µm", 1e6)
    if unit == "Pa":
        return ("MPa", 1e-6) if peak >= 1e6 else ("bar", 1e-5)
    if unit == "m**3/s":
        return "L/min", 6e4
    if unit == "m/s":
        return ("mm/s", 1e3) if 0.0 < peak < 0.1 else ("m/s", 1.0)
    if unit == "m**2":
        return ("mm²", 1e6) if peak < 1e-2 else ("m²", 1.0)
    if unit == "m**3":
        return ("L", 1e3) if peak < 1.0 else ("m³", 1.0)
    if unit == "N":
        return ("kN", 1e-3) if peak >= 1e3 else ("N", 1.0)
    if unit == "W":
        return ("kW", 1e-3) if peak >= 1e3 else ("W", 1.0)
    if unit == "rad/s":
        return "rev/min", 60.0 / (2.0 * math.pi)
    return unit, 1.0


def time_unit(span: float) -> tuple[str, float]:
    """``('ms', 1e3)`` for a run shorter than a second, else ``('s', 1.0)``."""
    return ("ms", 1e3) if 0.0 < span < 1.0 else ("s", 1.0)


def _axis_label(unit: str, shown: str) -> str:
    what = QUANTITY.get(unit)
    if unit == "":
        return "signal [-]"
    return f"{what} [{shown}]" if what else f"[{shown}]"


def _matplotlib() -> Any:
    try:
        from matplotlib.figure import Figure
    except ImportError:
        raise BlockflowError(
            "plots need matplotlib, which is not installed: pip install 'blockflow[plot]'"
        ) from None
    return Figure


def check_variables(runs: Sequence[tuple[str, Trace]], variables: Sequence[str]) -> None:
    """Every variable in every run, else a clean error with a 'did you mean' hint."""
    if not variables:
        raise BlockflowError("plot: name at least one variable (block.variable)")
    for label, tr in runs:
        for v in variables:
            if v not in tr:
                hint = suggest(v, tr.names) or (
                    "the results hold: "
                    + ", ".join(tr.names[:12])
                    + (", ..." if len(tr.names) > 12 else "")
                )
                raise BlockflowError(f"plot: {v!r} is not in the results of {label}; {hint}")


def plot_traces(
    runs: Trace | Sequence[tuple[str, Trace]], variables: Sequence[str], title: str | None = None
) -> Any:
    """A ``matplotlib.figure.Figure`` of ``variables`` against time: one panel (Axes) per SI
    unit in the order the variables are named, values in the display unit of
    :func:`display_unit`; ``runs`` is one trace or ``[(label, trace), ...]`` (overlaid)."""
    Figure = _matplotlib()
    if isinstance(runs, Trace):
        runs = [(runs.name or "run", runs)]
    runs = list(runs)
    if not runs:
        raise BlockflowError("plot: no results to plot")
    variables = list(dict.fromkeys(variables))
    check_variables(runs, variables)
    panels: dict[str, list[str]] = {}
    for v in variables:
        panels.setdefault(runs[0][1].units.get(v, ""), []).append(v)
    t_lo = min(float(tr.t[0]) for _, tr in runs if len(tr.t))
    t_hi = max(float(tr.t[-1]) for _, tr in runs if len(tr.t))
    t_label, t_factor = time_unit(t_hi - t_lo)
    fig = Figure(figsize=(8.0, 0.8 + 2.6 * len(panels)), layout="constrained")
    axes = fig.subplots(len(panels), 1, sharex=True, squeeze=False)[:, 0]
    styles = ("-", "--", ":", "-.")
    several = len(runs) > 1
    for ax, (unit, names) in zip(axes, panels.items(), strict=True):
        shown, factor = display_unit(unit, [tr[v] for _, tr in runs for v in names])
        for k, (label, tr) in enumerate(runs):
            for j, v in enumerate(names):
                if several:
                    text = label if len(names) == 1 else f"{v} ({label})"
                    color, style = f"C{k % 10}", styles[j % len(styles)]
                else:
                    text, color, style = v, f"C{j % 10}", "-"
                ax.plot(tr.t * t_factor, tr[v] * factor, style, color=color, label=text, lw=1.2)
        ax.set_ylabel(_axis_label(unit, shown))
        ax.grid(True, alpha=0.3)
        heading = names[0] if several and len(names) == 1 else None  # the runs name the lines
        ax.legend(loc="best", fontsize="small", title=heading, title_fontsize="small")
    axes[-1].set_xlabel(f"time [{t_label}]")
    axes[-1].set_xlim(t_lo * t_factor, t_hi * t_factor)
    if title:
        fig.suptitle(title)
    return fig


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write ``fig`` atomically in the format of ``path``'s suffix, without a creation date:
    identical figures give identical bytes."""
    path = Path(path)
    fmt = path.suffix[1:]
    import matplotlib

    meta = {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt)
    # svg ids are hashed with a salt: a fixed one makes identical figures identical files
    with atomic_output(path) as tmp, matplotlib.rc_context({"svg.hashsalt": "blockflow"}):
        fig.savefig(tmp, format=fmt, dpi=120, metadata=meta)
    return path


def load_results(result: str | Path) -> tuple[list[tuple[str, Trace]], list[Path]]:
    """``([(label, trace), ...], input files)`` from a saved trace (.npz/.csv), a folder of
    .npz results (a sweep: one run per file, labelled by its stem) or a diagram (run first)."""
    path = Path(result)
    if not str(result).strip():
        raise BlockflowError("plot: empty result file name")
    if path.is_dir():
        files = sorted(path.glob("*.npz"))
        if not files:
            raise BlockflowError(f"{result}: no .npz results in this folder")
        return [(f.stem, Trace.load(f)) for f in files], files
    if not path.exists():
        raise BlockflowError(f"{result}: no such file")
    if not path.is_file():
        raise BlockflowError(f"{result}: not a regular file")
    if path.suffix in TRACE_SUFFIXES:
        tr = Trace.load(path)
        return [(tr.name or path.stem, tr)], [path]
    if path.suffix in DIAGRAM_SUFFIXES:
        from . import load_diagram, run
        from .cli import input_files

        d = load_diagram(str(path))
        return [(d.name or path.stem, run(d))], input_files(d)
    raise BlockflowError(
        f"{result}: unknown result format {path.suffix or '(no suffix)'!r}; expected a .npz or "
        ".csv result, a folder of .npz results or a diagram (.yaml)"
    )


def plot_file(result: str | Path, variables: Sequence[str], output: str | Path) -> Any:
    """``blockflow plot``: load (or run) ``result``, draw ``variables``, write ``output``."""
    out = check_output(output, PLOT_SUFFIXES, option="-o")
    _matplotlib()  # before a run: a missing extra is said at once
    if Path(result).is_file():  # a diagram is checked against before it runs
        check_output(out, PLOT_SUFFIXES, [result], option="-o")
    runs, inputs = load_results(result)
    check_output(out, PLOT_SUFFIXES, inputs, option="-o")
    title = runs[0][1].name if len(runs) == 1 else f"{runs[0][1].name} ({len(runs)} runs)"
    fig = plot_traces(runs, variables, title=title)
    save_figure(fig, out)
    return fig


# ---- the command -----------------------------------------------------------------------------
def add_cli(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot variables of a result (.npz/.csv, sweep folder, .yaml)")
    p.add_argument("result", help="a saved .npz/.csv, a sweep folder of .npz, or a diagram")
    p.add_argument("variables", nargs="+", metavar="VAR", help="block.variable to plot")
    p.add_argument("-o", "--output", required=True, help="the figure (.png, .svg or .pdf)")


def cli_plot(a: argparse.Namespace) -> int:
    from .cli import escape, say

    plot_file(a.result, a.variables, a.output)
    say(f"wrote {escape(str(a.output))}")
    return 0
