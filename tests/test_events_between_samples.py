"""Regressions from a new user's first diagrams (issue 8): a frictionless mass under a force step
(events friction without dry friction must not chatter at t = 0), and a state event that fires
before the next print sample (solve_ivp then returns ``t`` as an empty list), both against the
closed form of a mass under constant forces."""

from __future__ import annotations

import numpy as np
import pytest

from blockflow import compile_diagram, diagram_from_text, simulate

ADAPTIVE = ("lsoda", "bdf", "radau", "rk45", "dop853")

FORCE_STEP_ON_A_MASS = """\
blockflow: 1
blocks:
  push: {type: FORC}
  step: {type: STEP0, params: {t0: 10 ms, out1: 1}}
  mass: {type: BLOCK}
  free: {type: F000}
connections:
  - step.out -> push.in
  - push.2 -> mass.2
  - mass.1 -> free.1
experiment: {t_end: 0.1 s, print_interval: 1 ms, solver: SOLVER, rtol: 1e-9}
"""


def run(text: str):
    return simulate(compile_diagram(diagram_from_text(text, "issue8.yaml")))


@pytest.mark.parametrize("block", ["MECMAS21", "MAS005"])
@pytest.mark.parametrize("solver", ADAPTIVE)
def test_force_step_on_a_frictionless_mass_is_free_flight(block, solver):
    tr = run(FORCE_STEP_ON_A_MASS.replace("BLOCK", block).replace("SOLVER", solver))
    m = {"MECMAS21": 0.02, "MAS005": 1.0}[block]  # the blocks' default masses
    assert tr.t[-1] == 0.1
    tau = np.clip(tr.t - 0.01, 0.0, None)
    # x = F/(2m) (t - t0)^2 after the step; measured max error 2e-16..2e-12 m (of up to 0.2 m)
    np.testing.assert_allclose(tr["mass.x"], 0.5 / m * tau**2, rtol=1e-10, atol=2e-11)
    np.testing.assert_allclose(tr["mass.v"], tau / m, rtol=1e-10, atol=2e-11)
    assert tr.stats["state_events"] == 0  # no dry friction: nothing to stick or break away


COULOMB_HALT_BETWEEN_SAMPLES = """\
blockflow: 1
blocks:
  push: {type: FORC}
  rise: {type: STEP0, params: {t0: 10 ms, out1: 1}}
  fall: {type: STEP0, params: {t0: 20 ms, out1: -1}}
  sum: {type: JUN3M}
  mass: {type: MAS005, params: {m: 20 g, Fc: 0.5 N, Fs: 0.5 N}}
  free: {type: F000}
connections:
  - rise.out -> sum.in1
  - fall.out -> sum.in2
  - sum.out -> push.in
  - push.2 -> mass.2
  - mass.1 -> free.1
experiment: {t_end: 0.1 s, print_interval: 50 ms, solver: SOLVER, rtol: 1e-9}
outputs: [mass.x, mass.v, mass.ph]
"""


@pytest.mark.parametrize("solver", ADAPTIVE)
def test_stick_after_a_halt_between_two_print_samples(solver):
    # 1 N on for 10 ms against 0.5 N Coulomb friction: a = 25 m/s^2 up to v = 0.25 m/s at 20 ms,
    # then -25 m/s^2 to rest at 30 ms (a state event between the samples at 0 and 50 ms), stuck
    # after: x = 2 * 25/2 * (10 ms)^2 = 2.5 mm
    tr = run(COULOMB_HALT_BETWEEN_SAMPLES.replace("SOLVER", solver))
    assert tr.t[-1] == 0.1
    assert tr.stats["state_events"] >= 1
    end = -1
    assert tr["mass.v"][end] == 0.0  # stuck: the velocity is exactly zero
    assert tr["mass.ph"][end] == 0.0
    # measured error <= 2e-12 m (lsoda, bdf), 1e-18 m (radau, rk45, dop853)
    assert abs(tr["mass.x"][end] - 2.5e-3) < 2e-11
