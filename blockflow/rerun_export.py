"""Traces as Rerun recordings (``.rrd``): one entity per kept variable, an embedded blueprint.

Layout of a recording:

* timeline ``sim_time`` (a duration in integer nanoseconds: float seconds lose a nanosecond);
* one entity per variable, by block and variable: ``lag.y`` -> ``/lag/y``, holding the values
  in an engineering display unit (``blockflow.display``: the view's ``unit:``, else mm/µm,
  bar/MPa, L/min, ... chosen from the data), its series named with that unit
  (``piston.x [mm]``; ``[1]`` for a dimensionless signal).  A variable that a later view shows
  in another ``unit:`` gets a second entity beside it (``/piston/x\\ \\[µm\\]``).  A sweep
  (:func:`runs_to_rerun`) adds one child per run (``/piston/x/ps\\=7\\ MPa``) whose series is
  named after the run's label, so that every view overlays the runs like an AMESim multi-run
  plot;
* an embedded default blueprint: time-series views grouped by quantity (from ``trace.units``),
  or the views the diagram declares (``views: [{title: ..., unit: mm, variables: [block.var,
  ...]}]``).  Rerun 0.46's blueprint has no axis titles (``TimeAxis``/``ScalarAxis`` take a
  range and a zoom lock only): the unit is in every series name and the viewer writes the time
  ticks as durations (``0.5s``).

Each signal is sent with one ``send_columns`` call: per-sample logging is ~400x slower.

Determinism: a recording holds no wall clock of ours: the recording id is a digest of the data
(not the process id), no ``log_time``/``log_tick`` timelines, no recording start time.  Two
identical runs still give different *bytes*: the SDK stamps every chunk id and row id with a
TUID (time + random) that the Python API cannot set (rerun-sdk 0.46).  The content read back
(entities, timelines, values, properties) is identical (``tests/test_outputs.py``).
The file is written to a temporary name next to the target and renamed when complete.
``rerun`` and numpy are imported inside the functions only, so that ``import blockflow`` and
the command line's ``--help`` stay light.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import BlockflowError
from .trace import atomic_output
from .unit_text import pretty
from .views import View, default_views, parse_views

if TYPE_CHECKING:
    import numpy as np

    from .diagram import Diagram
    from .trace import Trace

APP_ID = "blockflow"
TIMELINE = "sim_time"
#: where ``--spawn`` finds (or starts) the viewer: Rerun's default, so one viewer collects runs
VIEWER_PORT = 9876


#: matplotlib's tab10 without its grey (lost among the viewer's grid lines)
PALETTE: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (188, 189, 34),
    (23, 190, 207),
)


# ---- names -----------------------------------------------------------------------------------


def series_name(name: str, unit: str) -> str:
    """``piston.x [mm]``: the legend entry of a variable shown in ``unit``."""
    return f"{name} [{pretty(unit)}]"


def entity_path(name: str, run: str | None = None, unit: str | None = None) -> str:
    """``lag.y`` -> ``/lag/y``; ``lag.x[0]`` -> ``/lag/x\\[0\\]``; a run adds a child; a
    ``unit`` (a second display unit of the variable) names a sibling ``/lag/y\\ \\[mm\\]``."""
    from rerun import escape_entity_path_part

    block, _, var = name.partition(".")
    if unit is not None:
        block, var = (block, f"{var} [{unit}]") if var else (f"{block} [{unit}]", var)
    parts = [block, var] if var else [block]
    if run is not None:
        parts.append(run)
    return "/" + "/".join(escape_entity_path_part(p) for p in parts)


# ---- writing ---------------------------------------------------------------------------------
def _time_ns(t: np.ndarray) -> np.ndarray:
    import numpy as np

    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


def grid_columns(n_views: int) -> int:
    """Views are stacked in one column up to three, then laid out in two."""
    return 1 if n_views <= 3 else 2


@dataclass(frozen=True)
class Series:
    """One recorded series: a variable in one display unit (``shown = factor * si``) at
    ``path``, coloured by its place ``slot`` in the first view showing it."""

    name: str
    path: str
    shown: str
    factor: float
    slot: int


def plan_series(
    views: Sequence[View],
    names: Sequence[str],
    units: dict[str, str],
    values_of: Any,
) -> tuple[list[Series], list[list[str]]]:
    """``(series, paths of each view)``.  Every variable is recorded once, in the display unit
    of the first view showing it (its ``unit:``, else ``blockflow.display.display_unit`` over
    that view's variables of the same unit and every run); a later view naming another
    ``unit:`` for it adds a second series beside it; variables in no view get
    ``display_unit`` of their own values."""
    from .display import view_axes

    own: dict[str, Series] = {}
    extra: dict[tuple[str, str], Series] = {}
    view_paths: list[list[str]] = []
    for view in views:
        chosen: dict[str, Series] = {}
        for axis in view_axes(view.title, view.variables, units, values_of, view.unit):
            for n, factor in axis.factors.items():
                slot = view.variables.index(n)
                first = own.setdefault(n, Series(n, entity_path(n), axis.shown, factor, slot))
                if first.shown == axis.shown or not axis.chosen:
                    chosen[n] = first
                else:
                    path = entity_path(n, unit=axis.shown)
                    chosen[n] = extra.setdefault(
                        (n, axis.shown), Series(n, path, axis.shown, factor, slot)
                    )
        view_paths.append([chosen[n].path for n in view.variables])
    for j, n in enumerate(names):
        if n not in own:
            (axis,) = view_axes(None, [n], units, values_of)
            own[n] = Series(n, entity_path(n), axis.shown, axis.factors[n], j)
    return [*own.values(), *extra.values()], view_paths


def _blueprint(views: Sequence[View], paths: list[list[str]], overlay: bool, span: tuple[int, int]):
    import rerun.blueprint as rrb
    from rerun.encodings import TimeRange, TimeRangeBoundary

    # the whole run on the time axis: by default the viewer follows the time cursor instead
    whole = rrb.archetypes.TimeAxis(
        view_range=TimeRange(
            start=TimeRangeBoundary.absolute(nanos=span[0]),
            end=TimeRangeBoundary.absolute(nanos=span[1]),
        )
    )
    panels = [
        rrb.TimeSeriesView(
            origin="/",
            contents=[p + ("/**" if overlay else "") for p in view_paths],
            name=view.title,
            axis_x=whole,
        )
        for view, view_paths in zip(views, paths, strict=True)
    ]
    layout = rrb.Grid(*panels, grid_columns=grid_columns(len(panels)))
    # plots fill the window; the panels are one click away (top-right icons)
    return rrb.Blueprint(
        layout,
        rrb.BlueprintPanel(state="collapsed"),
        rrb.SelectionPanel(state="collapsed"),
        rrb.TimePanel(state="collapsed", timeline=TIMELINE),
        auto_views=False,
    )


def _send_signal(rec, path: str, t_ns: np.ndarray, y: np.ndarray, name: str, color) -> None:
    import numpy as np
    import rerun as rr

    rec.log(
        path, rr.SeriesLines(names=name, colors=color, aggregation_policy="minmax"), static=True
    )
    rec.send_columns(
        path,
        indexes=[rr.TimeColumn(TIMELINE, duration=t_ns.astype("timedelta64[ns]"))],
        columns=rr.Scalars.columns(scalars=np.ascontiguousarray(y, dtype=np.float64)),
    )


def write_recording(
    runs: Sequence[tuple[str | None, Trace]],
    path: str | Path | None,
    views: Any = None,
    *,
    name: str = "",
    spawn: bool = False,
) -> Path | None:
    """Write the runs (label None: a single run) to ``path`` and/or a spawned viewer."""
    import rerun as rr

    if not runs:
        raise ValueError("no runs to record")
    labels = [label for label, _ in runs]
    overlay = len(runs) > 1 or labels[0] is not None
    if overlay and (None in labels or len(set(labels)) != len(labels)):
        raise ValueError(f"every run of a sweep needs its own label; got {labels}")
    names = list(dict.fromkeys(n for _, tr in runs for n in tr.names))
    units: dict[str, str] = {}
    for _, tr in reversed(runs):
        units.update(tr.units)
    if views is None:  # the diagram's own views, kept in the trace, else quantity groups
        views = runs[0][1].diagram.get("views") if isinstance(runs[0][1].diagram, dict) else None
    chosen = (
        default_views(names, units) if views is None else parse_views(views, names, units=units)
    )
    # every kept variable is recorded; those in no view stay one click away in the viewer
    series, paths = plan_series(
        chosen, names, units, lambda n: [tr.values[n] for _, tr in runs if n in tr.values]
    )
    starts = [_time_ns(tr.t[:1]) for _, tr in runs if len(tr.t)]
    ends = [_time_ns(tr.t[-1:]) for _, tr in runs if len(tr.t)]
    span = (int(min(starts)[0]), int(max(ends)[0])) if starts else (0, 1)
    blueprint = _blueprint(chosen, paths, overlay, span)

    # no wall clock in the recording: the id is a digest of the data (identical runs share it,
    # a different run gets its own), no recording start time, no log_time/log_tick timelines
    rec = rr.RecordingStream(APP_ID, recording_id=recording_id(runs, name), send_properties=False)
    rec.set_log_time_enabled(False)
    rec.set_log_tick_enabled(False)
    sinks = []
    if spawn:
        # reuses a viewer already on that port
        rr.spawn(port=VIEWER_PORT, connect=False, executable_path=viewer_executable())
        sinks.append(rr.GrpcSink(f"rerun+http://127.0.0.1:{VIEWER_PORT}/proxy"))
    with contextlib.ExitStack() as stack:
        if path is not None:
            path = Path(path)
            path.parent.mkdir(parents=True, exist_ok=True)
            if path.is_dir():
                raise BlockflowError(f"{path}: is a folder; expected a .rrd file")
            tmp = stack.enter_context(atomic_output(path))
            sinks.append(rr.FileSink(str(tmp)))
        _write(rec, sinks, blueprint, runs, name, series, overlay)
    return path


def recording_id(runs: Sequence[tuple[str | None, Trace]], name: str) -> str:
    """``<name>-<digest of labels, names, units, times and values>``: deterministic."""
    import hashlib

    import numpy as np

    h = hashlib.sha256()
    for label, tr in runs:
        h.update(repr((label, tr.names, sorted(tr.units.items()))).encode("utf-8", "replace"))
        h.update(np.ascontiguousarray(tr.t, dtype=np.float64).tobytes())
        for v in tr.values.values():
            h.update(np.ascontiguousarray(v, dtype=np.float64).tobytes())
    return f"{name or 'blockflow'}-{h.hexdigest()[:16]}"


def _write(rec, sinks, blueprint, runs, name, series: Sequence[Series], overlay: bool) -> None:
    from .display import scaled

    rec.set_sinks(*sinks, default_blueprint=blueprint)
    try:
        if name:
            rec.send_recording_name(name)
        for k, (label, tr) in enumerate(runs):
            t_ns = _time_ns(tr.t)
            for s in series:
                if s.name not in tr.values:
                    continue
                base = series_name(s.name, s.shown)
                if overlay:
                    p, sname, color = f"{s.path}/{_part(label)}", f"{base} ({label})", k
                else:
                    p, sname, color = s.path, base, s.slot
                y = scaled(tr.values[s.name], s.factor)
                _send_signal(rec, p, t_ns, y, sname, PALETTE[color % len(PALETTE)])
        rec.flush()
    finally:
        rec.disconnect()


def _part(text: str) -> str:
    from rerun import escape_entity_path_part

    return escape_entity_path_part(text)


def trace_to_rerun(trace: Trace, path: str | Path, views: Any = None) -> Path:
    """One run into ``path`` (see ``Trace.to_rerun``)."""
    out = write_recording([(None, trace)], path, views, name=trace.name)
    assert out is not None
    return out


def runs_to_rerun(runs: Sequence[tuple[str, Trace]], path: str | Path, views: Any = None) -> Path:
    """Several labelled runs (a sweep) in one recording, overlaid in the same views.

    ``runs`` is ``[("ps=7 MPa", trace), ...]``; every variable gets one series per run, named
    ``"<variable> [unit] (<label>)"`` and coloured by run (the same colour in every view).
    """
    name = next((tr.name for _, tr in runs if tr.name), "")
    out = write_recording([(label, tr) for label, tr in runs], path, views, name=name)
    assert out is not None
    return out


def has_display() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def default_rrd(diagram: Diagram) -> Path:
    stem = Path(diagram.file).stem if not diagram.file.startswith("<") else diagram.name
    return Path(f"{stem or 'blockflow'}.rrd")


def export_run(
    trace: Trace, diagram: Diagram, rrd: str | Path | None = None, spawn: bool = False
) -> Path | None:
    """``blockflow run --rrd FILE [--spawn]``: the diagram's ``views:`` or the default ones.

    ``spawn`` opens the viewer live only when a display exists; without one the recording is
    saved (to ``rrd`` or ``<diagram>.rrd``) and the user is told how to open it.
    """
    views = diagram.views
    if views is not None:
        parse_views(views, trace.names, units=trace.units)  # bad views before spawning
    live = spawn and has_display()
    if spawn and not live:
        rrd = rrd or default_rrd(diagram)
        _print(
            f"no display (DISPLAY and WAYLAND_DISPLAY are unset): not opening the viewer; "
            f"saving the recording to {rrd} instead"
        )
    out = write_recording([(None, trace)], rrd, views, name=trace.name, spawn=live)
    if out is not None:
        _print(f"wrote {out} ({len(trace.names)} signals, {_size(out)})")
        if spawn and not live:
            _print(_how_to_open(out, f"blockflow view {out}  (or: rerun {out})"))
    if live:
        _print("sent the recording to the Rerun viewer")
    return out


def _print(*parts: Any, file=None) -> None:
    """print() with control characters escaped (paths come from the command line) that
    survives a closed pipe."""
    from .cli import escape, say

    say(*(escape(str(p), keep_newlines=True) for p in parts), file=file)


def _size(path: Path) -> str:
    n = path.stat().st_size
    return f"{n / 1e6:.1f} MB" if n >= 1e5 else f"{n / 1e3:.1f} kB"


def _how_to_open(path: Path, native: str) -> str:
    return (
        f"  open it where there is a display: {native}\n"
        f"  or serve the web viewer from here: blockflow view {path} --serve-web  "
        f"(or: rerun {path} --serve-web; then browse to http://localhost:9090)"
    )


# ---- blockflow view --------------------------------------------------------------------------
def view_file(path: str | Path, serve_web: bool = False) -> int:
    """Open a saved recording in the native viewer (or serve the web viewer)."""
    import subprocess

    path = Path(path)
    if not path.is_file():
        raise BlockflowError(f"{path}: no such recording")
    cmd = [sys.executable, "-m", "rerun", str(path)]
    if serve_web:
        _print(f"serving the web viewer for {path} (Ctrl+C to stop)")
        return subprocess.call(cmd + ["--serve-web"])
    if not has_display():
        _print(
            "no display (DISPLAY and WAYLAND_DISPLAY are unset): cannot open the viewer here\n"
            + _how_to_open(path, f"rerun {path}"),
            file=sys.stderr,
        )
        return 1
    return subprocess.call(cmd)


def add_cli(sub: argparse._SubParsersAction) -> None:
    v = sub.add_parser("view", help="open a Rerun recording (.rrd) in the viewer")
    v.add_argument("file")
    v.add_argument(
        "--serve-web", action="store_true", help="serve the web viewer instead (no display needed)"
    )
    v.add_argument("--screenshot", metavar="PNG", help="render headless to a PNG instead")


def cli_view(a: argparse.Namespace) -> int:
    if a.screenshot is not None:
        from .rerun_screenshot import screenshot
        from .trace import check_output

        png = check_output(a.screenshot, (".png",), [a.file], option="--screenshot")
        if not Path(a.file).is_file():
            raise BlockflowError(f"{a.file}: no such recording")
        from .cli import escape, say

        say(f"wrote {escape(str(screenshot(a.file, png)))}")
        return 0
    return view_file(a.file, serve_web=a.serve_web)


def viewer_executable() -> str | None:
    """The ``rerun`` viewer installed beside this Python (a venv's ``bin/``), so that a
    ``blockflow`` run from a venv that is not activated finds it; None: search ``PATH``."""
    candidate = Path(sys.executable).parent / ("rerun.exe" if os.name == "nt" else "rerun")
    return str(candidate) if candidate.is_file() else None
