"""The generated model code (issue 9): locals named after their block and variable, names that
cannot collide or shadow what the code uses, the emitted module's header, the generated lines in
a ``--debug`` traceback; and the run statistics ``steps``, ``rhs_evaluations``, ``jacobians`` as
the solvers' own counts on every path, whatever the print interval."""

from __future__ import annotations

import keyword
import os
import re
import subprocess
import sys
import traceback
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import odeint, solve_ivp

import blockflow
from blockflow import (
    SimulationError,
    codegen,
    compile_diagram,
    diagram_from_text,
    integrators,
    load_diagram,
    simulate,
)
from blockflow.cli import main
from blockflow.solve import Stats, atol_vector, sample_times

ROOT = Path(__file__).resolve().parents[1]
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"
DETAILED = ROOT / "diagrams" / "detailed_screw_feedback.yaml"


def model_of(text: str, inline: bool = True, **experiment: object):
    d = diagram_from_text(text, "codegen_test.yaml")
    for key, value in experiment.items():
        setattr(d.experiment, key, value)
    return compile_diagram(d, inline=inline)


def function_source(model, name: str) -> str:
    return next(f for f in model.source.split("\n\n") if f.startswith(f"def {name}("))


# ---- names ------------------------------------------------------------------------------------


def test_fig11_locals_are_named_after_block_and_variable():
    model = compile_diagram(load_diagram(FIG11))
    rhs = function_source(model, "rhs")
    # the states unpacked by name, in state order, and returned as their derivatives
    assert rhs.splitlines()[1] == "    drive_z, cap_pc, piston_v, piston_x = y.tolist()"
    assert [f"{s.block}.{s.name}" for s in model.states][3] == "piston.x"
    assert rhs.splitlines()[-1] == (
        "    return [drive_z_dot, cap_pc_dot, piston_v_dot, piston_x_dot]"
    )
    # outputs: the chamber pressure is its state, the valve flows are summed into it by name
    assert "    cap_p = cap_pc\n" in rhs
    assert re.search(r" = pa_q2 \+ at_q2 \+ cap_face_q \+ gap_q1\n", rhs)  # cap's body, inlined
    evaluate = function_source(model, "evaluate")
    k = model.variables.index(("pa", "q"))
    assert f"    out[{k}] = pa_q\n" in evaluate + "\n"
    # no slot names are left (s0, v12, d3)
    assert not re.search(r"\b[svd]\d+\b", model.source)
    # and the names are the code: the same values as the model computed without inlining
    plain = compile_diagram(load_diagram(FIG11), inline=False)
    y = model.y0 + np.array([1e-4, 1e5, 1e-3, 1e-3])
    assert model.rhs(0.3, y) == plain.rhs(0.3, y)


def test_choose_names_disambiguates_joins_that_collide():
    wanted = [
        ("a_b.c", "a_b_c", "a_b__c"),
        ("a.b_c", "a_b_c", "a__b_c"),
        ("x.y", "x_y", "x__y"),
        ("x_.y", "x__y", "x___y"),  # plain 'x__y' is unique, so it is taken as it is
        ("q.r", "q_r", "q__r"),
        ("q_.r", "q__r", "q___r"),
        ("if.z", "sum", "if__z"),  # reserved plain name (a builtin the code uses)
    ]
    names = codegen.choose_names(wanted, {"sum"})
    assert names["a_b.c"] == "a_b__c" and names["a.b_c"] == "a__b_c"
    assert names["x.y"] == "x_y" and names["x_.y"] == "x__y"
    assert names["if.z"] == "if__z" and names["q.r"] == "q_r" and names["q_.r"] == "q__r"
    assert len(set(names.values())) == len(wanted)
    # numbered when the escaped form is taken or reserved too
    again = codegen.choose_names([("1", "a_b", "a__b"), ("2", "a_b", "a__b")], {"a__b"})
    assert again == {"1": "a__b_2", "2": "a__b_3"}
    # the same input, the same names (the generated code is deterministic)
    assert codegen.choose_names(list(wanted), {"sum"}) == names


