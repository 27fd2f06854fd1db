"""Run a Model: scipy's integrators behind one interface, restarted at every time event and at
located state events, results at the print interval (exact times) plus the event instants.

LSODA runs through ``scipy.integrate.odeint`` (ODEPACK's LSODA in one compiled loop per
segment, output interpolated at the print times) when the model has no zero-crossing functions;
with state events, and for BDF/Radau/RK45/DOP853, ``solve_ivp`` locates the events.  ``euler`` and
``rk4`` are AMESim's fixed-step modes (``experiment.step``).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from .errors import BlockflowError, SimulationError
from .trace import Trace

if TYPE_CHECKING:  # a compiled run needs neither scipy's integrators nor the diagram's modules
    from .experiment import Experiment
    from .flat import FlatModel
    from .model import Model

#: a print grid of more samples than this is refused before the run (memory)
MAX_SAMPLES = 100_000_000  # as diagram.py's check of the file
#: a fixed-step run of more steps than this is refused before the run
MAX_FIXED_STEPS = 10_000_000


@dataclass
class Stats:
    steps: int = 0
    rhs_evaluations: int = 0
    jacobians: int = 0
    time_events: int = 0
    state_events: int = 0
    segments: int = 0
    wall_time: float = 0.0


def sample_times(exp: Experiment, events: list[float]) -> np.ndarray:
    """The print grid, with event instants added and grid points within round-off of an
    event snapped onto it (so a sample at an event is the value just after it)."""
    span = (exp.t_end - exp.t_start) / exp.print_interval
    if not span <= MAX_SAMPLES:
        raise SimulationError(
            f"experiment: t_end - t_start = {exp.t_end - exp.t_start:.6g} s at print_interval "
            f"{exp.print_interval:.6g} s is {span:.3g} samples, more than {MAX_SAMPLES:.0e}; "
            "hint: make print_interval longer or t_end shorter",
            time=exp.t_start,
        )
    n = int(math.floor(span * (1 + 1e-12)))
    grid = exp.t_start + exp.print_interval * np.arange(n + 1)
    if grid[-1] < exp.t_end - 1e-9 * exp.print_interval:
        grid = np.append(grid, exp.t_end)
    else:
        grid[-1] = exp.t_end
    if events:
        ev = np.unique(np.asarray(events))
        k = np.searchsorted(grid, ev)
        tol = 1e-9 * exp.print_interval
        for j, (te, kk) in enumerate(zip(ev, k, strict=True)):
            for cand in (kk - 1, kk):
                if 0 <= cand < len(grid) and abs(grid[cand] - te) <= tol:
                    grid[cand] = te
                    ev[j] = np.nan
        grid = np.union1d(grid, ev[~np.isnan(ev)])
    return grid


def atol_vector(model: Model, exp: Experiment) -> np.ndarray:
    """Absolute tolerance per state: ``rtol * nominal scale`` unless the experiment says."""
    atol = np.empty(model.n_states)
    for s in model.states:
        atol[s.start : s.start + s.size] = exp.rtol * s.nominal
    if isinstance(exp.atol, float):
        atol[:] = exp.atol
    elif isinstance(exp.atol, dict):
        index = {f"{s.block}.{s.name}": s for s in model.states}
        for name, value in exp.atol.items():
            if name not in index:
                from .errors import suggest

                raise SimulationError(
                    f"experiment.atol: {name!r} is not a state; "
                    f"{suggest(name, index) or 'states: ' + ', '.join(index)}"
                )
            s = index[name]
            atol[s.start : s.start + s.size] = value
    return atol


class Recorder:
    """Evaluates every model variable at the sample instants of one segment."""

    def __init__(self, model: Model):
        self.model = model
        self.t: list[np.ndarray] = []
        self.y: list[np.ndarray] = []
        self.v: list[np.ndarray] = []

    def add(self, ts: np.ndarray, ys: np.ndarray) -> None:
        if len(ts) == 0:
            return
        record = self.model.record
        rows = np.asarray(ys, dtype=float).reshape(len(ts), -1).tolist()
        values = [
            record(t, row) for t, row in zip(np.asarray(ts, float).tolist(), rows, strict=True)
        ]
        out = np.array(values, dtype=float).reshape(len(ts), len(self.model.record_vars))
        self.t.append(np.asarray(ts, dtype=float))
        self.y.append(np.asarray(ys, dtype=float).reshape(len(ts), -1))
        self.v.append(out)

    def resample_last(self, t: float, y: np.ndarray) -> None:
        """Record the sample at ``t`` again from ``y``, if it is the last one: the end time's
        sample after the time events there (samples are right-continuous, the last too)."""
        if not self.t or self.t[-1][-1] != t:
            return
        self.t[-1], self.y[-1], self.v[-1] = self.t[-1][:-1], self.y[-1][:-1], self.v[-1][:-1]
        self.add(np.array([t]), y[None, :])


def simulate(model: Model, exp: Experiment | None = None, backend: str | None = None) -> Trace:
    """Integrate ``model`` over the experiment; returns a Trace (raises SimulationError, whose
    message starts with the diagram file).

    ``backend``: ``auto`` (the compiled backend where it can run the model, else this module's
    Python one), ``python`` or ``compiled``; None takes the experiment's ``backend``, else
    ``$BLOCKFLOW_BACKEND``, else ``auto`` (``blockflow.compiled.backend.choose``)."""
    exp = exp or model.diagram.experiment
    from .compiled.backend import asked_for, choose

    chosen, why = choose(model, exp, backend)
    if chosen == "compiled":
        from .compiled.backend import simulate_compiled

        return simulate_compiled(model, exp, explicit=asked_for(exp, backend) == "compiled")
    return simulate_python(model, exp, why)


def simulate_python(model: Model, exp: Experiment, why: str | None = None) -> Trace:
    """``simulate`` on the Python backend; ``why``: the reason the compiled one was not used
    (said in the trace's message)."""
    try:
        trace = _simulate(model, exp)
        trace.stats["backend"], trace.stats["method"] = "python", exp.solver
        if why:
            trace.message = f"{trace.message} (Python backend: {why})"
        return trace
    except SimulationError as exc:
        raise _in_file(exc, model.diagram.file) from exc
    except BlockflowError:
        raise
    except Exception as exc:  # a block function raised (math domain error, ...)
        located = model.raised_in(exc) or SimulationError(
            f"{type(exc).__name__}: {exc} (raised outside the blocks' code)"
        )
        raise _in_file(located, model.diagram.file) from exc


def _in_file(exc: SimulationError, file: str) -> SimulationError:
    """``exc`` with the diagram file in front of its message (once)."""
    text = str(exc)
    if text.startswith(f"{file}: "):
        return exc
    return SimulationError(f"{file}: {text}", block=exc.block, variable=exc.variable, time=exc.time)


def _simulate(model: Model, exp: Experiment) -> Trace:
    if exp.solver in ("euler", "rk4"):
        h = exp.step if exp.step is not None else exp.print_interval / 10
        n_steps = (exp.t_end - exp.t_start) / h
        if not n_steps <= MAX_FIXED_STEPS:
            raise SimulationError(
                f"experiment: {exp.solver} with step {h:.6g} s over {exp.t_end - exp.t_start:.6g}"
                f" s is {n_steps:.3g} steps, more than {MAX_FIXED_STEPS:.0e}; hint: a longer "
                "experiment.step, a shorter t_end, or an adaptive solver",
                time=exp.t_start,
            )
    stats = Stats()
    wall0 = _time.perf_counter()
    t_events = _merge_instants(model.time_events, exp)
    samples = sample_times(exp, sorted({te for te, _, _ in t_events if te >= exp.t_start}))
    rec = Recorder(model)
    y, ev_k = start_state(model, exp, t_events)
    bounds = sorted({te for te, _, _ in t_events[ev_k:] if te < exp.t_end} | {exp.t_end})
    t = exp.t_start
    atol = atol_vector(model, exp)
    for tb in bounds:
        seg = samples[(samples >= t) & ((samples < tb) | ((tb == exp.t_end) & (samples <= tb)))]
        y = _segment(model, exp, t, tb, y, seg, atol, rec, stats)
        t = tb
        stats.segments += 1
        g_before = model.zero_crossings(tb, y) if model.zero_crossings is not None else None
        fired = False
        while ev_k < len(t_events) and t_events[ev_k][0] <= tb:
            y = model.apply_event(t_events[ev_k][1], -1 - t_events[ev_k][2], tb, y)
            ev_k += 1
            stats.time_events += 1
            fired = True
        if fired and g_before is not None:
            y = _events_across_jump(model, tb, np.asarray(g_before), y, stats)
        if fired and tb == exp.t_end:
            rec.resample_last(tb, y)
    stats.wall_time = _time.perf_counter() - wall0
    return _trace(model.flat, exp, rec, stats)


def start_state(
    model: Model, exp: Experiment, t_events: list[tuple[float, str, int]] | None = None
) -> tuple[np.ndarray, int]:
    """The state a run starts from, and how many of the (merged) time events set it: the modes
    reset, the time events at t_start applied (the sources' initial modes), then the blocks
    initialised from their inputs (XVLC01's lag state from u(0) of a step at t_start); with
    ``initial: steady`` the equilibrium there (``steady.find_steady``, AMESim's stabilizing
    run)."""
    if t_events is None:
        t_events = _merge_instants(model.time_events, exp)
    model.modes[:] = model.modes0
    y = model.y0.copy()
    ev_k = 0
    while ev_k < len(t_events) and t_events[ev_k][0] <= exp.t_start:
        y = model.apply_event(t_events[ev_k][1], -1 - t_events[ev_k][2], exp.t_start, y)
        ev_k += 1
    y = _initialize(model, exp.t_start, y)
    if exp.initial == "steady":
        from .steady import find_steady

        y = find_steady(model, exp, exp.t_start, y).y
    return y, ev_k


def _merge_instants(events: list[tuple[float, str, int]], exp: Experiment):
    """Time events closer than round-off (sources computing the same instant two ways, 1.6 and
    1.6000000000000001) happen at one instant: no zero-length segment between them."""
    tol = 1e-12 * max(1.0, abs(exp.t_end), abs(exp.t_start))
    merged: list[tuple[float, str, int]] = []
    for te, bid, k in events:
        if merged and te - merged[-1][0] <= tol:
            te = merged[-1][0]
        elif abs(te - exp.t_end) <= tol:
            te = exp.t_end
        merged.append((te, bid, k))
    return merged


def _events_across_jump(model: Model, t: float, g_before: np.ndarray, y: np.ndarray, stats):
    """State events a time event triggers (a force step releasing a mass held at a stop): a
    zero-crossing function whose sign changed across the jump, in its direction, fires now;
    the integrator restarting after the jump would never see that crossing."""
    from .integrators import crossed

    g_after = np.asarray(model.zero_crossings(t, y))
    for j, (bid, local, direction) in enumerate(model.event_owners):
        if crossed(g_before[j], g_after[j], direction):
            y = model.apply_event(bid, local, t, y)
            stats.state_events += 1
    return y


def _initialize(model: Model, t: float, y: np.ndarray) -> np.ndarray:
    for bid, cls in model.flat.classes.items():
        if hasattr(cls, "initialize") and cls.states:
            new = cls.initialize(*model.block_args(bid, t, y))
            k = 0
            for s in model.states:
                if s.block == bid:
                    y[s.start : s.start + s.size] = new[k]
                    k += 1
            # optional start modes after the states (a friction mass starting stuck or sliding)
            for m in cls.modes[: max(len(new) - k, 0)]:
                model.modes[model.mode_index[(bid, m.name)]] = float(new[k])
                k += 1
    return y


def _segment(
    model: Model,
    exp: Experiment,
    ta: float,
    tb: float,
    y: np.ndarray,
    seg: np.ndarray,
    atol: np.ndarray,
    rec: Recorder,
    stats: Stats,
) -> np.ndarray:
    if model.n_states == 0:
        rec.add(seg, np.zeros((len(seg), 0)))
        return y
    from .integrators import (
        TINY_SEGMENT_ULPS,
        fixed_step,
        ivp_segment,
        odeint_segment,
        tiny_segment,
    )

    if exp.solver in ("euler", "rk4"):
        return fixed_step(model, exp, ta, tb, y, seg, rec, stats)
    if tb - ta <= TINY_SEGMENT_ULPS * np.spacing(max(abs(ta), abs(tb), 1.0)):
        return tiny_segment(model, ta, tb, y, seg, rec, stats)
    if exp.solver == "lsoda" and model.zero_crossings is None:
        return odeint_segment(model, exp, ta, tb, y, seg, atol, rec, stats)
    return ivp_segment(model, exp, ta, tb, y, seg, atol, rec, stats)


def _trace(f: FlatModel, exp: Experiment, rec: Recorder, stats: Stats) -> Trace:
    """The Trace of a run from its recorded samples: needs the flat model only (a run plan's
    compiled run has no Model: ``blockflow.plan``)."""
    t = np.concatenate(rec.t) if rec.t else np.zeros(0)
    ys = np.concatenate(rec.y) if rec.y else np.zeros((0, f.n_states))
    vs = np.concatenate(rec.v) if rec.v else np.zeros((0, len(f.record_vars)))
    values, units = {}, {}
    for col in f.trace_columns:
        if col.kind == "state":
            values[col.name] = ys[:, col.index]
        elif col.kind == "output":
            values[col.name] = vs[:, col.index]
        else:  # an input: the sum of its drivers, else its default
            total = sum((vs[:, k] for k in col.drivers), np.zeros(len(t)))
            values[col.name] = total if col.drivers else total + col.default
        units[col.name] = col.unit
    for name, arr in values.items():
        bad = ~np.isfinite(arr)
        if bad.any():
            k = int(np.argmax(bad))
            bid = name.split(".", 1)[0]
            raise SimulationError(
                f"t = {t[k]:.9g} s: {name} ({f.code(bid)}) is {arr[k]}",
                block=bid,
                variable=name.split(".", 1)[1],
                time=float(t[k]),
            )
    return Trace(
        t,
        values,
        units,
        f.source,
        dict(f.globals),
        vars(stats).copy(),
        0,
        "the run reached the end time",
        f.name,
    )
