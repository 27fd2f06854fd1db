"""Linear analysis (``blockflow linearize``) and the steady state (``blockflow steady``,
``experiment: {initial: steady}``) against closed forms and the hand-written cylinder model.

* a mass-spring-damper: eigenvalues ``-zeta wn +- i wn sqrt(1 - zeta^2)``, the matrices, the
  frequency response ``1 / (k - m w^2 + j c w)``, the static deflection ``F / k``;
* a chamber filled through an orifice, linearised during the filling (a nonzero flow): the
  eigenvalue ``-1/tau``, ``tau = V / (beta Kq)``, ``Kq = dq/dp`` of the orifice law by hand;
* a chamber between two orifices: the steady pressure of the orifice balance and the eigenvalue
  there;
* fig11 at the hold (t = 0.9 s, after the extension, before the return) against a central
  difference Jacobian of ``tests/cylinder_model.py`` (an independent scipy model of the same
  cylinder) at the same state; fig11's steady start: the cap pressure is the static balance
  ``p_bal`` the diagram gives by hand and the piston sits at minus the leakage-balance opening;
* states with no equilibrium (a free mass under a force) and states no equation fixes;
* the commands: ``--json``, ``--bode``, bad ``--at`` / ``--inputs`` / ``--outputs``.

Every tolerance sits within ~10x of the error measured today, written beside it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import cylinder_model
import numpy as np
import pytest

import blockflow
from blockflow import DiagramError
from blockflow.cli import main
from blockflow.diagram import diagram_from_text, load_diagram
from blockflow.jacobian import central_jacobian, steps
from blockflow.linearize import linearize
from blockflow.model import compile_diagram
from blockflow.steady import SteadyStateError, steady_state

ROOT = Path(__file__).resolve().parents[1]
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"

M, K, C, F0 = 2.0, 800.0, 8.0, 40.0  # wn = 20 rad/s, zeta = 0.1, static deflection 50 mm
MSD = f"""\
blockflow: 1
name: msd
blocks:
  ground: {{type: V001}}
  spring: {{type: SD0000A, params: {{k: {K} N/m, c: {C} N*s/m}}}}
  mass:   {{type: MAS002, params: {{m: {M} kg}}}}
  push:   {{type: FORC}}
  demand: {{type: CONS00, params: {{k: {F0}}}}}
connections:
  - ground.1 -> spring.1
  - spring.2 -> mass.1
  - push.2 -> mass.2
  - demand.out -> push.in
