"""Parameter branches of the supply blocks: the fixed displacement pump PU001 and the relief
valve RV000 (issue 10's shared supply), each against a closed form.

PU001: the flow ``eta_v Dp n / (2 pi)`` with the units a diagram writes (``cm**3/rev``, ``rpm``),
the torque's pumping and motoring branches, the shaft power; a pump filling a closed chamber
(pressure linear in time).  RV000: both laws at known pressures (closed, the opening cubics,
the linear and square-root laws), value and slope continuity at both ends of the opening
band, the back pressure, no reverse flow; a pump against a relief valve settling to
``p_crack + q / grad`` (linear law: exponentially, time constant ``V / (beta grad)``) and to
``p_crack + q^2 / (grad^2 dp_nom)`` (quadratic law).  Tolerances ~10x the measured error,
written beside them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_block_branches_hydraulic import BETA, out, run

# ---- PU001 --------------------------------------------------------------------------------------


@pytest.mark.parametrize("eta_v", [1.0, 0.9])
def test_pu001_flow_is_displacement_times_speed_times_efficiency(eta_v):
    """q = eta_v Dp n / (2 pi), taken out of port 1 and put into port 2, whatever the pressures
    (an ideal flow source)."""
    dp_, n = 12e-6, 2 * math.pi * 1450 / 60  # 12 cm^3/rev at 1450 rpm
    for p1, p2 in ((0.0, 0.0), (1e5, 2e7), (3e6, 1e5)):
        o = out("PU001", {"p1": p1, "p2": p2}, Dp=dp_, n=n, eta_v=eta_v)
        q = eta_v * 12e-6 * 1450 / 60
        assert o["q"] == pytest.approx(q, rel=1e-15)  # measured 0
        assert o["q2"] == -o["q1"] == o["q"]


@pytest.mark.parametrize("dp", [8e6, -2e6])
def test_pu001_torque_pumping_and_motoring(dp):
    """T = Dp dp / (2 pi eta_m) when pumping (dp = p2 - p1 >= 0), Dp dp eta_m / (2 pi) when
    the fluid drives the shaft; P = T n."""
    dp_, n, eta_m = 10e-6, 150.0, 0.85
    o = out("PU001", {"p1": 1e5, "p2": 1e5 + dp}, Dp=dp_, n=n, eta_m=eta_m)
    ideal = dp_ * dp / (2 * math.pi)
    torque = ideal / eta_m if dp >= 0 else ideal * eta_m
    assert o["T"] == pytest.approx(torque, rel=1e-14)  # measured 0
    assert o["P"] == pytest.approx(torque * n, rel=1e-14)
    assert abs(o["T"]) > abs(ideal) if dp >= 0 else abs(o["T"]) < abs(ideal)


def test_pu001_fills_a_closed_chamber_linearly_with_diagram_units():
    """10 cm**3 at 1500 rpm, eta_v 0.9 into a 1 L chamber: q = 0.9 * 10e-6 * 25 = 2.25e-4 m^3/s,
    p = p0 + beta q t / V0; the units of the diagram (cm**3 per revolution, rpm) are SI here."""
    tr = run(
        "  tank: {type: TK000}\n"
        "  pump: {type: PU001, params: {Dp: 10 cm**3/rev, n: 1500 rpm, eta_v: 0.9}}\n"
        "  line: {type: HV000, params: {V0: 1 L, p0: 1 MPa}}\n",
        "[tank.1 -> pump.1, pump.2 -> line.1]",
        t_end=0.02,
        dt=1e-3,
    )
    q = 0.9 * 10e-6 * 25.0
    np.testing.assert_allclose(tr["pump.q"], q, rtol=1e-14)  # measured 0
    p = 1e6 + BETA * q * tr.t / 1e-3
    np.testing.assert_allclose(tr["line.pc"], p, rtol=1e-12)  # measured 1.9e-16


# ---- RV000 --------------------------------------------------------------------------------------

P_CRACK, GRAD, DP_NOM, DP_TR = 8.5e6, 2e-10, 5e5, 2e4


def relief(p1, p2=0.0, law="linear"):
    return out(
        "RV000",
        {"p1": p1, "p2": p2},
        p_crack=P_CRACK,
        grad=GRAD,
        law=law,
        dp_nom=DP_NOM,
        dp_tr=DP_TR,
    )


@pytest.mark.parametrize("law", ["linear", "quadratic"])
def test_rv000_closed_below_cracking_and_never_backwards(law):
    for p1, p2 in ((0.0, 0.0), (P_CRACK, 0.0), (P_CRACK - 1.0, 0.0), (0.0, 2e7), (9e6, 1e6)):
        o = relief(p1, p2, law)
        assert o["q"] == o["q1"] == o["q2"] == 0.0
        assert o["x"] == p1 - p2 - P_CRACK


@pytest.mark.parametrize("x", [DP_TR, 3e4, 4e5, 2e6])
def test_rv000_linear_law_above_the_opening_band(x):
    """q = grad (dp - p_crack), measured on dp = p1 - p2 (a back pressure shifts it)."""
    for p2 in (0.0, 3e5):
        o = relief(p2 + P_CRACK + x, p2)
        assert o["q"] == pytest.approx(GRAD * x, rel=1e-14)  # measured 0
        assert o["q2"] == -o["q1"] == o["q"]


@pytest.mark.parametrize("x", [DP_TR, 3e4, DP_NOM, 2e6])
def test_rv000_quadratic_law_above_the_opening_band(x):
    """q = grad sqrt(dp_nom x): the overpressure is quadratic in the flow,
    x = q^2 / (grad^2 dp_nom); at x = dp_nom both laws pass grad dp_nom."""
    o = relief(P_CRACK + x, law="quadratic")
    assert o["q"] == pytest.approx(GRAD * math.sqrt(DP_NOM * x), rel=1e-14)  # measured 1.1e-16
    assert o["x"] == pytest.approx(o["q"] ** 2 / (GRAD**2 * DP_NOM), rel=1e-14)  # 2.2e-16
    if x == DP_NOM:
        assert o["q"] == pytest.approx(relief(P_CRACK + x)["q"], rel=1e-12)


@pytest.mark.parametrize("s", [0.1, 0.5, 0.9])
def test_rv000_opening_cubics_inside_the_band(s):
    """r1 = dp_tr (2 s^2 - s^3), r2 = sqrt(dp_tr) (2.5 s^2 - 1.5 s^3), s = x / dp_tr."""
    x = s * DP_TR
    lin, quad = relief(P_CRACK + x)["q"], relief(P_CRACK + x, law="quadratic")["q"]
    assert lin == pytest.approx(GRAD * DP_TR * (2 * s**2 - s**3), rel=1e-14)  # measured 2.2e-16
    r2 = math.sqrt(DP_TR) * (2.5 * s**2 - 1.5 * s**3)
    assert quad == pytest.approx(GRAD * math.sqrt(DP_NOM) * r2, rel=1e-14)  # measured 3.3e-16
    assert 0.0 < lin < GRAD * x  # the band opens later than the kinked law, never earlier


@pytest.mark.parametrize("law", ["linear", "quadratic"])
def test_rv000_value_and_slope_continuous_at_both_ends_of_the_band(law):
    """At x = 0 the flow leaves 0 with zero slope; at x = dp_tr the cubic meets the law with
    its slope (grad, resp. grad sqrt(dp_nom) / (2 sqrt(dp_tr))): one-sided differences."""
    h = 1e-3  # Pa; the cubic's curvature makes the one-sided slopes differ by ~h/dp_tr

    def q(x):
        return relief(P_CRACK + x, law=law)["q"]

    def slope_at(x, side):
        return (q(x + h) - q(x)) / h if side > 0 else (q(x) - q(x - h)) / h

    law_slope = GRAD if law == "linear" else GRAD * math.sqrt(DP_NOM) / (2 * math.sqrt(DP_TR))
    assert q(0.0) == 0.0 and q(1.0) < 1e-3 * GRAD  # q(1 Pa) ~ grad * 1 Pa * 1e-4
    assert slope_at(0.0, +1) == pytest.approx(0.0, abs=1e-6 * law_slope)
    lo, hi = slope_at(DP_TR, -1), slope_at(DP_TR, +1)
    assert lo == pytest.approx(law_slope, rel=4e-6)  # measured 3.6e-7 (cubic curvature)
    assert hi == pytest.approx(law_slope, rel=2e-6)  # measured 1.6e-7 (curvature above)
    assert relief(P_CRACK + DP_TR - 1e-9, law=law)["q"] == pytest.approx(q(DP_TR), rel=1e-12)


def supply_run(law: str, p0: float, t_end: float) -> tuple:
    """A 10 cm^3 / 1500 rpm pump (2.5e-4 m^3/s) into a 2 L line protected by the valve."""
    tr = run(
        "  tank: {type: TK000}\n"
        "  pump: {type: PU001, params: {Dp: 10 cm**3/rev, n: 1500 rpm}}\n"
        f"  line: {{type: HV000, params: {{V0: 2 L, p0: {p0} Pa}}}}\n"
        f"  relief: {{type: RV000, params: {{p_crack: {P_CRACK} Pa, grad: {GRAD} m**3/s/Pa,"
        f" law: {law}, dp_nom: {DP_NOM} Pa, dp_tr: {DP_TR} Pa}}}}\n",
        "[tank.1 -> pump.1, pump.2 -> line.1, line.1 -> relief.1, relief.2 -> tank.1]",
        t_end=t_end,
        dt=1e-3,
    )
    return tr, 10e-6 * 25.0


def test_rv000_linear_relief_holds_the_line_at_cracking_plus_flow_over_gradient():
    """Open from the start (p0 above the band): dp/dt = beta/V (q_p - grad (p - p_crack)),
    p = p_ss + (p0 - p_ss) exp(-t / tau), p_ss = p_crack + q_p / grad, tau = V / (beta grad)."""
    p0 = P_CRACK + 3e5
    tr, qp = supply_run("linear", p0, 0.05)
    p_ss, tau = P_CRACK + qp / GRAD, 2e-3 / (BETA * GRAD)
    assert p_ss == pytest.approx(9.75e6)
    exact = p_ss + (p0 - p_ss) * np.exp(-tr.t / tau)
    np.testing.assert_allclose(tr["line.pc"], exact, rtol=2e-9)  # measured 1.9e-10
    relieved = GRAD * (exact - P_CRACK)
    np.testing.assert_allclose(tr["relief.q"], relieved, rtol=4e-8)  # measured 3.5e-9


def test_rv000_quadratic_relief_settles_at_the_square_law_pressure():
    """p_ss = p_crack + q_p^2 / (grad^2 dp_nom), from a start below cracking (the valve opens
    through its band during the run)."""
    tr, qp = supply_run("quadratic", 8e6, 1.0)
    p_ss = P_CRACK + qp**2 / (GRAD**2 * DP_NOM)
    assert tr["line.pc"][0] == 8e6 and tr["relief.q"][0] == 0.0
    assert tr["line.pc"][-1] == pytest.approx(p_ss, rel=1e-11)  # measured 5.7e-13
    assert tr["relief.q"][-1] == pytest.approx(qp, rel=1e-11)  # measured 1.1e-12
