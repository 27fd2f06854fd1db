"""The detailed screw-feedback model (diagrams/detailed_screw_feedback.yaml) against closed forms.

The spool is the screw of the feedback pair, its nut rides on the piston, so the valve opening is
``x_v = x_r - x_p - d`` (``x_r = lead theta_r / 2 pi`` of the rotor, ``d`` the deflection of the
pair).  Every expected value below is derived from the model's physics, not from a run:

* hold (piston and spool at rest): the opening is the leakage-balance opening of benchmark.md,
  ``(x_v^2 + c^2)/c^2 = p1/(ps - p1)``; the two edges' steady jet forces leave a net force
  ``Fn = 2 Cd cos(jet) (A_AT p1 - A_PA (ps - p1))`` on the spool (towards +x_v: the A->T
  leakage sees the larger pressure drop), which the thread holds on its - flank:
  ``d = -bl/2 - Fn/k``; the rotor holds the thread's torque ``T = r (-Fn)`` (the model's
  blend at w = 0 is lossless) with a lag ``e = asin(Nr T / k_m) / Nr``, ``x_m - x_r = r e``; the
  thread's reaction on the piston moves the balance pressure to ``p1 = p_bal + Fn / A1``.  So the
  hold error is ``x_m - x_p = x_v(p1) - bl/2 - Fn/k + r e`` at both holds (the same flank).
* steady ramp (the middle of each move, ramp form): the piston moves at ``V = lead f step / 2pi``;
  the opening passes ``A1 V`` with ``p1 = (ps A2 + F_load + b V - F)/A1``; the spool is at rest,
  so the thread carries the jet forces ``F = F_PA - F_AT`` (on its + flank extending, - flank
  retracting), and the rotor lags by ``e = asin(Nr ((b_r + c_m) W + r F / eta_d) / k_m) / Nr``.
  fig11 (x_v = x_m - x_p, the same plant, no screw) then leads the detailed model by
  ``x_p,fig11 - x_p,detailed = r e + d + x_v,detailed - x_v,fig11``.

Tolerances relative, one per quantity (``TOL``), each 3-8x what it measures today over both
forms and both holds (ramp: both moves): the solver's noise floor at the holds is about 2e-11 m
on the spool and piston positions (rtol 1e-8 times their 1 mm nominal scale; it keeps the 578 Hz
hydraulic mode alive at that level), a few 1e-6 of the ~4.6 um error and ~1e-5 of the thread
force; the slowest hold transient (the hydraulic mode with the thread engaged, decaying ~10x per
20 ms) is gone long before t1.
The whole model runs in about 1 s (ramp) and 5 s (staircase), so these tests are not slow.

"""

from __future__ import annotations

import functools
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

import blockflow

ROOT = Path(__file__).resolve().parents[1]
DETAILED = ROOT / "diagrams" / "detailed_screw_feedback.yaml"
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"
RHO = 850.0  # kg/m^3, the diagrams' fluid density (checked below)
# relative tolerances (module docstring), the measured worst case beside each
TOL = {
    "hold error": 1e-5,  # measured 2.4e-6 (ramp)
    "hold xv": 1e-5,  # measured 2.0e-6
    "hold d": 1e-6,  # measured 1.8e-7
    "hold F": 5e-5,  # measured 1.3e-5
    "hold e": 1e-5,  # measured 1.4e-6
    "hold p1": 0.01,  # of the shift Fn/A1 ~ 15 Pa; measured 2.8e-3 (staircase)
    "ramp gap": 1e-5,  # measured 3.2e-6 (retraction)
    "ramp F": 1e-5,  # measured 1.1e-6
    "ramp e": 1e-8,  # measured 2.0e-9
    "ramp xv": 5e-6,  # measured 6.2e-7
}


def _fluid_density_is_rho(path: Path) -> bool:
    return yaml.safe_load(path.read_text())["fluid"]["density"] == "850 kg/m^3"


@functools.cache
def _runs(form: str):
    """(detailed trace, its wall time, fig11 trace, its wall time): compile + solve, in turn."""
    out = []
    for path in (DETAILED, FIG11):
        start = time.perf_counter()
        tr = blockflow.run(path, {"form": form})
        out += [tr, time.perf_counter() - start]
    return tuple(out)


@pytest.fixture(scope="module", params=["ramp", "staircase"])
def runs(request):
    return request.param, _runs(request.param)