experiment: {{t_end: 2 s, print_interval: 1 ms, rtol: 1e-10}}
"""


def msd_exact() -> tuple[float, float, complex]:
    wn = math.sqrt(K / M)
    zeta = C / (2 * math.sqrt(K * M))
    return wn, zeta, complex(-zeta * wn, wn * math.sqrt(1 - zeta**2))


@pytest.mark.parametrize("at", [0.3, "steady"])
def test_mass_spring_damper_eigenvalues_and_matrices(at):
    lin = linearize(diagram_from_text(MSD), at, ["demand.y"], ["mass.x", "spring.F1"])
    wn, zeta, lam = msd_exact()
    assert lin.states == ["mass.v", "mass.x"]
    values = sorted((m.value for m in lin.modes), key=lambda z: z.imag)
    err = max(abs(values[0] - lam.conjugate()), abs(values[1] - lam)) / wn
    assert err < 3e-9  # measured 8.6e-11 (at 0.3 s), 2.8e-10 (steady)
    for m in lin.modes:
        assert m.frequency_hz == pytest.approx(wn / (2 * math.pi), rel=3e-10)  # 3.4e-11
        assert m.damping == pytest.approx(zeta, rel=3e-8)  # measured 2.8e-9 (steady)
        # both states take part: |v| / 0.1 m/s against |x| / 1 mm, the vector's x = v / lam
        share_x = (1 / wn / 1e-3) / (1 / wn / 1e-3 + 1 / 0.1)
        assert m.participation["mass.x"] == pytest.approx(share_x, rel=5e-11)  # 5.6e-12
    # dv/dt = (F - k x - c v) / m, dx/dt = v; spring force k x + c v; x from the state
    exact_a = np.array([[-C / M, -K / M], [1.0, 0.0]])
    # the zeros are exact: no state enters those derivatives at all
    np.testing.assert_allclose(lin.A, exact_a, rtol=3e-8, atol=0)  # measured 2.8e-9 (steady)
    np.testing.assert_allclose(lin.B, [[1 / M], [0.0]], rtol=1e-14, atol=0)  # measured 0
    np.testing.assert_allclose(lin.C, [[0.0, 1.0], [C, K]], rtol=3e-8, atol=0)  # 2.8e-9
    np.testing.assert_array_equal(lin.D, [[0.0], [0.0]])
    # the frequency response x/F = 1 / (k - m w^2 + j c w), through the resonance
    freq = np.array([0.1, 1.0, wn / (2 * math.pi), 10.0, 100.0])
    w = 2 * math.pi * freq
    exact = 1 / (K - M * w**2 + 1j * C * w)
    got = lin.frequency_response(freq)[:, 0, 0]
    assert np.max(np.abs(got / exact - 1)) < 3e-8  # measured 8.8e-10 (0.3 s), 2.8e-9 (steady)
    if at == "steady":  # the static deflection F / k, at rest
        x = lin.point.y[1]
        assert x == pytest.approx(F0 / K, rel=1e-15)  # measured 0
        assert abs(lin.point.y[0]) < 3e-32  # measured 2.5e-33 m/s


PS, A_IN, A_OUT, V0, BETA, RHO, CQ = 10e6, 1.0e-6, 0.5e-6, 1e-3, 1.7e9, 850.0, 0.7
CHAMBER = f"""\
blockflow: 1
name: chamber
blocks:
  supply: {{type: PS000, params: {{p_s: {PS} Pa}}}}
  inlet:  {{type: OR000, params: {{A: {A_IN} m^2, Cq: {CQ}}}}}
  cap:    {{type: HV000, params: {{V0: {V0} m^3, p0: 0}}}}
  OUTLET
connections:
  - supply.p1 -> inlet.p1
  - inlet.p2 -> cap.p1
  WIRES
