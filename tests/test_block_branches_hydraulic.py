"""Parameter branches of the hydraulic and HCD blocks the per-block tests leave unexercised.

Found by mutation testing (see ``test_block_branches.py``): the flow-number regime's hydraulic
diameter, BAL00's given conductance, BAF01's shear switch at c = 0, the chamber-volume floors,
the jacks' leakage, end stops and volume outputs, the sleeve lands' port flows, internals and
regime at small pressure drops, the flow force of a covered laminar-overlap edge, sensor
offsets.  Algebraic blocks are evaluated directly (``outputs`` with named inputs and
parameters); dynamic ones run in small diagrams.  Answers are hand formulas or closed forms;
tolerances ~10x the measured error, written beside them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockflow
from blockflow.registry import registry

RHO, NU, BETA = 850.0, 4.6e-5, 1.7e9


def out(code: str, inputs: dict, **given) -> dict:
    """The outputs of a block by name, at named inputs and states (others at their defaults or
    0) and parameters (declared defaults unless given; choices by name)."""
    cls = registry()[code]
    args = [float(inputs.get(v.name, v.default)) for _, _, v in cls.input_vars()]
    args += [float(inputs.get(s.name, 0.0)) for s in cls.states]  # states by name, else 0
    values = {}
    for p in cls.params:
        value = given.get(p.name, p.default)
        values[p.name] = float(p.choices.index(value)) if p.kind == "choice" else float(value)
    args += cls.param_args(values)  # a parameter group as one argument
    assert not set(given) - {p.name for p in cls.params}
    return dict(zip(cls.output_names(), cls.outputs(0.0, *args), strict=True))


def run(blocks: str, connections: str, t_end=0.05, dt=1e-4, rtol=1e-10) -> blockflow.Trace:
    text = f"""
