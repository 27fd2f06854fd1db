"""A block that exists runs (issue 8): every registered block, in a minimal diagram generated
from its declarations (``every_block.py``: each port closed by a library block of the opposite
causality), under every solver and every scenario (free ends; STEP0s at t = 0, between two
samples, exactly at t_end; a print interval longer than the run).

Each case either runs to t_end (first sample at t_start, last exactly at t_end, strictly
increasing times, the print grid present, every value finite) or is refused with a
``BlockflowError`` that names the diagram file and a block of the diagram (and, for a run that
failed, the time).  Any other exception fails the test with its traceback; a hang fails it
through pytest-timeout.  ``python tests/every_block.py`` prints the whole outcome table.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
import yaml
from every_block import SCENARIOS, T_END, library_codes, located_problems, run_case

import blockflow.registry
from blockflow import SimulationError, compile_diagram, integrators, load_diagram, simulate
from blockflow.block import Block, In, Out, Port, State
from blockflow.errors import BlockflowError
from blockflow.experiment import SOLVERS, Experiment
from blockflow.registry import registry

CODES = library_codes()


def test_every_registered_block_is_in_the_tier():
    assert set(CODES) == {c for c in registry() if not c.startswith("ZZT")}
    assert len(CODES) >= 50


def _check_trace(outcome, scenario) -> list[str]:
    tr = outcome.trace
    out = []
    t = np.asarray(tr.t)
    t0 = scenario.t_start
    if t.size < 2 or t[0] != t0 or t[-1] != T_END:
        out.append(f"times {t[:3]} .. {t[-3:]}: expected {t0} .. {T_END} exactly")
    if np.any(np.diff(t) <= 0):
        out.append("sample times not strictly increasing")
    dt = scenario.print_interval
    span = T_END - t0
    grid = t0 + dt * np.arange(int(round(span / dt)) + 1) if dt <= span else np.array([t0])
    grid = np.append(grid[grid < T_END - 1e-12], T_END)
    missing = [g for g in grid if not np.any(np.abs(t - g) <= 1e-12)]
    if missing:
        out.append(f"print samples missing: {missing[:5]}")
    if scenario.t_step is not None and t0 <= scenario.t_step < T_END:
        if not np.any(t == scenario.t_step):
            out.append(f"no sample at the event t = {scenario.t_step}")
    if scenario.t_step is not None and scenario.t_step < t0:
        # a step before the start is applied at t_start: the sources start after it
        blocks = yaml.safe_load(outcome.path.read_text())["blocks"]
        for bid, b in blocks.items():
            if bid != "ut" and b["type"] == "STEP0" and not np.all(tr[f"{bid}.out"] == 1.0):
                out.append(f"{bid} (STEP0 at {scenario.t_step} s) is not 1 from t_start on")
    for name in tr.names:
        v = np.asarray(tr[name], dtype=float)
        if v.shape[0] != t.size:
            out.append(f"{name}: {v.shape[0]} values for {t.size} times")
        elif not np.all(np.isfinite(v)):
            out.append(f"{name} is not finite at t = {t[~np.isfinite(v)][0]}")
    return out


@pytest.mark.timeout(60)
@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.name for s in SCENARIOS])
@pytest.mark.parametrize("code", CODES)
def test_block_runs_or_is_refused_with_a_located_error(code, scenario, tmp_path, record_property):
    bad = []
    record = {}
    adaptive = {}
    for solver in SOLVERS:
        outcome = run_case(code, scenario, solver, tmp_path)
        record[solver] = outcome.status + (f": {outcome.reason}" if outcome.reason else "")
        if outcome.status == "ran":
            bad += [f"{solver}: {p}" for p in _check_trace(outcome, scenario)]
            if solver not in ("euler", "rk4"):
                adaptive[solver] = outcome.trace
        else:
            ids = list(yaml.safe_load(outcome.path.read_text())["blocks"])
            problems = located_problems(outcome, outcome.path.name, ids)
            bad += [f"{solver}: refusal {p}: {outcome.message}" for p in problems]
    record_property("outcomes", record)
    bad += _disagreements(adaptive)
    assert not bad, f"{code} ({scenario.name}):\n  " + "\n  ".join(bad)


#: the adaptive solvers at rtol 1e-6 agree to < 5e-4 of each variable's range on every block
#: but MAS011RT (an undamped 1e7 N/m stop contact: ~5 %); 10 % still catches a lost segment
#: or a missed event (a late bounce is a difference of the order of the whole range)
AGREEMENT = 0.1


def _disagreements(traces: dict) -> list[str]:
    """The adaptive solvers' traces against the first one: the same sample times, the same
    values to ``AGREEMENT`` of each variable's range (an independent check: odeint's LSODA and
    scipy's four other methods share no integration code)."""
    if len(traces) < 2:
        return []
    (ref_name, ref), *others = traces.items()
    out = []
    for name, tr in others:
        if tr.t.shape != ref.t.shape or np.any(tr.t != ref.t):
            out.append(f"{name}: sample times differ from {ref_name}'s")
            continue
        for var in ref.names:
            a, b = np.asarray(ref[var]), np.asarray(tr[var])
            scale = max(np.ptp(a), np.abs(a).max(), 1e-12)
            if np.abs(a - b).max() > AGREEMENT * scale:
                out.append(f"{name}: {var} differs from {ref_name}'s by {np.abs(a - b).max():.3g}")
    return out