#: constants whose ids joined with their output 'y' spell the functions of the block 'y' (a bank
#: of two lags: its outputs and derivatives are called), a builtin the code uses (``sum``) and a
#: keyword (``if``) as block ids; each constant drives its own lags
COLLIDING = """\
blockflow: 1
name: colliding
blocks:
  outputs: {type: CONS00, params: {k: 2}}
  derivatives: {type: CONS00, params: {k: 3}}
  y: {type: ZZTVEC, params: {n: 2, tau: 5 ms}}
  lag: {type: LAG1, params: {tau: 7 ms}}
  lag2: {type: LAG1, params: {tau: 7 ms}}
  sum: {type: CONS00, params: {k: -4}}
  if: {type: LAG1, params: {tau: 3 ms}}
connections:
  - outputs.out -> y.in
  - y.out -> lag.in
  - derivatives.out -> lag2.in
  - sum.out -> if.in
experiment: {t_end: 0.3 s, print_interval: 1 ms, rtol: 1e-10}
"""


@pytest.mark.parametrize("inline", [True, False], ids=["inlined", "calls"])
def test_colliding_names_compile_and_run_with_the_right_values(inline):
    model = model_of(COLLIDING, inline=inline)
    names = model.names
    # the constants' plain names would be the functions of block y: escaped
    assert names.output[("outputs", "y")] == "outputs__y"
    assert names.output[("derivatives", "y")] == "derivatives__y"
    assert names.output[("sum", "y")] == "sum_y" and names.state[("if", "x")] == "if_x"
    rhs = function_source(model, "rhs")
    if not inline:  # the block's functions are called by those names, beside the constants
        assert "outputs_y(" in rhs and "derivatives_y(" in rhs and "outputs__y = 2.0" in rhs
    every = [*names.state.values(), *names.derivative.values(), *names.output.values()]
    assert len(set(every)) == len(every)
    assert not set(every) & (set(model.rhs.__globals__) | set(keyword.kwlist))
    tr = simulate(model)
    # each chain settles on its own constant (a shadowed function or a swapped value would not)
    assert tr["y.y"][-1] == pytest.approx(2.0, rel=1e-6)
    assert tr["lag.y"][-1] == pytest.approx(2.0, rel=1e-6)
    assert tr["lag2.y"][-1] == pytest.approx(3.0, rel=1e-8)
    assert tr["if.y"][-1] == pytest.approx(-4.0, rel=1e-8)
    t = tr.t
    np.testing.assert_allclose(tr["lag2.y"], 3.0 * (1 - np.exp(-t / 7e-3)), atol=1e-7)
    bank = 2.0 * (1 - (np.exp(-t / 5e-3) + np.exp(-t / 10e-3)) / 2)
    np.testing.assert_allclose(tr["y.y"], bank, atol=1e-7)


def test_naive_names_would_shadow_the_code_and_are_refused(monkeypatch):
    """The guard behind the names: a local spelt like a global of the generated code (here the
    constant 'outputs' joined with 'y' = the lag y's function) is an error at compile time,
    never a run with the wrong function."""
    monkeypatch.setattr(
        codegen, "choose_names", lambda wanted, reserved: {k: plain for k, plain, _ in wanted}
    )
    with pytest.raises(RuntimeError, match="derivatives_y.*outputs_y"):
        model_of(COLLIDING, inline=False)


def test_generated_code_has_no_builtins_or_keywords_as_locals():
    model = model_of(COLLIDING)
    reserved = codegen.reserved_names(model.flat)
    assert {"sum", "float", "print", "t", "y", "out", "M", "outputs_y", "g_if"} <= reserved
    assert not model.names.locals() & reserved


# ---- the emitted module -----------------------------------------------------------------------


def test_emitted_module_starts_with_a_header_and_is_valid_python(tmp_path, capsys):
    out = tmp_path / "model.py"
    assert main(["check", str(FIG11), "--emit", str(out)]) == 0
    capsys.readouterr()
    text = out.read_text()
    first, second = text.splitlines()[:2]
    assert first.startswith("# Generated by blockflow ")
    assert f"blockflow {blockflow.__version__} " in first
    assert "'fig11_signal_feedback'" in first
    assert second == f"# Names: {codegen.LEGEND}."
    assert "<block>_<variable>" in second and "<block>__<variable>" in second
    compile(text, str(out), "exec")  # valid Python (ruff parses what compile accepts)
    # the legend row of the mass position names its local and its place in y
    assert re.search(r"^#   piston_x\s+y\[3\]\s+piston_x_dot\s+piston\.x \[m\]$", text, re.M)


# ---- tracebacks -------------------------------------------------------------------------------

