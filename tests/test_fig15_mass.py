"""diagrams/fig15_sleeve_mass.yaml: the sleeve follow-up model with a MAS011RT spool mass.

The spool (20 g) is driven from the imposed command motion x_m through a stiff, critically
damped spring-damper (causality: a mass cannot sit behind an imposed motion). Checked against
closed forms and against the ideal-spool model fig15_sleeve_followup (an independent diagram):

* statically the coupling carries no force (pressure-balanced lands, no flow force), so at the
  end of each hold the spool stands at x_m and the hold error x_m - x_p is the leakage-balance
  opening of benchmark.md;
* dynamically the spool lags the command; the difference in x_p to fig15 is small and shrinks
  with the coupling stiffness k as the integrated lag of the spool behind a velocity step V of
  the command: the spring sees x_m, the damper XVLC01's velocity lagged by tau, so for
  x_m = V t the lag e = x_m - x_s has E(s) = V (m + c tau / (1 + tau s)) / (m s^2 + c s + k)
  and int e dt = E(0) = V (m / k + 2 zeta tau sqrt(m / k)) (c = 2 zeta sqrt(k m)),
  i.e. 1/sqrt(k) once 2 zeta tau >> sqrt(m / k) (measured on the ramp: 10.5x from 1e8 to
  1e10 N/m, this formula 10.6x; 1/k would be 100x);
* the relative stops of MAS011RT (+-spool_stroke) are never touched.
"""

from __future__ import annotations

import functools
import math
from pathlib import Path

import numpy as np
import pytest

import blockflow

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
FIG15 = DIAGRAMS / "fig15_sleeve_followup.yaml"
MASS = DIAGRAMS / "fig15_sleeve_mass.yaml"
FORMS = ["ramp", "staircase"]


@functools.cache
def run(path: Path, form: str, k_couple: float | None = None, rtol: str | None = None):
    over = {"form": form}
    if k_couple is not None:
        over["k_couple"] = f"{k_couple} N/m"
    if rtol is not None:
        over["experiment.rtol"] = rtol
    d = blockflow.load_diagram(path, over)
    return blockflow.run(d), d


def hold_opening(g: dict) -> float:
    """The steady opening of benchmark.md from the diagram's globals (SI)."""
    A1 = math.pi / 4 * g["D"] ** 2
    A2 = math.pi / 4 * (g["D"] ** 2 - g["d_rod"] ** 2)
    F_load = g["pL"] * math.pi / 4 * g["dL"] ** 2
    ps, c = g["ps"], g["c"]
    p1 = (ps * A2 + F_load) / A1
    return c * math.sqrt(p1 / (ps - p1) - 1.0)


def hold_ends(tr: blockflow.Trace, g: dict) -> list[int]:
    """Index of the last sample before the retraction starts (t1) and of the last sample (t2)."""
    return [int(np.searchsorted(tr.t, g["t1"], side="left")) - 1, len(tr.t) - 1]


def max_dxp(form: str, k_couple: float | None = None, rtol: str | None = None) -> float:
    a, _ = run(FIG15, form, rtol=rtol)
    b, _ = run(MASS, form, k_couple, rtol)
    assert np.array_equal(a.t, b.t)
    assert np.max(np.abs(a["command.y"] - b["command.y"])) == 0.0  # the same input
    return float(np.max(np.abs(a["piston.x"] - b["piston.x"])))


def test_nominal_coupling_is_the_documented_one():
    g = blockflow.load_diagram(MASS).globals
    assert g["m_spool"] == pytest.approx(0.02)
    assert g["k_couple"] == pytest.approx(1e8)
    # critically damped: c = 2 sqrt(k m)
    assert g["c_couple"] == pytest.approx(2 * math.sqrt(g["k_couple"] * g["m_spool"]), rel=1e-12)