# ---- closed forms -----------------------------------------------------------------------------
def _geometry(p):
    w = math.pi * p["d_spool"]
    r = p["lead"] / (2 * math.pi)
    tan_lead = p["lead"] / (math.pi * p["dm_screw"])
    lam = math.atan(tan_lead)
    phi = math.atan(p["mu_screw"] / math.cos(p["flank"]))
    eta_d = tan_lead / math.tan(lam + phi)
    eta_b = math.tan(lam - phi) / tan_lead
    return w, r, eta_d, eta_b


def _q(area, dp, p):
    """Turbulent orifice flow of benchmark.md (every dp here is far above dp_tr)."""
    assert abs(dp) > p["dp_tr"]
    return p["Cd"] * area * math.sqrt(2 * abs(dp) / RHO) * math.copysign(1.0, dp)


def _lag(torque, p):
    """Rotor lag behind the command with the sine law: (k/Nr) sin(Nr e) = torque."""
    return math.asin(p["Nr"] * torque / p["k_motor"]) / p["Nr"]


def hold_prediction(p) -> dict:
    """Opening, thread force, deflection, rotor lag and error x_m - x_p at a hold."""
    w, r, eta_d, eta_b = _geometry(p)
    c, ps, cj = p["c"], p["ps"], math.cos(p["jet"])
    p1 = p["p_bal"]
    for _ in range(5):  # p1 <- the thread's reaction on the piston (converges at once)
        xv = c * math.sqrt(p1 / (ps - p1) - 1.0)
        a_pa, a_at = w * math.hypot(xv, c), w * c
        fn = 2 * p["Cd"] * cj * (a_at * p1 - a_pa * (ps - p1))
        p1 = p["p_bal"] + fn / p["A1"]
    force = -fn
    d = -p["backlash"] / 2 + force / p["k_screw"]
    e = _lag(r * force, p)  # SCREW0's blend passes the torque r F unchanged at w = 0
    return {"xv": xv, "F": force, "d": d, "e": e, "p1": p1, "error": xv + d + r * e}


def _steady_opening(V, force, p) -> tuple[float, float]:
    """Opening x_v and cap pressure of a steady move at piston speed V with a thread force
    ``force`` on the piston (pushing +x_p): q_PA - q_AT = A1 V."""
    w, c, ps = math.pi * p["d_spool"], p["c"], p["ps"]
    p1 = (ps * p["A2"] + p["F_load"] + p["b"] * V - force) / p["A1"]
    if V > 0:  # P->A open: w sqrt(x^2 + c^2) = (A1 V + q_AT(c)) / (Cd sqrt(2 (ps - p1)/rho))
        a = (p["A1"] * V + _q(w * c, p1, p)) / _q(1.0, ps - p1, p)
        return math.sqrt((a / w) ** 2 - c * c), p1
    a = (-p["A1"] * V + _q(w * c, ps - p1, p)) / _q(1.0, p1, p)  # A->T open
    return -math.sqrt((a / w) ** 2 - c * c), p1


def ramp_prediction(p, sign: int) -> dict:
    """Steady move (sign +1 extending, -1 retracting): the detailed model's opening, thread
    force, deflection and rotor lag, fig11's opening, and x_p,fig11 - x_p,detailed."""
    w, r, eta_d, _ = _geometry(p)
    c, ps, cj = p["c"], p["ps"], math.cos(p["jet"])
    W = sign * p["f"] * p["step"]
    V = r * W
    force = 0.0
    for _ in range(20):  # fixed point: the thread force shifts p1 by F/A1 (~1e-4 of ps - p1)
        xv, p1 = _steady_opening(V, force, p)
        a_pa, a_at = w * math.hypot(max(xv, 0.0), c), w * math.hypot(min(xv, 0.0), c)
        force = 2 * p["Cd"] * cj * (a_pa * (ps - p1) - a_at * p1)
    xv_fig11, _ = _steady_opening(V, 0.0, p)
    d = sign * p["backlash"] / 2 + force / p["k_screw"]
    e = _lag((p["b_rotor"] + p["c_motor"]) * W + r * force / eta_d, p)
    return {"xv": xv, "F": force, "d": d, "e": e, "p1": p1, "gap": r * e + d + xv - xv_fig11}


# ---- tests ------------------------------------------------------------------------------------
def test_the_closed_forms_use_the_diagrams_fluid():
    assert _fluid_density_is_rho(DETAILED) and _fluid_density_is_rho(FIG11)