fluid: {{bulk_modulus: {BETA} Pa, density: {RHO} kg/m^3}}
experiment: {{t_end: 0.1 s, print_interval: 0.1 ms, rtol: 1e-10}}
"""


def chamber(outlet: bool) -> str:
    if not outlet:
        return CHAMBER.replace("  OUTLET\n", "").replace("  WIRES\n", "")
    return CHAMBER.replace(
        "  OUTLET\n",
        f"  outlet: {{type: OR000, params: {{A: {A_OUT} m^2, Cq: {CQ}}}}}\n"
        "  tank: {type: TK000}\n",
    ).replace("  WIRES\n", "  - cap.p1 -> outlet.p1\n  - outlet.p2 -> tank.p1\n")


def orifice_gain(area: float, dp: float) -> float:
    """Kq = dq/d(dp) of q = Cq A sqrt(2 dp / rho), dp far above dp_tr (1e4 Pa)."""
    return CQ * area * math.sqrt(2 / RHO) / (2 * math.sqrt(dp))


def test_chamber_filling_through_an_orifice_has_tau_v_over_beta_kq():
    """dp/dt = beta/V Cq A sqrt(2 (ps - p) / rho): at t = 40 ms the flow is far from zero; the
    one eigenvalue is -beta Kq / V with Kq = dq/dp there, and supply.p -> cap.p has the gain
    beta Kq / V on dp/dt."""
    lin = linearize(diagram_from_text(chamber(False)), 0.04, ["supply.p"], ["cap.p", "inlet.q"])
    p = lin.point.y[0]
    # the filling in closed form: sqrt(ps - p) = sqrt(ps) - beta Cq A sqrt(2/rho) t / (2 V)
    root = math.sqrt(PS) - BETA * CQ * A_IN * math.sqrt(2 / RHO) * 0.04 / (2 * V0)
    assert p == pytest.approx(PS - root**2, rel=1e-15)  # measured 1.1e-16
    assert 0.2 * PS < p < 0.9 * PS  # a nonzero flow
    kq = orifice_gain(A_IN, PS - p)
    tau = V0 / (BETA * kq)
    (mode,) = lin.modes
    assert mode.value.imag == 0.0
    assert mode.value.real == pytest.approx(-1 / tau, rel=5e-10)  # measured 5.7e-11
    assert mode.damping == 1.0 and mode.participation == {"cap.pc": 1.0}
    assert lin.B[0, 0] == pytest.approx(BETA * kq / V0, rel=5e-10)  # measured 5.7e-11
    # C, D: cap.p is the state; the orifice flow falls with p and rises with ps by Kq
    np.testing.assert_allclose(lin.C[:, 0], [1.0, -kq], rtol=5e-10, atol=0)  # 4.7e-11
    np.testing.assert_allclose(lin.D[:, 0], [0.0, kq], rtol=5e-10, atol=0)  # 4.7e-11


def test_chamber_between_two_orifices_steady_pressure_and_time_constant():
    """Steady: A1 sqrt(ps - p) = A2 sqrt(p), p = ps A1^2 / (A1^2 + A2^2) (8 MPa); linearised
    there: -1/tau = -beta (Kq1 + Kq2) / V."""
    d = diagram_from_text(chamber(True))
    ss = steady_state(compile_diagram(d))
    p_exact = PS * A_IN**2 / (A_IN**2 + A_OUT**2)
    assert ss.names == ["cap.pc"] and ss.method in ("hybr", "lm")
    assert ss.y[0] == pytest.approx(p_exact, rel=1e-15)  # measured 0 (bitwise)
    assert abs(ss.derivatives[0]) <= ss.tolerance[0]
    lin = linearize(d, "steady")
    assert lin.point.kind == "steady" and lin.point.t == 0.0
    kq = orifice_gain(A_IN, PS - p_exact) + orifice_gain(A_OUT, p_exact)
    assert lin.modes[0].value.real == pytest.approx(-BETA * kq / V0, rel=3e-10)  # 2.8e-11


def test_initial_steady_starts_the_run_at_rest():
    d = diagram_from_text(chamber(True), overrides={"experiment.initial": "steady"})
    assert d.experiment.initial == "steady"
    tr = blockflow.run(d)
    p_exact = PS * A_IN**2 / (A_IN**2 + A_OUT**2)
    assert tr["cap.pc"][0] == pytest.approx(p_exact, rel=1e-15)  # measured 0
    # at rest: the pressure stays there over the run (1e-13 of it; measured 0)
    assert np.max(np.abs(tr["cap.pc"] - p_exact)) < 1e-6
    # the default starts from p0 = 0 and fills
    assert blockflow.run(diagram_from_text(chamber(True)))["cap.pc"][0] == 0.0


def test_initial_must_be_given_or_steady():
    text = chamber(True).replace("rtol: 1e-10", "rtol: 1e-10, initial: stedy")
    with pytest.raises(DiagramError) as info:
        diagram_from_text(text)
    (problem,) = info.value.problems
    assert problem.code == "experiment.bad-value" and problem.subject == "experiment.initial"
    assert "given | steady" in problem.expected and problem.got == "'stedy'"
    assert "steady" in (problem.hint or "")
    line = next(k for k, row in enumerate(text.splitlines(), 1) if "stedy" in row)
    assert problem.location.line == line


# ---- fig11 -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fig11_hold():
    return linearize(load_diagram(FIG11), 0.9, ["load_value.y", "command.y"], ["piston.x"])


def test_fig11_at_the_hold_against_the_hand_written_model(fig11_hold):
    """The same state in the independent model (x, v, p1); its Jacobian by central differences
    of its own right-hand side; the four eigenvalues of blockflow's are its three and the
    spool drive's lag -1/tau (XVLC01, tau = 0.1 ms), which no cylinder state feeds back into."""
    lin = fig11_hold
    assert lin.states == ["drive.z", "cap.pc", "piston.v", "piston.x"]
    p, formulation = cylinder_model.from_diagram(FIG11)
    z, p1, v, x = lin.point.y
    y = np.array([x, v, p1])
    assert 0.65 < 0.9 < p.t1  # after the extension (240 pulses by 0.65 s), before the return

    def hand(state):
        return cylinder_model.rhs(0.9, state, p, formulation, float(p.pulses), 0.9, 0.0)

    a_hand = central_jacobian(hand, y, steps(y, np.array([1e-3, 1e-1, 1e7])))
    # blockflow's A restricted to (x, v, p1), in the hand model's order
    order = [3, 2, 1]
    a_bf = lin.A[np.ix_(order, order)]
    rel = np.abs(a_bf - a_hand) / np.maximum(np.abs(a_hand), 1e-300)
    assert np.max(rel[a_hand != 0]) < 5e-9  # measured 5.2e-10 (d(dv/dt)/dv), the rest 0
    assert np.all(a_bf[a_hand == 0] == 0)
    np.testing.assert_array_equal(lin.A[1:, 0], 0.0)  # the cylinder ignores the drive's lag
    hand_values = np.sort_complex(np.linalg.eigvals(a_hand))
    ours = np.sort_complex(np.array([m.value for m in lin.modes if m.value.real > -5000]))
    err = np.max(np.abs(ours - hand_values) / np.abs(hand_values))
    assert err < 2e-10  # measured 1.8e-11
    drive = [m for m in lin.modes if m.value.real <= -5000]
    assert len(drive) == 1 and drive[0].value.real == pytest.approx(-1e4, rel=1e-14)  # 0
    # the hold's oscillating mode: 578 Hz, damping 0.024 (cap pressure and piston velocity)
    osc = [m for m in lin.modes if m.value.imag > 0]
    assert len(osc) == 1
    lam = complex(hand_values[np.argmax(hand_values.imag)])
    assert osc[0].frequency_hz == pytest.approx(abs(lam) / (2 * math.pi), rel=4e-12)  # 3.9e-13
    assert osc[0].damping == pytest.approx(-lam.real / abs(lam), rel=8e-9)  # measured 7.6e-10
    top = sorted(osc[0].participation, key=osc[0].participation.get)[-2:]
    assert set(top) == {"piston.v", "cap.pc"}
    print(f"fig11 hold eigenvalues: {[m.value for m in lin.modes]}, err {err:.2g}")


