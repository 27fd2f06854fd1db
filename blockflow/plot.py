"""Figures of results without the viewer: ``blockflow plot RESULT [VAR...] -o fig.png``.

One panel per display unit: the variables named, grouped by their SI unit, or (no variable
named) the diagram's ``views:``, one panel per view (a view of several units: one per unit),
titled with the view's title.  Values are shown in the view's ``unit:`` when a view names one
for the variable, else in an engineering unit chosen from the data (m -> mm or µm, Pa -> bar or
MPa, m³/s -> L/min, s -> ms for a short run): ``blockflow.display``, the same choice as the
Rerun export.  Several runs (a sweep folder) are overlaid with a legend entry per run.
matplotlib is imported only here, inside the functions (the ``[plot]`` extra); the figure is a
plain ``matplotlib.figure.Figure`` (no pyplot, no global state), returned so that callers and
tests can read back what was drawn.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .display import QUANTITY, Axis, display_unit, scaled, time_unit, view_axes
from .errors import BlockflowError, suggest
from .trace import TRACE_SUFFIXES, Trace, atomic_output, check_output

if TYPE_CHECKING:
    from .views import View

__all__ = ["QUANTITY", "display_unit", "plot_file", "plot_traces", "save_figure", "time_unit"]

#: figure formats by suffix
PLOT_SUFFIXES = (".png", ".svg", ".pdf")
DIAGRAM_SUFFIXES = (".yaml", ".yml")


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


def _units(runs: Sequence[tuple[str, Trace]]) -> dict[str, str]:
    units: dict[str, str] = {}
    for _, tr in reversed(runs):
        units.update(tr.units)
    return units


def diagram_views(runs: Sequence[tuple[str, Trace]]) -> list[View] | None:
    """The ``views:`` of the diagram that produced the first run (kept in a .npz result, not in
    a .csv), checked against its variables and units; None when it has none."""
    from .views import parse_views

    tr = runs[0][1]
    spec = tr.diagram.get("views") if isinstance(tr.diagram, dict) else None
    return None if spec is None else parse_views(spec, tr.names, units=_units(runs))


def panels(
    runs: Sequence[tuple[str, Trace]],
    variables: Sequence[str] = (),
    views: Sequence[View] | None = None,
) -> list[Axis]:
    """The panels of a figure.  ``views`` given: each view's axes (its ``unit``, else one axis
    per SI unit).  Else the ``variables``, one axis per SI unit in the order named, each in the
    unit the diagram's views name for it (the first view with a ``unit:`` showing the variable),
    else in the display unit chosen from the data."""
    units = _units(runs)

    def values_of(n: str) -> list[Any]:
        return [tr.values[n] for _, tr in runs if n in tr.values]

    if views is not None:
        return [a for v in views for a in view_axes(v.title, v.variables, units, values_of, v.unit)]
    named: dict[str, str] = {}
    for v in diagram_views(runs) or ():
        for n in v.variables if v.unit is not None else ():
            named.setdefault(n, v.unit)
    groups: dict[tuple[str, str | None], list[str]] = {}
    for n in variables:
        groups.setdefault((units.get(n, ""), named.get(n)), []).append(n)
    return [a for (_, u), ns in groups.items() for a in view_axes(None, ns, units, values_of, u)]


def plot_traces(
    runs: Trace | Sequence[tuple[str, Trace]],
    variables: Sequence[str] = (),
    title: str | None = None,
    *,
    views: Sequence[View] | None = None,
) -> Any:
    """A ``matplotlib.figure.Figure`` of ``variables`` (or of ``views``, see :func:`panels`)
    against time, one panel (Axes) per display unit, values converted from SI for display;
    ``runs`` is one trace or ``[(label, trace), ...]`` (overlaid)."""
    Figure = _matplotlib()
    if isinstance(runs, Trace):
        runs = [(runs.name or "run", runs)]
    runs = list(runs)
    if not runs:
        raise BlockflowError("plot: no results to plot")
    variables = list(dict.fromkeys(variables))
    if views is None:
        check_variables(runs, variables)
    else:
        check_variables(runs, list(dict.fromkeys(n for v in views for n in v.variables)))
    axes_spec = panels(runs, variables, views)
    t_lo = min(float(tr.t[0]) for _, tr in runs if len(tr.t))
    t_hi = max(float(tr.t[-1]) for _, tr in runs if len(tr.t))
    t_label, t_factor = time_unit(t_hi - t_lo)
    fig = Figure(figsize=(8.0, 0.8 + 2.6 * len(axes_spec)), layout="constrained")
    axes = fig.subplots(len(axes_spec), 1, sharex=True, squeeze=False)[:, 0]
    styles = ("-", "--", ":", "-.")
    several = len(runs) > 1
    for ax, spec in zip(axes, axes_spec, strict=True):
        names = spec.variables
        for k, (label, tr) in enumerate(runs):
            for j, v in enumerate(names):
                if several:
                    text = label if len(names) == 1 else f"{v} ({label})"
                    color, style = f"C{k % 10}", styles[j % len(styles)]
                else:
                    text, color, style = v, f"C{j % 10}", "-"
                y = scaled(tr[v], spec.factors[v])
                ax.plot(tr.t * t_factor, y, style, color=color, label=text, lw=1.2)
        ax.set_ylabel(spec.label)
        if spec.title:
            ax.set_title(spec.title, fontsize="medium")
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
        tr = run(d)
        if d.views is not None:  # located problems (file:line), which the trace's copy lacks
            from .views import parse_views

            parse_views(d.views, tr.names, units=tr.units)
        return [(d.name or path.stem, tr)], input_files(d)
    raise BlockflowError(
        f"{result}: unknown result format {path.suffix or '(no suffix)'!r}; expected a .npz or "
        ".csv result, a folder of .npz results or a diagram (.yaml)"
    )


def plot_file(result: str | Path, variables: Sequence[str], output: str | Path) -> Any:
    """``blockflow plot``: load (or run) ``result``, draw ``variables`` (none: the diagram's
    ``views:``), write ``output``."""
    out = check_output(output, PLOT_SUFFIXES, option="-o")
    _matplotlib()  # before a run: a missing extra is said at once
    if Path(result).is_file():  # a diagram is checked against before it runs
        check_output(out, PLOT_SUFFIXES, [result], option="-o")
    runs, inputs = load_results(result)
    check_output(out, PLOT_SUFFIXES, inputs, option="-o")
    title = runs[0][1].name if len(runs) == 1 else f"{runs[0][1].name} ({len(runs)} runs)"
    views = None
    if not variables:
        views = diagram_views(runs)
        if views is None:
            raise BlockflowError(
                f"plot: name the variables to plot (block.variable); {result} holds no "
                "views: section to plot instead"
                + ("" if Path(result).suffix != ".csv" else " (a .csv keeps no diagram)")
            )
    fig = plot_traces(runs, variables, title=title, views=views)
    save_figure(fig, out)
    return fig


# ---- the command -----------------------------------------------------------------------------
def add_cli(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot variables of a result (.npz/.csv, sweep folder, .yaml)")
    p.add_argument("result", help="a saved .npz/.csv, a sweep folder of .npz, or a diagram")
    p.add_argument(
        "variables",
        nargs="*",
        metavar="VAR",
        help="block.variable to plot (none: the diagram's views, one panel per view and unit)",
    )
    p.add_argument("-o", "--output", required=True, help="the figure (.png, .svg or .pdf)")
    p.add_argument(
        "--hist",
        action="append",
        metavar="COLUMN",
        help="a sweep folder's histogram of a summary column: a metric, 'final block.var' or a "
        "sampled global (the header without its unit); repeatable (blockflow.sweep_plot)",
    )
    p.add_argument("--bins", type=int, metavar="N", help="--hist: N bins (default: numpy's auto)")


def cli_plot(a: argparse.Namespace) -> int:
    from .cli import escape, say

    if a.hist or a.bins is not None:
        from .sweep_plot import hist_file

        if not a.hist:
            raise BlockflowError("plot: --bins goes with --hist COLUMN (a sweep's histogram)")
        if a.variables:
            raise BlockflowError("plot: --hist draws summary columns; name no variables with it")
        hist_file(a.result, a.hist, a.output, a.bins)
        say(f"wrote {escape(str(a.output))}")
        return 0
    plot_file(a.result, a.variables, a.output)
    say(f"wrote {escape(str(a.output))}")
    return 0
