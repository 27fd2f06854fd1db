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
import warnings
from dataclasses import dataclass

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK45, ODEintWarning, Radau, odeint, solve_ivp

from .diagram import Experiment
from .errors import BlockflowError, SimulationError
from .model import Model
from .trace import Trace

IVP_METHODS = {"bdf": "BDF", "radau": "Radau", "rk45": "RK45", "dop853": "DOP853", "lsoda": "LSODA"}
MAX_EVENTS_AT_ONE_INSTANT = 100
#: an adaptive solver that takes more steps than this between two consecutive samples (or
#: events) is stuck: a stiff model under an explicit method, a step size that no longer moves
#: t (t_end = 1e300 s); the run stops with an error naming the time and the fastest state
#: (odeint's LSODA: ``mxstep``, ``ODEINT_MXSTEP``; it runs compiled, so its limit is higher)
MAX_STEPS_BETWEEN_SAMPLES = 100_000
ODEINT_MXSTEP = 1_000_000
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


def simulate(model: Model, exp: Experiment | None = None) -> Trace:
    """Integrate ``model`` over the experiment; returns a Trace (raises SimulationError, whose
    message starts with the diagram file)."""
    exp = exp or model.diagram.experiment
    try:
        return _simulate(model, exp)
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
    model.modes[:] = model.modes0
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
    y = model.y0.copy()
    # time events at the start set the sources' initial modes, before the blocks initialise
    # from their inputs (XVLC01's lag state from u(0) of a step at t_start)
    ev_k = 0
    while ev_k < len(t_events) and t_events[ev_k][0] <= exp.t_start:
        y = model.apply_event(t_events[ev_k][1], -1 - t_events[ev_k][2], exp.t_start, y)
        ev_k += 1
    y = _initialize(model, exp.t_start, y)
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
    return _trace(model, exp, rec, stats)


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


#: what an exactly-zero event function reads as for solve_ivp: just short of zero, on the side
#: it crosses from
ZERO_SIDE = 1e-300


def _crossed(g_old: float, g_new: float, direction: int) -> bool:
    """The one rule for state events: a zero-crossing function fires when it moves strictly
    past zero in its direction, from zero or from the other side.  A function that stays at
    exactly zero does not fire (its block's condition holds with equality: stuck at
    ``|Fa| = Fs``, at rest on a stop under no force)."""
    rising = g_old <= 0.0 < g_new
    falling = g_old >= 0.0 > g_new
    return (direction >= 0 and rising) or (direction <= 0 and falling)


def _events_across_jump(model: Model, t: float, g_before: np.ndarray, y: np.ndarray, stats):
    """State events a time event triggers (a force step releasing a mass held at a stop): a
    zero-crossing function whose sign changed across the jump, in its direction, fires now;
    the integrator restarting after the jump would never see that crossing."""
    g_after = np.asarray(model.zero_crossings(t, y))
    for j, (bid, local, direction) in enumerate(model.event_owners):
        if _crossed(g_before[j], g_after[j], direction):
            y = model.apply_event(bid, local, t, y)
            stats.state_events += 1
    return y


def _initialize(model: Model, t: float, y: np.ndarray) -> np.ndarray:
    for inst in model.diagram.instances.values():
        if hasattr(inst.cls, "initialize") and inst.cls.states:
            new = inst.cls.initialize(*model.block_args(inst.id, t, y))
            k = 0
            for s in model.states:
                if s.block == inst.id:
                    y[s.start : s.start + s.size] = new[k]
                    k += 1
            # optional start modes after the states (a friction mass starting stuck or sliding)
            for m in inst.cls.modes[: max(len(new) - k, 0)]:
                model.modes[model.mode_index[(inst.id, m.name)]] = float(new[k])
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
    if exp.solver in ("euler", "rk4"):
        return _fixed_step(model, exp, ta, tb, y, seg, rec, stats)
    if tb - ta <= TINY_SEGMENT_ULPS * np.spacing(max(abs(ta), abs(tb), 1.0)):
        return _tiny_segment(model, ta, tb, y, seg, rec)
    if exp.solver == "lsoda" and model.zero_crossings is None:
        return _odeint_segment(model, exp, ta, tb, y, seg, atol, rec, stats)
    return _ivp_segment(model, exp, ta, tb, y, seg, atol, rec, stats)


