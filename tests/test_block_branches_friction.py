"""Phase logic of the friction masses (MAS005 / MECMAS21, ``_friction_mass.py``) that the
per-block tests leave unexercised (found by mutation testing, see ``test_block_branches.py``):
forces on both ports with m != 1, stiction without Coulomb friction, the stuck/sliding boundary
|Fa| = Fs, halting and sliding back, breakaway during a run, starting at a stop or inside an
elastic stop, leaving the upper stop against stiction, event friction without dry friction.
Closed forms by hand; tolerances ~10x the measured error, written beside them.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_mechanical_blocks import run  # one diagram-from-parts helper for the tier

EXP = "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-10\n"


def two_forces(mass: str, f1: float, f2: str) -> tuple[str, str]:
    """Port 1 pushed with the constant F1 (compressing the source), port 2 with F2 (a STEP0
    spec or a constant): the net force on the mass along +x is F2 - F1."""
    blocks = (
        f"  c1: {{type: CONS00, params: {{k: {f1}}}}}\n  s1: {{type: FORC}}\n"
        f"  c2: {f2}\n  s2: {{type: FORC}}\n  mass: {mass}\n"
    )
    wires = "  - c1.out -> s1.1\n  - s1.2 -> mass.1\n  - c2.out -> s2.1\n  - s2.2 -> mass.2\n"
    return blocks, wires


@pytest.mark.parametrize("code", ["MAS005", "MECMAS21"])
def test_forces_on_both_ports_and_a_mass_other_than_one(code):
    """m = 2 kg, F1 = 3 N, F2 = 8 N, Coulomb 1 N, viscous 0.5 N*s/m: from rest it breaks away
    along +x (|5| > Fs = 2) and m v' = 5 - 1 - 0.5 v: v = 8 (1 - exp(-t/4))."""
    b, w = two_forces(
        f"{{type: {code}, params: {{m: 2 kg, Fc: 1 N, Fs: 2 N, cv: 0.5 N*s/m, xmin: -1 m, "
        "xmax: 1 m}}",
        3.0,
        "{type: CONS00, params: {k: 8}}",
    )
    tr = run(b, w, EXP)
    v = 8.0 * (1.0 - np.exp(-tr.t / 4.0))
    np.testing.assert_allclose(tr["mass.v"], v, atol=3.4e-12)  # measured 3.4e-13
    np.testing.assert_allclose(tr["mass.a"], (4.0 - 0.5 * v) / 2.0, atol=8.5e-13)  # 8.5e-14
    assert np.all(tr["mass.ph"] == 1.0)


def test_stiction_alone_holds_below_fs():
    """Fc = 0, Fs = 0.5 N (stiction without Coulomb friction): 0.3 N holds it: v = 0, a = 0,
    Ff = Fa (static friction)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 2 kg, Fs: 0.5 N}}", 0.0, "{type: CONS00, params: {k: 0.3}}"
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.ph"] == 0.0) and np.all(tr["mass.x"] == 0.0)
    assert np.all(tr["mass.a"] == 0.0)
    np.testing.assert_allclose(tr["mass.Ff"], 0.3, rtol=1e-15)


def test_stiction_boundary_at_the_start_is_stuck():
    """|Fa| = Fs exactly from the start: stuck ('stuck if |Fa| <= Fs').  Found by this test:
    the breakaway function |Fa| - Fs = 0 used to fire at t = 0 and the mass slid (x = 0.5 m
    after 1 s); fixed by the engine's one crossing rule (1f6baf7)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 2 kg, Fs: 2 N}}", 0.0, "{type: CONS00, params: {k: 2}}"
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.ph"] == 0.0) and np.all(tr["mass.x"] == 0.0)


