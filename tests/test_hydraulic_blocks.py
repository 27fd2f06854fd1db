"""Hydraulic library: the shared orifice law and every block against closed forms, conservation
laws or the hand-written benchmark model (``tests/cylinder_model.py``; also the shared reference
``../shared/reference/digital_cylinder.py`` where present).

Integrated responses run with rtol 1e-10 and are held to a small multiple of it.
"""

from __future__ import annotations

import importlib.util
import math
from pathlib import Path

import cylinder_model
import numpy as np
import pytest
from blockflow.libraries.hydraulic._orifice import (
    flow_coefficient,
    laminar_annulus,
    orifice_flow,
    sqrt_reg,
)

import blockflow
from blockflow.registry import block_type

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
RHO, NU, BETA = 850.0, 4e-5, 1.7e9


def run(blocks: str, connections: str, t_end=0.1, dt=1e-3, rtol=1e-10, extra=""):
    text = f"""
blockflow: 1
name: hydraulic_test
fluid: {{bulk_modulus: {BETA} Pa, density: {RHO} kg/m^3, viscosity: {NU} m^2/s}}
blocks:
{blocks}
connections: {connections}
experiment: {{t_end: {t_end}, print_interval: {dt}, rtol: {rtol}{extra}}}
"""
    return blockflow.simulate(blockflow.compile_diagram(blockflow.diagram_from_text(text)))