def test_the_free_tier_runs_every_block_under_the_stiff_solvers(tmp_path):
    """A block with default parameters and free/fixed ends is the simplest diagram it can be
    in: it must run, not just be refused cleanly, under the stiff integrators."""
    free = next(s for s in SCENARIOS if s.name == "free")
    refused = []
    for code in CODES:
        for solver in ("lsoda", "bdf", "radau"):
            o = run_case(code, free, solver, tmp_path / code)
            if o.status != "ran":
                refused.append(f"{code}/{solver}: {o.message}")
    assert not refused, "\n".join(refused)


# ---- the engine's failures are located (issue 8) -----------------------------------------------

LAG = """\
blockflow: 1
blocks:
  src: {type: CONS00, params: {k: K}}
  lag: {type: LAG1, params: {tau: TAU}}
connections: [src.out -> lag.in]
experiment: {t_end: T_END, print_interval: DT, solver: SOLVER}
"""

INTEGRATOR = """\
blockflow: 1
blocks:
  src: {type: CONS00, params: {k: 1e308}}
  int: {type: INT0}
  g: {type: GA00}
connections: [src.out -> int.in, int.out -> g.in]
experiment: {t_end: 3 s, print_interval: 1 s, solver: SOLVER}
outputs: [g.out]
"""


def _write(tmp_path, text: str, name: str = "issue8_case.yaml"):
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _run_file(tmp_path, text: str):
    return simulate(compile_diagram(load_diagram(_write(tmp_path, text))))


def _lag(solver, k="1", tau="5 ms", t_end="10 ms", dt="1 ms"):
    return (
        LAG.replace("K", k)
        .replace("TAU", tau)
        .replace("T_END", t_end)
        .replace("DT", dt)
        .replace("SOLVER", solver)
    )


def _assert_located(err: SimulationError, block: str):
    msg = str(err)
    assert msg.split(": ", 1)[0].endswith("issue8_case.yaml"), msg
    assert err.block == block and f"{block}" in msg, msg
    assert "t = " in msg and err.time is not None and np.isfinite(err.time), msg


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("solver", SOLVERS)
def test_an_overflowing_model_is_a_located_error_under_every_solver(solver, tmp_path):
    """d/dt = 1e308: scipy's LU on the non-finite Jacobian (BDF, Radau: 'array must not contain
    infs or NaNs'), ODEPACK's 'Illegal input', DOP853's step-size underflow, RK45's and the fixed
    steps' overflowed state: each a SimulationError naming the file, the block and the time."""
    with pytest.raises(SimulationError) as info:
        _run_file(tmp_path, INTEGRATOR.replace("SOLVER", solver))
    _assert_located(info.value, "int")


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_lsoda_illegal_input_is_located(tmp_path):
    with pytest.raises(SimulationError) as info:
        _run_file(tmp_path, _lag("lsoda", tau="1e-300 s"))
    assert "LSODA failed" in str(info.value) and "Illegal input" in str(info.value)
    _assert_located(info.value, "lag")


