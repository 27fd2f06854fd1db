"""The compiled integrator (``blockflow.compiled.rosenbrock``, RODAS4 in numba) and its LU
(``blockflow.compiled.linalg``): every result against a closed form or scipy, each tolerance
within about 10x of the error measured today (written beside it).

The model functions are numba functions with the module's signatures; a test's parameters
travel in ``modes`` (the model's discrete state), so one compiled function serves several
tests.  The integrator compiles once per machine (~15 s) and loads from numba's cache after."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from blockflow.compiled import linalg  # noqa: E402
from blockflow.compiled import rosenbrock as rb  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
jit = numba.njit

# ---------------------------------------------------------------------------------------------
# model functions


@jit(rb.REC_SIG, cache=True)
def rec_none(t, y, m, row):
    pass


@jit(rb.REC_SIG, cache=True)
def rec_modes(t, y, m, row):
    for i in range(row.shape[0]):
        row[i] = m[i]


@jit(rb.ZC_SIG, cache=True)
def zc_none(t, y, m, g):
    pass


@jit(rb.EVT_SIG, cache=True)
def evt_none(t, kind, index, y, m):
    pass


@jit(rb.RHS_SIG, cache=True)
def rhs_source(t, y, m, d):
    """y' = -k y + sin t, k = m[0]"""
    d[0] = -m[0] * y[0] + math.sin(t)


def source_exact(t, k, y0):
    b = -1.0 / (1.0 + k * k)
    return (y0 - b) * np.exp(-k * t) + (k * np.sin(t) + b * (1.0 + k * k) * np.cos(t)) / (
        1.0 + k * k
    )


@jit(rb.RHS_SIG, cache=True)
def rhs_stiff_linear(t, y, m, d):
    """eigenvalues -1 (eigenvector (1, 1)) and -1e6 (eigenvector (1, -1))"""
    a = -(1.0 + 1e6) / 2.0
    b = (1e6 - 1.0) / 2.0
    d[0] = a * y[0] + b * y[1]
    d[1] = b * y[0] + a * y[1]


@jit(rb.RHS_SIG, cache=True)
def rhs_robertson(t, y, m, d):
    d[0] = -0.04 * y[0] + 1e4 * y[1] * y[2]
    d[1] = 0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] * y[1]
    d[2] = 3e7 * y[1] * y[1]


@jit(rb.RHS_SIG, cache=True)
def rhs_oscillator(t, y, m, d):
    d[0] = y[1]
    d[1] = -y[0]


@jit(rb.RHS_SIG, cache=True)
def rhs_input(t, y, m, d):
    """y' = u = m[0]"""
    d[0] = m[0]


@jit(rb.EVT_SIG, cache=True)
def evt_input(t, kind, index, y, m):
    if kind == 0:
        if index == 0:
            m[0] = 2.0
        elif index == 1:
            m[0] = -1.0
        elif index == 2:
            m[0] *= 2.0
        elif index == 3:
            m[0] += 1.0


@jit(rb.RHS_SIG, cache=True)
def rhs_ball(t, y, m, d):
    d[0] = y[1]
    d[1] = -9.81


@jit(rb.ZC_SIG, cache=True)
def zc_ball(t, y, m, g):
    g[0] = y[0]


@jit(rb.EVT_SIG, cache=True)
def evt_ball(t, kind, index, y, m):
    if kind == 1 and index == 0:
        y[1] = -m[0] * y[1]


@jit(rb.ZC_SIG, cache=True)
def zc_flat(t, y, m, g):
    """g0 stays exactly 0; g1 is 0 up to t = 0.5 and rises after"""
    g[0] = 0.0
    g[1] = max(t - 0.5, 0.0)


@jit(rb.EVT_SIG, cache=True)
def evt_count(t, kind, index, y, m):
    """counts the state events of each function in m[index]"""
    if kind == 1:
        m[index] += 1.0


