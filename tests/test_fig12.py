"""fig12 (velocity-signal feedback, paper Fig. 12) against fig11, the hand-written model
(``cylinder_model.py``, always), the shared reference model (only where ../shared is present) and
the analytic leakage balance.

fig12 drives the spool with VELC02 from the velocity signal v_m - v_p, so its opening is the
integrated state x_s = integral of (v_m - v_p), where fig11 forms x_m - x_p algebraically.  The
two models are the same equations: what separates their traces is how the integrator treats the
extra state.  Measured (lsoda, 0.1 ms samples, benchmark row A3):

* max |x_p(fig12) - x_p(fig11)| = 2.95e-11 m at rtol 1e-8, 5.9e-13 m at rtol 1e-10;
* max |x_s - (x_m - x_p)| = 1.8e-16 m at rtol 1e-8, 9.4e-17 m at rtol 1e-10: round-off, not the
  tolerance, because d(x_s + x_p)/dt = v_m(t) is a linear invariant, which linear multistep
  methods keep exactly, and v_m is piecewise constant between time events;
* max |x_p(fig12) - x_p(hand-written model)| and |x_p(fig12) - x_p(reference)| over the
  experiment rows, and the hold error vs the leakage-balance opening: see the tolerances below.
"""

from __future__ import annotations

import functools

import cylinder_model
import numpy as np
import pytest
from paper_reference import (
    FIG11,
    HAVE_REFERENCE,
    MISSING,
    ROOT,
    hold_opening,
    on_grid,
    overrides,
    reference_trace,
    unique_rows,
)

import blockflow
from blockflow import compile_diagram, diagram_from_text, simulate

FIG12 = ROOT / "diagrams" / "fig12_velocity_feedback.yaml"
# max |x_p(fig12) - x_p(model)| over the rows (ramp; fig12 as shipped, rtol 1e-8)
TOL_MODEL = 2e-10  # m; measured 4.9e-11 m (A1)
# max |x_p(fig12) - x_p(shared reference)| (benchmark.md's criterion: 0.05 um)
TOL_REFERENCE = 2e-10  # m; measured 5.0e-11 m (A1)
# |hold error / leakage-balance opening - 1| at both holds
TOL_HOLD = 1e-5  # measured 1.9e-6 (A3)
ROWS = unique_rows()
IDS = ["+".join(r) for r in ROWS.values()]


def _pair(rtol: str):
    o = {"experiment.rtol": rtol}
    return blockflow.run(FIG11, o), blockflow.run(FIG12, o)


def test_fig12_agrees_with_fig11_to_the_solver_tolerance():
    diffs = {}
    for rtol in ("1e-8", "1e-10"):
        a, b = _pair(rtol)
        # the same 0.1 ms grid (fig12's retraction-end sample is the merged event instant
        # 1.5999999999999999 s, where UD00 and STEPPER compute 1.6 s two ways)
        assert a.t.shape == b.t.shape and np.max(np.abs(a.t - b.t)) < 1e-12
        diffs[rtol] = np.max(np.abs(a["piston.x"] - b["piston.x"]))
        # the spool opening of fig12 is its own integrated state; fig11's is x_m - x_p
        assert np.max(np.abs(b["drive.xs"] - a["error.y"])) <= diffs[rtol] + 1e-15
        # VELC02's state equals x_m - x_p, where x_m is the STEPPER ramp (an independent
        # source of the same program): the invariant x_s + x_p = integral of v_m holds to
        # round-off (measured 1.8e-16 m and 9.4e-17 m)
        drift = np.max(np.abs(b["drive.xs"] - (b["command.y"] - b["piston.x"])))
        print(f"\nrtol {rtol}: |x_p(fig12) - x_p(fig11)| {diffs[rtol]:.3g} m, drift {drift:.3g} m")
        assert drift < 1e-15, f"rtol {rtol}: max |x_s - (x_m - x_p)| = {drift:.3e} m"
        # not vacuous: the piston travelled 3 mm and back and the spool really opened
        assert 2.9e-3 < b["piston.x"].max() < 3.1e-3 and abs(b["piston.x"][-1]) < 1e-5
        assert 1e-5 < np.max(np.abs(b["drive.xs"])) < 1e-4  # tens of um: far inside 2 mm
    # measured 2.95e-11 m and 5.9e-13 m: of the order of rtol times the 1 mm nominal scale,
    # and shrinking with the tolerance
    assert diffs["1e-8"] < 1e-10, diffs  # measured 2.95e-11 m
    assert diffs["1e-10"] < diffs["1e-8"] / 10, diffs  # measured ratio 50