@pytest.mark.timeout(60)
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("solver", SOLVERS)
def test_a_huge_t_end_runs_or_is_a_located_error(solver, tmp_path, monkeypatch):
    """t_end = 1e300 s: LSODA and Radau reach it; BDF's step stalls at ~1e-4 t against the
    round-off of t and the explicit ones are held by stability: refused as soon as the steps
    still needed are 10x the budget, naming the fastest state; the fixed-step ones diverge
    (h = 1e298 s) and name the block.  The budget is lowered to 1e4 here (BDF's steps there
    cost ~1 ms); ``..._at_the_default_budget`` (slow) runs BDF with the real one."""
    monkeypatch.setattr(integrators, "MAX_STEPS_BETWEEN_SAMPLES", 10_000)
    _huge_t_end(solver, tmp_path)


@pytest.mark.slow
@pytest.mark.timeout(120)
@pytest.mark.filterwarnings("ignore::RuntimeWarning")
def test_a_huge_t_end_is_refused_in_seconds_at_the_default_budget(tmp_path):
    t0 = time.perf_counter()
    _huge_t_end("bdf", tmp_path)
    assert time.perf_counter() - t0 < 30.0  # 1e5 steps of BDF there would be ~50 s


def _huge_t_end(solver, tmp_path):
    try:
        tr = _run_file(tmp_path, _lag(solver, t_end="1e300 s", dt="1e299 s"))
    except SimulationError as err:
        _assert_located(err, "lag")
        return
    assert tr.t[-1] == 1e300 and np.all(np.isfinite(tr["lag.y"]))
    assert abs(tr["lag.y"][-1] - 1.0) < 1e-3


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_print_grid_too_large_for_memory_is_refused(solver, tmp_path):
    """Refused when the diagram is read (DiagramError); ``simulate`` refuses it too when an
    Experiment is given directly (SimulationError), before any memory is taken."""
    with pytest.raises(BlockflowError) as info:
        _run_file(tmp_path, _lag(solver, t_end="1e300 s", dt="1 ms"))
    msg = str(info.value)
    assert "issue8_case.yaml" in msg and "print_interval" in msg
    tr_exp = Experiment(t_end=1e300, print_interval=1e-3, solver=solver)
    model = compile_diagram(load_diagram(_write(tmp_path, _lag(solver))))
    with pytest.raises(SimulationError) as info:
        simulate(model, tr_exp)
    msg = str(info.value)
    what = "experiment.step" if solver in ("euler", "rk4") else "print_interval"  # checked first
    assert msg.split(": ", 1)[0].endswith("issue8_case.yaml") and what in msg


@pytest.mark.parametrize("solver", ["euler", "rk4"])
def test_a_fixed_step_run_of_too_many_steps_is_refused(solver, tmp_path):
    """Refused when the file is read (DiagramError, past 1e10 steps) and, before any step list
    is built, by ``simulate`` (past 1e7) for an Experiment given directly."""
    text = _lag(solver, t_end="1e6 s", dt="1e5 s")
    text = text.replace(f"solver: {solver}}}", f"solver: {solver}, step: 1 us}}")
    with pytest.raises(BlockflowError) as info:
        _run_file(tmp_path, text)
    assert "issue8_case.yaml" in str(info.value) and "experiment.step" in str(info.value)
    model = compile_diagram(load_diagram(_write(tmp_path, _lag(solver))))
    exp = Experiment(t_end=100.0, print_interval=1.0, solver=solver, step=1e-6)
    with pytest.raises(SimulationError) as info:
        simulate(model, exp)
    msg = str(info.value)
    assert msg.split(": ", 1)[0].endswith("issue8_case.yaml"), msg
    assert "experiment.step" in msg and "1e+08 steps" in msg, msg