def test_fig11_inputs_load_and_command(fig11_hold):
    """B by hand: the load force acts on the mass alone (-1/m on dv/dt); the command enters the
    spool opening x_v = x_m - x_p, so its column is minus the piston position's column in the
    rows that see x_v (the drive lag and the cap pressure), D = 0 for piston.x."""
    lin = fig11_hold
    p, _ = cylinder_model.from_diagram(FIG11)
    np.testing.assert_allclose(lin.B[:, 0], [0.0, 0.0, -1 / p.mass, 0.0], rtol=3e-9, atol=0)
    # the cap row of x also holds the volume change A1 v-term (zero at v ~ 0): compare with
    # the hand model's derivative of dp1/dt with respect to x_m alone
    z, p1, v, x = lin.point.y

    def dp1(xm_offset: float) -> float:
        n = p.pulses + xm_offset / p.x_step
        return cylinder_model.rhs(0.9, [x, v, p1], p, "signal", n, 0.9, 0.0)[2]

    h = 1e-6 * 3e-3
    b_cap = (dp1(h) - dp1(-h)) / (2 * h)
    assert lin.B[1, 1] == pytest.approx(b_cap, rel=2e-10)  # measured 2.1e-11
    assert lin.B[0, 1] == pytest.approx(1e4, rel=1e-14)  # dz/dt = (u - z) / tau: measured 0
    assert lin.B[2, 1] == 0.0 and lin.B[3, 1] == 0.0
    np.testing.assert_array_equal(lin.D, 0.0)
    np.testing.assert_array_equal(lin.C, [[0.0, 0.0, 0.0, 1.0]])
    # at DC the servo follows its command, x_p = x_m - (the opening that balances the flows):
    # gain 1, but for the pressure still settling at 0.9 s (dp1/dt != 0), whose volume term
    # -dp1/dt A1 / V adds to d(dp1/dt)/dx: G(0) = 1 / (1 + dp1/dt A1 / (V b_cap)) (2.6e-8 off 1)
    volume = p.V0 + p.A1 * x
    g0 = 1 / (1 + lin.point.derivatives[1] * p.A1 / (volume * b_cap))
    g = lin.frequency_response(np.array([0.0]))[0, 0, 1]
    assert abs(g / g0 - 1) < 1.5e-9  # measured 1.6e-10