def test_small_forces_halt_and_slide_back_along_the_force():
    """v0 = -1 m/s against +0.6 N (Fs = 0.3 N, Fc = 0.2 N, 1 kg): decelerates at 0.8 m/s^2,
    halts at t1 = 1.25 s, then slides along +x at 0.4 m/s^2."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 0.2 N, Fs: 0.3 N, v0: -1 m/s}}",
        0.0,
        "{type: CONS00, params: {k: 0.6}}",
    )
    tr = run(b, w, "  t_end: 2 s\n  print_interval: 1 ms\n  rtol: 1e-10\n")
    t, t1 = tr.t, 1.25
    after = t > t1 + 1e-9
    assert np.all(tr["mass.ph"][after] == 1.0)
    np.testing.assert_allclose(tr["mass.v"][after], 0.4 * (t[after] - t1), atol=3e-15)  # 2.2e-16


def test_halts_then_slides_back_when_the_force_beats_stiction():
    """v0 = +1 m/s against F = -5 N (m = 2 kg, Fc = 1 N, Fs = 3 N): decelerates at 3 m/s^2,
    halts at t1 = 1/3 s (event), |Fa| = 5 > Fs: slides back at a = (-5 + 1)/2 = -2 m/s^2."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 2 kg, Fc: 1 N, Fs: 3 N, v0: 1 m/s}}",
        0.0,
        "{type: CONS00, params: {k: -5}}",
    )
    tr = run(b, w, EXP)
    t, t1 = tr.t, 1.0 / 3.0
    x1 = 1.0 * t1 - 1.5 * t1**2
    first, second = t < t1 - 1e-9, t > t1 + 1e-9
    np.testing.assert_allclose(tr["mass.x"][first], t[first] - 1.5 * t[first] ** 2, atol=3e-15)
    assert np.all(tr["mass.ph"][first] == 1.0) and np.all(tr["mass.ph"][second] == 2.0)
    expected = x1 - (t[second] - t1) ** 2
    np.testing.assert_allclose(tr["mass.x"][second], expected, atol=5e-12)  # measured 5e-13


@pytest.mark.parametrize(
    "slope, fs, fc", [(6.0, 3.0, 1.0), (-6.0, 3.0, 1.0), (1.2, 0.6, 0.2)], ids=["+", "-", "small"]
)
def test_breakaway_during_the_run_when_a_ramp_reaches_fs(slope, fs, fc):
    """F = slope * t on 1.5 kg: stuck until |F| = Fs at t_b = Fs/|slope| (state event), then
    slides along F: m v' = slope t - sign(slope) Fc, v = (slope (t^2 - t_b^2)/2
    - sign(slope) Fc (t - t_b)) / m (hand calculation)."""
    b, w = two_forces(
        f"{{type: MAS005, params: {{m: 1.5 kg, Fc: {fc} N, Fs: {fs} N}}}}",
        0.0,
        f"{{type: UD00, params: {{stages: [[0, {slope}, 1 s]]}}}}",
    )
    tr = run(b, w, EXP)
    t, tb, sign = tr.t, fs / abs(slope), math.copysign(1.0, slope)
    stuck, sliding = t < tb - 1e-6, t > tb + 1e-6
    assert np.all(tr["mass.ph"][stuck] == 0.0) and np.all(tr["mass.v"][stuck] == 0.0)
    assert np.all(tr["mass.ph"][sliding] == (1.0 if slope > 0 else 2.0))
    ts = t[sliding]
    v = (0.5 * slope * (ts**2 - tb**2) - sign * fc * (ts - tb)) / 1.5
    np.testing.assert_allclose(tr["mass.v"][sliding], v, atol=4e-12)  # measured 4.2e-13