@pytest.mark.parametrize("solver", ["bdf", "radau", "rk45", "dop853"])
def test_steps_count_the_solvers_own_steps(solver, tmp_path):
    """On the solve_ivp path ``steps`` is the number of accepted steps, as scipy's own
    ``solve_ivp`` without ``t_eval`` reports them (one output per step), not the samples."""
    from scipy.integrate import solve_ivp

    tr = _run_file(tmp_path, _lag(solver, t_end="50 ms", dt="1 ms"))
    method = {"bdf": "BDF", "radau": "Radau", "rk45": "RK45", "dop853": "DOP853"}[solver]
    ref = solve_ivp(
        lambda t, y: [(1.0 - y[0]) / 5e-3],
        (0.0, 0.05),
        [0.0],
        method=method,
        rtol=1e-6,
        atol=1e-6 * 1.0,  # LAG1's state: unit '' -> nominal 1
    )
    assert tr.stats["steps"] == len(ref.t) - 1
    assert tr.stats["steps"] != len(tr.t)  # not the 51 samples


# ---- time events only up to a bound (issue 8) --------------------------------------------------

PROGRAMS = {
    "STEPPER": "{type: STEPPER, params: {frequency: 1e9 Hz, moves: [[0, 1000000000]]}}",
    "UD00": "{type: UD00, params: {stages: [[0, 1, 1e-300 s]], cyclic: 1}}",
    "TABLE0": "{type: TABLE0, params: {table: t.csv, interp: hold, period: 1e-12 s}}",
}


@pytest.mark.timeout(30)
@pytest.mark.parametrize("code", list(PROGRAMS))
def test_a_time_event_program_too_long_is_refused_at_the_block(code, tmp_path):
    """1e9 stepper pulses, a 1e-300 s UD00 cycle, a 1e-12 s TABLE0 hold period: refused with
    the block and the count, in well under a second, no list of the events built."""
    (tmp_path / "t.csv").write_text("x,y\n0,0\n1,1\n", encoding="utf-8")
    text = "blockflow: 1\nblocks:\n  src: " + PROGRAMS[code]
    text += "\nexperiment: {t_end: 10 ms, print_interval: 1 ms}\n"
    with pytest.raises(BlockflowError) as info:
        _run_file(tmp_path, text)
    msg = str(info.value)
    assert "issue8_case.yaml:3:" in msg and f"'src' ({code})" in msg, msg
    assert "1000000 time events" in msg or "1e6" in msg, msg


def test_the_engine_reads_a_lazy_time_event_program_only_up_to_its_bound():
    """A block whose ``time_events`` is an endless iterator: the compiler stops reading at
    ``MAX_TIME_EVENTS`` and names the block and its line (no hang, no memory)."""
    import itertools
    from types import SimpleNamespace

    from blockflow.errors import DiagramError, Location
    from blockflow.model import MAX_TIME_EVENTS, _time_events

    class Endless:  # the part of a block class the compiler reads here
        code = "ENDLESS"
        params = ()

        @staticmethod
        def param_args(values):  # no parameters (a Block builds groups here)
            return []

        @staticmethod
        def time_events(t_end):
            return (1e-300 * k for k in itertools.count())

    inst = SimpleNamespace(id="src", cls=Endless, params={}, loc=Location("d.yaml", 3, 8))
    with pytest.raises(DiagramError) as info:
        _time_events(inst, 0.01)
    assert info.value.codes == ["blocks.too-many-events"]
    assert str(info.value).count("d.yaml:3:8: block 'src' (ENDLESS)") == 1
    assert f"more than {MAX_TIME_EVENTS} time events" in str(info.value)


# ---- a block that raises is named (issue 8) ----------------------------------------------------


class _SqrtOfRest(Block):
    """Test-only: ``y = sqrt(1 - x)`` with ``dx/dt = u``: a math domain error once x > 1.

    AMESim: none (test block ZZTDOMAIN, registered only inside the test that uses it).

    Equations
    ---------
    dx/dt = u;  y = sqrt(1 - x)

    Sign convention
    ---------------
    None (plain signals).
    """

    code = "ZZTDOMAIN"
    description = "test-only: raises ValueError once its integral passes 1"
    ports = (
        Port(1, "in", "signal", "u", value=In("u", "input")),
        Port(2, "out", "signal", "y", value=Out("y", "sqrt(1 - x)")),
    )
    states = (State("x", "", "integral of u"),)

    @staticmethod
    def outputs(t, u, x):
        return (math.sqrt(1.0 - x),)

    @staticmethod
    def derivatives(t, u, x):
        return (u,)


