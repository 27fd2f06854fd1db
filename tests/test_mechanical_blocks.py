"""Linear mechanical blocks against closed-form answers and conservation laws."""

from __future__ import annotations

import math

import numpy as np
import pytest

import blockflow

G = 9.80665


def run(blocks: str, connections: str, experiment: str, overrides=None) -> blockflow.Trace:
    text = (
        "blockflow: 1\nname: t\nblocks:\n"
        + blocks
        + "connections:\n"
        + connections
        + "experiment:\n"
        + experiment
    )
    return blockflow.simulate(
        blockflow.compile_diagram(blockflow.diagram_from_text(text, overrides=overrides))
    )


SPRING_MASS = """\
  ground: {type: V001}
  spring: {type: SD0000A, params: {k: 4000 N/m, c: 0}}
  mass:   {type: MAS001, params: {m: 2.5 kg, x0: 10 mm}}
"""
SPRING_MASS_WIRES = "  - ground.1 -> spring.1\n  - mass.1 -> spring.2\n"


def test_spring_mass_frequency():
    tr = run(
        SPRING_MASS, SPRING_MASS_WIRES, "  t_end: 1 s\n  print_interval: 0.1 ms\n  rtol: 1e-10\n"
    )
    x, t = tr["mass.x"], tr.t
    up = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    # linear interpolation of the upward zero crossings, then the mean period
    tc = t[up] - x[up] * (t[up + 1] - t[up]) / (x[up + 1] - x[up])
    period = (tc[-1] - tc[0]) / (len(tc) - 1)
    assert len(tc) >= 5
    assert period == pytest.approx(2 * math.pi * math.sqrt(2.5 / 4000), rel=1e-6)
    # and the trajectory itself: x0 cos(w t)
    w = math.sqrt(4000 / 2.5)
    assert np.max(np.abs(x - 0.01 * np.cos(w * t))) < 1e-8


def test_undamped_two_mass_chain_conserves_energy():
    """ground - k1 - MAS002 - k2 - MAS001: kinetic + spring energy is constant."""
    blocks = """\
  ground: {type: V001}
  k1:     {type: SD0000A, params: {k: 3000 N/m, c: 0}}
  m1:     {type: MAS002, params: {m: 1.5 kg, v0: 0.2 m/s}}
  k2:     {type: SD0000A, params: {k: 1200 N/m, c: 0}}
  m2:     {type: MAS001, params: {m: 0.7 kg, x0: -15 mm}}
"""
    wires = "  - ground.1 -> k1.1\n  - k1.2 -> m1.1\n  - m1.2 -> k2.1\n  - k2.2 -> m2.1\n"
    tr = run(blocks, wires, "  t_end: 2 s\n  print_interval: 1 ms\n  rtol: 1e-11\n")
    energy = (
        0.5 * 1.5 * tr["m1.v"] ** 2
        + 0.5 * 0.7 * tr["m2.v"] ** 2
        + 0.5 * 3000 * tr["k1.x"] ** 2
        + 0.5 * 1200 * tr["k2.x"] ** 2
    )
    e0 = 0.5 * 1.5 * 0.2**2 + 0.5 * 1200 * 0.015**2
    assert energy[0] == pytest.approx(e0, rel=1e-14)
    assert np.max(np.abs(energy - e0)) / e0 < 1e-7
    # port 2 of MAS002 carries the reversed motion; SD0000A's compression is x1 + x2
    np.testing.assert_array_equal(tr["m1.v2"], -tr["m1.v"])
    np.testing.assert_array_equal(tr["k2.x"], -tr["m1.x"] + tr["m2.x"])


def test_gravity_sags_a_hanging_mass_by_mg_over_k():
    """theta = +90 degree: +x points down; a damped spring-mass settles at m g / k."""
    tr = run(
        "  ground: {type: V001}\n"
        "  spring: {type: SD0000A, params: {k: 1000 N/m, c: 40 N*s/m}}\n"
        "  mass:   {type: MAS001, params: {m: 2 kg, theta: 90 deg}}\n",
        SPRING_MASS_WIRES,
        "  t_end: 5 s\n  print_interval: 10 ms\n  rtol: 1e-9\n",
    )
    assert tr.final("mass.x") == pytest.approx(2 * G / 1000, rel=1e-6)
    assert tr["mass.a"][0] == pytest.approx(G, rel=1e-15)