@functools.cache
def _ramp(values):
    return blockflow.run(FIG12, overrides(*values, "ramp"))


def test_fig12_has_fig11s_parameter_values():
    """The hand-written model reads fig11's values: fig12 must have the same plant and input."""
    g11, g12 = (blockflow.load_diagram(p).globals for p in (FIG11, FIG12))
    for key in cylinder_model.GLOBALS.values():
        assert g12[key] == g11[key], key


@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig12_reproduces_the_hand_written_model(values):
    _, _, ref = cylinder_model.run(FIG11, overrides(*values, "ramp"))
    trace = _ramp(values)
    x = on_grid(trace.t, trace["piston.x"], ref["t"])
    err = np.max(np.abs(x - ref["x"]))
    print(f"\n{'+'.join(ROWS[values])}: max |x_p(fig12) - x_p,model| = {err:.3g} m")
    assert err < TOL_MODEL


@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig12_reproduces_the_shared_reference(values):
    if not HAVE_REFERENCE:
        pytest.skip(MISSING)
    grid, x_ref = reference_trace(*values, "ramp")
    trace = _ramp(values)
    x = on_grid(trace.t, trace["piston.x"], grid)
    err = np.max(np.abs(x - x_ref))
    print(f"\n{'+'.join(ROWS[values])}: max |x_p(fig12) - x_p,ref| = {err:.3g} m")
    assert err < TOL_REFERENCE


@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig12_hold_error_equals_the_leakage_balance(values):
    trace = _ramp(values)
    error = trace["command.y"] - trace["piston.x"]
    expected = hold_opening(values[0], values[1])
    t1 = trace.parameters["t1"]
    at_t1 = error[np.searchsorted(trace.t, t1) - 1]  # last sample of the extension hold
    at_t2 = error[-1]  # end of the retraction hold
    rel = max(abs(got / expected - 1) for got in (at_t1, at_t2))
    print(f"\n{'+'.join(ROWS[values])}: hold error vs leakage balance {rel:.3g} relative")
    assert rel <= TOL_HOLD, (at_t1, at_t2, expected)


def test_fig12_staircase_form_is_accepted_and_the_loop_stays_ramp_driven():
    """fig12 is ramp-only in its loop (see the diagram's description): form=staircase changes
    the displayed command x_m, not the constant-speed signal that drives the spool."""
    ramp = blockflow.run(FIG12)
    stair = blockflow.run(FIG12, {"form": "staircase"})
    step = 3e-3 / 240
    # the command is the staircase: x_m lags the ramp by up to one step between pulse edges
    lag = ramp["command.y"] - stair["command.y"]
    assert 0.9 * step < lag.max() <= step * (1 + 1e-9)
    # the piston follows the same constant-speed loop (only the motor's 480 restarts differ)
    d = np.max(np.abs(stair["piston.x"] - ramp["piston.x"]))
    print(f"\nstaircase vs ramp: max |dx_p| {d:.3g} m, lag {lag.max() / step:.6g} step")
    assert d < 1e-10  # measured 3.05e-11 m


EVENT_AN_ULP_AFTER_THE_START = """
blockflow: 1
experiment: {{t_start: 1.6 s, t_end: 2 s, print_interval: 10 ms, solver: {solver}, rtol: 1e-9}}
blocks:
  a:   {{type: STEP0, params: {{out0: 0, out1: 1, t0: 1.6000000000000003}}}}
  lag: {{type: LAG1, params: {{tau: 0.1}}}}
connections: [a.out -> lag.in]
"""


@pytest.mark.parametrize("solver", ["lsoda", "bdf", "rk45"])
def test_a_segment_of_an_ulp_is_one_euler_step(solver):
    """Engine regression found with fig12 (UD00 ends its last stage at 0.05 + 0.6 + 0.35 + 0.6 =
    1.5999999999999999 s, STEPPER its move at 1.0 + 0.6 = 1.6 s): a segment an ulp long made
    LSODA fail ("illegal input") and solve_ivp crash.  Events a round-off apart are merged into
    one instant (test_solver.py); an event an ulp after t_start still leaves such a segment,
    which ``integrators.tiny_segment`` takes as one Euler step."""
    text = EVENT_AN_ULP_AFTER_THE_START.format(solver=solver)
    model = compile_diagram(diagram_from_text(text, "t.yaml"))
    assert 0 < model.time_events[0][0] - 1.6 < 1e-15  # the case exists
    trace = simulate(model)
    assert trace.stats["segments"] == 2
    exact = 1.0 - np.exp(-(trace.t - 1.6) / 0.1)
    assert np.max(np.abs(trace["lag.y"] - exact)) < 1e-6