@jit(rb.ZC_SIG, cache=True)
def zc_flip(t, y, m, g):
    g[0] = -1.0
    g[1] = (t - 0.5) * m[0]


@jit(rb.EVT_SIG, cache=True)
def evt_flip(t, kind, index, y, m):
    if kind == 1:
        m[0] = -m[0]


@jit(rb.ZC_SIG, cache=True)
def zc_switch(t, y, m, g):
    g[0] = m[0] - 0.5


@jit(rb.EVT_SIG, cache=True)
def evt_switch(t, kind, index, y, m):
    if kind == 0:
        m[0] = 1.0
    else:
        y[0] = 42.0
        m[1] += 1.0
        m[2] = t


@jit(rb.RHS_SIG, cache=True)
def rhs_zero(t, y, m, d):
    d[0] = 0.0


@jit(rb.RHS_SIG, cache=True)
def rhs_blocks(t, y, m, d):
    """four stiff nonlinear 2x2 blocks: columns 0, 2, 4, 6 share no row, nor do 1, 3, 5, 7"""
    for b in range(4):
        a = 10.0 ** (b + 1)
        d[2 * b] = -a * (y[2 * b] - math.cos(t)) + y[2 * b + 1]
        d[2 * b + 1] = y[2 * b] - y[2 * b + 1] ** 3


@jit(rb.RHS_SIG, cache=True)
def rhs_nan_after_half(t, y, m, d):
    d[0] = 1.0 if t < 0.5 else math.nan


@jit(rb.RHS_SIG, cache=True)
def rhs_decay(t, y, m, d):
    d[0] = -y[0]


def run(rhs, y0, t_end, zc=zc_none, evt=evt_none, rec=rec_none, **kw):
    return rb.solve(rhs, rec, zc, evt, 0.0, t_end, y0, **kw)


# ---------------------------------------------------------------------------------------------
# linear algebra


@pytest.mark.parametrize("n", [1, 2, 3, 7, 30])
def test_lu_solves_as_numpy(n):
    rng = np.random.default_rng(n)
    a = rng.standard_normal((n, n))
    if n > 1:
        a[0, 0] = 0.0  # the first pivot needs a row interchange
    b = rng.standard_normal(n)
    lu = a.copy()
    piv = np.zeros(n, np.int64)
    assert linalg.lu_factor(lu, piv) == 0
    x = b.copy()
    linalg.lu_solve(lu, piv, x)
    # measured 0 .. 3.1e-15 relative to |x| for n <= 30
    ref = np.linalg.solve(a, b)
    assert np.max(np.abs(x - ref)) <= 3e-14 * max(1.0, np.max(np.abs(ref)))


def test_lu_reports_a_singular_column():
    a = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 0.0, 1.0]])
    piv = np.zeros(3, np.int64)
    assert linalg.lu_factor(a, piv) == 2  # column 1 has no pivot left after eliminating column 0


# ---------------------------------------------------------------------------------------------
# accuracy


def test_source_term_error_shrinks_with_rtol_at_order_four():
    ts = np.linspace(0.0, 10.0, 101)
    errors, steps = [], []
    for rtol in (1e-4, 1e-6, 1e-8, 1e-10):
        r = run(rhs_source, [1.0], 10.0, modes=[1.0], rtol=rtol, atol=rtol * 1e-2, samples=ts)
        assert r["status"] == rb.OK, r["message"]
        np.testing.assert_array_equal(r["t"], ts)
        errors.append(np.max(np.abs(r["y"][:, 0] - source_exact(ts, 1.0, 1.0))))
        steps.append(r["stats"]["steps"])
    print("errors", errors, "steps", steps)
    # measured max errors 4.0e-5, 4.1e-7, 2.8e-9, 2.8e-11 (error ~ rtol; steps 46, 144, 449, 1415)
    for rtol, err in zip((1e-4, 1e-6, 1e-8, 1e-10), errors, strict=True):
        assert err < 10 * rtol
    # steps grow by 100^(1/4) = 3.16 per factor 100 in rtol: the order is 4 (measured 3.1, 3.1)
    assert 2.6 < steps[2] / steps[1] < 3.8
    assert 2.6 < steps[3] / steps[2] < 3.8
    # and the error itself falls with rtol (measured ratios 99, 145, 101)
    assert errors[0] > 20 * errors[1] > 400 * errors[2] > 8000 * errors[3]


