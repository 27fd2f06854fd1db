"""Parameter branches of the mechanical blocks that the per-block tests leave unexercised.

Found by mutation testing (mutmut over ``libraries/``, see the issue-8 report): gravity on the
two-port masses, the coil-geometry stiffness of SD0000A, the lower end stop of the friction masses
(ideal and elastic), stiction at a stop, smooth friction's tanh law, MAS011RT's damped relative
stops, SCREW0's assembly offset, axial port, damping and backlash flanks (the friction masses'
phase logic is in ``test_block_branches_friction.py``).  Each test checks a closed form or a
hand calculation; the tolerance is about 10x the measured error, written beside it.

The mutation run (mutmut 3.x, one worker) needs a copy in which ``libraries/`` sits where it is
imported from (``blockflow.libraries``), so that mutmut's module names match::

    git archive HEAD | tar -x -C /tmp/mut && cd /tmp/mut && mv libraries blockflow/libraries
    # pyproject.toml of the copy: package-dir = { "blockflow" = "blockflow" }, and
    # [tool.mutmut] source_paths = ["blockflow/"], only_mutate = ["blockflow/libraries/*"],
    #   pytest_add_cli_args_test_selection = [the block test files], also_copy = ["conftest.py",
    #   "tests/", "diagrams/"], pytest_add_cli_args = ["-p", "no:timeout", "-q"]
    mutmut run --max-children 1 && mutmut results --all true
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_mechanical_blocks import G, run  # one diagram-from-parts helper for the tier

# ---- MAS002: inclination ----------------------------------------------------------------------


@pytest.mark.parametrize("theta_deg", [20.0, -35.0])
def test_mas002_on_an_incline_accelerates_by_g_sin_theta_plus_the_port_forces(theta_deg):
    """Pushed at port 2 with F2 = 1.5 N and at port 1 with F1 = 0.6 N:
    a = (F2 - F1)/m + g sin(theta), from rest: x = a t^2 / 2, v = a t; port 2 carries -v, -x."""
    tr = run(
        "  push: {type: FORC}\n  src: {type: CONS00, params: {k: 1.5}}\n"
        "  push1: {type: FORC}\n  src1: {type: CONS00, params: {k: 0.6}}\n"
        f"  mass: {{type: MAS002, params: {{m: 3 kg, theta: {theta_deg} deg}}}}\n",
        "  - src.out -> push.1\n  - push.2 -> mass.2\n  - src1.out -> push1.1\n"
        "  - push1.2 -> mass.1\n",
        "  t_end: 0.5 s\n  print_interval: 10 ms\n  rtol: 1e-10\n",
    )
    a = (1.5 - 0.6) / 3.0 + G * math.sin(math.radians(theta_deg))
    t = tr.t
    np.testing.assert_allclose(tr["mass.a"], a, rtol=1e-14)  # measured 0 (exact arithmetic)
    np.testing.assert_allclose(tr["mass.v"], a * t, atol=1e-14)  # measured 8.9e-16
    np.testing.assert_allclose(tr["mass.x"], 0.5 * a * t**2, rtol=2e-9)  # measured 1.7e-10
    np.testing.assert_array_equal(tr["mass.x2"], -tr["mass.x"])


# ---- SD0000A: stiffness from the coil geometry -----------------------------------------------


def test_sd0000a_geometry_stiffness_gives_the_helical_spring_rate():
    """k = G d^4 / (8 D^3 n): steel wire d = 2 mm, coil D = 20 mm, n = 10 turns,
    G = 79.3 GPa -> k = 1982.5 N/m (hand calculation); the rate parameter k is ignored.
    A 2 kg mass on it oscillates at sqrt(k/m); the preload force0 shifts the rest point."""
    k = 79.3e9 * 0.002**4 / (8 * 0.02**3 * 10)
    assert k == pytest.approx(1982.5, rel=1e-12)
    tr = run(
        "  ground: {type: V001}\n"
        "  spring: {type: SD0000A, params: {stiffmode: geometry, k: 1 N/m, c: 0, G: 79.3 GPa,"
        " wdiam: 2 mm, sdiam: 20 mm, ncoils: 10, force0: 5 N}}\n"
        "  mass:   {type: MAS001, params: {m: 2 kg, x0: 1 mm}}\n",
        "  - ground.1 -> spring.1\n  - mass.1 -> spring.2\n",
        "  t_end: 0.5 s\n  print_interval: 0.5 ms\n  rtol: 1e-11\n",
    )
    np.testing.assert_allclose(tr["spring.kval"], k, rtol=1e-14)
    # m x'' = -(force0 + k x): x = -force0/k + (x0 + force0/k) cos(w t)
    w, xe = math.sqrt(k / 2.0), -5.0 / k
    x_exact = xe + (0.001 - xe) * np.cos(w * tr.t)
    assert np.max(np.abs(tr["mass.x"] - x_exact)) < 4e-12  # measured 4.1e-13
    np.testing.assert_allclose(
        tr["spring.Fs"], 5.0 + k * tr["mass.x"], rtol=1e-12, atol=1e-12
    )  # measured 0


def test_sd0000a_damping_uses_the_sum_of_both_end_velocities():
    """Both ends moved by VELC02 sources (v1 = 0.2, v2 = 0.1 m/s into the spring): the force is
    force0 + k (x1 + x2) + c (v1 + v2) with x_i = v_i t."""
    tr = run(
        "  u1: {type: CONS00, params: {k: 0.2}}\n  u2: {type: CONS00, params: {k: 0.1}}\n"
        "  s1: {type: VELC02}\n  s2: {type: VELC02}\n"
        "  spring: {type: SD0000A, params: {k: 500 N/m, c: 30 N*s/m, force0: -2 N}}\n",
        "  - u1.out -> s1.1\n  - u2.out -> s2.1\n  - s1.2 -> spring.1\n  - s2.2 -> spring.2\n",
        "  t_end: 0.2 s\n  print_interval: 10 ms\n  rtol: 1e-10\n",
    )
    t = tr.t
    expected = -2.0 + 500.0 * 0.3 * t + 30.0 * 0.3
    np.testing.assert_allclose(tr["spring.F1"], expected, rtol=4e-15)  # measured 3.6e-16
    np.testing.assert_allclose(tr["spring.F2"], expected, rtol=4e-15)
    np.testing.assert_allclose(tr["spring.x"], 0.3 * t, atol=1e-16)  # measured 1.4e-17


# ---- friction masses: the lower stop, stiction at a stop, smooth friction ----------------------

STOP_BLOCKS = """\
  force: {type: STEP0, params: {out0: OUT0, out1: OUT1, t0: T0}}
  push:  {type: FORC}
  free:  {type: F000}
  mass:  {type: TYPE, params: {m: 1 kg, stops: STOPS, xmin: -10 mm, xmax: 1 m}}