def test_breakaway_from_inside_an_elastic_stop_counts_the_contact_force():
    """Stuck 10 um inside an elastic lower stop (kc = 1e5 N/m: the contact pushes 1 N along
    +x, cc = 10 N*s/m), Fs = 3 N; an applied ramp 4 N/s along +x breaks it away when
    1 N + 4 t = Fs, at t = 0.5 s (not 0.75 s, as without the contact)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: elastic, xmin: 0, "
        "xmax: 1 m, kc: 1e5 N/m, cc: 10 N*s/m, x0: -1e-5 m}}",
        0.0,
        "{type: UD00, params: {stages: [[0, 4, 1 s]]}}",
    )
    tr = run(b, w, EXP)
    moving = tr["mass.ph"] != 0.0
    assert tr.t[np.argmax(moving)] == pytest.approx(0.5, abs=1e-14)  # measured 0
    before = tr.t < 0.5 - 1e-9
    assert np.all(tr["mass.x"][before] == -1e-5)
    ff = 1.0 + 4.0 * tr.t[before]  # static friction = contact + applied force
    np.testing.assert_allclose(tr["mass.Ff"][before], ff, rtol=1e-15)  # measured 0


@pytest.mark.parametrize("end", ["lower", "upper"])
def test_release_functions_act_only_at_a_stop(end):
    """Sliding freely between ideal stops (v0 = +/-0.5 m/s, 1 kg, no friction) while the force
    ramps through zero (-1 -> +1 N or +1 -> -1 N over 1 s): nothing happens at the zero
    crossing; x = x0 + v0 t + F(t) integrated twice (hand formula)."""
    sign = 1.0 if end == "lower" else -1.0
    b, w = two_forces(
        f"{{type: MAS005, params: {{m: 1 kg, stops: ideal, xmin: -1 m, xmax: 1 m, "
        f"v0: {0.5 * sign} m/s}}}}",
        0.0,
        f"{{type: UD00, params: {{stages: [[{-sign}, {sign}, 1 s]]}}}}",
    )
    tr = run(b, w, EXP)
    t = tr.t
    x = 0.5 * sign * t - 0.5 * sign * t**2 + sign * t**3 / 3.0
    np.testing.assert_allclose(tr["mass.x"], x, atol=8e-13)  # measured 7.9e-14
    assert np.all(tr["mass.ph"] == 1.0)


def test_upper_stop_with_stiction_holds_against_a_pull_below_fs():
    """Pushed into the upper stop (+5 N), pulled with -2 N (< Fs = 3 N) from 0.5 s: held."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: ideal, xmin: -1 m, "
        "xmax: 10 mm}}",
        0.0,
        "{type: STEP0, params: {out0: 5, out1: -2, t0: 0.5 s}}",
    )
    tr = run(b, w, EXP)
    late = tr.t > 0.2
    assert np.all(tr["mass.ph"][late] == 4.0) and np.all(tr["mass.x"][late] == 0.01)


def test_start_at_the_lower_stop_pulled_below_fs_is_held_at_the_stop():
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: ideal, xmin: -10 mm, "
        "xmax: 1 m, x0: -10 mm}}",
        0.0,
        "{type: CONS00, params: {k: 2}}",
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.ph"] == 3.0) and np.all(tr["mass.x"] == -0.01)


def test_leaving_the_upper_stop_without_friction_is_phase_one():
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, stops: ideal, xmin: -1 m, xmax: 10 mm}}",
        0.0,
        "{type: STEP0, params: {out0: 2, out1: -2, t0: 0.5 s}}",
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.ph"][tr.t > 0.5 + 1e-9] == 1.0)
    assert tr.final("mass.x") == pytest.approx(0.01 - 0.25, abs=5e-12)  # measured 5e-13


@pytest.mark.parametrize("pull", [-2.0, 0.5])
def test_start_at_the_lower_stop(pull):
    """x0 = xmin, ideal stops, no friction: pushed into the stop (-2 N) it is held from the
    start (phase 3, x = xmin, Ff = 0, the stop pushes back 2 N); a pull of 0.5 N moves it off
    at once: x = xmin + 0.25 t^2 (m = 1 kg)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, stops: ideal, xmin: -10 mm, xmax: 1 m, x0: -10 mm}}",
        0.0,
        f"{{type: CONS00, params: {{k: {pull}}}}}",
    )
    tr = run(b, w, EXP)
    if pull < 0.0:
        assert np.all(tr["mass.ph"] == 3.0) and np.all(tr["mass.x"] == -0.01)
        assert np.all(tr["mass.Ff"] == 0.0) and np.all(tr["mass.a"] == 0.0)
        np.testing.assert_allclose(tr["mass.Fstop"], -pull, rtol=1e-15)
    else:
        assert np.all(tr["mass.ph"] == 1.0)
        expected = -0.01 + 0.25 * tr.t**2
        np.testing.assert_allclose(tr["mass.x"], expected, atol=2e-11)  # measured 1.9e-12


@pytest.mark.parametrize("end", ["lower", "upper"])
def test_at_rest_on_a_stop_with_no_force_stays_there(end):
    """At rest on an ideal stop under no force, no dry friction: stays put.  Found by this
    test: the release function Fa - 0 sat on zero and 'leave_lower'/'leave_upper' chattered
    at t = 0 (SimulationError); fixed by the engine's one crossing rule (1f6baf7)."""
    x0 = "-10 mm" if end == "lower" else "10 mm"
    b, w = two_forces(
        f"{{type: MAS005, params: {{m: 1 kg, stops: ideal, xmin: -10 mm, xmax: 10 mm, x0: {x0}}}}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.x"] == tr["mass.x"][0])
    assert np.all(tr["mass.ph"] == (3.0 if end == "lower" else 4.0))