def test_stiff_linear_system_against_its_exponential():
    ts = np.concatenate(([0.0, 1e-7, 1e-6, 3e-6, 1e-5], np.linspace(0.1, 10.0, 100)))
    r = run(rhs_stiff_linear, [1.0, 0.0], 10.0, rtol=1e-8, atol=1e-12, samples=ts)
    assert r["status"] == rb.OK
    fast = 0.5 * np.exp(-1e6 * ts)
    slow = 0.5 * np.exp(-ts)
    exact = np.column_stack((slow + fast, slow - fast))
    err = np.max(np.abs(r["y"] - exact))
    print("stiff linear", err, r["stats"])
    assert err < 1e-8  # measured 1.2e-9
    # a stiff method: the step follows the slow mode once the fast one has died out (measured
    # 423 steps over 10 s, 1e7 time constants of the fast mode). Forward differences
    # (jac_fd=1) take 4319 steps: their Jacobian's rounding error, ~sqrt(eps) |J| = 0.015,
    # perturbs the slow eigenvalue -1, and a Rosenbrock method's accuracy rests on J
    assert r["stats"]["steps"] < 600
    fwd = run(rhs_stiff_linear, [1.0, 0.0], 10.0, rtol=1e-8, atol=1e-12, samples=ts, jac_fd=1)
    assert fwd["stats"]["steps"] > 5 * r["stats"]["steps"]


@pytest.fixture(scope="module")
def robertson_reference():
    from scipy.integrate import solve_ivp

    def f(t, y):
        return [
            -0.04 * y[0] + 1e4 * y[1] * y[2],
            0.04 * y[0] - 1e4 * y[1] * y[2] - 3e7 * y[1] ** 2,
            3e7 * y[1] ** 2,
        ]

    def jac(t, y):
        return [
            [-0.04, 1e4 * y[2], 1e4 * y[1]],
            [0.04, -1e4 * y[2] - 6e7 * y[1], -1e4 * y[1]],
            [0.0, 6e7 * y[1], 0.0],
        ]

    ts = np.concatenate(([0.0], np.logspace(-5, 5, 41)))
    sol = solve_ivp(f, (0.0, 1e5), [1.0, 0.0, 0.0], "Radau", ts, rtol=1e-12, atol=1e-20, jac=jac)
    assert sol.success
    return ts, sol.y.T


def test_robertson_against_radau(robertson_reference):
    ts, ref = robertson_reference
    r = run(rhs_robertson, [1.0, 0.0, 0.0], 1e5, rtol=1e-6, atol=[1e-10, 1e-14, 1e-10], samples=ts)
    assert r["status"] == rb.OK
    scale = np.max(np.abs(ref), axis=0)
    rel = np.max(np.abs(r["y"] - ref), axis=0) / scale
    print("robertson rtol 1e-6: max error / max |y|", rel, r["stats"])
    # measured 1.4e-7, 1.2e-6, 1.4e-7 (relative to each component's largest value)
    assert np.all(rel < 1e-5)
    # measured: 206 steps, 2679 rhs calls (central-difference Jacobian columns included: 1236;
    # with forward differences 2061). scipy at rtol 1e-6, same atol, same samples: Radau 1834 rhs
    # + 107 FD Jacobians x 3 = 2155, errors 1.7e-8, 1.0e-7, 1.8e-8; BDF 1089 + 12 x 3, errors
    # 3.3e-7, 2.1e-6, 3.3e-7; LSODA (solve_ivp) 1369 rhs with its FD Jacobians (120 of them),
    # odeint 599 steps, 1215 rhs + 103 Jacobians, errors 3.2e-7, 4.0e-7, 3.3e-7
    assert r["stats"]["steps"] < 300
    assert r["stats"]["rhs_evaluations"] < 4000
    r9 = run(rhs_robertson, [1.0, 0.0, 0.0], 1e5, rtol=1e-9, atol=[1e-13, 1e-17, 1e-13], samples=ts)
    rel9 = np.max(np.abs(r9["y"] - ref), axis=0) / scale
    print("robertson rtol 1e-9:", rel9, r9["stats"])
    assert np.all(rel9 < 1e-8)  # measured 2.2e-10, 3.4e-9, 2.3e-10 (2582 steps)