@pytest.mark.parametrize("form", FORMS)
def test_hold_error_is_the_leakage_balance_opening(form):
    tr, d = run(MASS, form)
    g = d.globals
    xv = hold_opening(g)
    assert 5e-6 < xv < 6e-6
    stroke = g["pulses"] * g["step"] * g["lead"] / (2 * math.pi)  # 240 pulses: 3 mm
    for i, xm in zip(hold_ends(tr, g), (stroke, 0.0), strict=True):
        assert tr["command.y"][i] == pytest.approx(xm, abs=1e-15)
        err = tr["command.y"][i] - tr["piston.x"][i]
        # measured over both forms and holds: 9.4e-7 relative, |v| 4.2e-8 m/s
        assert abs(err / xv - 1) < 5e-6, f"t = {tr.t[i]}: hold error {err:.6g} m vs {xv:.6g} m"
        assert abs(tr["piston.v"][i]) < 2e-7  # settled
        # statically exact: no steady force on the spool, so the spring is unloaded
        # (measured 5.2e-18 m and 1.2e-9 N, staircase extension hold)
        assert abs(tr["command.y"][i] - tr["spool.x"][i]) < 5e-17
        assert abs(tr["coupling.F1"][i]) < 1e-8  # N


def test_ramp_difference_to_fig15_shrinks_as_the_integrated_spool_lag():
    """Max |x_p(mass) - x_p(fig15)| at k and 100 k against V (m/k + 2 zeta tau sqrt(m/k))."""
    rtol = "1e-10"  # the 1e10 N/m difference (6e-10 m) well above the solver's (1e-12 m here)
    k1, k2 = 1e8, 1e10
    d1, d2 = max_dxp("ramp", k1, rtol), max_dxp("ramp", k2, rtol)
    assert d1 < 1e-8  # small: < 0.2 % of the hold opening (measured 6.0e-9 m)
    assert d2 < d1
    _, dia = run(MASS, "ramp", k1, rtol)
    g, tau = dia.globals, dia.instances["drive"].params["tau"]
    m, zeta = g["m_spool"], g["zeta_couple"]

    def lag(k):
        return m / k + 2 * zeta * tau * math.sqrt(m / k)

    predicted = lag(k1) / lag(k2)  # 10.6 (1/sqrt(k): 10, 1/k: 100)
    # measured 10.55 against 10.63: 0.75 % off
    assert d1 / d2 == pytest.approx(predicted, rel=0.03), (d1, d2, predicted)


def test_staircase_difference_to_fig15_shrinks_as_one_over_sqrt_k():
    """Every jump: the spool lags the full step for ~2 sqrt(m/k), then overshoots during the
    damper's lagged velocity pulse (tau); that doublet's moment c J tau / k ~ 1/sqrt(k)."""
    d1, d2 = max_dxp("staircase"), max_dxp("staircase", 1e10)
    assert d1 < 1e-7  # small: < 2 % of the hold opening (measured 4.2e-8 m)
    ratio = d1 / d2  # measured 9.1; 1/sqrt(k) -> 10 as sqrt(m/k) << tau, 1/k would be 100
    assert 8 < ratio < 10.5, (d1, d2)


@pytest.mark.parametrize("form", FORMS)
def test_relative_stops_are_never_reached(form):
    tr, d = run(MASS, form)
    stop = d.globals["spool_stroke"]
    spool = d.instances["spool"].params
    assert (spool["xmin"], spool["xmax"]) == (-stop, stop)
    xr = tr["spool.xr"]
    # < 0.1 mm against the 2 mm stops (measured 0.023 stop, staircase)
    assert np.max(np.abs(xr)) < 0.05 * stop
    assert np.max(np.abs(tr["spool.R"])) == 0.0  # cr = 0: R is the stop force alone
    # the wiring: the lands' opening is the spool-minus-sleeve displacement of MAS011RT
    assert np.max(np.abs(tr["pa.h"] - xr)) < 1e-15  # measured 0
    assert np.max(np.abs(tr["spool.x"] - tr["sleeve.x"] - xr)) < 1e-15  # measured 0