"""
STOP_WIRES = "  - force.out -> push.1\n  - push.2 -> mass.2\n  - mass.1 -> free.1\n"


def stop_blocks(code, stops, out0, out1, t0):
    return (
        STOP_BLOCKS.replace("TYPE", code)
        .replace("STOPS", stops)
        .replace("OUT0", str(out0))
        .replace("OUT1", str(out1))
        .replace("T0", t0)
    )


@pytest.mark.parametrize("code", ["MAS005", "MECMAS21"])
def test_ideal_lower_stop_holds_the_mass_until_the_force_pulls_it_away(code):
    """-2 N on 1 kg: x = -t^2 reaches xmin = -10 mm at t = 0.1 s (a state event), is held there
    (phase 3, v = 0, the stop pushes back with +2 N) and leaves when the force turns to +2 N at
    1 s: x = -0.01 + (t - 1)^2."""
    tr = run(
        stop_blocks(code, "ideal", -2, 2, "1 s"),
        STOP_WIRES,
        "  t_end: 1.08 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
    )
    t, x = tr.t, tr["mass.x"]
    held = tr["mass.ph"] == 3.0
    assert t[held][0] == pytest.approx(0.1, abs=7e-12)  # measured 6.9e-13
    assert t[held][-1] < 1.0
    assert np.all(x[held] == -0.01) and np.all(tr["mass.v"][held] == 0.0)
    np.testing.assert_allclose(tr["mass.Fstop"][held], 2.0, rtol=1e-15)
    before = t < 0.1
    np.testing.assert_allclose(x[before], -(t[before] ** 2), atol=1.4e-12)  # measured 1.4e-13
    after = t >= 1.0
    assert np.all(tr["mass.ph"][after] == 1.0)
    # measured 1.4e-10 (relative, at the smallest |x| just after the release)
    np.testing.assert_allclose(x[after], -0.01 + (t[after] - 1.0) ** 2, rtol=1.4e-9)


def test_ideal_stop_with_stiction_holds_against_a_pull_below_fs():
    """Fc = 1 N, Fs = 3 N, -5 N from rest: breaks away at once (|-5| > Fs), slides with
    a = -5 + Fc = -4, so x = -2 t^2 reaches -10 mm at t = sqrt(0.005); held at the stop.  The
    force turns to +2 N (< Fs) at 0.5 s: the mass stays at the stop (phase 3, x = xmin)."""
    tr = run(
        stop_blocks("MAS005", "ideal", -5, 2, "0.5 s"),
        STOP_WIRES,
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
        overrides={"mass.Fc": "1 N", "mass.Fs": "3 N"},
    )
    t, x = tr.t, tr["mass.x"]
    t_hit = math.sqrt(0.005)
    before = t < t_hit - 1e-9  # the event instant itself is recorded in the new phase
    assert np.all(tr["mass.ph"][before] == 2.0)  # sliding in -x from the start
    np.testing.assert_allclose(x[before], -2.0 * t[before] ** 2, atol=1.4e-12)  # meas. 1.4e-13
    np.testing.assert_allclose(tr["mass.Ff"][before][1:], -1.0, rtol=1e-15)  # Coulomb, along -x
    held = tr["mass.ph"] == 3.0
    assert t[held][0] == pytest.approx(t_hit, abs=5e-12)  # measured 4.9e-13
    assert np.all(held[t >= t_hit + 1e-3])  # still held after the +2 N pull
    assert np.all(x[t >= t_hit + 1e-3] == -0.01)


def test_ideal_stop_with_stiction_released_by_a_pull_above_fs():
    """As above, but the pull is +5 N > Fs at 0.5 s: the mass leaves the stop and slides with
    a = 5 - Fc = 4: x = -0.01 + 2 (t - 0.5)^2."""
    tr = run(
        stop_blocks("MAS005", "ideal", -5, 5, "0.5 s"),
        STOP_WIRES,
        "  t_end: 0.6 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
        overrides={"mass.Fc": "1 N", "mass.Fs": "3 N"},
    )
    t, x = tr.t, tr["mass.x"]
    after = t >= 0.5
    assert np.all(tr["mass.ph"][after] == 1.0)
    expected = -0.01 + 2.0 * (t[after] - 0.5) ** 2
    np.testing.assert_allclose(x[after], expected, rtol=1e-9, atol=3e-12)  # measured 2.5e-13


@pytest.mark.parametrize("code", ["MAS005", "MECMAS21"])
def test_elastic_lower_stop_penetrates_by_force_over_stiffness(code):
    """-2 N into an elastic lower stop kc = 2e5 N/m: rests at xmin - 2/kc with the stop pushing
    +2 N; no events; the contact never pulls (Fstop >= 0)."""
    tr = run(
        stop_blocks(code, "elastic", -2, -2, "10 s"),
        STOP_WIRES,
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-9\n",
        overrides={"mass.kc": "2e5 N/m", "mass.cc": "2000 N*s/m"},
    )
    assert tr.final("mass.x") == pytest.approx(-0.01 - 2.0 / 2e5, rel=4e-12)  # measured 3.8e-13
    assert tr.final("mass.Fstop") == pytest.approx(2.0, rel=8e-9)  # measured 7.9e-10
    assert np.all(tr["mass.Fstop"] >= 0.0)
    assert np.all(tr["mass.Fstop"][tr["mass.x"] > -0.01] == 0.0)  # no force before contact
    assert tr.stats["state_events"] == 0


def test_elastic_stop_contact_damping_only_pushes():
    """A 1 kg mass at 1 m/s hits an elastic lower stop (kc = 1e4 N/m, cc = 50 N*s/m, no force):
    while in contact m x'' = kc (xmin - x) - cc v as long as that is >= 0 (a damped oscillator
    started at the wall with v = -1 m/s), then the stop lets go (no pull).  Closed form of the
    contact phase, and the rebound speed below the impact speed."""
    tr = run(
        "  l: {type: F000}\n  r: {type: F000}\n"
        "  mass: {type: MAS005, params: {m: 1 kg, v0: -1 m/s, x0: -10 mm, stops: elastic,"
        " xmin: -10 mm, xmax: 1 m, kc: 1e4 N/m, cc: 50 N*s/m}}\n",
        "  - mass.1 -> l.1\n  - mass.2 -> r.1\n",
        "  t_end: 0.1 s\n  print_interval: 0.05 ms\n  rtol: 1e-11\n  max_step: 0.05 ms\n",
    )
    t = tr.t
    zeta_w, wd = 25.0, math.sqrt(1e4 - 25.0**2)
    pen = np.exp(-zeta_w * t) * np.sin(wd * t) / wd  # xmin - x for x(0) = xmin, v(0) = -1
    force = 1e4 * pen - 50.0 * tr["mass.v"]
    first_release = np.argmax((force < 0) & (t > 1e-4))
    early = t < t[first_release] - 1e-4
    np.testing.assert_allclose(-0.01 - tr["mass.x"][early], pen[early], atol=7e-15)  # 6.5e-16
    assert np.all(tr["mass.Fstop"] >= 0.0)
    np.testing.assert_allclose(tr["mass.a"], tr["mass.Fstop"] / 1.0, rtol=1e-15)  # m a = Fstop
    assert 0.0 < tr.final("mass.v") < 1.0


def test_smooth_friction_is_coulomb_tanh_plus_viscous():
    """friction: smooth, v_eps = 0.05 m/s, Fc = 2 N, cv = 3 N*s/m: Ff = cv v + Fc tanh(v/v_eps)
    at every sample (checked against the recorded v), and the mass decelerates by Ff / m."""
    tr = run(
        "  left: {type: F000}\n  right: {type: F000}\n"
        "  mass: {type: MECMAS21, params: {m: 1 kg, Fc: 2 N, cv: 3 N*s/m, v0: 1 m/s,"
        " friction: smooth, v_eps: 0.05 m/s}}\n",
        "  - mass.1 -> left.1\n  - mass.2 -> right.1\n",
        "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-10\n",
    )
    v = tr["mass.v"]
    ff = 3.0 * v + 2.0 * np.tanh(v / 0.05)
    np.testing.assert_allclose(tr["mass.Ff"], ff, atol=9e-15)  # measured 8.9e-16
    np.testing.assert_allclose(tr["mass.a"], -ff, atol=9e-15)  # measured 8.9e-16
    # while tanh ~ 1 (v >> v_eps): v = (1 + Fc/cv) exp(-cv t) - Fc/cv
    fast = v > 0.3
    v_exact = (1.0 + 2.0 / 3.0) * np.exp(-3.0 * tr.t[fast]) - 2.0 / 3.0
    np.testing.assert_allclose(v[fast], v_exact, atol=2e-6)  # measured 1.9e-7 (tanh(6) ~ 1)


def test_mas001_acceleration_with_a_port_force_and_gravity():
    """MAS001, m = 2 kg, theta = 10 degree, pushed at its port with F1 = 3 N (compressing the
    source, so the mass feels -F1): a = -F1/m + g sin(theta), x = a t^2 / 2."""
    tr = run(
        "  src: {type: CONS00, params: {k: 3}}\n  push: {type: FORC}\n"
        "  mass: {type: MAS001, params: {m: 2 kg, theta: 10 deg}}\n",
        "  - src.out -> push.1\n  - push.2 -> mass.1\n",
        "  t_end: 0.5 s\n  print_interval: 10 ms\n  rtol: 1e-10\n",
    )
    a = -1.5 + G * math.sin(math.radians(10.0))
    np.testing.assert_allclose(tr["mass.a"], a, rtol=1e-15)  # measured 0
    np.testing.assert_allclose(tr["mass.x"], 0.5 * a * tr.t**2, rtol=2e-9)  # measured 2e-10


# ---- MAS011RT: relative stops with contact damping -------------------------------------------

SPOOL = """\
  wall: {type: V001}
  c1: {type: CONS00, params: {k: F1}}
  s1: {type: FORC}
  c2: {type: CONS00, params: {k: F2}}
  s2: {type: FORC}
  spool: {type: MAS011RT, params: {m: 0.05 kg, ks: 1e4 N/m, cs: 20 N*s/m, xmin: -1 mm,
          xmax: 1 mm}}