#: a segment between time events at most this many ulps long is one explicit Euler step: two
#: sources computing "the same" event time by different float arithmetic (1.6 as 1.0 + 0.6 and
#: as 0.05 + 0.6 + 0.35 + 0.6) leave a segment of an ulp or two, which LSODA rejects as
#: illegal input and solve_ivp cannot step either; Euler's error there is O(h^2), h ~ 1e-16 s
TINY_SEGMENT_ULPS = 64


def _tiny_segment(model, ta, tb, y, seg, rec):
    dy = np.asarray(model.rhs(ta, y), dtype=float)
    rec.add(seg, y[None, :] + (seg - ta)[:, None] * dy[None, :])
    return y + (tb - ta) * dy


def _odeint_segment(model, exp, ta, tb, y, seg, atol, rec, stats):
    inner = seg[(seg > ta) & (seg < tb)]
    ts = np.concatenate(([ta], inner, [tb]))
    hmax = 0.0 if math.isinf(exp.max_step) else exp.max_step
    try:
        with warnings.catch_warnings():
            # a failure is raised below, located; odeint's own warning only says to use
            # full_output (which this call does)
            warnings.simplefilter("ignore", ODEintWarning)
            ys, info = odeint(
                model.rhs,
                y,
                ts,
                rtol=exp.rtol,
                atol=atol,
                tcrit=[tb],
                hmax=hmax,
                mxstep=ODEINT_MXSTEP,
                full_output=True,
                tfirst=True,
            )
    except SimulationError:
        raise
    except Exception as exc:  # a block raised inside the integration
        raise _raised(model, exp, ta, y, atol, exc, f"LSODA failed after t = {ta:.9g} s") from exc
    if info["message"] != "Integration successful.":
        # the last output reached: odeint's rows after the failure are not results
        reached = np.nonzero(np.asarray(info["tcur"]) >= ts[1:] * (1 - 1e-15))[0]
        j = int(reached[-1]) + 1 if reached.size else 0
        t_fail = float(np.max(info["tcur"])) if np.size(info["tcur"]) else ta
        raise _solver_failure(
            model,
            exp,
            t_fail,
            ys[j],
            atol,
            f"LSODA failed between t = {ta:.9g} s and {tb:.9g} s: {info['message'].strip()}",
            t_known=float(ts[j]),
        )
    _check_finite(model, ts, ys)
    stats.steps += int(info["nst"][-1])
    stats.rhs_evaluations += int(info["nfe"][-1])
    stats.jacobians += int(info["nje"][-1])
    keep = np.isin(ts, seg)
    keep[0] = bool(seg.size and seg[0] == ta)
    rec.add(ts[keep], ys[keep])
    return ys[-1].copy()


def _ivp_segment(model, exp, ta, tb, y, seg, atol, rec, stats):
    events = []
    owners = model.event_owners
    cache: dict = {}
    if model.zero_crossings is not None:

        def zc(t, yy):
            key = (t, yy.tobytes())
            if cache.get("key") != key:
                cache["key"], cache["val"] = key, model.zero_crossings(t, yy)
            return cache["val"]

        def event_function(k: int, direction: int):
            if direction == 0:
                return lambda t, yy: zc(t, yy)[k]
            # exactly zero counts as not yet crossed (see _crossed): a function resting on
            # zero (a mass stuck with |Fa| = Fs) never fires; scipy alone would fire it
            rest = -direction * ZERO_SIDE

            def fn(t, yy):
                g = zc(t, yy)[k]
                return g if g != 0.0 else rest

            return fn

        for k, (_, _, direction) in enumerate(owners):
            fn = event_function(k, direction)
            fn.terminal = True
            fn.direction = direction
            events.append(fn)
    t = ta
    fired_here = 0
    while True:
        t_eval = seg[(seg >= t) & (seg <= tb)]
        sol = _solve_ivp(model, exp, t, tb, y, atol, stats, t_eval, events)
        stats.rhs_evaluations += sol.nfev
        stats.jacobians += int(sol.njev)
        if sol.status == 1:
            k = next(i for i, te in enumerate(sol.t_events) if len(te))
            te, ye = float(sol.t_events[k][0]), sol.y_events[k][0]
            mask = sol.t < te if sol.t.size else np.zeros(0, bool)
            rec.add(sol.t[mask], sol.y.T[mask])
            fired_here = fired_here + 1 if te == t else 1
            if fired_here > MAX_EVENTS_AT_ONE_INSTANT:
                bid, local, _ = owners[k]
                raise SimulationError(
                    f"t = {te:.9g} s: event {model.diagram.instances[bid].cls.events[local]!r} of "
                    f"block {bid!r} fired {fired_here} times at one instant (chattering)",
                    block=bid,
                    time=te,
                )
            bid, local, _ = owners[k]
            y = model.apply_event(bid, local, te, ye)
            cache.clear()  # the modes changed: (te, y) may be the same key with new values
            stats.state_events += 1
            rec.add(np.array([te]), y[None, :])
            t = te
            seg = seg[seg > te]
            continue
        if sol.t.size:
            last_is_tb = sol.t[-1] == tb
            mask = np.ones(sol.t.size, bool)
            if last_is_tb and not (seg.size and seg[-1] == tb):
                mask[-1] = False
            rec.add(sol.t[mask], sol.y.T[mask])
        return _final_state(sol, t, tb, model, exp, y, atol, stats)