def test_leaving_the_upper_stop_against_stiction_slides_in_minus_x():
    """Pushed into the upper stop (+5 N), then pulled away with -5 N > Fs = 3 N at 0.5 s:
    slides in -x with Coulomb friction Fc = 1 N along +x: x = xmax - 2 (t - 0.5)^2 (m = 1)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: ideal, xmin: -1 m, "
        "xmax: 10 mm}}",
        0.0,
        "{type: STEP0, params: {out0: 5, out1: -5, t0: 0.5 s}}",
    )
    tr = run(b, w, "  t_end: 0.6 s\n  print_interval: 1 ms\n  rtol: 1e-10\n")
    t = tr.t
    after = t > 0.5 + 1e-9
    assert np.all(tr["mass.ph"][(t > 0.2) & (t < 0.5)] == 4.0)
    assert np.all(tr["mass.ph"][after] == 2.0)
    expected = 0.01 - 2.0 * (t[after] - 0.5) ** 2
    np.testing.assert_allclose(tr["mass.x"][after], expected, atol=2.5e-12)  # measured 2.5e-13
    np.testing.assert_allclose(tr["mass.Ff"][after], -1.0, rtol=1e-15)


def test_event_friction_without_dry_friction_is_one_phase_whatever_the_sign_of_v0():
    """Fc = Fs = 0 with friction: events, v0 = -1 m/s, viscous 2 N*s/m on 1 kg: phase 1
    throughout (nothing sticks), no state events, v = -exp(-2 t)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, cv: 2 N*s/m, v0: -1 m/s}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, EXP)
    assert np.all(tr["mass.ph"] == 1.0) and tr.stats["state_events"] == 0
    np.testing.assert_allclose(tr["mass.v"], -np.exp(-2.0 * tr.t), rtol=1.3e-9)  # meas. 1.3e-10


def test_slow_start_with_coulomb_friction_halts_at_the_coulomb_distance():
    """v0 = 0.5 m/s (below 1 m/s), m = 2 kg, Fc = 1 N, Fs = 1.5 N, no force: decelerates at
    0.5 m/s^2, halts at t = 1 s after x = v0^2 m / (2 Fc) = 0.25 m, then stuck."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 2 kg, Fc: 1 N, Fs: 1.5 N, v0: 0.5 m/s}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, "  t_end: 1.5 s\n  print_interval: 1 ms\n  rtol: 1e-10\n")
    t = tr.t
    moving = t < 1.0 - 1e-9
    np.testing.assert_allclose(
        tr["mass.x"][moving], 0.5 * t[moving] - 0.25 * t[moving] ** 2, atol=4e-15
    )  # measured 4.2e-16
    assert tr.final("mass.x") == pytest.approx(0.25, abs=3e-15)  # measured 2.8e-16
    assert tr.final("mass.ph") == 0.0


def test_start_inside_an_elastic_stop_with_damping_breaks_away_at_once():
    """As below, depth 50 um with cc = 10 N*s/m: at rest the contact pushes kc depth = 5 N
    (the damping adds nothing at v = 0) > Fs = 3 N, so it slides from the start."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: elastic, xmin: 0, "
        "xmax: 1 m, kc: 1e5 N/m, cc: 10 N*s/m, x0: -5e-5 m}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, "  t_end: 0.01 s\n  print_interval: 0.1 ms\n  rtol: 1e-11\n")
    assert np.all(tr["mass.ph"][1:] == 1.0) and tr["mass.x"][-1] > -5e-5


