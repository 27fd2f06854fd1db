"""HCD library: spool lands, pistons, clearances, chambers against their geometric formulas,
force and flow balances, closed-form motions, and the valve/cylinder draft's leakage balance
(``shared/spec/benchmark.md``)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

import blockflow
from blockflow.errors import DiagramError
from blockflow.registry import block_type

ROOT = Path(__file__).resolve().parents[1]
RHO, NU, BETA = 850.0, 4e-5, 1.7e9


def params(code: str, **given) -> list:
    """The parameter arguments of a block's functions: declared defaults (choices as indices)
    + given, a group packed as the block's functions receive it."""
    cls = block_type(code)
    values = {}
    for p in cls.params:
        v = given.get(p.name, p.default)
        values[p.name] = float(p.choices.index(v)) if p.kind == "choice" else float(v)
    return cls.param_args(values)


def run(blocks: str, connections: str, t_end=0.05, dt=1e-4, rtol=1e-10):
    text = f"""
blockflow: 1
name: hcd_test
fluid: {{bulk_modulus: {BETA} Pa, density: {RHO} kg/m^3, viscosity: {NU} m^2/s}}
blocks:
{blocks}
connections: {connections}
experiment: {{t_end: {t_end}, print_interval: {dt}, rtol: {rtol}}}
"""
    return blockflow.simulate(blockflow.compile_diagram(blockflow.diagram_from_text(text)))


# ---- spool lands --------------------------------------------------------------------------
@pytest.mark.parametrize("lap", [0.0, 20e-6, -30e-6])
@pytest.mark.parametrize("c", [0.0, 5e-6])
def test_bao_opening_area_curves(lap, c):
    d = 0.018
    pv = params("BAO011", d=d, lap=lap, c=c, rho=RHO, nu=NU)
    fwd, rev = block_type("BAO011"), block_type("BAO012")
    names = fwd.output_names()
    for x in np.linspace(-100e-6, 100e-6, 41):
        exact = math.pi * d * math.sqrt(max(x + lap, 0.0) ** 2 + c * c)
        a = dict(zip(names, fwd.outputs(0.0, 9e6, 3e6, 0.0, x, 0.0, *pv), strict=True))
        assert a["area"] == pytest.approx(exact, rel=1e-14, abs=1e-300)
        assert a["h"] == pytest.approx(x + lap, abs=1e-18)
        # the reversed variant receives the motion along -e: the mirrored edge
        b = dict(
            zip(rev.output_names(), rev.outputs(0.0, 9e6, 3e6, 0.0, 0.0, -x, *pv), strict=True)
        )
        assert b["area"] == pytest.approx(exact, rel=1e-14, abs=1e-300)
        assert b["q"] == a["q"]
        q = 0.7 * exact * math.sqrt(2 * 6e6 / RHO)
        assert a["q"] == pytest.approx(q, rel=1e-13, abs=1e-300)
        assert a["q1"] == -a["q"] and a["q2"] == a["q"]


def test_bao_laminar_overlap_leakage():
    d, c, l_min = 0.018, 5e-6, 1e-4
    pv = params(
        "BAO011", d=d, c=c, lap=0.0, area_model="laminar_overlap", l_min=l_min, rho=RHO, nu=NU
    )
    names = block_type("BAO011").output_names()
    g = lambda seal: math.pi * d * c**3 / (12 * RHO * NU * seal)  # noqa: E731
    dp = 4e6
    for x in (-200e-6, -50e-6, -1e-6):
        out = dict(
            zip(names, block_type("BAO011").outputs(0.0, dp, 0.0, 0.0, x, 0.0, *pv), strict=True)
        )
        assert out["area"] == 0.0
        assert out["q"] == pytest.approx(g(-x + l_min) * dp, rel=1e-13)
    x = 30e-6
    out = dict(
        zip(names, block_type("BAO011").outputs(0.0, dp, 0.0, 0.0, x, 0.0, *pv), strict=True)
    )
    turb = 0.7 * math.pi * d * x * math.sqrt(2 * dp / RHO)
    assert out["q"] == pytest.approx(turb + g(l_min) * dp, rel=1e-13)