def _as_arrays(sol, n_states: int) -> None:
    """solve_ivp returns ``t`` and ``y`` as empty *lists* when no ``t_eval`` point was reached
    (a terminal event before the next print sample): make them arrays of the usual shapes."""
    sol.t = np.asarray(sol.t, dtype=float).reshape(-1)
    sol.y = np.asarray(sol.y, dtype=float).reshape(n_states, sol.t.size)


def _final_state(sol, t, tb, model, exp, y, atol, stats):
    """The state at ``tb`` of a solve from (t, y) whose samples may stop short of it."""
    if sol.t.size and sol.t[-1] == tb:
        return sol.y[:, -1].copy()
    # t_eval did not include tb: integrate on from the last sample (or from the start, when no
    # sample lay after it: a state event just before a time event) to get the end state
    t0 = sol.t[-1] if sol.t.size else t
    y0 = sol.y[:, -1] if sol.t.size else y
    if t0 == tb:
        return np.array(y0, dtype=float)
    end = _solve_ivp(model, exp, t0, tb, y0, atol, stats, None, [])
    stats.rhs_evaluations += end.nfev
    stats.jacobians += int(end.njev)
    return np.asarray(end.y, dtype=float)[:, -1].copy()


def _raised(model, exp, t, y, atol, exc: Exception, what: str) -> SimulationError:
    """An exception from inside an integration as a located error: the block that raised it
    where the traceback names one, else the solver's failure at ``t``."""
    located = model.raised_in(exc)
    if located is not None:
        return located
    return _solver_failure(model, exp, t, y, atol, f"{what}: {type(exc).__name__}: {exc}")


def _check_finite(model: Model, ts: np.ndarray, ys: np.ndarray) -> None:
    """A state that overflowed (a finite derivative times a step) is an error at the first
    sample where it is not finite, naming the block."""
    if ys.size and not np.isfinite(ys).all():
        k = int(np.argmax(~np.isfinite(ys).all(axis=1)))
        raise model.diagnose(float(ts[k]), ys[k])


class _Budget:
    """Steps of one solve_ivp call: counted (the ``steps`` statistic) and bounded between
    consecutive marks (samples, the segment end) by ``MAX_STEPS_BETWEEN_SAMPLES``."""

    def __init__(self, marks: np.ndarray):
        self.marks = marks
        self.next = 0
        self.steps = 0
        self.since_mark = 0


class _Stuck(Exception):
    def __init__(self, t: float, y: np.ndarray, h: float, steps: int, needed: float):
        self.t, self.y, self.h, self.steps, self.needed = t, y, h, steps, needed


class _Crashed(Exception):
    def __init__(self, t: float, y: np.ndarray, exc: BaseException):
        self.t, self.y, self.exc = t, y, exc


_BASES = {"bdf": BDF, "radau": Radau, "rk45": RK45, "dop853": DOP853, "lsoda": LSODA}