def test_fig11_steady_start_is_the_static_balance():
    """The cap pressure that holds the piston against supply x annulus and the load (the
    diagram's p_bal, by hand); the piston at minus the leakage-balance opening (x_m = 0), the
    drive lag at the opening, the piston at rest."""
    d = load_diagram(FIG11)
    ss = steady_state(compile_diagram(d))
    p, _ = cylinder_model.from_diagram(FIG11)
    z, p1, v, x = ss.y
    assert p1 == pytest.approx(d.globals["p_bal"], rel=1e-15)  # measured 0 (bitwise)
    assert p1 == pytest.approx(p.p_bal, rel=1e-15)  # the hand model's own p_bal: measured 0
    opening = cylinder_model.hold_opening(p)
    assert x == pytest.approx(-opening, rel=4e-11)  # measured 3.8e-12
    assert z == pytest.approx(opening, rel=7e-11)  # measured 6.8e-12
    assert abs(v) < 3e-27  # measured 2.7e-28 m/s
    assert np.all(np.abs(ss.derivatives) <= ss.tolerance)
    assert ss.undetermined == []
    print(f"fig11 steady cap pressure {p1!r} Pa, p_bal {d.globals['p_bal']!r} Pa")


# ---- no steady state ---------------------------------------------------------------------------
FREE_MASS = """\
blockflow: 1
name: free_mass
blocks:
  mass:   {type: MAS001, params: {m: 2 kg}}
  EXTRA
connections:
  WIRES
experiment: {t_end: 1 s, print_interval: 1 ms}
"""


def test_a_free_mass_under_a_force_has_no_steady_state(tmp_path, capsys):
    text = FREE_MASS.replace(
        "  EXTRA\n", "  push: {type: FORC}\n  demand: {type: CONS00, params: {k: 10}}\n"
    ).replace("  WIRES\n", "  - push.2 -> mass.1\n  - demand.out -> push.in\n")
    with pytest.raises(SteadyStateError) as info:
        steady_state(compile_diagram(diagram_from_text(text)))
    msg = str(info.value)
    assert info.value.states == ["mass.v"]
    assert "d(mass.v)/dt = -5 m/s²" in msg and "free mass" in msg and "hint:" in msg
    path = tmp_path / "free.yaml"
    path.write_text(text)
    assert main(["steady", str(path)]) == 1
    err = capsys.readouterr().err
    assert "mass.v" in err and "Traceback" not in err
    # a run that starts from the steady state says the same, at the file
    assert main(["run", str(path), "--set", "experiment.initial=steady"]) == 1
    err = capsys.readouterr().err
    assert f"{path}: " in err and "no steady state" in err and "mass.v" in err