"""
SPOOL_WIRES = (
    "  - wall.1 -> spool.s3\n  - c1.out -> s1.1\n  - s1.2 -> spool.p1\n"
    "  - c2.out -> s2.1\n  - s2.2 -> spool.p2\n"
)


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_mas011rt_relative_stop_contact_is_a_damped_oscillator(side):
    """Sleeve fixed, net force F = F2 - F1 = +/-1.5 N on 50 g: free flight to the stop at
    +/-1 mm, then m pen'' = |F| - ks pen - cs pen' (pen'(0) = the impact speed) while the stop
    pushes, and rest at pen = |F| / ks with R = F, F3 = -R (closed forms)."""
    f1, f2 = (0.5, 2.0) if side > 0 else (2.0, 0.5)
    blocks = SPOOL.replace("F1", str(f1)).replace("F2", str(f2))
    tr = run(blocks, SPOOL_WIRES, "  t_end: 0.1 s\n  print_interval: 0.02 ms\n  rtol: 1e-11\n")
    t, x = tr.t, tr["spool.x"]
    acc = 1.5 / 0.05
    t_hit = math.sqrt(2 * 1e-3 / acc)
    free = t < t_hit
    np.testing.assert_allclose(x[free], side * 0.5 * acc * t[free] ** 2, atol=1e-17)  # 1.1e-18
    tau = t[~free] - t_hit
    wd, decay = math.sqrt(1e4 / 0.05 - 200.0**2), 200.0
    a_c = -1.5 / 1e4
    b_c = (acc * t_hit + decay * a_c) / wd
    pen = 1.5 / 1e4 + np.exp(-decay * tau) * (a_c * np.cos(wd * tau) + b_c * np.sin(wd * tau))
    assert np.all(1e4 * pen + 20.0 * np.gradient(pen, tau) > -1e-6)  # the stop never lets go
    np.testing.assert_allclose(side * x[~free] - 1e-3, pen, atol=7e-13)  # measured 6.8e-14
    np.testing.assert_allclose(tr.final("spool.R"), side * 1.5, rtol=1.2e-7)  # 1.2e-8 (decay)
    np.testing.assert_allclose(tr["spool.F3"], -tr["spool.R"], rtol=1e-15)


def stop_law(xr, vr, ks, cs, lo=-1e-3, hi=1e-3):
    """MAS011RT's documented push-only relative stop force (hand formula)."""
    out = np.zeros_like(xr)
    up, down = xr > hi, xr < lo
    out[up] = np.maximum(0.0, ks * (xr[up] - hi) + cs * vr[up])
    out[down] = np.minimum(0.0, ks * (xr[down] - lo) + cs * vr[down])
    return out


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_mas011rt_light_damping_bounces_and_the_stop_never_pulls(side):
    """cs = 2 N*s/m: the spool bounces off the stop; R = Fst at every sample follows the
    push-only law from the recorded xr, vr, including the instants where the spring-damper
    would pull (clipped to 0)."""
    f1, f2 = (0.5, 2.0) if side > 0 else (2.0, 0.5)
    blocks = SPOOL.replace("F1", str(f1)).replace("F2", str(f2)).replace("cs: 20", "cs: 2")
    tr = run(blocks, SPOOL_WIRES, "  t_end: 0.1 s\n  print_interval: 0.02 ms\n  rtol: 1e-11\n")
    law = stop_law(tr["spool.xr"], tr["spool.vr"], 1e4, 2.0)
    pen, rate = side * tr["spool.xr"] - 1e-3, side * tr["spool.vr"]  # into the stop
    assert np.any((pen > 0) & (1e4 * pen + 2.0 * rate < 0))  # the clip is exercised
    np.testing.assert_allclose(tr["spool.R"], law, rtol=0, atol=1e-12)  # measured 0