def _counted_method(base: type, budget: _Budget) -> type:
    """``base`` with every step counted and bounded, and any exception from inside a step
    (scipy's LU on a non-finite Jacobian, a block raising) carried out with the solver's t, y."""

    class Counted(base):  # type: ignore[misc, valid-type]
        def _step_impl(self):
            budget.steps += 1
            budget.since_mark += 1
            if budget.since_mark > MAX_STEPS_BETWEEN_SAMPLES or (
                budget.since_mark % 1000 == 0
                and _steps_needed(self, budget) > 10 * MAX_STEPS_BETWEEN_SAMPLES
            ):
                raise _Stuck(
                    float(self.t),
                    np.array(self.y, dtype=float),
                    _step_size(self),
                    budget.since_mark,
                    _steps_needed(self, budget),
                )
            t_before, y_before = float(self.t), np.array(self.y, dtype=float)
            try:
                result = super()._step_impl()
            except (SimulationError, _Stuck):
                raise
            except Exception as exc:
                raise _Crashed(t_before, y_before, exc) from exc
            marks = budget.marks
            while budget.next < marks.size and self.direction * (self.t - marks[budget.next]) >= 0:
                budget.next += 1
                budget.since_mark = 0
            return result

    Counted.__name__ = Counted.__qualname__ = f"Counted{base.__name__}"
    return Counted


def _steps_needed(solver, budget: _Budget) -> float:
    """After 2000 steps towards one sample, an estimate of the steps still needed to reach it:
    the fewer of "at this step size" and "with steps growing in proportion to t" (the best an
    integrator does once the round-off of t limits it: t_end = 1e300 s, BDF's step ~1e-4 t).
    A run that would need more than 10x the budget stops now, not after it (0: no estimate)."""
    if budget.since_mark < 2000 or budget.next >= budget.marks.size:
        return 0.0
    t, h = abs(float(solver.t)), _step_size(solver)
    remaining = abs(float(budget.marks[budget.next]) - float(solver.t))
    if h <= 0.0:
        return math.inf
    linear = remaining / h
    geometric = math.log1p(remaining / t) / math.log1p(h / t) if t > 0.0 else linear
    return min(linear, geometric)


def _step_size(solver) -> float:
    h = getattr(solver, "h_abs", None)
    if h is None:
        h = abs(getattr(solver, "step_size", None) or 0.0)
    return float(h)


def _solve_ivp(model, exp, ta, tb, y, atol, stats, t_eval, events):
    """One ``solve_ivp`` call with counted, bounded steps; any failure is a located
    SimulationError."""
    marks = np.asarray(t_eval if t_eval is not None else [], dtype=float)
    budget = _Budget(np.append(marks, tb))
    method = _counted_method(_BASES[exp.solver], budget)
    try:
        sol = solve_ivp(
            model.rhs,
            (ta, tb),
            y,
            method=method,
            rtol=exp.rtol,
            atol=atol,
            max_step=exp.max_step,
            t_eval=t_eval,
            events=events or None,
        )
    except _Stuck as stuck:
        stats.steps += budget.steps
        nxt = budget.marks[min(budget.next, budget.marks.size - 1)]
        raise _solver_failure(
            model,
            exp,
            stuck.t,
            stuck.y,
            atol,
            f"{exp.solver} is not reaching the next sample at t = {nxt:.9g} s: {stuck.steps} "
            f"steps since the last one, step size {stuck.h:.3g} s"
            + (f", about {stuck.needed:.2g} more needed" if stuck.needed else "")
            + f" (limit {MAX_STEPS_BETWEEN_SAMPLES} per sample)",
            hint=(
                "an explicit method on a stiff model: use lsoda, bdf or radau"
                if exp.solver in ("rk45", "dop853")
                else f"the step stays small against the span to t_end = {exp.t_end:.6g} s: a "
                "shorter t_end, or a shorter print_interval (the limit is per sample)"
            ),
        ) from None
    except _Crashed as crash:
        stats.steps += budget.steps
        located = model.raised_in(crash.exc)
        if located is not None:
            raise located from crash.exc
        raise _solver_failure(
            model,
            exp,
            crash.t,
            crash.y,
            atol,
            f"{exp.solver} failed in a step from t = {crash.t:.9g} s: "
            f"{type(crash.exc).__name__}: {crash.exc}",
        ) from crash.exc
    except SimulationError:
        raise
    except Exception as exc:  # the solver's set-up (first step size) or a block at ta
        raise _raised(
            model, exp, ta, y, atol, exc, f"{exp.solver} failed at t = {ta:.9g} s"
        ) from exc
    stats.steps += budget.steps
    _as_arrays(sol, np.size(y))
    if sol.t.size and sol.t[0] == ta:
        sol.y[:, 0] = y  # BDF's dense output at t0 can be an ulp off the initial state
    _check_finite(model, sol.t, sol.y.T)
    if sol.status == -1:
        t_fail = float(np.asarray(sol.t)[-1]) if np.size(sol.t) else ta
        y_fail = np.asarray(sol.y, dtype=float)[:, -1] if np.size(sol.t) else y
        raise _solver_failure(
            model,
            exp,
            t_fail,
            y_fail,
            atol,
            f"{exp.solver} failed between t = {ta:.9g} s and {tb:.9g} s: {sol.message}",
            t_known=t_fail,
        )
    return sol


