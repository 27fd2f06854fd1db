"""diagrams/pump_orifice.yaml, a diagram written from the docs alone (the README, ``blockflow
blocks``, ``blockflow doc``), against closed forms written from the physics:

* the pump delivers q = Dp n (10 cm^3/rev at 1500 rpm: 15 L/min; the units say per revolution);
* at steady state the orifice passes it: q = Cq A sqrt(2 p / rho), p = rho/2 (q / (Cq A))^2;
* the line's pressure settles with tau = V / (beta Kq), Kq = dq/dp = q / (2 p), the one
  eigenvalue -1/tau;
* with a smaller orifice the relief valve (linear law) takes the rest:
  q = Cq A sqrt(2 p / rho) + grad (p - p_crack), solved here by brentq.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from scipy.optimize import brentq

import blockflow
from blockflow import load_diagram
from blockflow.linearize import linearize

DIAGRAM = Path(__file__).resolve().parents[1] / "diagrams" / "pump_orifice.yaml"
RHO, CQ, V0, BETA = 850.0, 0.7, 1e-3, 1.7e9
Q = 10e-6 * 1500 / 60  # 10 cm^3/rev at 25 rev/s


def orifice_pressure(d: float) -> float:
    area = math.pi / 4 * d**2
    return RHO / 2 * (Q / (CQ * area)) ** 2


def test_the_pump_delivers_dp_n_and_the_orifice_sets_the_pressure():
    tr = blockflow.run(DIAGRAM)
    assert tr["pump.q"][-1] == pytest.approx(Q, rel=1e-12)  # measured 2.2e-16
    p = orifice_pressure(2e-3)  # 5.4925 MPa
    # measured 8.0e-9 relative after 0.5 s (19 time constants)
    assert tr["line.p"][-1] == pytest.approx(p, rel=1e-7)
    assert tr["relief.q"][-1] == 0.0  # 55 bar, below its 200 bar


def test_the_line_settles_with_v_over_beta_kq():
    p = orifice_pressure(2e-3)
    tau = V0 / (BETA * Q / (2 * p))  # 25.85 ms
    lin = linearize(load_diagram(DIAGRAM), 0.5)
    (mode,) = lin.modes
    # measured -38.688849 1/s against -1/tau = -38.688849 (4.1e-9 relative)
    assert mode.value.real == pytest.approx(-1 / tau, rel=1e-7)
    assert mode.value.imag == 0.0
    assert mode.participation == {"line.pc": 1.0}


def test_a_small_orifice_opens_the_relief_valve():
    d, p_crack, grad = 1.2e-3, 200e5, 1e-3 / 60 / 1e5  # RV000's default grad: 1 L/min/bar
    area = math.pi / 4 * d**2
    p = brentq(
        lambda x: CQ * area * math.sqrt(2 * x / RHO) + grad * (x - p_crack) - Q, p_crack, 1e9
    )
    tr = blockflow.run(DIAGRAM, {"d_or": "1.2 mm", "experiment.t_end": "1 s"})
    # measured (p = 20.458 MPa): pressure 6.8e-12, relief flow 3.0e-10, their sum 9.5e-11 relative
    assert tr["line.p"][-1] == pytest.approx(p, rel=1e-10)
    assert tr["relief.q"][-1] == pytest.approx(grad * (p - p_crack), rel=3e-9)
    assert tr["relief.q"][-1] + tr["orifice.q"][-1] == pytest.approx(Q, rel=1e-9)