def test_bao_forces_pressure_face_flow_force_and_link_balance():
    d, d_rod, x, p1, p2 = 0.018, 0.008, 40e-6, 9e6, 2e6
    face = math.pi / 4 * (d * d - d_rod * d_rod)
    off = params("BAO011", d=d, d_rod=d_rod, c=0.0, rho=RHO, nu=NU)
    on = params("BAO011", d=d, d_rod=d_rod, c=0.0, rho=RHO, nu=NU, flow_force="on")
    fwd, rev = block_type("BAO011"), block_type("BAO012")
    n = fwd.output_names()
    a = dict(zip(n, fwd.outputs(0.0, p1, p2, 0.0, x, 123.0, *off), strict=True))
    assert a["Fh"] == pytest.approx(p1 * face, rel=1e-14)
    assert a["F3"] == pytest.approx(123.0 - p1 * face, rel=1e-14)
    b = dict(zip(n, fwd.outputs(0.0, p1, p2, 0.0, x, 123.0, *on), strict=True))
    area = math.pi * d * x
    jet = 2 * 0.7 * area * (p1 - p2) * math.cos(69 * math.pi / 180)  # turbulent: 2 Cq A dp cos
    assert b["Fh"] == pytest.approx(p1 * face - jet, rel=1e-12)
    r = dict(zip(rev.output_names(), rev.outputs(0.0, p1, p2, 50.0, 0.0, -x, *on), strict=True))
    assert r["F4"] == pytest.approx(50.0 + b["Fh"], rel=1e-14)  # F4 = F3 + Fh
    assert (r["v3"], r["x3"]) == (0.0, -x)  # motion passed on unchanged


def test_bro_opening_from_spool_minus_sleeve():
    d, c, lap = 0.018, 5e-6, 10e-6
    pv = params("BRO011", d=d, c=c, lap=lap, rho=RHO, nu=NU)
    fwd, rev = block_type("BRO011"), block_type("BRO012")
    for xs, xsl in ((30e-6, 10e-6), (-20e-6, 5e-6), (0.0, -40e-6), (1e-3, 1e-3)):
        exact = math.pi * d * math.sqrt(max(xs - xsl + lap, 0.0) ** 2 + c * c)
        a = dict(
            zip(
                fwd.output_names(),
                fwd.outputs(0.0, 5e6, 1e6, 0.0, xs, 7.0, 0.0, xsl, 11.0, *pv),
                strict=True,
            )
        )
        assert a["area"] == pytest.approx(exact, rel=1e-14)
        assert a["F3"] == pytest.approx(7.0 - a["Fh"], rel=1e-14)  # spool: F3 = F4 - Fh
        assert a["F5"] == pytest.approx(11.0 + a["Fh"], rel=1e-14)  # sleeve takes the reaction
        b = dict(
            zip(
                rev.output_names(),
                rev.outputs(0.0, 5e6, 1e6, 7.0, 0.0, -xs, 11.0, 0.0, -xsl, *pv),
                strict=True,
            )
        )
        assert b["area"] == pytest.approx(exact, rel=1e-14)
        assert b["F4"] == pytest.approx(7.0 + b["Fh"], rel=1e-14)
        assert b["F6"] == pytest.approx(11.0 - b["Fh"], rel=1e-14)


def test_three_way_valve_chain_mirrors_the_second_edge_and_balances_forces():
    """drive -> BAO011 (3->4) -> BAO012 (4->3) -> free end: the second edge opens for x < 0,
    and the drive holds the spool against both land-face pressure forces."""
    d, lap = 0.018, 15e-6
    face = math.pi / 4 * d * d
    tr = run(
        f"""  sig: {{type: SIN0, params: {{a: 1e-4, f: 50 Hz}}}}
  drive: {{type: XVLC01}}
  pa: {{type: BAO011, params: {{d: {d} m, lap: {lap} m, c: 0 m}}}}
  at: {{type: BAO012, params: {{d: {d} m, lap: {lap} m, c: 0 m}}}}
  free: {{type: F000}}
  supply: {{type: PS000, params: {{p_s: 9 MPa}}}}
  tank: {{type: TK000, params: {{p_t: 0.2 MPa}}}}
  port_a: {{type: PS000, params: {{p_s: 4 MPa}}}}""",
        "[sig.out -> drive.in, drive.p2 -> pa.m3, pa.m4 -> at.m4, at.m3 -> free.p1, "
        "supply.p1 -> pa.p1, pa.p2 -> port_a.p1, tank.p1 -> at.p1, at.p2 -> port_a.p1]",
        t_end=0.04,
    )
    x = 1e-4 * np.sin(2 * math.pi * 50 * tr.t)
    np.testing.assert_allclose(tr["pa.h"], x + lap, rtol=0, atol=1e-15)
    np.testing.assert_allclose(tr["at.h"], -x + lap, rtol=0, atol=1e-15)
    np.testing.assert_allclose(tr["pa.area"], math.pi * d * np.maximum(x + lap, 0), atol=1e-18)
    np.testing.assert_allclose(tr["at.area"], math.pi * d * np.maximum(-x + lap, 0), atol=1e-18)
    # spool equilibrium along pa's axis: F_drive + p_P face - p_T face = 0
    np.testing.assert_allclose(tr["pa.F3"], (0.2e6 - 9e6) * face, rtol=1e-12)


