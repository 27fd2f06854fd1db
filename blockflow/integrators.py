"""The integrators behind ``simulate``: one segment between two time events, integrated by
ODEPACK's LSODA (``odeint``, no state events), by ``solve_ivp`` (BDF, Radau, RK45, DOP853,
LSODA with located state events; every step counted and bounded), or by the fixed-step Euler
and RK4 of AMESim's real-time modes.  Every failure inside leaves as a located
SimulationError (block, variable, time).

A model of more than ``SPARSE_MIN_STATES`` states gives the implicit solvers the Jacobian's
sparsity pattern from its structure (``blockflow.sparsity``): BDF and Radau get
``jac_sparsity`` (finite-difference columns grouped, sparse LU), or ``jac`` by the chain rule
through summed inputs where a dense row would need a group per state (``blockflow.chain``: a
supply feeding many cylinders); LSODA gets that chain's matrix as a dense ``Dfun`` (its own
columns would cost one rhs call per state, each O(N), and the arrowhead has no narrow band),
else its band (``ml``, ``mu``) when the natural state order is banded narrowly (LSODA cannot
reorder); otherwise it stays dense.  Smaller models run exactly as before."""

from __future__ import annotations

import math
import warnings

import numpy as np

from .lazy_numpy import defer

defer()  # before scipy's first import: numpy's f2py, ma and testing are not a run's

from scipy.integrate import (  # noqa: E402
    BDF,
    DOP853,
    LSODA,
    RK45,
    ODEintWarning,
    Radau,
    odeint,
    solve_ivp,
)

from .chain import chain_jacobian  # noqa: E402
from .errors import SimulationError  # noqa: E402
from .model import Model  # noqa: E402
from .sparsity import bandwidths, cached_pattern, density  # noqa: E402

IVP_METHODS = {"bdf": "BDF", "radau": "Radau", "rk45": "RK45", "dop853": "DOP853", "lsoda": "LSODA"}
MAX_EVENTS_AT_ONE_INSTANT = 100
#: an adaptive solver that takes more steps than this between two consecutive samples (or
#: events) is stuck: a stiff model under an explicit method, a step size that no longer moves
#: t (t_end = 1e300 s); the run stops with an error naming the time and the fastest state
#: (odeint's LSODA: ``mxstep``, ``ODEINT_MXSTEP``; it runs compiled, so its limit is higher)
MAX_STEPS_BETWEEN_SAMPLES = 100_000
ODEINT_MXSTEP = 1_000_000
#: models with more states than this give BDF/Radau the Jacobian's sparsity pattern and LSODA
#: its band; smaller ones keep the dense finite-difference Jacobian (bit for bit as before)
SPARSE_MIN_STATES = 8
#: a pattern denser than this fraction stays dense (a sparse LU of a full matrix is slower)
SPARSE_MAX_DENSITY = 0.5
#: LSODA is given the band only when ml + mu + 1 is at most this fraction of the states
BAND_MAX_FRACTION = 1.0 / 3.0


def jacobian_options(model: Model, solver: str, threshold: np.ndarray | None = None) -> dict:
    """Extra arguments for the solver from the model's Jacobian pattern (empty: dense as
    before): for bdf/radau ``jac``, the chain rule through summed inputs (``chain``: a dense
    supply row in a few evaluations; ``threshold``, atol / rtol per state, sets its steps),
    where the model has such inputs and ``threshold`` is given, else ``jac_sparsity``; for
    LSODA the chain's ``jac`` returning ndarrays (odeint's ``Dfun``), else ``ml``/``mu``
    (``lband``/``uband`` for solve_ivp's) when the band is narrow."""
    n = model.n_states
    if n <= SPARSE_MIN_STATES or solver not in ("bdf", "radau", "lsoda"):
        return {}
    pattern = cached_pattern(model)
    jac = chain_jacobian(model, threshold) if threshold is not None else None
    if solver in ("bdf", "radau"):
        if jac is not None:
            return {"jac": jac}
        return {"jac_sparsity": pattern} if density(pattern) <= SPARSE_MAX_DENSITY else {}
    if jac is not None:  # a dense row: no narrow band, and LSODA's own columns cost n calls
        return {"jac": jac.as_dense()}
    ml, mu = bandwidths(pattern)
    if ml + mu + 1 > BAND_MAX_FRACTION * n:
        return {}
    return {"ml": ml, "mu": mu}


#: what an exactly-zero event function reads as for solve_ivp: just short of zero, on the side
#: it crosses from
ZERO_SIDE = 1e-300


def crossed(g_old: float, g_new: float, direction: int) -> bool:
    """The one rule for state events: a zero-crossing function fires when it moves strictly
    past zero in its direction, from zero or from the other side.  A function that stays at
    exactly zero does not fire (its block's condition holds with equality: stuck at
    ``|Fa| = Fs``, at rest on a stop under no force)."""
    rising = g_old <= 0.0 < g_new
    falling = g_old >= 0.0 > g_new
    return (direction >= 0 and rising) or (direction <= 0 and falling)


