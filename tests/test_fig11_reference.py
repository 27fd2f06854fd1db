"""fig11 (displacement-signal feedback) against the hand-written model and the shared reference.

Two independent yardsticks, on the 0.1 ms grid, for the ramp and the staircase input and for
every distinct row of experiments A, B, C (A3 = B1, A1 = C2):

* ``tests/cylinder_model.py``: the project's own monolithic scipy model of benchmark.md (always
  runs; it needs nothing outside the repository), integrated at rtol 1e-10, where its own error
  is ~3e-13 m (LSODA 1e-10 vs 1e-12, Radau and DOP853 at 1e-10 all agree to 3.5e-13 m on A3);
* ``../shared/reference/digital_cylinder.py`` (benchmark.md's criterion 0.05 um): only where the
  shared folder is present; otherwise these tests skip and say so.

The diagram runs as shipped (LSODA, rtol 1e-8), so what the comparisons measure is blockflow's
own integration error (at rtol 1e-12 it agrees with the hand-written model to 1.3e-14 m on A3).
The steady hold error equals the analytic leakage-balance opening.
"""

from __future__ import annotations

import dataclasses

import cylinder_model
import numpy as np
import pytest
from paper_reference import (
    FIG11,
    HAVE_REFERENCE,
    MISSING,
    hold_opening,
    on_grid,
    overrides,
    reference_trace,
    unique_rows,
)

import blockflow

ROWS = unique_rows()
IDS = ["+".join(r) for r in ROWS.values()]
# max |x_p(fig11) - x_p(model)| over all rows and both forms
TOL_MODEL = 1e-10  # m; measured 3.3e-11 m (ramp B3), staircase <= 1.6e-11 m (A3)
# max |x_p(fig11) - x_p(shared reference, LSODA rtol 1e-8)| (benchmark.md's criterion: 0.05 um)
TOL_REFERENCE = 2e-10  # m; measured 5.9e-11 m (ramp C3), staircase 4.8e-11 m (B2)
# |hold error / leakage-balance opening - 1| at both holds, fig11 (ramp)
TOL_HOLD = 1e-5  # measured 1.8e-6 (A2)
# the same for the hand-written model itself (rtol 1e-10)
TOL_HOLD_MODEL = 1e-8  # measured 1.7e-9 (B2)


@pytest.fixture(scope="module")
def ours():
    cache = {}

    def get(values, form):
        if (values, form) not in cache:
            cache[values, form] = blockflow.run(FIG11, overrides(*values, form))
        return cache[values, form]

    return get


def _same_values(got, want):
    a, b = dataclasses.asdict(got), dataclasses.asdict(want)
    bad = {
        k: (a[k], b[k])
        for k in a
        if a[k] != (b[k] if isinstance(b[k], str) else pytest.approx(b[k], rel=1e-12))
    }
    assert not bad, bad  # unit conversions leave round-off (18 mm -> 0.018000000000000002)


def test_the_model_reads_the_benchmark_values_from_the_diagram():
    """fig11's globals are benchmark.md's values (typed by hand into cylinder_model.Params)."""
    p, formulation = cylinder_model.from_diagram(FIG11)
    assert formulation == "signal"
    _same_values(p, cylinder_model.Params())
    p, _ = cylinder_model.from_diagram(FIG11, overrides("5 MPa", "7 MPa", "200 Hz", "staircase"))
    _same_values(p, cylinder_model.Params(ps=5e6, pL=7e6, f=200.0, form="staircase"))
    assert (p.t1, p.t2) == pytest.approx(
        (1.6, 3.2), abs=1e-15
    )  # benchmark.md's 200 Hz rule: the holds keep their lengths


def test_a_diagram_the_model_does_not_follow_fails_loudly(tmp_path):
    """A block given a value other than the global the model reads is caught, not integrated."""
    old = "pa:         {type: BAO011, params: {d: d_spool, c: c,"
    text = FIG11.read_text()
    assert old in text
    changed = tmp_path / FIG11.name
    changed.write_text(text.replace(old, old.replace("c: c,", "c: 2 * c,")))
    with pytest.raises(cylinder_model.DiagramMismatch, match="pa.c"):
        cylinder_model.from_diagram(changed)