def test_variant_hint_when_causality_does_not_fit():
    text = """
blockflow: 1
blocks:
  drive: {type: XVLC01}
  sig: {type: CONS00}
  pa: {type: BAO011}
  at: {type: BAO012}
  free: {type: F000}
  src: {type: PS000}
connections: [sig.out -> drive.in, drive.p2 -> pa.m3, pa.m4 -> at.m3, at.m4 -> free.p1,
              src.p1 -> pa.p1, src.p1 -> pa.p2, src.p1 -> at.p1, src.p1 -> at.p2]
experiment: {t_end: 1, print_interval: 0.1}
"""
    with pytest.raises(DiagramError) as err:
        blockflow.diagram_from_text(text)
    msg = str(err.value)
    assert "use BAO012 instead of BAO011" in msg or "use BAO011 instead of BAO012" in msg


# ---- pistons, clearance, chamber ----------------------------------------------------------
@pytest.mark.parametrize("code", ["BAP11", "BAP12"])
def test_piston_pushed_at_constant_speed_into_closed_chamber(code):
    """BAP11 driven at port 2 shrinks its chamber, BAP12 driven at port 3 enlarges it:
    p = p0 -/+ beta ln(V/V0) with V = V0 -/+ A v t; the drive feels F = p A (force balance)."""
    v, D, d, v0, p0 = 0.04, 0.03, 0.01, 1e-4, 1e6
    a = math.pi / 4 * (D * D - d * d)
    drive_port, end_port = ("m2", "m3") if code == "BAP11" else ("m3", "m2")
    tr = run(
        f"""  speed: {{type: CONS00, params: {{k: {v}}}}}
  drive: {{type: VELC02}}
  face: {{type: {code}, params: {{D: {D} m, d: {d} m}}}}
  free: {{type: F000}}
  cap: {{type: BHC11, params: {{V0: {v0}, p0: {p0}}}}}""",
        f"[speed.out -> drive.in, drive.p2 -> face.{drive_port}, face.{end_port} -> free.p1, "
        "face.p1 -> cap.p1]",
        t_end=0.02,
    )
    sign = 1.0 if code == "BAP11" else -1.0
    vol = v0 - sign * a * v * tr.t
    np.testing.assert_allclose(tr["cap.V"], vol, rtol=1e-12)
    exact = p0 + BETA * np.log(v0 / vol)
    assert np.max(np.abs(tr["cap.p"] - exact)) < 1e-8 * np.max(np.abs(exact))
    early = tr.t < 1e-3  # the linear answer beta A v t / V0 at small displacement
    np.testing.assert_allclose(
        tr["cap.p"][early] - p0, sign * BETA * a * v * tr.t[early] / v0, rtol=2e-2, atol=1.0
    )
    np.testing.assert_allclose(tr[f"face.F{drive_port[1]}"], sign * tr["cap.p"] * a, rtol=1e-12)


def test_baf01_leakage_couette_and_friction():
    D, c, L, ecc, b = 0.05, 20e-6, 0.03, 0.5, 300.0
    pv = params("BAF01", D=D, c=c, L=L, ecc=ecc, b=b, shear="on", rho=RHO, nu=NU)
    cls = block_type("BAF01")
    out = dict(
        zip(cls.output_names(), cls.outputs(0.0, 8e6, 1e6, 0.2, 0.0, 40.0, *pv), strict=True)
    )
    mu = RHO * NU
    q = math.pi * D * c**3 * (1 + 1.5 * ecc**2) / (12 * mu * L) * 7e6 + math.pi * D * c * 0.2 / 2
    assert out["q"] == pytest.approx(q, rel=1e-13)
    assert out["q1"] + out["q2"] == 0.0
    b_tot = b + mu * math.pi * D * L / c
    assert out["F3"] == pytest.approx(40.0 + b_tot * 0.2, rel=1e-13)
    assert out["Ff"] == pytest.approx(-b_tot * 0.2, rel=1e-13)


