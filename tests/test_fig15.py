"""diagrams/fig15_sleeve_followup.yaml, the valve-sleeve follow-up model (paper Figs. 5, 14, 15).

Checked against independent models and against closed forms:

* the hand-written model's sleeve formulation (``cylinder_model.py``: opening x_m - x_sl, the
  sleeve driven at k v_p + (k x_p - x_sl) / tau_sl, the plant of benchmark.md), with the values
  of the diagram, for k = 1 and k != 1, ramp and staircase: piston and sleeve on the 0.1 ms grid;
* with k = 1 it is the same negative feedback as fig11's displacement-signal model (a different
  diagram: the opening there is a signal, here the relative displacement of spool and sleeve),
  so both give the same piston trace at a tight tolerance, ramp and staircase;
* at the end of each hold the opening x_m - k x_p is the leakage-balance opening of
  benchmark.md, (x_v^2 + c^2) / c^2 = p1 / (p_s - p1) at p1 = (p_s A2 + F_load) / A1;
* with k != 1 the sleeve moves k x_p and the piston settles at (x_m - x_v) / k.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import cylinder_model
import numpy as np
import pytest
from paper_reference import on_grid

import blockflow

DIAGRAMS = Path(__file__).resolve().parents[1] / "diagrams"
FIG11 = DIAGRAMS / "fig11_signal_feedback.yaml"
FIG15 = DIAGRAMS / "fig15_sleeve_followup.yaml"
TIGHT = {"experiment.rtol": "1e-10"}
#: (k setting, form) -> tolerance on max |x_p(fig15) - x_p(model)| (fig15 as shipped, rtol 1e-8);
#: the sleeve's own difference is k times it (x_sl = k x_p in both)
MODEL_CASES = {
    ("1", "ramp"): 1e-10,  # m; measured 2.35e-11 m
    ("1", "staircase"): 1e-10,  # m; measured 1.62e-11 m
    ("ta / tb", "ramp"): 1e-10,  # m; measured 3.11e-11 m (sleeve 1.55e-11 m)
    ("ta / tb", "staircase"): 1e-10,  # m; measured 1.51e-11 m
    # k = 2 doubles the loop gain: the holds ring down slowly (|v| 4e-6 m/s 0.15 s into the
    # extension hold), so the difference is the integrators' (rtol 1e-10: 9e-11 m)
    ("2", "ramp"): 3e-8,  # m; measured 6.59e-9 m (sleeve 1.32e-8 m)
}
SLOW_CASES = {("ta / tb", "staircase"), ("2", "ramp")}  # the fast tier keeps k = 1/2 on the ramp


def run(path: Path, overrides: dict[str, str] | None = None) -> blockflow.Trace:
    return blockflow.run(blockflow.load_diagram(path, overrides or {}))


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


@pytest.fixture(scope="module")
def shipped():
    """fig15 as shipped (ramp, k = 1, rtol 1e-8) and its globals."""
    return run(FIG15), blockflow.load_diagram(FIG15).globals


@pytest.mark.parametrize("form", ["ramp", "staircase"])
def test_k1_equals_the_signal_feedback_model(form):
    over = {**TIGHT, "form": form}
    a, b = run(FIG11, over), run(FIG15, over)
    assert np.array_equal(a.t, b.t)
    assert b.final("command.y") == 0.0 and np.max(b["command.y"]) == pytest.approx(3e-3)
    assert np.max(np.abs(a["command.y"] - b["command.y"])) == 0.0  # the same input
    err = np.max(np.abs(a["piston.x"] - b["piston.x"]))
    dh = np.max(np.abs(b["pa.h"] - a["error.y"]))
    print(f"\n{form}: max |x_p(fig15) - x_p(fig11)| {err:.3g} m, max |h - x_v| {dh:.3g} m")
    assert err < 5e-12, f"max |x_p(fig15) - x_p(fig11)| = {err:.3g} m"  # measured 9.8e-13 m (ramp)
    # the opening is the relative displacement spool - sleeve, fig11's x_m - x_p
    assert dh < 5e-12  # measured 9.8e-13 m (ramp)


def test_hold_error_is_the_leakage_balance_opening(shipped):
    tr, g = shipped
    xv = hold_opening(g)
    assert 5e-6 < xv < 6e-6  # a few micrometres (benchmark.md), positive: P->A edge open
    stroke = g["pulses"] * g["step"] * g["lead"] / (2 * math.pi)  # 240 pulses: 3 mm
    for i, xm in zip(hold_ends(tr, g), (stroke, 0.0), strict=True):
        assert tr["command.y"][i] == pytest.approx(xm, abs=1e-15)
        err = tr["command.y"][i] - tr["piston.x"][i]
        print(f"\nt = {tr.t[i]}: hold error {err / xv - 1:.3g} rel, v {tr['piston.v'][i]:.3g}")
        # measured 1.36e-6 relative and |v| 2.7e-8 m/s (end of the retraction hold)
        assert abs(err / xv - 1) < 1e-5, f"t = {tr.t[i]}: hold error {err:.6g} m vs {xv:.6g} m"
        assert abs(tr["piston.v"][i]) < 2e-7  # settled


@pytest.mark.parametrize(
    ("setting", "k"),
    [("ta / tb", 0.5), ("2", 2.0)],  # the two-stage screw of the diagram's comment; a k > 1
)
def test_scale_factor_k_scales_the_piston_travel(setting, k):
    g = blockflow.load_diagram(FIG15, {"k": setting}).globals
    assert g["k"] == pytest.approx(k, rel=1e-15)
    tr = run(FIG15, {"k": setting, "experiment.t_end": f"{g['t1']} s"})
    # the sleeve follows k x_p (velocity path + displacement pin)
    pin = np.max(np.abs(tr["sleeve.x"] - k * tr["piston.x"]))
    xm, xp = tr.final("command.y"), tr.final("piston.x")
    xv = hold_opening(g)
    print(f"\nk = {k}: |x_sl - k x_p| {pin:.3g} m, hold {(xm - k * xp) / xv - 1:.3g} rel")
    assert pin < 2e-18  # measured 2.2e-19 m (k = 0.5), 0 (k = 2)
    assert abs(xp - xm / k) < 1.01 * xv / k  # settles at x_m / k, short by the leakage opening
    # and that shortfall is the balance opening: measured 3.3e-6 relative (k = 2), 3e-7 (k = 0.5)
    assert abs((xm - k * xp) / xv - 1) < 2e-5


def test_the_model_reads_the_sleeve_values_from_the_diagram():
    p, formulation = cylinder_model.from_diagram(FIG15)
    assert formulation == "sleeve"
    assert (p.k, p.tau_sl) == (1.0, pytest.approx(1e-3))
    want = dataclasses.asdict(cylinder_model.Params())
    got = dataclasses.asdict(p)
    bad = {
        k: (got[k], want[k])
        for k in got
        if got[k] != (want[k] if isinstance(want[k], str) else pytest.approx(want[k], rel=1e-12))
    }
    assert not bad, bad  # benchmark.md's values
    p, _ = cylinder_model.from_diagram(FIG15, {"k": "ta / tb"})
    assert p.k == pytest.approx(0.5, rel=1e-15)


@pytest.mark.parametrize(
    ("setting", "form"),
    [
        pytest.param(*case, marks=[pytest.mark.slow] if case in SLOW_CASES else [])
        for case in MODEL_CASES
    ],
    ids=[f"k={s.replace(' ', '')}-{f}" for s, f in MODEL_CASES],
)
def test_fig15_reproduces_the_hand_written_sleeve_model(setting, form):
    over = {"k": setting, "form": form}
    p, formulation, ref = cylinder_model.run(FIG15, over)
    assert formulation == "sleeve"
    tr = run(FIG15, over)
    x = on_grid(tr.t, tr["piston.x"], ref["t"])
    x_sl = on_grid(tr.t, tr["sleeve.x"], ref["t"])
    err = float(np.max(np.abs(x - ref["x"])))
    err_sl = float(np.max(np.abs(x_sl - ref["x_sl"])))
    print(f"\nk = {setting}, {form}: max |dx_p| {err:.3g} m, max |dx_sl| {err_sl:.3g} m")
    tol = MODEL_CASES[setting, form]
    assert err < tol, f"max |x_p(fig15) - x_p(model)| = {err:.4g} m"
    assert err_sl < max(p.k, 1.0) * tol
    # the input is the same and the model's sleeve sits at k x_p (its displacement pin)
    assert np.max(np.abs(cylinder_model.x_m(tr.t, p) - tr["command.y"])) < 1e-18
    assert np.max(np.abs(ref["x_sl"] - p.k * ref["x"])) < 1e-16  # measured 2.2e-18 m (k = 2)
    # not vacuous: the piston travelled 3 mm / k and back
    assert 0.95 * 3e-3 / p.k < np.max(x) < 1.05 * 3e-3 / p.k


@pytest.mark.parametrize("setting", ["1", "ta / tb"])
def test_the_sleeve_model_holds_at_the_leakage_balance(setting):
    p, _, ref = cylinder_model.run(FIG15, {"k": setting, "form": "ramp"})
    xv = cylinder_model.hold_opening(p)
    i1 = int(np.searchsorted(ref["t"], p.t1)) - 1
    rel = max(abs((ref["x_m"][i] - ref["x_sl"][i]) / xv - 1) for i in (i1, -1))
    print(f"\nk = {setting}: model hold opening vs leakage balance {rel:.3g} relative")
    assert rel < 5e-8  # measured 6.9e-9 (k = 0.5), 1.3e-9 (k = 1)