blockflow: 1
name: branches
fluid: {{bulk_modulus: {BETA} Pa, density: {RHO} kg/m^3, viscosity: {NU} m^2/s}}
blocks:
{blocks}
connections: {connections}
experiment: {{t_end: {t_end}, print_interval: {dt}, rtol: {rtol}}}
"""
    return blockflow.simulate(
        blockflow.compile_diagram(blockflow.diagram_from_text(text, "branches.yaml"))
    )


# ---- orifices and leakages ----------------------------------------------------------------------


@pytest.mark.parametrize("dp", [100.0, 2e3, 1e5])
def test_or000_flow_number_regime_uses_the_hydraulic_diameter_of_its_area(dp):
    """spec = area, regime = flow_number: d_h = sqrt(4 A / pi), u = sqrt(2 dp / rho),
    q = Cq_max tanh(2 d_h u / (nu lambda_crit)) A u (hand formula).  At dp = 100 Pa the tanh is
    far from saturated (argument 0.34), so a wrong d_h shows."""
    a = 2e-6
    o = out("OR000", {"p1": dp, "p2": 0.0}, A=a, regime="flow_number", rho=RHO, nu=NU)
    u = math.sqrt(2.0 * dp / RHO)
    d_h = math.sqrt(4.0 * a / math.pi)
    q = 0.7 * math.tanh(2.0 * d_h * u / (NU * 100.0)) * a * u
    assert o["q"] == pytest.approx(q, rel=1e-14)  # measured 0
    assert o["q2"] == -o["q1"] == o["q"]
    back = out("OR000", {"p1": 0.0, "p2": dp}, A=a, regime="flow_number", rho=RHO, nu=NU)
    assert back["q"] == -o["q"]  # odd in dp


def test_flow_coefficient_follows_the_flow_number():
    """Cq = Cq_max tanh(2 lambda / lambda_crit), lambda = d_h / nu sqrt(2 |dp| / rho)."""
    from blockflow.libraries.hydraulic._orifice import flow_coefficient

    for dp in (50.0, -3e3, 2e5):
        lam = 1e-3 / NU * math.sqrt(2.0 * abs(dp) / RHO)
        expected = 0.65 * math.tanh(2.0 * lam / 80.0)
        assert flow_coefficient(dp, RHO, NU, 1e-3, 0.65, 80.0) == pytest.approx(
            expected, 1e-14
        )  # meas. 0


@pytest.mark.parametrize("mode", ["geometry", "coefficient"])
def test_bal00_conductance_from_geometry_or_given(mode):
    """geometry: g = pi d c^3 (1 + 1.5 ecc^2) / (12 rho nu L); coefficient: g = k."""
    d, c, L, ecc, k, dp = 0.02, 8e-6, 3e-3, 0.4, 3e-12, 5e6
    o = out("BAL00", {"p1": dp, "p2": 0.0}, mode=mode, d=d, c=c, L=L, ecc=ecc, k=k, rho=RHO, nu=NU)
    g = math.pi * d * c**3 * (1 + 1.5 * ecc**2) / (12 * RHO * NU * L) if mode == "geometry" else k
    assert o["q"] == pytest.approx(g * dp, rel=4e-15)  # measured 3.7e-16
    assert o["q1"] == -o["q"] and o["q2"] == o["q"]


def test_baf01_shear_switch_needs_a_clearance():
    """shear: on with c = 0 (a sealed piston) adds no film friction (and does not divide by
    zero); shear: off with c > 0 adds none either: F3 - F4 = b v in both."""
    for shear, c in (("on", 0.0), ("off", 20e-6)):
        o = out("BAF01", {"p1": 1e6, "p2": 0.0, "v3": 0.3, "F4": 10.0}, c=c, b=200.0, shear=shear)
        assert o["F3"] == pytest.approx(10.0 + 200.0 * 0.3, rel=1e-15)
        assert o["Ff"] == pytest.approx(-200.0 * 0.3, rel=1e-15)


# ---- sensors and piston faces ---------------------------------------------------------------


def test_pt000_and_xvsg0_gains_and_offsets():
    assert out("PT000", {"p": 2e5}, k=1e-5, offset=0.5) == {"q": 0.0, "y": 2.5}
    o = out("XVSG0", {"v": 0.2, "x": 0.01}, gv=10.0, ov=-1.0, gx=-100.0, ox=3.0)
    assert o == {"F": 0.0, "sv": pytest.approx(1.0, 1e-15), "sx": pytest.approx(2.0, 1e-15)}


@pytest.mark.parametrize("code", ["BAP11", "BAP12"])
def test_piston_face_pressure_force_internal(code):
    """Fp = -p A along +e for both faces (the chamber lies on the +e side)."""
    D, d, p = 0.05, 0.02, 3e6
    o = out(code, {"p": p}, D=D, d=d)
    a = math.pi / 4 * (D * D - d * d)
    assert o["A"] == pytest.approx(a, rel=1e-15)
    assert o["Fp"] == pytest.approx(-p * a, rel=1e-15)


# ---- chambers: the volume floor --------------------------------------------------------------


def test_chamber_volume_is_floored_at_a_thousandth_of_the_dead_volume():
    """BAP11 driven at 0.04 m/s into a 1e-6 m^3 chamber: V = V0 - A v t reaches the floor
    1e-3 V0 at t_f = 0.999 V0 / (A v); from there dp/dt = beta A v / (1e-3 V0) (a straight
    line) instead of the log law p = beta ln(V0 / V) before."""
    v, D, v0 = 0.04, 0.01, 1e-6
    a = math.pi / 4 * D * D
    t_f = 0.999 * v0 / (a * v)
    tr = run(
        f"""  speed: {{type: CONS00, params: {{k: {v}}}}}
  drive: {{type: VELC02}}
  face: {{type: BAP11, params: {{D: {D} m}}}}
  free: {{type: F000}}
  cap: {{type: HV000, params: {{V0: {v0}}}}}""",
        "[speed.out -> drive.in, drive.p2 -> face.m2, face.m3 -> free.p1, face.p1 -> cap.p1]",
        t_end=1.5 * t_f,
        dt=t_f / 200,
        rtol=1e-11,
    )
    t = tr.t
    before, after = t < t_f * (1 - 1e-6), t > t_f * (1 + 1e-6)
    np.testing.assert_allclose(tr["cap.V"][before], v0 - a * v * t[before], rtol=2.5e-12)  # 2.5e-13
    assert np.all(tr["cap.V"][after] == 1e-3 * v0)  # measured: exactly the floor
    p_f = BETA * math.log(1e3)
    expected = p_f + BETA * a * v * (t[after] - t_f) / (1e-3 * v0)
    np.testing.assert_allclose(tr["cap.p"][after], expected, rtol=3e-9)  # measured 3.0e-10


# ---- jacks -----------------------------------------------------------------------------------

JACK = dict(D=0.05, d=0.03, stroke=0.2, V01=1e-4, V02=2e-4, beta=BETA)
A1 = math.pi / 4 * 0.05**2
A2 = A1 - math.pi / 4 * 0.03**2


def jack_params(**given) -> str:
    p = {**JACK, **given}
    return "{" + ", ".join(f"{k}: {v!r}" for k, v in p.items()) + "}"


def test_hj000_leakage_across_a_fixed_piston_equalises_the_chambers():
    """Rod held (V001): only the leakage k (p1 - p2) couples the chambers.
    d(p1 - p2)/dt = -beta k (1/V1 + 1/V2) (p1 - p2): an exponential, and V1 p1 + V2 p2 is
    conserved; V1 = V01 + A1 x0, V2 = V02 + A2 (stroke - x0); F = p1 A1 - p2 A2."""
    k, x0, p10, p20 = 2e-13, 0.05, 8e6, 1e6
    tr = run(
        f"""  wall: {{type: V001}}
  jack: {{type: HJ000, params: {jack_params(k_leak=k, x0=x0, p10=p10, p20=p20)}}}""",
        "[wall.1 -> jack.3]",
        t_end=0.5,
        dt=1e-3,
        rtol=1e-11,
    )
    v1, v2 = 1e-4 + A1 * x0, 2e-4 + A2 * (0.2 - x0)
    np.testing.assert_allclose(tr["jack.V1"], v1, rtol=1e-15)
    np.testing.assert_allclose(tr["jack.V2"], v2, rtol=1e-15)
    rate = BETA * k * (1 / v1 + 1 / v2)
    dp = (p10 - p20) * np.exp(-rate * tr.t)
    p_mean = (v1 * p10 + v2 * p20) / (v1 + v2)
    p1 = p_mean + v2 / (v1 + v2) * dp
    p2 = p_mean - v1 / (v1 + v2) * dp
    assert rate * 0.5 > 1.0  # the run covers more than one time constant
    np.testing.assert_allclose(tr["jack.p1"], p1, rtol=1.6e-9)  # measured 4.6e-11
    np.testing.assert_allclose(tr["jack.p2"], p2, rtol=1.6e-9)  # measured 1.6e-10
    np.testing.assert_allclose(
        tr["jack.F"], tr["jack.p1"] * A1 - tr["jack.p2"] * A2, rtol=1e-14
    )  # measured 0


@pytest.mark.parametrize("end, v", [("retracted", 0.01), ("extended", 0.01), ("extended", -0.01)])
def test_hj000_end_stops_push_only_with_stiffness_and_damping(end, v):
    """The rod moved at +/-10 mm/s of extension (VELC02 gives x3 = -v t into the jack) from
    1 mm inside an end stop, into it or out of it: F_stop = max(0, -k x - c v) below 0,
    min(0, -k (x - stroke) - c v) above the stroke (hand formula), zero inside; moving out, the
    damping makes the formula pull before the rod leaves the stop and the contact lets go
    (k = 1e4 N/m, c = 100 N*s/m: the last newton is crossed over 10 ms, sampled every 1 ms)."""
    k, c = 1e4, 100.0
    x0 = -1e-3 if end == "retracted" else 0.2 + 1e-3
    tr = run(
        f"""  speed: {{type: CONS00, params: {{k: {-v}}}}}
  drive: {{type: VELC02}}
  jack: {{type: HJ000, params: {jack_params(k_stop=k, c_stop=c, x0=x0)}}}""",
        "[speed.out -> drive.in, drive.p2 -> jack.3]",
        t_end=0.2,
        dt=1e-3,
    )
    x = x0 + v * tr.t
    np.testing.assert_allclose(tr["jack.x"], x, rtol=0, atol=3e-16)  # measured 2.8e-17
    if end == "retracted":
        expected = np.where(x < 0, np.maximum(-k * x - c * v, 0.0), 0.0)
    else:
        expected = np.where(x > 0.2, np.minimum(-k * (x - 0.2) - c * v, 0.0), 0.0)
    np.testing.assert_allclose(tr["jack.F_stop"], expected, rtol=0, atol=3e-12)  # 2.8e-13 N
    assert np.any(expected != 0.0)
    if (end == "retracted") == (v > 0):  # moving out: the clip and the last newton are sampled
        assert np.any(expected == 0.0)
        assert np.any((np.abs(expected) > 0.0) & (np.abs(expected) < 1.0))
    # the rod force includes it: F = p1 A1 - p2 A2 - b v + F_stop
    np.testing.assert_allclose(
        tr["jack.F"],
        tr["jack.p1"] * A1 - tr["jack.p2"] * A2 + tr["jack.F_stop"],
        rtol=1e-14,
        atol=1e-9,
    )  # measured 0


@pytest.mark.parametrize("code", ["HJ000", "HJ020"])
def test_jack_volumes_are_floored_beyond_the_ends(code):
    """Started 2 * V01 / A1 beyond full retraction (V01 + A1 x < 0) and beyond full extension:
    the reported chamber volumes are 1e-3 of the dead volumes; inside they are the formula."""
    far = 2.0 * 1e-4 / A1
    for x0, (v1, v2) in (
        (-far, (1e-7, 2e-4 + A2 * (0.2 + far))),
        (0.2 + 2.0 * 2e-4 / A2, (1e-4 + A1 * (0.2 + 2.0 * 2e-4 / A2), 2e-7)),
        (0.07, (1e-4 + A1 * 0.07, 2e-4 + A2 * 0.13)),
    ):
        o = out(code, {"pos": x0}, **JACK, x0=x0)  # HJ000: x = x0 - x3, x3 = 0
        assert o["V1"] == pytest.approx(v1, rel=1e-12)
        assert o["V2"] == pytest.approx(v2, rel=1e-12)


def test_hj020_leakage_internal_and_derivatives():
    """HJ020's q_leak = k (p1 - p2) and the chamber rates
    beta/V1 (q1 - A1 v - q_leak), beta/V2 (q2 + A2 v + q_leak) (hand formulas at one point)."""
    cls = registry()["HJ020"]
    values = {**{p.name: p.default for p in cls.params}, **JACK, "k_leak": 3e-12, "m": 5.0}
    q1, q2, f, p1, p2, vel, pos = 2e-5, -1e-5, 100.0, 6e6, 2e6, 0.05, 0.08
    args = (q1, q2, f, p1, p2, vel, pos, *cls.param_args(values))
    o = dict(zip(cls.output_names(), cls.outputs(0.0, *args), strict=True))
    ql = 3e-12 * (p1 - p2)
    assert o["q_leak"] == pytest.approx(ql, rel=1e-15)
    v1, v2 = 1e-4 + A1 * pos, 2e-4 + A2 * (0.2 - pos)
    d = cls.derivatives(0.0, *args)
    assert d[0] == pytest.approx(BETA / v1 * (q1 - A1 * vel - ql), rel=1e-13)
    assert d[1] == pytest.approx(BETA / v2 * (q2 + A2 * vel + ql), rel=1e-13)
    assert d[2] == pytest.approx((p1 * A1 - p2 * A2 - f) / 5.0, rel=1e-13)


# ---- spool lands in a sleeve, small pressure drops, covered edges -------------------------------

LAND = dict(d=0.018, d_rod=0.006, lap=10e-6, c=5e-6, rho=RHO, nu=NU)


def cubic_flow(area, dp, cq=0.7, dp_tr=1e4):
    s = dp / dp_tr
    return cq * area * math.sqrt(2 / RHO) * math.sqrt(dp_tr) * (1.25 * s - 0.25 * s**3)


@pytest.mark.parametrize("code", ["BRO011", "BRO012"])
def test_sleeve_land_port_flows_forces_and_internals_below_the_transition(code):
    """Spool at 30 um, sleeve at 12 um along e; dp = 4 kPa < dp_tr: the cubic branch
    (flow-number would give another value).  h = xs - xsl + lap; q1 = -q, q2 = q;
    Fh = p1 pi/4 (d^2 - d_rod^2) exactly (flow force off); spool chain F = -/+ Fh,
    sleeve chain the reaction."""
    xs, xsl, p1, p2 = 30e-6, 12e-6, 1.004e6, 1e6
    if code == "BRO011":
        o = out(code, {"p1": p1, "p2": p2, "x3": xs, "x5": xsl, "F4": 7.0, "F6": -3.0}, **LAND)
    else:  # the motions arrive along -e at ports 4 and 6
        o = out(code, {"p1": p1, "p2": p2, "x4": -xs, "x6": -xsl, "F3": 7.0, "F5": -3.0}, **LAND)
    h = xs - xsl + 10e-6
    area = math.pi * 0.018 * math.sqrt(h * h + 25e-12)
    q = cubic_flow(area, p1 - p2)
    fh = p1 * math.pi / 4 * (0.018**2 - 0.006**2)
    assert o["h"] == pytest.approx(h, rel=1e-12)
    assert o["xs"] == pytest.approx(xs, rel=1e-15) and o["xsl"] == pytest.approx(xsl, 1e-15)
    assert o["q"] == pytest.approx(q, rel=2e-15)  # measured 1.6e-16
    assert o["q1"] == -o["q"] and o["q2"] == o["q"]
    assert o["Fh"] == pytest.approx(fh, rel=1e-15)
    if code == "BRO011":
        assert o["F3"] == pytest.approx(7.0 - fh, rel=1e-15)
        assert o["F5"] == pytest.approx(-3.0 + fh, rel=1e-15)
    else:
        assert o["F4"] == pytest.approx(7.0 + fh, rel=1e-15)
        assert o["F6"] == pytest.approx(-3.0 - fh, rel=1e-15)


@pytest.mark.parametrize("code", ["BAO011", "BAO012"])
def test_land_small_dp_cubic_branch_and_port_flow_signs(code):
    x = 25e-6
    motion = {"x3": x} if code == "BAO011" else {"x4": -x}
    o = out(code, {"p1": 2e6, "p2": 2.003e6, **motion}, **LAND)
    area = math.pi * 0.018 * math.sqrt((x + 10e-6) ** 2 + 25e-12)
    assert o["q"] == pytest.approx(cubic_flow(area, -3e3), rel=1e-14)  # measured 0
    assert o["q1"] == -o["q"] > 0.0 and o["q2"] == o["q"]


def test_covered_laminar_overlap_edge_has_no_flow_force():
    """area_model laminar_overlap, flow force on, edge covered (h < 0): the turbulent area is
    0, so there is no jet and no flow force: Fh is the face pressure force alone; the flow is
    the laminar leakage pi d c^3 / (12 mu (-h + l_min)) dp."""
    x, p1, p2 = -40e-6, 5e6, 1e6
    o = out(
        "BAO011",
        {"p1": p1, "p2": p2, "x3": x},
        **LAND,
        area_model="laminar_overlap",
        flow_force="on",
        l_min=1e-4,
    )
    h = x + 10e-6
    assert o["area"] == 0.0
    assert o["Fh"] == pytest.approx(p1 * math.pi / 4 * (0.018**2 - 0.006**2), rel=1e-15)
    q_lam = math.pi * 0.018 * 5e-6**3 / (12 * RHO * NU * (-h + 1e-4)) * (p1 - p2)
    assert o["q"] == pytest.approx(q_lam, rel=3e-15)  # measured 2.3e-16


@pytest.mark.parametrize("area_model", ["clearance", "laminar_overlap"])
def test_land_flow_number_regime_uses_the_land_hydraulic_diameter(area_model):
    """regime flow_number on a land: d_h = 2 sqrt(h^2 + c^2) (clearance) or 2 h (laminar
    overlap, open edge), q_turb = Cq tanh(2 d_h u / (nu lambda_crit)) A u with
    u = sqrt(2 dp / rho) (hand formula); dp = 200 Pa keeps the tanh unsaturated."""
    x, dp = 30e-6, 200.0
    o = out(
        "BAO011",
        {"p1": 1e6 + dp, "p2": 1e6, "x3": x},
        **LAND,
        regime="flow_number",
        area_model=area_model,
    )
    h = x + 10e-6
    u = math.sqrt(2 * dp / RHO)
    if area_model == "clearance":
        r = math.sqrt(h * h + 25e-12)
        area, d_h, lam = math.pi * 0.018 * r, 2 * r, 0.0
    else:
        area, d_h = math.pi * 0.018 * h, 2 * h
        lam = math.pi * 0.018 * 5e-6**3 / (12 * RHO * NU * 1e-4) * dp  # l_min seal
    q = 0.7 * math.tanh(2 * d_h * u / (NU * 100.0)) * area * u + lam
    assert 2 * d_h * u / (NU * 100.0) < 0.1
    assert o["q"] == pytest.approx(q, rel=1e-14)  # measured 0