def test_cylinder_chain_gives_the_benchmark_equation_of_motion():
    """mass -> BAP12 -> BAF01 -> BAP11 -> load with both faces at constant pressures:
    m dv/dt = p1 A1 - ps A2 - F_load - b v, so v = v_inf (1 - exp(-b t / m)); the closed-form
    displacement follows, and the cap face adds A1 x_p to its chamber (V1 = V0 + A1 x_p)."""
    D, d, m, b, p1, ps, fl = 0.16, 0.1, 200.0, 5e4, 7e6, 9e6, 3e6 * math.pi / 4 * 0.08**2
    a1, a2 = math.pi / 4 * D * D, math.pi / 4 * (D * D - d * d)
    tr = run(
        f"""  piston: {{type: MAS002, params: {{m: {m}}}}}
  pos: {{type: XVSG0, params: {{gx: -1, gv: -1}}}}
  cap_face: {{type: BAP12, params: {{D: {D} m}}}}
  gap: {{type: BAF01, params: {{D: {D} m, b: {b}}}}}
  rod_face: {{type: BAP11, params: {{D: {D} m, d: {d} m}}}}
  load_value: {{type: CONS00, params: {{k: {fl}}}}}
  load: {{type: FORC}}
  cap_src: {{type: PS000, params: {{p_s: {p1}}}}}
  supply: {{type: PS000, params: {{p_s: {ps}}}}}""",
        "[piston.p1 -> pos.p1, piston.p2 -> cap_face.m3, cap_face.m2 -> gap.m3, "
        "gap.m4 -> rod_face.m2, rod_face.m3 -> load.p2, load_value.out -> load.in, "
        "cap_face.p1 -> cap_src.p1, gap.p1 -> cap_src.p1, gap.p2 -> supply.p1, "
        "rod_face.p1 -> supply.p1]",
        t_end=0.03,
    )
    v_inf = (p1 * a1 - ps * a2 - fl) / b
    tau = m / b
    v = v_inf * (1 - np.exp(-tr.t / tau))
    x = v_inf * (tr.t - tau * (1 - np.exp(-tr.t / tau)))
    np.testing.assert_allclose(tr["pos.sv"], v, rtol=1e-7, atol=1e-9 * abs(v_inf))
    np.testing.assert_allclose(tr["pos.sx"], x, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(tr["cap_face.Vb"], a1 * x, rtol=1e-7, atol=1e-15)
    np.testing.assert_allclose(tr["cap_face.q"], -a1 * v, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(tr["rod_face.q"], a2 * v, rtol=1e-7, atol=1e-12)


# ---- the valve/cylinder draft ---------------------------------------------------------------
def test_valve_cylinder_draft_holds_at_the_leakage_balance():
    """benchmark.md: at a hold, (x_v^2 + c^2)/c^2 = p1/(p_s - p1), p1 = (p_s A2 + F_load)/A1."""
    tr = blockflow.run(ROOT / "diagrams" / "valve_cylinder_draft.yaml")
    D, d, c, ps = 0.160, 0.100, 5e-6, 9e6
    a1, a2 = math.pi / 4 * D**2, math.pi / 4 * (D**2 - d**2)
    p_bal = (ps * a2 + 3e6 * math.pi / 4 * 0.080**2) / a1
    xv = c * math.sqrt(p_bal / (ps - p_bal) - 1.0)
    assert tr["error.y"][-1] == pytest.approx(xv, rel=1e-3)
    assert tr["cap.p"][-1] == pytest.approx(p_bal, rel=1e-6)
    assert abs(tr["piston.v"][-1]) < 1e-7
    assert tr["position.sx"][-1] == pytest.approx(1e-3 - xv, rel=1e-6)
    # the two edges' leakages balance
    assert tr["pa.q"][-1] == pytest.approx(-tr["at.q"][-1], rel=1e-4)