def test_dense_output_of_the_harmonic_oscillator():
    ts = np.linspace(0.0, 20.0, 4001)
    r = run(rhs_oscillator, [1.0, 0.0], 20.0, rtol=1e-8, atol=1e-10, samples=ts)
    assert r["status"] == rb.OK
    err = np.max(np.abs(r["y"] - np.column_stack((np.cos(ts), -np.sin(ts)))))
    print("oscillator", err, r["stats"])
    # measured 2.0e-8 on the 5 ms grid, 581 steps: 7 samples per step from the dense output
    assert err < 1e-7
    assert r["stats"]["steps"] * 5 < ts.size  # most samples come from the dense output


# ---------------------------------------------------------------------------------------------
# time events


def input_exact(t):
    """u = 1, then 2 at 0.3, then (2 * 2) + 1 = 5 at 0.5 (ids 2 then 3), then -1 at 0.7"""
    return np.piecewise(
        t,
        [t < 0.3, (t >= 0.3) & (t < 0.5), (t >= 0.5) & (t < 0.7), t >= 0.7],
        [
            lambda s: s,
            lambda s: 0.3 + 2.0 * (s - 0.3),
            lambda s: 0.7 + 5.0 * (s - 0.5),
            lambda s: 1.7 - (s - 0.7),
        ],
    )