def _solver_failure(model, exp, t, y, atol, what, t_known=None, hint=None) -> SimulationError:
    """A solver failure located: a non-finite value there is diagnosed (block, variable);
    otherwise the state that changes fastest relative to its tolerance is named."""
    y = np.asarray(y, dtype=float)
    t_at = t if t_known is None else t_known
    if not np.all(np.isfinite(y)):
        diag = model.diagnose(t_at, y)
        return SimulationError(f"{what}; {diag}", block=diag.block, variable=diag.variable, time=t)
    try:
        dy = np.abs(np.asarray(model.rhs(t_at, y), dtype=float))
    except SimulationError as diag:
        return SimulationError(f"{what}; {diag}", block=diag.block, variable=diag.variable, time=t)
    except Exception as exc:
        diag = model.diagnose(t_at, y)
        return SimulationError(
            f"{what}; at t = {t_at:.9g} s: {type(exc).__name__}: {exc}; {diag}",
            block=diag.block,
            time=t,
        )
    text = f"t = {t:.9g} s: {what}"
    block = variable = None
    if dy.size:
        k = int(np.argmax(dy / (atol + exp.rtol * np.abs(y))))
        slot = next(s for s in model.states if s.start <= k < s.start + s.size)
        name = model.state_names()[k]
        code = model.diagram.instances[slot.block].cls.code
        text += (
            f"; fastest state relative to its tolerance: {name} ({code}) = {y[k]:.6g} "
            f"{slot.unit}, |d/dt| = {dy[k]:.3g}"
        )
        block, variable = slot.block, slot.name
    if hint:
        text += f"\n    hint: {hint}"
    return SimulationError(text, block=block, variable=variable, time=t)