def test_piston_follows_and_holds_at_the_leakage_balance_plus_the_screw_offsets(runs):
    form, (tr, _, _, _) = runs
    p = tr.parameters
    assert p["flow_force"] == "on"
    exp = hold_prediction(p)
    err = tr["command.y"] - tr["piston.x"]
    i1 = np.searchsorted(tr.t, p["t1"]) - 1  # last sample of the extension hold
    for i in (i1, -1):
        assert abs(err[i] - exp["error"]) <= TOL["hold error"] * exp["error"], (form, err[i], exp)
        assert abs(tr["spool.x"][i] - exp["xv"]) <= TOL["hold xv"] * exp["xv"]
        assert abs(tr["screw.d"][i] - exp["d"]) <= TOL["hold d"] * abs(exp["d"])
        assert abs(tr["screw.F"][i] - exp["F"]) <= TOL["hold F"] * abs(exp["F"])
        assert abs(tr["stator.e"][i] - exp["e"]) <= TOL["hold e"] * abs(exp["e"])
        # the thread's reaction on the piston: the mean cap pressure over the last 20 ms of the
        # hold is p_bal + Fn/A1 (Fn/A1 ~ 15 Pa; the 578 Hz noise-floor ripple averages out)
        window = (tr.t > tr.t[i] - 0.02) & (tr.t <= tr.t[i])
        p_mean = float(np.mean(tr["cap.p"][window]))
        shift = abs(exp["p1"] - p["p_bal"])
        assert abs(p_mean - exp["p1"]) < TOL["hold p1"] * shift, (p_mean, exp["p1"])
    # it really moved 3 mm out and back, within the spool's stroke and without losing a step
    # (the rotor never fell behind the unstable equilibrium of the sine law, half an electrical
    # period pi/Nr; a lost step would end 2 pi/Nr off, which the lag checks above exclude too)
    x = tr["piston.x"]
    assert abs(x[i1] - 3e-3) < 10e-6 and abs(x[-1]) < 10e-6  # measured 4.6e-6 m (staircase)
    assert np.max(np.abs(tr["spool.Fstop"])) == 0.0
    assert np.max(np.abs(tr["stator.e"])) < math.pi / p["Nr"]


def test_steady_ramps_lag_fig11_by_the_rotor_lag_the_backlash_and_the_thread_compliance():
    tr, t_det, tf, t_fig = _runs("ramp")
    p = tr.parameters
    assert np.array_equal(tr.t, tf.t)
    gap = tf["piston.x"] - tr["piston.x"]
    ramp = p["pulses"] / p["f"]
    for start, sign in ((p["t0"], +1), (p["t1"], -1)):
        exp = ramp_prediction(p, sign)
        i = np.searchsorted(tr.t, start + 0.75 * ramp)  # 0.45 s into the move: steady
        assert abs(gap[i] - exp["gap"]) <= TOL["ramp gap"] * abs(exp["gap"]), (sign, gap[i], exp)
        assert abs(tr["screw.F"][i] - exp["F"]) <= TOL["ramp F"] * abs(exp["F"])
        assert abs(tr["stator.e"][i] - exp["e"]) <= TOL["ramp e"] * abs(exp["e"])
        assert abs(tr["spool.x"][i] - exp["xv"]) <= TOL["ramp xv"] * abs(exp["xv"])
    during = ((tr.t >= p["t0"]) & (tr.t <= p["t0"] + ramp)) | (
        (tr.t >= p["t1"]) & (tr.t <= p["t1"] + ramp)
    )
    print(
        f"\nramp: max |x_p,detailed - x_p,fig11| during the ramps {np.max(np.abs(gap[during])):.4g}"
        f" m, overall {np.max(np.abs(gap)):.4g} m; wall detailed/fig11 {t_det / t_fig:.3g}"
        f" ({t_det:.3g} s / {t_fig:.3g} s; solver only"
        f" {tr.stats['wall_time'] / tf.stats['wall_time']:.3g})"
    )


def test_both_forms_stay_within_the_lag_and_backlash_band_of_fig11(runs):
    """Both forms: the two models differ by a few micrometres at most (the rotor lag, the
    backlash and the thread deflection: bounded by max |r e| + bl/2 + max |F|/k plus the
    closed loop's overshoot), and both end within the leakage-balance band."""
    form, (tr, t_det, tf, t_fig) = runs
    p = tr.parameters
    r = p["lead"] / (2 * math.pi)
    gap = tf["piston.x"] - tr["piston.x"]
    shift = r * np.abs(tr["stator.e"]) + np.abs(tr["screw.d"])
    assert np.max(np.abs(gap)) <= 1.5 * np.max(shift)
    assert np.max(np.abs(gap)) >= p["backlash"] / 2  # not vacuous: the models do differ
    print(
        f"\n{form}: max |x_p,detailed - x_p,fig11| {np.max(np.abs(gap)):.4g} m;"
        f" wall detailed/fig11 {t_det / t_fig:.3g} ({t_det:.3g} s / {t_fig:.3g} s)"
    )