def test_damper_decay():
    tr = run(
        "  ground: {type: V001}\n  dash: {type: DAM000, params: {c: 30 N*s/m}}\n"
        "  mass: {type: MAS001, params: {m: 3 kg, v0: 2 m/s}}\n",
        "  - ground.1 -> dash.1\n  - mass.1 -> dash.2\n",
        "  t_end: 0.5 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
    )
    np.testing.assert_allclose(tr["mass.v"], 2 * np.exp(-10 * tr.t), rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(tr["mass.x"], 0.2 * (1 - np.exp(-10 * tr.t)), atol=1e-9)


LAG_SOURCE = """\
  sine: {type: SIN0, params: {f: 5 Hz, a: 20 mm}}
  road: {type: XVLC01, params: {tau: 1 ms, V0: VZERO}}
  free: {type: F000}
"""


@pytest.mark.parametrize("v0", [0.0, 0.3])
def test_xvlc01_lag_differentiator(v0):
    """dz/dt = (u - z)/tau, z(0) = u(0) - tau V0, u = a sin(w t): closed form."""
    tr = run(
        LAG_SOURCE.replace("VZERO", f"{v0} m/s"),
        "  - sine.out -> road.1\n  - road.2 -> free.1\n",
        "  t_end: 0.4 s\n  print_interval: 0.1 ms\n  rtol: 1e-10\n",
    )
    a, w, tau, t = 0.02, 2 * math.pi * 5, 1e-3, tr.t
    zp = a * (np.sin(w * t) - w * tau * np.cos(w * t)) / (1 + (w * tau) ** 2)
    c = -tau * v0 + a * w * tau / (1 + (w * tau) ** 2)
    z = zp + c * np.exp(-t / tau)
    v = (a * np.sin(w * t) - z) / tau
    np.testing.assert_array_equal(tr["road.x"], tr["sine.output"])
    assert tr["road.v"][0] == pytest.approx(v0, abs=1e-12)
    assert np.max(np.abs(tr["road.v"] - v)) < 1e-6 * a * w
    # after the transient the velocity lags the true derivative by atan(w tau)
    late = t > 0.1
    ideal = a * w * np.cos(w * t - math.atan(w * tau)) / math.sqrt(1 + (w * tau) ** 2)
    assert np.max(np.abs(tr["road.v"][late] - ideal[late])) < 1e-6 * a * w


def test_xvlc01_displacement_is_its_input_so_the_lag_state_drives_only_the_velocity():
    """fig11's valve drive: the spool displacement x = u does not depend on the lag state z,
    so z's Jacobian column has one entry (its own row).  Checked against finite differences
    of the rhs: perturbing z changes no other derivative."""
    from pathlib import Path

    from blockflow.sparsity import jacobian_pattern

    fig11 = Path(__file__).resolve().parents[1] / "diagrams" / "fig11_signal_feedback.yaml"
    model = blockflow.compile_diagram(blockflow.load_diagram(fig11))
    names = model.state_names()
    z = names.index("drive.z")
    pattern = jacobian_pattern(model).toarray().astype(bool)
    assert [names[i] for i in np.flatnonzero(pattern[:, z])] == ["drive.z"]
    y = np.array(model.y0, dtype=float) + np.array([1e-4, 1e5, 1e-3, 1e-3])
    base = np.array(model.rhs(0.3, y))
    bumped = y.copy()
    bumped[z] += 1e-6
    column = (np.array(model.rhs(0.3, bumped)) - base) / 1e-6
    others = np.delete(column, z)
    assert np.all(others == 0.0)  # measured: exactly 0 (z enters nothing else)
    assert column[z] == pytest.approx(-1.0 / 1e-4, rel=1e-6)  # d(dz/dt)/dz = -1/tau


def test_velc02_integrates_and_transducer_reads_the_port():
    tr = run(
        "  speed: {type: SIN0, params: {f: 2 Hz, a: 0.5, level0: 0.1}}\n"
        "  drive: {type: VELC02, params: {x0: 5 mm}}\n"
        "  probe: {type: XVSG0, params: {gx: 1000, ox: -5, gv: -1}}\n",
        "  - speed.out -> drive.1\n  - drive.2 -> probe.1\n",
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
    )
    t, w = tr.t, 2 * math.pi * 2
    x = 0.005 + 0.1 * t + 0.5 * (1 - np.cos(w * t)) / w
    np.testing.assert_allclose(tr["drive.x"], x, atol=1e-10)
    np.testing.assert_array_equal(tr["drive.v"], tr["speed.output"])
    np.testing.assert_allclose(tr["probe.sx"], 1000 * tr["drive.x"] - 5, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(tr["probe.sv"], -tr["drive.v"])


# ---- MAS005 / MECMAS21: friction and end stops ------------------------------------------------
FRICTION_BLOCKS = """\
  left:  {type: F000}
  right: {type: F000}
  mass:  {type: TYPE, params: {m: 1 kg, theta: 30 deg, Fc: 3 N, Fs: FS, v0: V0}}
"""
FRICTION_WIRES = "  - mass.1 -> left.1\n  - mass.2 -> right.1\n"


@pytest.mark.parametrize("code", ["MAS005", "MECMAS21"])
def test_coulomb_incline_slides_when_gravity_beats_stiction(code):
    """m g sin(theta) = 4.90 N > Fs = 4.5 N: slides with a = g sin(theta) - Fc/m."""
    blocks = FRICTION_BLOCKS.replace("TYPE", code).replace("FS", "4.5 N").replace("V0", "0")
    tr = run(blocks, FRICTION_WIRES, "  t_end: 1 s\n  print_interval: 10 ms\n  rtol: 1e-10\n")
    a = G * 0.5 - 3.0
    np.testing.assert_allclose(tr["mass.x"], 0.5 * a * tr.t**2, rtol=1e-9, atol=1e-12)
    assert np.all(tr["mass.ph"] == 1.0)
    np.testing.assert_allclose(tr["mass.Ff"][1:], 3.0, rtol=1e-12)


def test_coulomb_incline_sticks_when_stiction_holds():
    blocks = FRICTION_BLOCKS.replace("TYPE", "MAS005").replace("FS", "6 N").replace("V0", "0")
    tr = run(blocks, FRICTION_WIRES, "  t_end: 1 s\n  print_interval: 10 ms\n")
    assert np.all(tr["mass.x"] == 0.0) and np.all(tr["mass.v"] == 0.0)
    assert np.all(tr["mass.ph"] == 0.0)
    np.testing.assert_allclose(tr["mass.Ff"], G * 0.5, rtol=1e-15)  # static friction holds it


def test_mass_thrown_up_an_incline_halts_and_sticks():
    """v0 = -2 m/s against gravity: decelerates at g sin + Fc/m, halts at t* (a state
    event), then stiction (6 N > m g sin) holds it for good."""
    blocks = FRICTION_BLOCKS.replace("TYPE", "MAS005").replace("FS", "6 N").replace("V0", "-2")
    tr = run(blocks, FRICTION_WIRES, "  t_end: 1 s\n  print_interval: 10 ms\n  rtol: 1e-10\n")
    dec = G * 0.5 + 3.0
    t_halt = 2.0 / dec
    stuck = np.nonzero(tr["mass.ph"] == 0.0)[0]
    assert tr.t[stuck[0]] == pytest.approx(t_halt, abs=1e-9)  # the event instant is recorded
    assert tr.final("mass.x") == pytest.approx(-(2.0**2) / (2 * dec), rel=1e-9)
    before = tr.t < t_halt
    np.testing.assert_allclose(
        tr["mass.v"][before], -2.0 + dec * tr.t[before], rtol=1e-9, atol=1e-12
    )
    assert np.all(tr["mass.v"][stuck] == 0.0)


STOP_BLOCKS = """\
  force: {type: STEP0, params: {out0: 2, out1: -2, t0: 1 s}}
  push:  {type: FORC}
  free:  {type: F000}
  mass:  {type: MAS005, params: {m: 1 kg, stops: STOPS, xmin: -1 m, xmax: 10 mm}}
"""
STOP_WIRES = "  - force.out -> push.1\n  - push.2 -> mass.2\n  - mass.1 -> free.1\n"


def test_ideal_stop_holds_the_mass_until_the_force_reverses():
    """+2 N on 1 kg: x = t^2 reaches the 10 mm stop at t = 0.1 s, stays there (v = 0) while
    pushed, and leaves when the force reverses at 1 s: x = 0.01 - (t - 1)^2."""
    tr = run(
        STOP_BLOCKS.replace("STOPS", "ideal"),
        STOP_WIRES,
        "  t_end: 1.08 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
    )
    t, x = tr.t, tr["mass.x"]
    held = tr["mass.ph"] == 4.0
    assert t[held][0] == pytest.approx(0.1, abs=1e-9)
    assert np.all(x[held] == 0.01) and np.all(tr["mass.v"][held] == 0.0)
    assert t[held][-1] < 1.0
    np.testing.assert_allclose(tr["mass.Fstop"][held], -2.0, rtol=1e-15)
    np.testing.assert_allclose(x[t < 0.1], t[t < 0.1] ** 2, rtol=1e-9, atol=1e-12)
    after = t >= 1.0
    np.testing.assert_allclose(x[after], 0.01 - (t[after] - 1.0) ** 2, rtol=1e-9)


def test_elastic_stop_penetrates_by_force_over_stiffness():
    """Elastic stops with smooth (here zero) friction: no events, rests at F / kc inside."""
    tr = run(
        STOP_BLOCKS.replace("STOPS", "elastic").replace("t0: 1 s", "t0: 10 s"),
        STOP_WIRES,
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-9\n",
        overrides={"mass.kc": "2e5 N/m", "mass.cc": "2000 N*s/m", "mass.friction": "smooth"},
    )
    assert tr.final("mass.x") == pytest.approx(0.01 + 2.0 / 2e5, rel=1e-6)
    assert tr.final("mass.Fstop") == pytest.approx(-2.0, rel=1e-6)
    assert np.all(tr["mass.Fstop"] <= 0.0)  # the stop only pushes
    assert tr.stats["state_events"] == 0


def test_smooth_friction_stops_a_sliding_mass_at_the_coulomb_distance():
    tr = run(
        "  left: {type: F000}\n  right: {type: F000}\n"
        "  mass: {type: MAS005, params: {m: 1 kg, Fc: 2 N, v0: 1 m/s, friction: smooth, "
        "v_eps: 1e-5 m/s}}\n",
        FRICTION_WIRES,
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-9\n",
    )
    assert tr.final("mass.x") == pytest.approx(1.0 / (2 * 2.0), rel=1e-4)
    assert abs(tr.final("mass.v")) < 1e-6
    assert tr.stats["state_events"] == 0


def test_ideal_stop_with_a_fixed_step_solver():
    """rk4, h = 50 us: the stop is detected at the end of the step that crosses it (no
    location, as fixed-step AMESim runs); samples before the hit keep the sliding phase."""
    tr = run(
        STOP_BLOCKS.replace("STOPS", "ideal"),
        STOP_WIRES,
        "  t_end: 1.08 s\n  print_interval: 1 ms\n  solver: rk4\n  step: 50 us\n",
    )
    t, x, ph = tr.t, tr["mass.x"], tr["mass.ph"]
    held = ph == 4.0
    assert np.all(ph[t < 0.1] == 1.0)
    assert 0.1 <= t[held][0] <= 0.1 + 1e-3 and t[held][-1] < 1.0
    assert np.all(x[held] == 0.01)
    np.testing.assert_allclose(x[t < 0.1], t[t < 0.1] ** 2, rtol=1e-12, atol=1e-15)
    after = t >= 1.0
    np.testing.assert_allclose(x[after], 0.01 - (t[after] - 1.0) ** 2, rtol=1e-12)