def test_a_position_no_equation_fixes_keeps_its_start_value():
    """A mass on a damper: v = 0 at rest wherever it is; x is kept and listed."""
    text = FREE_MASS.replace("params: {m: 2 kg}", "params: {m: 2 kg, x0: 7 mm, v0: 1 m/s}")
    text = text.replace(
        "  EXTRA\n", "  ground: {type: V001}\n  dash: {type: DAM000, params: {c: 30 N*s/m}}\n"
    ).replace("  WIRES\n", "  - ground.1 -> dash.1\n  - mass.1 -> dash.2\n")
    ss = steady_state(compile_diagram(diagram_from_text(text)))
    assert ss.y[0] == pytest.approx(0.0, abs=1e-15)
    assert ss.y[1] == 7e-3 and ss.undetermined == ["mass.x"]


# ---- the commands ------------------------------------------------------------------------------
def test_linearize_json(capsys):
    assert main(["linearize", str(FIG11), "--at", "steady", "--inputs", "load_value.y",
                 "--outputs", "piston.x,cap.p", "--json"]) == 0  # fmt: skip
    out = json.loads(capsys.readouterr().out)
    assert out["states"] == ["drive.z", "cap.pc", "piston.v", "piston.x"]
    assert np.array(out["A"]).shape == (4, 4) and np.array(out["B"]).shape == (4, 1)
    assert np.array(out["C"]).shape == (2, 4) and np.array(out["D"]).shape == (2, 1)
    assert out["operating_point"]["kind"] == "steady"
    p1 = out["operating_point"]["states"]["cap.pc"]
    assert p1 == pytest.approx(load_diagram(FIG11).globals["p_bal"], rel=1e-13)
    for e in out["eigenvalues"]:
        lam = complex(e["re"], e["im"])
        assert e["frequency_hz"] == pytest.approx(abs(lam) / (2 * math.pi), rel=1e-15)
        assert e["damping"] == pytest.approx(-lam.real / abs(lam), rel=1e-15)
    assert out["B"][2][0] == pytest.approx(-1 / 200, rel=1e-8)  # -1/m on dv/dt


def test_linearize_text_and_bode(tmp_path, capsys):
    fig = tmp_path / "bode.png"
    argv = ["linearize", str(FIG11), "--at", "t1 - 0.1 s", "--inputs", "command.y",
            "--outputs", "piston.x", "--bode", str(fig)]  # fmt: skip
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "linearised at t = 0.9 s" in out and "578.14" in out and "±3631.5" in out
    assert f"wrote {fig}" in out
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 10_000