# ---- SCREW0: assembly offset, axial port, damping, backlash ----------------------------------

SCREW = """\
  frame: {type: W000}
  un: {type: CONS00, params: {k: VN}}
  nut: {type: VELC02, params: {x0: XN0}}
  ua: {type: CONS00, params: {k: VA}}
  ax: {type: VELC02}
  screw: {type: SCREW0, params: PARAMS}
"""
SCREW_WIRES = (
    "  - frame.1 -> screw.screw\n  - un.out -> nut.1\n  - nut.2 -> screw.nut\n"
    "  - ua.out -> ax.1\n  - ax.2 -> screw.axial\n"
)


def screw_run(vn, xn0, va, params):
    blocks = (
        SCREW.replace("VN", repr(vn))
        .replace("XN0", f"{xn0!r} m")
        .replace("VA", repr(va))
        .replace("PARAMS", params)
    )
    return run(blocks, SCREW_WIRES, "  t_end: 0.1 s\n  print_interval: 0.1 ms\n  rtol: 1e-10\n")


def test_screw0_linear_contact_with_offset_axial_motion_and_damping():
    """Screw not turning (w = 0), nut at 0.1 mm/s, screw axially at -0.03 mm/s, d0 = 5 um:
    d = x + xa - d0, F = k d + c (v + va), Fa = F, T = r F (eta = 1).  With bl = 0 the
    contact pulls (F(0) = -1.5 N), and the damping c (v + va) = 3.5 N makes it push while
    d < 0 still (0.021 s < t < 0.071 s)."""
    k, c, d0, vn, va = 1e6, 5e4, 5e-6, 1e-4, -3e-5
    tr = screw_run(vn, 0.0, va, f"{{k: {k}, c: {c}, d0: {d0} m}}")
    d = (vn + va) * tr.t - d0
    f = k * d + c * (vn + va)
    np.testing.assert_allclose(tr["screw.d"], d, atol=4e-20)  # measured 4.2e-21
    np.testing.assert_allclose(tr["screw.F"], f, atol=4.5e-14)  # measured 4.4e-15
    np.testing.assert_allclose(tr["screw.Fa"], f, atol=4.5e-14)
    np.testing.assert_allclose(tr["screw.T"], 3e-3 / (2 * math.pi) * f, atol=2e-17)  # 2.2e-18
    assert tr["screw.F"][0] < 0.0
    assert np.any((tr["screw.F"] > 0.0) & (tr["screw.d"] < 0.0))


@pytest.mark.parametrize("v", [2.4e-4, -2.4e-4])
def test_screw0_backlash_flanks_push_only_with_damping(v):
    """bl = 10 um, nut swept across d = -/+12 um at 0.24 mm/s either way (screw fixed): F = 0
    in the gap |d| <= 5 um, even where the damping c v alone would pull; beyond,
    min(0, k (d + bl/2) + c v) on the - flank and max(0, k (d - bl/2) + c v) on the + flank
    (hand formula)."""
    k, c = 2e6, 3e3
    start = -12e-6 if v > 0 else 12e-6
    tr = screw_run(v, start, 0.0, f"{{k: {k}, c: {c}, bl: 10 um}}")
    d = start + v * tr.t
    expected = np.where(
        d > 5e-6,
        np.maximum(0.0, k * (d - 5e-6) + c * v),
        np.where(d < -5e-6, np.minimum(0.0, k * (d + 5e-6) + c * v), 0.0),
    )
    assert np.any(expected < 0.0) and np.any(expected > 0.0) and np.any(expected == 0.0)
    np.testing.assert_allclose(tr["screw.F"], expected, atol=2e-13)  # measured 2e-14 N