def reference_module():
    path = SHARED / "reference" / "digital_cylinder.py"
    if not path.exists():
        pytest.skip(f"{path} not found: the check against the shared reference is skipped")
    spec = importlib.util.spec_from_file_location("digital_cylinder", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


# ---- the orifice law ----------------------------------------------------------------------
@pytest.mark.parametrize("dp_tr", [1e3, 1e4, 2.5e5])
def test_cubic_regularisation_value_and_slope_continuous_at_transition(dp_tr):
    eps = 1e-7 * dp_tr
    inside, outside = sqrt_reg(dp_tr - eps, dp_tr), sqrt_reg(dp_tr + eps, dp_tr)
    assert inside == pytest.approx(math.sqrt(dp_tr), rel=1e-6)
    assert outside == pytest.approx(math.sqrt(dp_tr), rel=1e-6)
    h = 1e-4 * dp_tr
    slope_in = (sqrt_reg(dp_tr, dp_tr) - sqrt_reg(dp_tr - h, dp_tr)) / h
    slope_out = (sqrt_reg(dp_tr + h, dp_tr) - sqrt_reg(dp_tr, dp_tr)) / h
    exact = 0.5 / math.sqrt(dp_tr)  # d sqrt(dp)/d dp at dp_tr
    assert slope_in == pytest.approx(exact, rel=1e-3)
    assert slope_out == pytest.approx(exact, rel=1e-3)
    # finite laminar-like slope at zero, odd symmetry, exact sqrt outside
    assert (sqrt_reg(1e-9 * dp_tr, dp_tr) / (1e-9 * dp_tr)) == pytest.approx(
        1.25 / math.sqrt(dp_tr), rel=1e-9
    )
    for dp in (0.3 * dp_tr, 0.9 * dp_tr, 3 * dp_tr, 1e3 * dp_tr):
        assert sqrt_reg(-dp, dp_tr) == -sqrt_reg(dp, dp_tr)
    assert sqrt_reg(7e6, dp_tr) == math.sqrt(7e6)


def test_cubic_orifice_matches_the_hand_written_model():
    p = cylinder_model.Params()
    assert (p.Cd, p.rho, p.dp_tr) == (0.7, RHO, 1e4)
    area = math.pi * 0.018 * 1e-3
    for dp in np.linspace(-2e4, 2e4, 41).tolist() + [5e6, -9e6, 1.0, 0.0]:
        mine = orifice_flow(area, dp, p.Cd, RHO, 0.0, p.dp_tr, NU, 1e-3, 100.0)
        theirs = cylinder_model.orifice(area, dp, p)
        assert mine == pytest.approx(theirs, rel=1e-14, abs=1e-30)


def test_cubic_orifice_matches_benchmark_reference():
    ref = reference_module()
    cq, area = 0.7, math.pi * 0.018 * 1e-3
    for dp in np.linspace(-2e4, 2e4, 41).tolist() + [5e6, -9e6, 1.0]:
        mine = orifice_flow(area, dp, cq, RHO, 0.0, 1e4, NU, 1e-3, 100.0)
        theirs = cq * area * math.sqrt(2.0 / RHO) * ref.sqrt_reg(dp, 1e4)
        assert mine == pytest.approx(theirs, rel=1e-14, abs=1e-30)


def test_flow_number_limits_and_smoothness():
    cq, area, d_h, lc = 0.7, 1e-6, 1e-3, 100.0
    # turbulent limit: Cq -> Cq_max (tanh(2 lambda/lc) = 1 - 2e-9 at lambda = 5 lc)
    dp_turb = 0.5 * RHO * (5 * lc * NU / d_h) ** 2
    assert flow_coefficient(dp_turb, RHO, NU, d_h, cq, lc) == pytest.approx(cq, rel=1e-8)
    big = 1e7
    q = orifice_flow(area, big, cq, RHO, 1.0, 1e4, NU, d_h, lc)
    assert q == pytest.approx(cq * area * math.sqrt(2 * big / RHO), rel=1e-12)
    # laminar limit: q -> 4 Cq A d_h dp / (nu lc rho)
    lam_slope = 4 * cq * area * d_h / (NU * lc * RHO)
    for dp in (1e-6, -1e-6, 1e-4):
        q = orifice_flow(area, dp, cq, RHO, 1.0, 1e4, NU, d_h, lc)
        assert q / dp == pytest.approx(lam_slope, rel=1e-6)
    # odd, continuous, monotonic through zero
    dps = np.linspace(-5e3, 5e3, 2001)
    qs = np.array([orifice_flow(area, x, cq, RHO, 1.0, 1e4, NU, d_h, lc) for x in dps])
    assert np.all(np.diff(qs) > 0)
    np.testing.assert_allclose(qs, -qs[::-1], rtol=0, atol=1e-30)


def test_laminar_annulus_formula():
    g = laminar_annulus(0.018, 5e-6, 2e-3, RHO * NU, 0.0)
    assert g == pytest.approx(math.pi * 0.018 * 125e-18 / (12 * RHO * NU * 2e-3), rel=1e-14)
    assert laminar_annulus(0.018, 5e-6, 2e-3, RHO * NU, 1.0) == pytest.approx(2.5 * g, rel=1e-14)


# ---- OR000 --------------------------------------------------------------------------------
def test_or000_area_and_diameter_give_the_same_flow_and_conserve_mass():
    cls = block_type("OR000")
    d = 1.2e-3
    a = math.pi / 4 * d * d
    by_area = cls.outputs(0.0, 5e6, 1e6, 0.0, a, 1.0, 0.65, 0.0, 1e4, 100.0, RHO, NU)
    by_diam = cls.outputs(0.0, 5e6, 1e6, 1.0, 1.0, d, 0.65, 0.0, 1e4, 100.0, RHO, NU)
    q = 0.65 * a * math.sqrt(2 * 4e6 / RHO)
    assert by_area[2] == pytest.approx(q, rel=1e-14)
    assert by_diam[2] == pytest.approx(q, rel=1e-14)
    for out in (by_area, by_diam):
        assert out[0] + out[1] == 0.0  # q1 = -q, q2 = q


# ---- chambers and sources -----------------------------------------------------------------
def test_chamber_fills_through_laminar_leak_exponentially():
    """dp/dt = beta/V k (ps - p): p = ps - (ps - p0) exp(-beta k t / V0)."""
    k, v0, ps, p0 = 2e-12, 1e-4, 10e6, 1e6
    tr = run(
        f"""  src: {{type: PS000, params: {{p_s: {ps}}}}}
  leak: {{type: BAL00, params: {{mode: coefficient, k: {k}}}}}
  vol: {{type: HV000, params: {{V0: {v0}, p0: {p0}}}}}""",
        "[src.p1 -> leak.p1, leak.p2 -> vol.p1]",
        t_end=0.2,
    )
    tau = v0 / (BETA * k)
    exact = ps - (ps - p0) * np.exp(-tr.t / tau)
    assert np.max(np.abs(tr["vol.p"] - exact)) < 1e-8 * ps
    np.testing.assert_allclose(tr["src.q_del"], k * (ps - tr["vol.p"]), rtol=1e-12)


def test_chamber_sums_any_number_of_connections():
    """Two sources through two leaks: p_inf = (k1 p1 + k2 p2)/(k1 + k2), rate beta (k1+k2)/V."""
    k1, k2, v0 = 1e-12, 3e-12, 2e-4
    tr = run(
        f"""  s1: {{type: PS000, params: {{p_s: 2 MPa}}}}
  s2: {{type: PS000, params: {{p_s: 10 MPa}}}}
  l1: {{type: BAL00, params: {{mode: coefficient, k: {k1}}}}}
  l2: {{type: BAL00, params: {{mode: coefficient, k: {k2}}}}}
  vol: {{type: HV000, params: {{V0: {v0}}}}}
  sense: {{type: PT000}}""",
        "[s1.p1 -> l1.p1, s2.p1 -> l2.p1, l1.p2 -> vol.p1, l2.p2 -> vol.p1, sense.p1 -> vol.p1]",
        t_end=0.3,
    )
    p_inf = (k1 * 2e6 + k2 * 10e6) / (k1 + k2)
    exact = p_inf * (1 - np.exp(-tr.t * BETA * (k1 + k2) / v0))
    assert np.max(np.abs(tr["vol.p"] - exact)) < 1e-8 * p_inf
    np.testing.assert_array_equal(tr["sense.y"], tr["vol.p"])
    np.testing.assert_allclose(tr["vol.q_net"], tr["s1.q_del"] + tr["s2.q_del"], rtol=1e-12)


def test_piston_at_constant_speed_into_closed_volume():
    """q = A v, V = V0 - A v t: p = p0 + beta ln(V0/(V0 - A v t)) (= beta A v t / V0 early)."""
    v, D, v0 = 0.05, 0.02, 1e-4
    a = math.pi / 4 * D * D
    tr = run(
        f"""  speed: {{type: CONS00, params: {{k: {v}}}}}
  drive: {{type: VELC02}}
  face: {{type: BAP11, params: {{D: {D} m}}}}
  free: {{type: F000}}
  vol: {{type: HV000, params: {{V0: {v0}}}}}""",
        "[speed.out -> drive.in, drive.p2 -> face.m2, face.m3 -> free.p1, face.p1 -> vol.p1]",
        t_end=0.05,
        dt=1e-4,
    )
    exact = BETA * np.log(v0 / (v0 - a * v * tr.t))
    assert np.max(np.abs(tr["vol.p"] - exact)) < 1e-8 * exact[-1]
    np.testing.assert_allclose(tr["vol.V"], v0 - a * v * tr.t, rtol=1e-12)
    early = tr.t < 2e-3
    np.testing.assert_allclose(
        tr["vol.p"][early], BETA * a * v * tr.t[early] / v0, rtol=2e-2, atol=1.0
    )
    # force balance: the drive pushes the piston with p A
    np.testing.assert_allclose(tr["face.F2"], tr["vol.p"] * a, rtol=1e-12)


def test_signal_pressure_source_and_tank():
    tr = run(
        """  demand: {type: SIN0, params: {a: 1e6, f: 5 Hz, level0: 2e6}}
  src: {type: PS001}
  tank: {type: TK000}
  orf: {type: OR000, params: {spec: diameter, d: 0.5 mm}}""",
        "[demand.out -> src.in, src.p1 -> orf.p1, orf.p2 -> tank.p1]",
        t_end=0.2,
    )
    a = math.pi / 4 * 0.5e-3**2
    p = 2e6 + 1e6 * np.sin(2 * math.pi * 5 * tr.t)
    np.testing.assert_allclose(tr["src.p"], p, rtol=1e-12)
    np.testing.assert_allclose(tr["tank.q_ret"], 0.7 * a * np.sqrt(2 * p / RHO), rtol=1e-12)
    np.testing.assert_allclose(tr["src.q_del"], tr["tank.q_ret"], rtol=1e-14)


# ---- jacks --------------------------------------------------------------------------------
JACK = "D: 0.16 m, d: 0.1 m, stroke: 0.22 m, V01: 2e-4 m**3, V02: 2e-4 m**3"


def test_hj020_hydraulic_natural_frequency():
    """Closed chambers: omega^2 = beta (A1^2/V1 + A2^2/V2) / m for small oscillations."""
    m, x0, p2 = 200.0, 0.11, 5e6
    a1 = math.pi / 4 * 0.16**2
    a2 = a1 - math.pi / 4 * 0.1**2
    p1 = p2 * a2 / a1 + 1e4  # 200 N out of balance
    tr = run(
        f"  jack: {{type: HJ020, params: {{{JACK}, m: {m}, x0: {x0}, p10: {p1}, p20: {p2}}}}}",
        "[]",
        t_end=0.05,
        dt=1e-5,
    )
    v1, v2 = 2e-4 + a1 * x0, 2e-4 + a2 * (0.22 - x0)
    f_exact = math.sqrt(BETA * (a1**2 / v1 + a2**2 / v2) / m) / (2 * math.pi)
    v = tr["jack.v"]
    k = np.where((v[:-1] > 0) & (v[1:] <= 0))[0]
    tz = tr.t[k] + (tr.t[k + 1] - tr.t[k]) * v[k] / (v[k] - v[k + 1])
    f_meas = (len(tz) - 1) / (tz[-1] - tz[0])
    assert len(tz) > 8
    assert f_meas == pytest.approx(f_exact, rel=1e-4)


def _fed_jack(mass_inside: bool, t_end=0.2, extra_jack="", load=2e4, orifice="3 mm"):
    feeds = f"""  supply: {{type: PS000, params: {{p_s: 10 MPa}}}}
  tank: {{type: TK000}}
  inlet: {{type: OR000, params: {{spec: diameter, d: {orifice}}}}}
  outlet: {{type: OR000, params: {{spec: diameter, d: {orifice}}}}}
  force: {{type: CONS00, params: {{k: {load:g}}}}}
  load: {{type: FORC}}
"""
    common = f"{JACK}, b: 2e4 N*s/m, x0: 0.01 m{extra_jack}"
    if mass_inside:
        blocks = feeds + f"  jack: {{type: HJ020, params: {{{common}, m: 50}}}}"
        conns = (
            "[supply.p1 -> inlet.p1, inlet.p2 -> jack.cap, jack.annulus -> outlet.p1, "
            "outlet.p2 -> tank.p1, force.out -> load.in, jack.rod -> load.p2]"
        )
    else:
        blocks = (
            feeds
            + f"""  jack: {{type: HJ000, params: {{{common}}}}}
  mass: {{type: MAS002, params: {{m: 50}}}}"""
        )
        conns = (
            "[supply.p1 -> inlet.p1, inlet.p2 -> jack.cap, jack.annulus -> outlet.p1, "
            "outlet.p2 -> tank.p1, mass.p1 -> jack.rod, mass.p2 -> load.p2, "
            "force.out -> load.in]"
        )
    return run(blocks, conns, t_end=t_end, dt=1e-3)


def test_hj020_terminal_velocity_matches_the_orifice_force_balance():
    """Steady extension: Q1 = A1 v, Q2 = A2 v through the orifices, p1 A1 - p2 A2 = F + b v:
    (ps - k1 v^2) A1 - k2 v^2 A2 - F - b v = 0 with ki = rho/2 (Ai/(Cq a))^2."""
    tr = _fed_jack(True, t_end=0.5)
    a1 = math.pi / 4 * 0.16**2
    a2 = a1 - math.pi / 4 * 0.1**2
    a = math.pi / 4 * 3e-3**2
    k1, k2 = RHO / 2 * (a1 / (0.7 * a)) ** 2, RHO / 2 * (a2 / (0.7 * a)) ** 2
    qa, qb, qc = k1 * a1 + k2 * a2, 2e4, -(10e6 * a1 - 2e4)
    v_exact = (-qb + math.sqrt(qb * qb - 4 * qa * qc)) / (2 * qa)
    assert tr["jack.v"][-1] == pytest.approx(v_exact, rel=1e-7)
    assert tr["jack.p1"][-1] == pytest.approx(10e6 - k1 * v_exact**2, rel=1e-7)


def test_hj000_with_external_mass_reproduces_hj020():
    inside, outside = _fed_jack(True), _fed_jack(False)
    np.testing.assert_allclose(outside["jack.x"], inside["jack.x"], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(outside["mass.x"], 0.01 - inside["jack.x"], rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(outside["jack.p1"], inside["jack.p1"], rtol=1e-7, atol=1.0)


def test_hj020_end_stop_holds_the_rod_at_the_stroke():
    """At the stop v = 0, p1 = ps, p2 = 0: x = stroke + (ps A1 - F)/k_stop."""
    tr = _fed_jack(True, t_end=0.8, extra_jack=", k_stop: 1e9, c_stop: 1e6", orifice="12 mm")
    a1 = math.pi / 4 * 0.16**2
    assert tr["jack.x"][-1] == pytest.approx(0.22 + (10e6 * a1 - 2e4) / 1e9, rel=1e-9)
    assert tr["jack.F_stop"][-1] == pytest.approx(-(10e6 * a1 - 2e4), rel=1e-6)