@pytest.mark.parametrize("depth", [1e-5, 5e-5])
def test_start_inside_an_elastic_stop_with_dry_friction(depth):
    """x0 = xmin - depth, kc = 1e5 N/m, cc = 0, Fc = 1 N, Fs = 3 N, m = 1 kg, at rest.
    depth 10 um: the contact pushes kc depth = 1 N < Fs: stuck inside, Ff = Fstop = 1 N.
    depth 50 um: 5 N > Fs: breaks away at once; in contact pen = Fc/kc + (depth - Fc/kc)
    cos(w t), it leaves the stop at v_out = w sqrt((depth - Fc/kc)^2 - (Fc/kc)^2), then
    Coulomb friction stops it at xmin + v_out^2 m / (2 Fc) (hand calculation)."""
    b, w = two_forces(
        "{type: MECMAS21, params: {m: 1 kg, Fc: 1 N, Fs: 3 N, stops: elastic, xmin: 0, "
        f"xmax: 1 m, kc: 1e5 N/m, cc: 0, x0: {-depth} m}}}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, "  t_end: 0.3 s\n  print_interval: 0.1 ms\n  rtol: 1e-11\n")
    if depth == 1e-5:
        assert np.all(tr["mass.ph"] == 0.0) and np.all(tr["mass.x"] == -depth)
        np.testing.assert_allclose(tr["mass.Ff"], 1.0, rtol=1e-12)
        np.testing.assert_allclose(tr["mass.Fstop"], 1.0, rtol=1e-12)
        return
    w, s = math.sqrt(1e5), 1.0 / 1e5
    v_out = w * math.sqrt((depth - s) ** 2 - s**2)
    assert tr["mass.ph"][1] == 1.0
    assert tr.final("mass.x") == pytest.approx(v_out**2 / 2.0, rel=4e-9)  # measured 4.1e-10
    assert tr.final("mass.ph") == 0.0
    t_out = math.acos(-s / (depth - s)) / w
    inside = tr.t < t_out - 1e-6
    pen = s + (depth - s) * np.cos(w * tr.t[inside])
    np.testing.assert_allclose(-tr["mass.x"][inside], pen, atol=2e-13)  # measured 2.1e-14


def test_halting_inside_an_elastic_stop_slides_back_out_when_the_contact_beats_fs():
    """Into an elastic lower stop at 0.5 m/s (kc = 1e4 N/m, cc = 0, m = 1 kg, Fc = 1 N,
    Fs = 2 N): Coulomb friction along +x while moving in, pen'' = -(kc pen + Fc)/m, halts at
    pen_max = -Fc/kc + sqrt((Fc/kc)^2 + (v0/w)^2) (event) where the contact kc pen_max = 49 N
    beats Fs: slides back out around Fc/kc, leaves at v_out = w sqrt((pen_max - Fc/kc)^2 -
    (Fc/kc)^2) and stops at v_out^2 m / (2 Fc) (hand calculation)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fc: 1 N, Fs: 2 N, stops: elastic, xmin: 0, "
        "xmax: 1 m, kc: 1e4 N/m, cc: 0, v0: -0.5 m/s}}",
        0.0,
        "{type: CONS00, params: {k: 0}}",
    )
    tr = run(b, w, "  t_end: 1 s\n  print_interval: 0.1 ms\n  rtol: 1e-11\n")
    om, s = 100.0, 1e-4
    pen_max = -s + math.sqrt(s * s + (0.5 / om) ** 2)
    assert 1e4 * pen_max > 2.0
    assert -tr["mass.x"].min() == pytest.approx(pen_max, rel=1e-10)  # the halt event: 9.6e-12
    v_out = om * math.sqrt((pen_max - s) ** 2 - s * s)
    assert tr.final("mass.x") == pytest.approx(v_out**2 / 2.0, rel=2.6e-10)  # measured 2.6e-11
    assert tr.final("mass.ph") == 0.0


def test_smooth_friction_has_no_stiction_at_an_ideal_stop():
    """friction: smooth with Fs = 3 N set: stiction belongs to event friction only, so a
    2 N pull (< Fs) takes the mass off the lower stop at once: x = xmin + t^2 (1 kg, Fc = 0)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, Fs: 3 N, friction: smooth, stops: ideal, xmin: -10 mm,"
        " xmax: 1 m, x0: -10 mm}}",
        0.0,
        "{type: STEP0, params: {out0: -2, out1: 2, t0: 0.2 s}}",
    )
    tr = run(b, w, EXP)
    after = tr.t > 0.2 + 1e-9
    expected = -0.01 + (tr.t[after] - 0.2) ** 2
    np.testing.assert_allclose(tr["mass.x"][after], expected, atol=5e-12)  # measured 5e-13