def _fixed_step(model, exp, ta, tb, y, seg, rec, stats):
    """Steps of ``h`` on the grid ``t_start + k h``.  A time event or a sample that falls inside a
    step splits it, so restarts and samples happen at their exact times (not the nearest step)."""
    h = exp.step if exp.step is not None else exp.print_interval / 10
    t0 = exp.t_start

    def grid(t: float) -> int | None:
        r = (t - t0) / h
        k = round(r)
        return k if abs(r - k) < 1e-9 else None

    ka, kb = grid(ta), grid(tb)
    lo = ka + 1 if ka is not None else math.floor((ta - t0) / h) + 1
    hi = kb - 1 if kb is not None else math.ceil((tb - t0) / h) - 1
    nodes = [(t0 + ka * h, ka) if ka is not None else (ta, None)]
    nodes += [(t0 + k * h, k) for k in range(lo, hi + 1)]
    nodes += [(s, None) for s in seg if ta < s < tb and grid(s) is None]
    nodes.append((t0 + kb * h, kb) if kb is not None else (tb, None))
    nodes.sort(key=lambda n: n[0])
    at_node = {}
    for j, (tn, kn) in enumerate(nodes):
        at_node[("k", kn) if kn is not None else ("t", tn)] = j
    wanted = {}
    for s in seg:
        ks = grid(s)
        j = at_node.get(("k", ks) if ks is not None else ("t", s))
        if j is not None and (j < len(nodes) - 1 or tb == exp.t_end):
            wanted[j] = s
    rhs = model.rhs
    zc = model.zero_crossings
    g_old = np.asarray(zc(ta, y)) if zc is not None else None
    ts, ys = [], []
    if 0 in wanted:
        ts.append(wanted[0])
        ys.append(y.copy())
    for j in range(len(nodes) - 1):
        (t, k), (t_new, k_new) = nodes[j], nodes[j + 1]
        dt = h if k is not None and k_new == k + 1 else t_new - t
        if exp.solver == "euler":
            y = y + dt * np.asarray(rhs(t, y))
        else:
            k1 = np.asarray(rhs(t, y))
            k2 = np.asarray(rhs(t + dt / 2, y + dt / 2 * k1))
            k3 = np.asarray(rhs(t + dt / 2, y + dt / 2 * k2))
            k4 = np.asarray(rhs(t + dt, y + dt * k3))
            y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            stats.rhs_evaluations += 3
        stats.rhs_evaluations += 1
        stats.steps += 1
        if not np.isfinite(y).all():  # a finite derivative can still overflow the state
            raise model.diagnose(t_new, y)
        if zc is not None:
            g_new = np.asarray(zc(t_new, y))
            for i, (bid, local, direction) in enumerate(model.event_owners):
                if _crossed(g_old[i], g_new[i], direction):
                    if ts:  # record the samples taken under the old modes before they change
                        rec.add(np.array(ts), np.array(ys).reshape(len(ts), -1))
                        ts, ys = [], []
                    y = model.apply_event(bid, local, t_new, y)
                    stats.state_events += 1
            g_old = np.asarray(zc(t_new, y))
        if j + 1 in wanted:
            ts.append(wanted[j + 1])
            ys.append(y.copy())
    if ts:
        rec.add(np.array(ts), np.array(ys).reshape(len(ts), -1))
    return y


def _trace(model: Model, exp: Experiment, rec: Recorder, stats: Stats) -> Trace:
    d = model.diagram
    t = np.concatenate(rec.t) if rec.t else np.zeros(0)
    ys = np.concatenate(rec.y) if rec.y else np.zeros((0, model.n_states))
    vs = np.concatenate(rec.v) if rec.v else np.zeros((0, len(model.record_vars)))
    index = {f"{b}.{v}": k for k, (b, v) in enumerate(model.record_vars)}
    unit_of = dict(zip(model.variables, model.units, strict=True))
    state_index = {}
    for s in model.states:
        for j in range(s.size):
            state_index[f"{s.block}.{s.name}" + (f"[{j}]" if s.size > 1 else "")] = (
                s.start + j,
                s.unit,
            )
    wanted = (
        [name for name, _ in d.outputs]
        if d.outputs is not None
        else list(index) + list(state_index)
    )
    values, units = {}, {}
    for name in wanted:
        if name in index:
            values[name] = vs[:, index[name]]
            units[name] = unit_of[model.record_vars[index[name]]]
        elif name in state_index:
            values[name], units[name] = ys[:, state_index[name][0]], state_index[name][1]
        elif name + "[0]" in state_index:
            for j in range(model.n_states):
                key = f"{name}[{j}]"
                if key not in state_index:
                    break
                values[key], units[key] = ys[:, state_index[key][0]], state_index[key][1]
        else:
            bid, var = name.split(".", 1)
            cls = d.instances[bid].cls
            drv = d.drivers.get((bid, var), [])
            values[name] = sum((vs[:, index[f"{b}.{v}"]] for b, v in drv), np.zeros(len(t)))
            if not drv:
                values[name] = values[name] + next(
                    x.default for _, _, x in cls.input_vars() if x.name == var
                )
            units[name] = cls.variable_unit(var)
    for name, arr in values.items():
        bad = ~np.isfinite(arr)
        if bad.any():
            k = int(np.argmax(bad))
            bid = name.split(".", 1)[0]
            raise SimulationError(
                f"t = {t[k]:.9g} s: {name} ({d.instances[bid].cls.code}) is {arr[k]}",
                block=bid,
                variable=name.split(".", 1)[1],
                time=float(t[k]),
            )
    return Trace(
        t,
        values,
        units,
        d.source,
        dict(d.globals),
        vars(stats).copy(),
        0,
        "the run reached the end time",
        d.name,
    )