def test_steady_command(capsys):
    assert main(["steady", str(FIG11), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    cap = next(s for s in out["states"] if s["name"] == "cap.pc")
    assert cap["value"] == pytest.approx(load_diagram(FIG11).globals["p_bal"], rel=1e-13)
    assert abs(cap["derivative"]) <= cap["tolerance"] and out["undetermined"] == []
    assert main(["steady", str(FIG11), "--set", "ps=7 MPa"]) == 0
    text = capsys.readouterr().out
    assert "steady state at t = 0 s" in text and "cap.pc" in text


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["--at", "5 s"], ["--at '5 s' = 5 s: outside the run [0, 2] s", "'steady'"]),
        (["--at", "soon"], ["--at 'soon'", "or 'steady'"]),
        (["--at", "0.9", "--inputs", "load_value.yy"], ["'load_value.yy'", "'load_value.y'"]),
        (["--at", "0.9", "--inputs", "piston.x"], ["is a state", "piston.x1"]),
        (["--at", "0.9", "--inputs", "load.u"], ["block input", "(load_value.y)"]),
        (["--at", "0.9", "--outputs", "piston.xx"], ["--outputs 'piston.xx'", "'piston.x'"]),
        (["--at", "0.9", "--bode", "b.png"], ["--bode: needs --inputs and --outputs"]),
        (["--at", "0.9", "--inputs", "a,,b"], ["--inputs 'a,,b': an empty name"]),
    ],
)
def test_linearize_bad_options_are_clean_errors(capsys, argv, expected):
    assert main(["linearize", str(FIG11), *argv]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for text in expected:
        assert text in err, err


def test_commands_help_loads_no_heavy_package():
    from test_lazy_imports import HEAVY, loaded_after

    for command in ("linearize", "steady"):
        code = f"""
            import contextlib, io
            import blockflow.cli
            with contextlib.redirect_stdout(io.StringIO()):
                try:
                    blockflow.cli.main([{command!r}, "--help"])
                except SystemExit as exc:
                    assert exc.code == 0
            """
        assert [m for m in loaded_after(code) if m in HEAVY] == []


TF = """\
blockflow: 1
name: tf
blocks:
  src: {type: CONS00, params: {k: 3}}
  tf:  {type: TF0, params: {num: [2], den: [1, 3, 2]}}
connections:
  - src.out -> tf.in
experiment: {t_end: 1 s, print_interval: 1 ms, rtol: 1e-10}
"""


def test_a_vector_state_transfer_function():
    """G(s) = 2 / (s^2 + 3 s + 2) = 2 / ((s + 1)(s + 2)): poles -1 and -2, static gain 1, so the
    steady output is the input (3); a vector state's entries by index."""
    lin = linearize(diagram_from_text(TF), "steady", ["src.y"], ["tf.y", "tf.x[1]"])
    assert lin.states == ["tf.x[0]", "tf.x[1]"]
    poles = sorted(m.value.real for m in lin.modes)
    assert all(m.value.imag == 0 for m in lin.modes)
    np.testing.assert_allclose(poles, [-2.0, -1.0], rtol=2.5e-10)  # measured 2.5e-11
    assert lin.output_values[0] == pytest.approx(3.0, rel=1e-15)  # measured 0
    w = np.array([0.0, 1.0, 10.0])
    exact = 2 / ((1j * w) ** 2 + 3j * w + 2)
    got = lin.frequency_response(w / (2 * math.pi))[:, 0, 0]
    assert np.max(np.abs(got - exact) / np.abs(exact)) < 8e-11  # measured 7.8e-12


def test_a_diagram_without_states(tmp_path, capsys):
    path = tmp_path / "gain.yaml"
    path.write_text(
        "blockflow: 1\nblocks:\n  src: {type: CONS00, params: {k: 2}}\n"
        "  g: {type: GA00, params: {k: 3}}\nconnections:\n  - src.out -> g.in\n"
        "experiment: {t_end: 1 s, print_interval: 1 ms}\n"
    )
    assert main(["linearize", str(path), "--at", "0", "--inputs", "src.y", "--outputs", "g.y"]) == 0
    out = capsys.readouterr().out
    assert "eigenvalues: none (no states)" in out and "g.y = 6" in out
    assert main(["steady", str(path)]) == 0
    assert "no states" in capsys.readouterr().out
    lin = linearize(load_diagram(path), 0.5, ["src.y"], ["g.y"])
    assert lin.D[0, 0] == pytest.approx(3.0, rel=5e-10) and lin.A.shape == (0, 0)  # 5.6e-11


def test_the_operating_point_on_either_backend(monkeypatch):
    """A run up to TIME on the default backend (compiled where numba is installed) gives the
    same modes and, within its integration error, the same eigenvalues as the Python one: the
    run stops at TIME (its time events and samples too) and hands its modes back."""
    lins = {}
    for backend in ("python", "auto"):
        monkeypatch.setenv("BLOCKFLOW_BACKEND", backend)
        lins[backend] = linearize(load_diagram(FIG11), 0.9)
    py, auto = lins["python"], lins["auto"]
    # STEPPER's n0, t_c, rate; MECMAS21's phase (1: sliding +) and Fhold (Fs = 0 in fig11)
    modes = [240.0, 0.65, 0.0, 1.0, 0.0]
    assert [float(m) for m in auto.point.modes] == py.point.modes == modes
    assert abs(auto.point.y[3] - py.point.y[3]) < 6e-11  # piston.x: measured 6e-12 m
    for a, b in zip(py.modes, auto.modes, strict=True):
        # the slow mode follows the opening, which the two integrations leave 1e-11 m apart
        assert abs(a.value - b.value) / abs(a.value) < 3e-6  # measured 3.0e-7 (slow mode)