def test_elastic_upper_stop_rests_at_a_small_force_over_stiffness():
    """0.5 N into an elastic upper stop (kc = 2e5 N/m, cc = 2000 N*s/m): rests at
    xmax + 0.5 / kc, the stop pushing back exactly 0.5 N (no minimum contact force)."""
    b, w = two_forces(
        "{type: MAS005, params: {m: 1 kg, stops: elastic, xmin: -1 m, xmax: 10 mm, "
        "kc: 2e5 N/m, cc: 2000 N*s/m}}",
        0.0,
        "{type: CONS00, params: {k: 0.5}}",
    )
    tr = run(b, w, "  t_end: 1 s\n  print_interval: 1 ms\n  rtol: 1e-10\n")
    assert tr.final("mass.x") == pytest.approx(0.01 + 0.5 / 2e5, rel=5.5e-12)  # measured 5.5e-13
    assert tr.final("mass.Fstop") == pytest.approx(-0.5, rel=2e-8)  # measured 2.0e-9


def _mass(**over):
    """MAS005's parameter group at its defaults (1 kg, event friction, no stops), as the block's
    functions receive it."""
    from blockflow.libraries.mechanical.MAS005 import FrictionMass

    (group,) = (g for g in FrictionMass.declared_params() if getattr(g, "params", None))
    values = {p.name: p.default for p in group.params}
    values.update(friction=0.0, stops=0.0, **over)  # choice indices: events, none
    return FrictionMass.group_type("mass")(*(float(values[p.name]) for p in group.params))


@pytest.mark.parametrize(("kind", "phase", "sign"), [(0, 1.0, 1.0), (1, 2.0, -1.0)])
def test_a_halt_sticks_where_the_located_force_reads_a_little_above_fs(kind, phase, sign):
    """Fs = Fc = 200 N.  A halt (v reaching 0 while sliding) shows the friction held the force
    along the motion, |Fa| <= Fc; a located halt reading |Fa| = Fs + 7.7e-6 N (fig11's compiled
    stall) used to slide on at v = 0, and the integrator found that non-event again and again.
    It sticks, holding Fhold = |Fa|: breakaway's |Fa| - Fhold is exactly 0 there (not past zero,
    so it does not fire at once) and rises past zero as soon as the force grows."""
    from blockflow.libraries.mechanical import _friction_mass as fm
    from blockflow.libraries.mechanical.MAS005 import FrictionMass as M

    mass = _mass(Fc=200.0, Fs=200.0)
    fa = sign * (200.0 + 7.7e-6)
    new = M.at_event(0.0, kind, 0.0, fa, 0.0, 0.3, phase, 200.0, mass)
    assert new[:3] == (0.0, 0.3, fm.STUCK) and new[3] == abs(fa)
    g = M.zero_crossings(0.0, 0.0, fa, 0.0, 0.3, fm.STUCK, new[3], mass)
    assert g[2] == 0.0
    g = M.zero_crossings(0.0, 0.0, fa + sign * 1e-3, 0.0, 0.3, fm.STUCK, new[3], mass)
    assert g[2] == pytest.approx(1e-3, rel=1e-9)
    # a genuine reversal: the force beats Fs against the motion it halted from
    back = M.at_event(0.0, kind, 0.0, -sign * 250.0, 0.0, 0.3, phase, 200.0, mass)
    assert back == (0.0, 0.3, fm.SLIDE_NEG if sign > 0 else fm.SLIDE_POS, 200.0)
    # below Fs it sticks holding Fs, as before
    held = M.at_event(0.0, kind, 0.0, sign * 150.0, 0.0, 0.3, phase, 200.0, mass)
    assert held == (0.0, 0.3, fm.STUCK, 200.0)