@pytest.mark.parametrize("form", ["ramp", "staircase"])
@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig11_reproduces_the_hand_written_model(values, form, ours):
    p, formulation, ref = cylinder_model.run(FIG11, overrides(*values, form))
    assert formulation == "signal"
    trace = ours(values, form)
    x = on_grid(trace.t, trace["piston.x"], ref["t"])
    err = np.max(np.abs(x - ref["x"]))
    print(f"\n{'+'.join(ROWS[values])} {form}: max |x_p - x_p,model| = {err:.3g} m")
    assert err < TOL_MODEL, f"max |x_p - x_p,model| = {err:.4g} m"
    # the same input: x_m of the model on blockflow's own instants (edges included)
    assert np.max(np.abs(cylinder_model.x_m(trace.t, p) - trace["command.y"])) < 1e-18
    # not vacuous: the piston really travelled 3 mm and back
    assert 2.9e-3 < x.max() < 3.1e-3


@pytest.mark.parametrize("form", ["ramp", "staircase"])
@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig11_reproduces_the_shared_reference(values, form, ours):
    if not HAVE_REFERENCE:
        pytest.skip(MISSING)
    grid, x_ref = reference_trace(*values, form)
    trace = ours(values, form)
    x = on_grid(trace.t, trace["piston.x"], grid)
    err = np.max(np.abs(x - x_ref))
    print(f"\n{'+'.join(ROWS[values])} {form}: max |x_p - x_p,ref| = {err:.3g} m")
    assert err < TOL_REFERENCE, f"max |x_p - x_p,ref| = {err * 1e6:.4g} um"
    assert 2.9e-3 < x.max() < 3.1e-3


def _hold_errors(t, xm, xp, t1) -> tuple[float, float]:
    """x_m - x_p at the last sample of the extension hold and at the end of the run."""
    i1 = int(np.searchsorted(t, t1)) - 1
    return float(xm[i1] - xp[i1]), float(xm[-1] - xp[-1])


@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_fig11_hold_error_equals_the_leakage_balance(values, ours):
    trace = ours(values, "ramp")
    expected = hold_opening(values[0], values[1])
    got = _hold_errors(trace.t, trace["command.y"], trace["piston.x"], trace.parameters["t1"])
    rel = max(abs(g / expected - 1) for g in got)
    print(f"\n{'+'.join(ROWS[values])}: hold error vs leakage balance {rel:.3g} relative")
    assert rel <= TOL_HOLD, (got, expected)


@pytest.mark.parametrize("values", list(ROWS), ids=IDS)
def test_the_hand_written_model_holds_at_the_leakage_balance(values):
    p, _, ref = cylinder_model.run(FIG11, overrides(*values, "ramp"))
    expected = cylinder_model.hold_opening(p)
    assert 3e-6 < expected < 3e-5  # a few micrometres, P->A edge open
    got = _hold_errors(ref["t"], ref["x_m"], ref["x"], p.t1)
    rel = max(abs(g / expected - 1) for g in got)
    print(f"\n{'+'.join(ROWS[values])}: model hold error vs leakage balance {rel:.3g} relative")
    assert rel <= TOL_HOLD_MODEL, (got, expected)


def test_the_hand_written_model_is_converged():
    """Its error is far below what the comparisons above assert: LSODA (odeint) and DOP853
    (solve_ivp), both at rtol 1e-10, agree on the A3 ramp."""
    values = ("9 MPa", "3 MPa", "400 Hz")
    p, _, lsoda = cylinder_model.run(FIG11, overrides(*values, "ramp"))
    _, _, dop = cylinder_model.run(FIG11, overrides(*values, "ramp"), method="DOP853")
    err = np.max(np.abs(lsoda["x"] - dop["x"]))
    print(f"\nA3 ramp: max |x_p,LSODA - x_p,DOP853| = {err:.3g} m")
    assert err < 2e-12  # measured 3.5e-13 m
    assert np.max(np.abs(lsoda["p1"] - dop["p1"])) < 1e-3 * p.ps  # the pressure too


def test_end_stops_push_only():
    p = cylinder_model.Params()
    assert cylinder_model.stop_force(0.0, 1.0, p) == 0.0  # free stroke
    assert cylinder_model.stop_force(p.x_lo - 1e-6, 0.0, p) == pytest.approx(p.k_stop * 1e-6)
    assert cylinder_model.stop_force(p.stroke + 1e-6, 0.0, p) == pytest.approx(-p.k_stop * 1e-6)
    # leaving a stop fast: the damper would pull, the contact does not
    assert cylinder_model.stop_force(p.x_lo - 1e-9, 1.0, p) == 0.0
    assert cylinder_model.stop_force(p.stroke + 1e-9, -1.0, p) == 0.0