RAISING = """\
blockflow: 1
blocks:
  src: {type: CONS00, params: {k: 200}}
  bad: {type: ZZTDOMAIN}
  lag: {type: LAG1, params: {tau: 1 ms}}
connections: [src.out -> bad.in, WIRE]
experiment: {t_end: 10 ms, print_interval: 1 ms, solver: SOLVER}
"""


@pytest.mark.parametrize("wire", ["bad.out -> lag.in", "src.out -> lag.in"], ids=["rhs", "record"])
@pytest.mark.parametrize("solver", SOLVERS)
def test_a_block_that_raises_is_named_with_the_time(solver, wire, tmp_path):
    """x = 200 t passes 1 at t = 5 ms: the ValueError from inside the derivative evaluation
    (``rhs``: the lag needs y) or from recording (nothing needs y) is a SimulationError naming
    block 'bad' and a time from 5 ms on, under every solver (was a bare ValueError, or a solver
    failure naming the wrong state)."""
    blockflow.registry._EXTRA["ZZTDOMAIN"] = _SqrtOfRest  # registered for this test only
    blockflow.registry.registry.cache_clear()
    try:
        with pytest.raises(SimulationError) as info:
            _run_file(tmp_path, RAISING.replace("WIRE", wire).replace("SOLVER", solver))
    finally:
        del blockflow.registry._EXTRA["ZZTDOMAIN"]
        blockflow.registry.registry.cache_clear()
    err = info.value
    _assert_located(err, "bad")
    assert "raised ValueError: math domain error" in str(err)
    assert 0.005 - 1e-9 <= err.time <= 0.006 + 1e-9


def test_a_long_explicit_run_within_the_step_budget_is_not_cut_short(tmp_path):
    """rk45 on the 5 ms lag over one 100 s sample: ~6000 stability-limited steps, below the
    budget, so the early estimate (taken after 2000 steps) must let it run."""
    tr = _run_file(tmp_path, _lag("rk45", t_end="100 s", dt="100 s"))
    assert tr.t[-1] == 100.0 and abs(tr["lag.y"][-1] - 1.0) < 1e-5
    assert 2000 < tr.stats["steps"] < integrators.MAX_STEPS_BETWEEN_SAMPLES


# ---- a state event just before a time event (found while counting steps) -----------------------

BALL_AND_CLOCK = """\
blockflow: 1
blocks:
  ball: {type: ZZTBALL, params: {h0: 1 m, e: 0.8}}
  clock: {type: STEP0, params: {t0: 0.46 s}}
experiment: {t_end: 2 s, print_interval: 0.1 s, rtol: 1e-9, solver: SOLVER}
"""


@pytest.mark.parametrize("solver", ["lsoda", "rk45", "dop853", "bdf", "radau"])
def test_a_state_event_with_no_sample_before_the_next_time_event_keeps_the_flight(solver, tmp_path):
    """The first bounce (0.4515 s) falls between the last sample (0.4 s) and an unrelated time
    event (0.46 s): the flight from the bounce to 0.46 s must be integrated (it was dropped:
    the next bounces came 8.5 ms late) and only samples and event instants recorded."""
    tr = _run_file(tmp_path, BALL_AND_CLOCK.replace("SOLVER", solver))
    g, e = 9.81, 0.8
    t1 = math.sqrt(2.0 / g)
    v = g * t1
    exact = [t1]
    while True:
        v *= e
        if exact[-1] + 2 * v / g > 2.0:
            break
        exact.append(exact[-1] + 2 * v / g)
    extra = np.setdiff1d(tr.t, 0.1 * np.arange(21))
    np.testing.assert_allclose(np.setdiff1d(extra, [0.46]), exact, rtol=0, atol=1e-7)
    assert 0.46 in extra and len(extra) == len(exact) + 1  # no solver steps among the samples