def test_time_events_piecewise_linear_with_duplicates_at_one_instant():
    te_times = [0.3, 0.5, 0.5, 0.7]
    te_ids = [0, 2, 3, 1]
    ts = np.union1d(np.linspace(0.0, 1.0, 21), te_times)
    r = run(
        rhs_input, [0.0], 1.0, evt=evt_input, rec=rec_modes, modes=[1.0], n_rec=1,
        te_times=te_times, te_ids=te_ids, samples=ts, rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    np.testing.assert_array_equal(r["t"], ts)
    # y' = const: exact up to rounding (measured 2.2e-16)
    np.testing.assert_allclose(r["y"][:, 0], input_exact(ts), rtol=0, atol=1e-14)
    u = dict(zip(r["t"], r["v"][:, 0], strict=True))
    # a sample at an event instant is recorded after its events (right-continuous)
    assert u[0.3] == 2.0 and u[0.5] == 5.0 and u[0.7] == -1.0  # 5 = 2 * 2 + 1: table order
    assert u[0.25] == 1.0 and u[0.45] == 2.0 and u[1.0] == -1.0
    assert r["stats"]["time_events"] == 4
    assert r["modes"][0] == -1.0


def test_time_event_at_t_end_and_at_t0_come_before_their_samples():
    r = run(
        rhs_input, [0.0], 1.0, evt=evt_input, rec=rec_modes, modes=[1.0], n_rec=1,
        te_times=[0.0, 1.0], te_ids=[3, 3], rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    np.testing.assert_array_equal(r["t"], [0.0, 1.0])
    np.testing.assert_array_equal(r["v"][:, 0], [2.0, 3.0])  # 1 + 1 at t0, + 1 at t_end
    assert r["y"][-1, 0] == pytest.approx(2.0, abs=1e-14)  # u = 2 on [0, 1]


def test_a_segment_of_one_ulp_is_one_euler_step():
    t1 = 0.4
    t2 = float(np.nextafter(t1, 1.0))
    r = run(
        rhs_input, [0.0], 1.0, evt=evt_input, rec=rec_modes, modes=[1.0], n_rec=1,
        te_times=[t1, t2], te_ids=[3, 3], rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    np.testing.assert_array_equal(r["t"], [0.0, t1, t2, 1.0])
    np.testing.assert_array_equal(r["v"][:, 0], [1.0, 2.0, 3.0, 3.0])
    # y = t up to 0.4, then slope 3 (the 1-ulp segment at slope 2 is below rounding)
    np.testing.assert_allclose(r["y"][:, 0], [0.0, 0.4, 0.4, 0.4 + 3 * 0.6], rtol=0, atol=1e-14)
    ref = run(
        rhs_input, [0.0], 1.0, evt=evt_input, modes=[1.0], te_times=[t1], te_ids=[3],
        rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["stats"]["steps"] == ref["stats"]["steps"] + 1  # the Euler step
    assert r["stats"]["rhs_evaluations"] == ref["stats"]["rhs_evaluations"] + 1


# ---------------------------------------------------------------------------------------------
# state events


def bounce_times(h0, e, g, t_end):
    t1 = math.sqrt(2 * h0 / g)
    v1 = g * t1
    times, t, k = [], t1, 0
    while t < t_end:
        times.append(t)
        k += 1
        t += 2 * v1 * e**k / g
    return np.array(times), v1


def test_bouncing_ball_event_times():
    ts = np.linspace(0.0, 3.0, 31)
    r = run(
        rhs_ball, [1.0, 0.0], 3.0, zc=zc_ball, evt=evt_ball, modes=[0.8], directions=[-1],
        samples=ts, rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    exact, v1 = bounce_times(1.0, 0.8, 9.81, 3.0)
    is_event = ~np.isin(r["t"], ts)
    t_ev = r["t"][is_event]
    assert len(t_ev) == len(exact) == r["stats"]["state_events"] == 6
    print("bounce times error", np.max(np.abs(t_ev - exact)))
    # measured 8.9e-16 s: the flight is a parabola, which RODAS4 and its dense output carry exactly
    np.testing.assert_allclose(t_ev, exact, rtol=0, atol=1e-13)
    # each event row is recorded after the event: rising at 0.8^k v1
    np.testing.assert_allclose(r["y"][is_event, 1], v1 * 0.8 ** np.arange(1, 7), rtol=1e-12)
    assert np.all(np.diff(r["t"]) >= 0.0)  # rows in time order
    np.testing.assert_array_equal(r["t"][~is_event], ts)


def test_direction_filters_the_crossings():
    ts = np.linspace(0.0, 1.0, 11)
    rising_only = run(
        rhs_ball, [1.0, 0.0], 1.0, zc=zc_ball, evt=evt_ball, modes=[0.8], directions=[1],
        samples=ts, rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    assert rising_only["stats"]["state_events"] == 0  # falls through the floor
    np.testing.assert_allclose(rising_only["y"][:, 0], 1.0 - 9.81 / 2 * ts**2, atol=1e-12)
    falling = run(
        rhs_ball, [1.0, 0.0], 1.0, zc=zc_ball, evt=evt_ball, modes=[0.8], directions=[-1],
        samples=ts, rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    assert falling["stats"]["state_events"] == 1  # at 0.4515 s (the next one at 1.174 s)


def test_a_function_resting_at_zero_does_not_fire():
    r = run(
        rhs_zero, [0.0], 1.0, zc=zc_flat, evt=evt_count, modes=[0.0, 0.0], directions=[0, 0],
        rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    # g0 == 0 throughout: never; g1 leaves zero upwards at t = 0.5: once, there
    np.testing.assert_array_equal(r["modes"], [0.0, 1.0])
    t_ev = r["t"][(r["t"] > 0.0) & (r["t"] < 1.0)]
    assert t_ev.size == 1
    assert 0.5 < t_ev[0] <= 0.5 + 4 * np.spacing(0.5)  # the first point on the crossed side


def test_chattering_names_the_function():
    r = run(
        rhs_zero, [0.0], 1.0, zc=zc_flip, evt=evt_flip, modes=[1.0], directions=[0, 0],
        rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.CHATTERING
    assert r["stats"]["zc_index"] == 1
    assert r["stats"]["state_events"] == rb.MAX_EVENTS_AT_ONE_INSTANT
    assert r["t_fail"] == pytest.approx(0.5, abs=1e-15)
    assert "function 1" in r["message"]


def test_a_time_event_that_moves_g_across_zero_fires_the_state_event():
    ts = [0.0, 0.2, 0.3, 0.5]
    r = run(
        rhs_zero, [0.0], 0.5, zc=zc_switch, evt=evt_switch, rec=rec_modes, modes=[0.0, 0.0, 0.0],
        n_rec=2, directions=[1], te_times=[0.3], samples=ts, rtol=1e-8, atol=1e-12,
    )  # fmt: skip
    assert r["status"] == rb.OK
    assert r["stats"]["time_events"] == 1 and r["stats"]["state_events"] == 1
    assert r["modes"][2] == 0.3  # the state event at the time event's instant
    # rows: 0, 0.2, the state event's row at 0.3, the sample at 0.3 (after both), 0.5
    np.testing.assert_array_equal(r["t"], [0.0, 0.2, 0.3, 0.3, 0.5])
    np.testing.assert_array_equal(r["y"][:, 0], [0.0, 0.0, 42.0, 42.0, 42.0])
    np.testing.assert_array_equal(r["v"][:, 1], [0.0, 0.0, 1.0, 1.0, 1.0])


def test_buffer_full_reruns_with_more_rows():
    ts = np.linspace(0.0, 3.0, 4)
    r = run(
        rhs_ball, [1.0, 0.0], 3.0, zc=zc_ball, evt=evt_ball, modes=[0.8], directions=[-1],
        samples=ts, rtol=1e-10, atol=1e-12, max_state_events=0,
    )  # fmt: skip
    assert r["status"] == rb.OK and r["runs"] == 2
    assert r["t"].size == 4 + 6
    # the compiled call itself says so
    n = 2
    cap = 5
    args = (
        rhs_ball, rec_none, zc_ball, evt_ball, 0.0, 3.0, np.array([1.0, 0.0]), np.array([0.8]),
        1e-10, np.full(n, 1e-12), 0.0, 0.0, np.arange(n), *rb.csc_pattern(None, n), 2,
        np.array([-1]), np.zeros(0), np.zeros(0, np.int64), ts, np.zeros(cap),
        np.zeros((cap, n)), np.zeros((cap, 0)), np.zeros(n), np.zeros(rb.N_INFO),
        np.zeros(rb.N_STATS, np.int64), *rb.DENSE_PLAN, *rb.NO_CHAIN,
    )  # fmt: skip
    assert rb.integrate(*args) == rb.BUFFER_FULL
    assert args[-12][rb.ST_ROWS] == cap


# ---------------------------------------------------------------------------------------------
# the Jacobian


def test_grouped_jacobian_same_solution_fewer_rhs_calls():
    n = 8
    block = np.kron(np.eye(4, dtype=bool), np.ones((2, 2), dtype=bool))
    ts = np.linspace(0.0, 2.0, 21)
    y0 = np.linspace(0.1, 0.8, n)
    kw = dict(rtol=1e-7, atol=1e-10, samples=ts)
    dense = run(rhs_blocks, y0, 2.0, **kw)
    pattern = run(rhs_blocks, y0, 2.0, jac_pattern=block, **kw)
    grouped = run(rhs_blocks, y0, 2.0, jac_pattern=block, groups=[0, 1] * 4, **kw)
    for r in (dense, pattern, grouped):
        assert r["status"] == rb.OK
    # the rows of a block depend on its own columns only: the same Jacobian to the bit
    np.testing.assert_array_equal(grouped["y"], dense["y"])
    np.testing.assert_array_equal(pattern["y"], dense["y"])
    sd, sg = dense["stats"], grouped["stats"]
    assert sd["jacobians"] == sg["jacobians"] and sd["steps"] == sg["steps"]
    # 8 columns -> 2 groups: 6 columns fewer per Jacobian, 2 rhs calls each (central
    # differences): measured 9096 vs 4356 calls
    assert sd["rhs_evaluations"] - sg["rhs_evaluations"] == 2 * 6 * sg["jacobians"]
    fwd = run(rhs_blocks, y0, 2.0, jac_pattern=block, groups=[0, 1] * 4, jac_fd=1, **kw)
    fwd_dense = run(rhs_blocks, y0, 2.0, jac_fd=1, **kw)
    np.testing.assert_array_equal(fwd["y"], fwd_dense["y"])
    assert (
        fwd_dense["stats"]["rhs_evaluations"] - fwd["stats"]["rhs_evaluations"]
        == 6 * fwd["stats"]["jacobians"]
    )
    np.testing.assert_array_equal(rb.column_groups(*rb.csc_pattern(block, n), n), [0, 1] * 4)
    # the solution itself, against scipy's Radau at rtol 1e-12
    from scipy.integrate import solve_ivp

    def f(t, y):
        d = np.empty(n)
        rhs_blocks.py_func(t, y, np.zeros(0), d)
        return d

    ref = solve_ivp(f, (0.0, 2.0), y0, "Radau", ts, rtol=1e-12, atol=1e-14).y.T
    err = np.max(np.abs(grouped["y"] - ref))
    print("blocks", err, sd["rhs_evaluations"], sg["rhs_evaluations"])
    assert err < 1e-6  # measured 1.4e-7


def test_overlapping_groups_are_refused():
    r = run(rhs_blocks, np.ones(8), 1.0, groups=[0, 1] * 4)  # with the full pattern
    assert r["status"] == rb.BAD_INPUT
    assert "share a row" in r["message"]


def test_rhs_counts_add_up():
    r = run(rhs_decay, [1.0], 5.0, rtol=1e-6, atol=1e-9)
    s = r["stats"]
    # per step: f, df/dt, one Jacobian column (2 calls: central differences); per attempt:
    # 5 stages; once: Hairer's h0 probe
    assert s["rhs_evaluations"] == s["steps"] * 4 + 5 * (s["steps"] + s["rejected"]) + 1
    assert s["lu_factorisations"] == s["steps"] + s["rejected"]
    assert s["jacobians"] == s["steps"]
    assert r["y"][-1, 0] == pytest.approx(math.exp(-5.0), rel=1e-5)  # measured 2e-7


# ---------------------------------------------------------------------------------------------
# failures


def test_non_finite_rhs_status_with_its_time():
    r = run(rhs_nan_after_half, [0.0], 1.0, samples=[0.0, 0.25, 1.0], rtol=1e-8, atol=1e-12)
    assert r["status"] == rb.NON_FINITE
    assert r["t_fail"] == pytest.approx(0.5, abs=1e-7)  # measured 0.5 + 1.2e-8 (a df/dt probe)
    d = np.zeros(1)
    rhs_nan_after_half.py_func(r["t_fail"], r["y_fail"], np.zeros(0), d)
    assert not np.isfinite(d[0])  # Python re-evaluates the failing point and sees the NaN
    np.testing.assert_array_equal(r["t"], [0.0, 0.25])  # the samples before it were recorded


def test_stuck_status_with_a_tiny_h_max():
    r = run(rhs_decay, [1.0], 1.0, h_max=1e-6, rtol=1e-6, atol=1e-9)
    assert r["status"] == rb.STUCK
    assert r["t_fail"] == pytest.approx(0.1, rel=1e-3)  # 100000 steps of 1 us
    assert r["y_fail"][0] == pytest.approx(math.exp(-r["t_fail"]), rel=1e-6)
    assert "stuck" in r["message"]


def test_bad_input_is_refused_not_crashed():
    r = run(rhs_decay, [1.0], 1.0, atol=-1.0)
    assert r["status"] == rb.BAD_INPUT and "atol" in r["message"]
    r = run(rhs_decay, [1.0], 1.0, samples=[0.0, 2.0])
    assert r["status"] == rb.BAD_INPUT and "samples" in r["message"]


# ---------------------------------------------------------------------------------------------
# the on-disk cache

CACHE_SCRIPT = textwrap.dedent(
    """\
    import json, sys, time
    CACHE_MODEL = sys.argv[1] == "cache"
    t0 = time.perf_counter()
    from blockflow.compiled import rosenbrock as rb
    import numba
    t_import = time.perf_counter() - t0

    @numba.njit(rb.RHS_SIG, cache=CACHE_MODEL)
    def rhs(t, y, m, d):
        d[0] = -y[0]

    @numba.njit(rb.REC_SIG, cache=CACHE_MODEL)
    def rec(t, y, m, row):
        pass

    @numba.njit(rb.ZC_SIG, cache=CACHE_MODEL)
    def zc(t, y, m, g):
        pass

    @numba.njit(rb.EVT_SIG, cache=CACHE_MODEL)
    def evt(t, kind, index, y, m):
        pass

    t1 = time.perf_counter()
    r = rb.solve(rhs, rec, zc, evt, 0.0, 1.0, [1.0], rtol=1e-8, atol=1e-12)
    t_call = time.perf_counter() - t1
    print(json.dumps({"import": t_import, "call": t_call, "y": r["y"][-1, 0]}))
    """
)


def _run_cache_script(script: Path, cache: Path | None, model: str = "cache") -> dict:
    """Run the script in a fresh process: with ``cache``, numba's cache in a new folder
    (``BLOCKFLOW_CACHE_DIR``), else this process's (``NUMBA_CACHE_DIR`` inherited)."""
    env = dict(os.environ)
    if cache is not None:
        env.pop("NUMBA_CACHE_DIR", None)
        env["BLOCKFLOW_CACHE_DIR"] = str(cache)
    out = subprocess.run(
        [sys.executable, str(script), model], env=env, cwd=ROOT, capture_output=True,
        text=True, timeout=300,
    )  # fmt: skip
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_second_process_loads_the_integrator_from_the_cache(tmp_path):
    script = tmp_path / "tiny_solve.py"
    script.write_text(CACHE_SCRIPT)
    cache = tmp_path / "cache"
    first = _run_cache_script(script, cache)  # compiles everything (~15 s)
    files = sorted(p.name for p in (cache / "numba").rglob("*.nbi"))
    second = _run_cache_script(script, cache)
    print("first", first, "second", second)
    assert files and files == sorted(p.name for p in (cache / "numba").rglob("*.nbi"))
    assert second["call"] < 0.3  # measured 2 ms (first process: the same, compiled at import)
    assert second["import"] < 0.5 * first["import"]  # measured 0.8 s vs 15 s
    assert second["y"] == first["y"] == pytest.approx(math.exp(-1.0), rel=1e-7)


def test_a_new_process_reuses_this_processs_cache(tmp_path):
    # this process compiled or loaded the integrator into numba's cache at import: a fresh
    # process pointed at the same cache loads it (the slow test above starts from an empty one)
    script = tmp_path / "tiny_solve.py"
    script.write_text(CACHE_SCRIPT)
    # (the model functions are not cached here: a new file each run, no litter in the cache)
    r = _run_cache_script(script, None, model="no-cache")
    print("fresh process", r)
    assert r["call"] < 0.3  # measured 2 ms
    assert r["import"] < 8.0  # measured 0.8 s (numba's own import 0.6 s); compiling: ~15 s
    assert r["y"] == pytest.approx(math.exp(-1.0), rel=1e-7)