DIVIDE = """\
blockflow: 1
name: divide
blocks:
  f: {type: ZZTFX, params: {f: 1/(t - 0.05)}}
  lag: {type: LAG1, params: {tau: 10 ms}}
connections:
  - f.out -> lag.in
experiment: {t_end: 0.1 s, print_interval: 1 ms, solver: euler, step: 1 ms}
"""


def test_debug_traceback_shows_the_generated_source_line(tmp_diagram):
    """An error raised on a line of the generated code (the expression block's division by zero
    at t = 50 ms) shows that line, named locals and all, in the ``--debug`` traceback: the
    source is registered with linecache."""
    path = tmp_diagram(DIVIDE)
    with pytest.raises(SimulationError) as info:
        main(["--debug", "run", str(path)])
    text = "".join(traceback.format_exception(info.value))
    model = compile_diagram(load_diagram(path))
    rhs = function_source(model, "rhs").splitlines()  # the first function of the source
    (lineno,) = [n for n, line in enumerate(rhs, start=1) if line.startswith("    f_y = ")]
    line = rhs[lineno - 1].strip()
    assert f'File "<blockflow model divide>", line {lineno}, in rhs\n    {line}\n' in text, text
    assert "ZeroDivisionError" in text


# ---- statistics: the solvers' own counts ------------------------------------------------------

#: a lag (a smooth, predictable step sequence) and a ball far above the ground: its zero-crossing
#: function never fires, but it sends lsoda through solve_ivp (events) instead of odeint
STATS = """\
blockflow: 1
name: stats
blocks:
  src: {type: CONS00, params: {k: 2}}
  lag: {type: LAG1, params: {tau: 20 ms, k: 1.5}}
BALL
connections:
  - src.out -> lag.in
experiment: {t_end: 0.2 s, print_interval: PRINT, rtol: 1e-9, solver: SOLVER}
"""
BALL = "  ball: {type: ZZTBALL, params: {h0: 1000 m}}"
FINE, COARSE = "0.01 ms", "100 ms"  # 20001 samples, 3 samples: ~15..200 steps between

ADAPTIVE_PATHS = {
    "lsoda-odeint": ("lsoda", False),
    "lsoda-solve_ivp": ("lsoda", True),
    "bdf": ("bdf", False),
    "radau": ("radau", False),
    "rk45": ("rk45", False),
    "dop853": ("dop853", True),
}


def stats_model(solver: str, ball: bool, print_interval: str):
    text = STATS.replace("BALL", BALL if ball else "").replace("PRINT", print_interval)
    return model_of(text.replace("SOLVER", solver))


def reference_counts(model, solver: str) -> dict[str, int]:
    """The same integration by scipy directly, on the model's own rhs and output grid."""
    exp = model.diagram.experiment
    atol = atol_vector(model, exp)
    grid = sample_times(exp, [])
    if model.zero_crossings is None and solver == "lsoda":
        _, info = odeint(
            model.rhs,
            model.y0,
            grid,
            rtol=exp.rtol,
            atol=atol,
            tcrit=[exp.t_end],
            mxstep=integrators.ODEINT_MXSTEP,
            full_output=True,
            tfirst=True,
        )
        return {
            "steps": info["nst"][-1],
            "rhs_evaluations": info["nfe"][-1],
            "jacobians": info["nje"][-1],
        }
    method = integrators.IVP_METHODS[solver]
    calls = [0]

    def rhs(t, y):  # every call: scipy's nfev omits BDF's and Radau's Jacobian columns
        calls[0] += 1
        return model.rhs(t, y)

    args = (rhs, (exp.t_start, exp.t_end), model.y0)
    free = solve_ivp(*args, method=method, rtol=exp.rtol, atol=atol)  # one output per step
    calls[0] = 0
    sampled = solve_ivp(*args, method=method, rtol=exp.rtol, atol=atol, t_eval=grid)
    return {"steps": len(free.t) - 1, "rhs_evaluations": calls[0], "jacobians": sampled.njev}