#: a segment between time events at most this many ulps long is one explicit Euler step: two
#: sources computing "the same" event time by different float arithmetic (1.6 as 1.0 + 0.6 and
#: as 0.05 + 0.6 + 0.35 + 0.6) leave a segment of an ulp or two, which LSODA rejects as
#: illegal input and solve_ivp cannot step either; Euler's error there is O(h^2), h ~ 1e-16 s
TINY_SEGMENT_ULPS = 64


def tiny_segment(model, ta, tb, y, seg, rec, stats):
    dy = np.asarray(model.rhs(ta, y), dtype=float)
    stats.steps += 1  # one explicit Euler step, counted as fixed_step counts one
    stats.rhs_evaluations += 1
    rec.add(seg, y[None, :] + (seg - ta)[:, None] * dy[None, :])
    return y + (tb - ta) * dy


def odeint_segment(model, exp, ta, tb, y, seg, atol, rec, stats):
    inner = seg[(seg > ta) & (seg < tb)]
    ts = np.concatenate(([ta], inner, [tb]))
    hmax = 0.0 if math.isinf(exp.max_step) else exp.max_step
    band = jacobian_options(model, "lsoda", atol / exp.rtol)
    jac = band.pop("jac", None)  # the chain's (odeint's nfe leaves its calls out)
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
                Dfun=jac,
                **band,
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
    stats.rhs_evaluations += int(info["nfe"][-1]) + (jac.calls[0] if jac is not None else 0)
    stats.jacobians += int(info["nje"][-1])
    keep = np.isin(ts, seg)
    keep[0] = bool(seg.size and seg[0] == ta)
    rec.add(ts[keep], ys[keep])
    return ys[-1].copy()


def ivp_segment(model, exp, ta, tb, y, seg, atol, rec, stats):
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
            # exactly zero counts as not yet crossed (see crossed): a function resting on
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
    # the tail: solve_ivp returns no state at tb when tb is not a sample (t_eval), so the stretch
    # from the last sample to tb is integrated again, with the same event functions: a halt in
    # it (a piston coming to rest just before a time event) would otherwise be missed, and the
    # mass would start the next segment in a phase its velocity has already left
    tail = False
    while True:
        if tail and t == tb:
            return np.array(y, dtype=float)
        t_eval = None if tail else seg[(seg >= t) & (seg <= tb)]
        sol = _solve_ivp(model, exp, t, tb, y, atol, stats, t_eval, events)
        stats.jacobians += int(sol.njev)
        if sol.status == 1:
            k = next(i for i, te in enumerate(sol.t_events) if len(te))
            te, ye = float(sol.t_events[k][0]), sol.y_events[k][0]
            if not tail:  # the tail's points are solver steps, not samples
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
        if tail:
            return np.asarray(sol.y, dtype=float)[:, -1].copy()
        if sol.t.size:
            last_is_tb = sol.t[-1] == tb
            mask = np.ones(sol.t.size, bool)
            if last_is_tb and not (seg.size and seg[-1] == tb):
                mask[-1] = False
            rec.add(sol.t[mask], sol.y.T[mask])
            if last_is_tb:
                return sol.y[:, -1].copy()
            t, y = float(sol.t[-1]), sol.y[:, -1]
        tail = True


def _as_arrays(sol, n_states: int) -> None:
    """solve_ivp returns ``t`` and ``y`` as empty *lists* when no ``t_eval`` point was reached
    (a terminal event before the next print sample): make them arrays of the usual shapes."""
    sol.t = np.asarray(sol.t, dtype=float).reshape(-1)
    sol.y = np.asarray(sol.y, dtype=float).reshape(n_states, sol.t.size)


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
    options = jacobian_options(model, exp.solver, atol / exp.rtol)
    if "ml" in options:  # solve_ivp's LSODA names the band lband/uband
        options = {"lband": options["ml"], "uband": options["mu"]}
    rhs, calls = model.rhs, [0]
    if "jac" in options:  # its evaluations count as rhs calls, as scipy's own columns do
        jac = options["jac"]
        jac.calls = calls

    def counted_rhs(t, yy):
        # every call counts: scipy's nfev leaves out BDF's and Radau's finite-difference
        # Jacobian columns, which LSODA's nfe includes
        calls[0] += 1
        return rhs(t, yy)

    try:
        sol = solve_ivp(
            counted_rhs,
            (ta, tb),
            y,
            method=method,
            rtol=exp.rtol,
            atol=atol,
            max_step=exp.max_step,
            t_eval=t_eval,
            events=events or None,
            **options,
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
    finally:
        stats.rhs_evaluations += calls[0]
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


def fixed_step(model, exp, ta, tb, y, seg, rec, stats):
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
                if crossed(g_old[i], g_new[i], direction):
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