@pytest.mark.parametrize("path", list(ADAPTIVE_PATHS))
def test_adaptive_statistics_are_the_solvers_counts_not_the_samples(path):
    """The same run sampled 20001 times and 3 times: ``steps``, ``rhs_evaluations`` and
    ``jacobians`` are what scipy itself does in that integration (odeint's nst/nfe/nje,
    solve_ivp's steps, calls of the rhs, njev), and the step count is far from either sample
    count."""
    solver, ball = ADAPTIVE_PATHS[path]
    runs = {}
    for interval in (FINE, COARSE):
        model = stats_model(solver, ball, interval)
        assert (model.zero_crossings is not None) == ball
        tr = simulate(model)
        got = {k: tr.stats[k] for k in ("steps", "rhs_evaluations", "jacobians")}
        assert got == reference_counts(model, solver), (path, interval)
        runs[interval] = (len(tr.t), got["steps"])
    (fine_samples, fine_steps), (coarse_samples, coarse_steps) = runs[FINE], runs[COARSE]
    assert fine_samples == 20001 and coarse_samples == 3
    assert 10 < fine_steps < fine_samples / 50  # not one step per sample
    assert coarse_steps > 3 * coarse_samples  # not one step per sample either
    # the step sequence does not depend on the samples (LSODA's first step only sees the
    # first output time: odeint's count may differ by a step or two)
    assert abs(fine_steps - coarse_steps) <= (3 if path == "lsoda-odeint" else 0)


@pytest.mark.parametrize("solver", ["euler", "rk4"])
@pytest.mark.parametrize("print_interval", ["1 ms", "100 ms"])
def test_fixed_step_statistics_are_t_end_over_step(solver, print_interval):
    """Steps of 0.1 ms over 0.2 s: 2000 steps whether sampled every 10 steps (201 samples) or
    every 1000 (3 samples); one rhs evaluation per Euler step, four per RK4 step, no Jacobian."""
    text = STATS.replace("BALL", "").replace("SOLVER", solver).replace("PRINT", print_interval)
    tr = simulate(model_of(text.replace("rtol: 1e-9", "step: 0.1 ms")))
    assert tr.stats["steps"] == 2000 != len(tr.t)
    assert tr.stats["rhs_evaluations"] == 2000 * (1 if solver == "euler" else 4)
    assert tr.stats["jacobians"] == 0


#: a step 1e-15 s after the start: the first segment is one explicit Euler step (tiny_segment)
TINY = """\
blockflow: 1
name: tiny
blocks:
  src: {type: STEP0, params: {t0: 1e-15 s, out0: 0, out1: 2}}
  lag: {type: LAG1, params: {tau: 20 ms}}
BALL
connections:
  - src.out -> lag.in
experiment: {t_end: 0.1 s, print_interval: 1 ms, rtol: 1e-9, solver: SOLVER}
"""


@pytest.mark.parametrize(
    "path", ["lsoda-odeint", "lsoda-solve_ivp", "bdf", "radau", "rk45", "dop853", "rk4"]
)
def test_rhs_evaluations_are_the_calls_of_rhs(path):
    """Every call of the model's rhs is counted, the tiny first segment's Euler step too (it
    was left out), and BDF's and Radau's finite-difference Jacobian columns (scipy's nfev
    leaves them out; they were 3-13 calls short here)."""
    solver, ball = ADAPTIVE_PATHS.get(path, (path, False))
    model = model_of(TINY.replace("BALL", BALL if ball else "").replace("SOLVER", solver))
    calls = []
    rhs = model.rhs

    def counted(t, y):
        calls.append(t)
        return rhs(t, y)

    model.rhs = counted
    tr = simulate(model)
    assert tr.stats["segments"] == 2 and min(calls) == 0.0
    assert tr.stats["rhs_evaluations"] == len(calls)


def test_a_tiny_segment_is_one_counted_euler_step():
    model = model_of(TINY.replace("BALL", "").replace("SOLVER", "lsoda"))
    stats = Stats()

    class Rec:
        def add(self, ts, ys):
            self.ts = ts

    y = integrators.tiny_segment(model, 0.0, 1e-15, np.array([1.0]), np.array([0.0]), Rec(), stats)
    assert (stats.steps, stats.rhs_evaluations, stats.jacobians) == (1, 1, 0)
    assert y[0] == pytest.approx(1.0 - 1e-15 / 0.02, rel=1e-15)  # dy/dt = (0 - 1) / 20 ms


def test_emitted_code_is_the_same_bytes_whatever_the_hash_seed(tmp_path):
    """The schedule follows the diagram's order, not string hashing (it used to reorder the
    lines of the generated code from one process to the next)."""
    texts = set()
    for seed in ("1", "2", "3"):
        out = tmp_path / f"m{seed}.py"
        subprocess.run(
            [sys.executable, "-m", "blockflow", "check", str(DETAILED), "--emit", str(out)],
            check=True,
            capture_output=True,
            env={**os.environ, "PYTHONHASHSEED": seed},
        )
        texts.add(out.read_text())
    assert len(texts) == 1
