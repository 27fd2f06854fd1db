"""The analytic hold error (diagrams/experiments/hold_error.py) against closed forms and fig11.

The references here are written from the physics, not from the module: the orifice law
Q = Cq A sqrt(2 dp / rho) with the clearance-limited areas A = w sqrt(max(+-x, 0)^2 + c^2),
BAF01's laminar leak g (ps - p) into the cap, solved by root finding (brentq) where the
module uses closed forms; and fig11 simulated with exact stick-slip friction (compiled backend).
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "diagrams" / "experiments"
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"


def _module(name: str, path: Path):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


he = _module("hold_error", EXPERIMENTS / "hold_error.py")
D, D_ROD, D_L, D_SPOOL = 0.160, 0.100, 0.080, 0.018
A1 = math.pi / 4 * D**2
A2 = math.pi / 4 * (D**2 - D_ROD**2)


def problem(ps=9e6, pl=3e6, c=5e-6, fc=0.0, fs=None, g=0.0):
    f_load = pl * math.pi / 4 * D_L**2
    return he.HoldProblem(
        ps=ps, A1=A1, A2=A2, F_load=f_load, d=D_SPOOL, c=c, Fc=fc, Fs=fc if fs is None else fs, g=g
    )


def inflow(pr, x, p):
    """The test's own orifice law: flow into the cap through both edges plus the piston leak."""
    w, k = math.pi * pr.d, pr.Cq * math.sqrt(2 / pr.rho)
    a_pa = w * math.sqrt(max(x, 0) ** 2 + pr.c**2)
    a_at = w * math.sqrt(max(-x, 0) ** 2 + pr.c**2)
    return k * (a_pa * math.sqrt(pr.ps - p) - a_at * math.sqrt(p)) + pr.g * (pr.ps - p)


def pressure_at(pr, x):
    return brentq(lambda p: inflow(pr, x, p), 1.0, pr.ps - 1.0, xtol=1e-10, rtol=1e-15)


def opening_at(pr, p):
    return brentq(lambda x: inflow(pr, x, p), -20 * pr.c, 20 * pr.c, xtol=1e-18, rtol=1e-15)


def benchmark_opening(ps, pl, c):
    """benchmark.md's balance: (x^2 + c^2)/c^2 = p1/(ps - p1) at p1 = (ps A2 + F_load)/A1."""
    p1 = (ps * A2 + pl * math.pi / 4 * D_L**2) / A1
    return c * math.sqrt(p1 / (ps - p1) - 1)


@pytest.mark.parametrize(
    ("ps", "pl", "c"), [(9e6, 3e6, 5e-6), (5e6, 3e6, 2e-6), (7e6, 7e6, 10e-6), (5e6, 7e6, 5e-6)]
)
def test_without_friction_both_moves_end_at_the_leakage_balance_opening(ps, pl, c):
    pred = he.predict(problem(ps, pl, c))
    x_ref = benchmark_opening(ps, pl, c)
    # measured: equal to the last bit or two (3.3e-16 relative)
    assert pred.ext == pytest.approx(x_ref, rel=3e-15)
    assert pred.ret == pytest.approx(x_ref, rel=3e-15)
    assert pred.band == 0.0
    # the paper report's own formula (what its 'analytic hold opening' column prints)
    report = _module("paper_report", EXPERIMENTS / "paper_report.py")
    globals_ = {"ps": ps, "A1": A1, "A2": A2, "F_load": pl * math.pi / 4 * D_L**2, "c": c}
    assert report.leakage_balance_opening(globals_) == pytest.approx(pred.x_bal, rel=3e-15)


def test_a_rest_below_half_supply_opens_towards_tank():
    # a load that pulls (F_load < 0) puts p_bal below ps/2: the mirrored branch,
    # x^2 = c^2 (ps - 2p)/p
    pr = problem(9e6, -5e6, 5e-6)
    p = he.balance_pressure(pr)
    assert p < pr.ps / 2
    x = he.predict(pr).x_bal
    assert x == pytest.approx(-pr.c * math.sqrt((pr.ps - 2 * p) / p), rel=3e-15)
    assert x == pytest.approx(opening_at(pr, p), rel=2e-14)  # measured 1.9e-15


def test_the_dead_band_is_linear_in_the_coulomb_force():
    bands = [he.predict(problem(fc=fc)).band for fc in (500.0, 1000.0, 5000.0)]
    # Fc / (A1 Kp) with Kp at the friction-free balance: exactly proportional (measured 0 ulp)
    assert bands[1] == pytest.approx(2 * bands[0], rel=1e-14)
    assert bands[2] == pytest.approx(10 * bands[0], rel=1e-14)
    # the exact rests x(p_bal +/- Fc/A1) approach x_bal +/- band as Fc -> 0, the curvature of
    # p(x) making the relative difference first order in Fc (measured 6.3e-5 at 10 N, 6.3e-4
    # at 100 N: ten times the force, ten times the difference)
    devs = []
    for fc, rel in ((10.0, 6e-4), (100.0, 6e-3)):
        pred = he.predict(problem(fc=fc))
        devs.append((pred.ext - pred.x_bal) / pred.band - 1)
        assert devs[-1] == pytest.approx(0, abs=rel)
        assert (pred.x_bal - pred.ret) / pred.band == pytest.approx(1, abs=rel)
    assert devs[1] / devs[0] == pytest.approx(10, rel=0.01)  # measured 10.03


@pytest.mark.parametrize("g", [0.0, 5e-13])
@pytest.mark.parametrize("x", [1e-6, 5.6e-6, 20e-6, -3e-6])
def test_kp_is_the_slope_of_the_orifice_law_balance(x, g):
    pr = problem(g=g)
    h = 1e-9  # m
    fd = (pressure_at(pr, x + h) - pressure_at(pr, x - h)) / (2 * h)
    # measured: 3.8e-8 relative at worst (the central difference's h^2 term, brentq's tolerance)
    assert he.pressure_gain(pr, x) == pytest.approx(fd, rel=4e-7)


def test_kp_without_leak_is_the_closed_form():
    pr = problem()
    for x in (1e-6, 4e-6, 12e-6, -2e-6):
        closed = 2 * pr.ps * pr.c**2 * abs(x) / (x**2 + 2 * pr.c**2) ** 2
        assert he.pressure_gain(pr, x) == pytest.approx(closed, rel=3e-15)  # measured 3.3e-16


@pytest.mark.parametrize("g", [1e-13, 1e-12, 4e-12])
@pytest.mark.parametrize("p", [3e6, 4.6e6, 6.2e6, 8e6])
def test_the_rest_with_a_laminar_leak_solves_the_flow_balance(p, g):
    pr = problem(g=g)
    # both branches (the rest is below x = 0 at 3 MPa, and at 4.6 MPa with the larger leaks);
    # measured: 3.3e-13 relative at worst (brentq's tolerance)
    assert he.rest_opening(pr, p) == pytest.approx(opening_at(pr, p), rel=3e-12)


def test_the_leak_lowers_the_rest_and_grows_as_c_cubed_over_viscosity():
    g = he.piston_leak_conductance(D, 20e-6, 0.05, 850 * 46e-6)
    assert g == pytest.approx(math.pi * D * (20e-6) ** 3 / (12 * 850 * 46e-6 * 0.05), rel=1e-15)
    assert he.piston_leak_conductance(D, 40e-6, 0.05, 850 * 46e-6) == pytest.approx(8 * g)
    assert he.piston_leak_conductance(D, 20e-6, 0.05, 850 * 23e-6) == pytest.approx(2 * g)
    rests = [he.predict(problem(g=k * g)).x_bal for k in (0, 1, 4, 16)]
    assert rests == sorted(rests, reverse=True)


def test_friction_beyond_the_supply_is_an_error_naming_the_pressures():
    pr = problem(5e6, 7e6, 5e-6, fc=5000.0)  # ps - p_bal = 0.2 MPa: at most 4.0 kN
    with pytest.raises(ValueError, match=r"needs 0 < p < ps = 5 MPa"):
        he.predict(pr)
    with pytest.raises(ValueError, match="below Coulomb"):
        he.predict(problem(fc=1000.0, fs=500.0))


def test_iso_vg46_viscosity_goes_through_its_two_points_and_falls():
    assert he.iso_vg46_viscosity(40) == pytest.approx(46e-6, rel=1e-12)
    assert he.iso_vg46_viscosity(100) == pytest.approx(6.8e-6, rel=1e-12)
    nus = [he.iso_vg46_viscosity(t) for t in range(0, 121, 10)]
    assert all(a > b for a, b in zip(nus, nus[1:], strict=False))
    # Walther: log log (nu + 0.7) is linear in log T
    w = [math.log10(math.log10(n * 1e6 + 0.7)) for n in nus]
    logt = [math.log10(t + 273.15) for t in range(0, 121, 10)]
    slopes = np.diff(w) / np.diff(logt)
    assert np.ptp(slopes) < 1e-9


def test_the_viscosity_sweep_holds_the_walther_values():
    study = _module("run_study", EXPERIMENTS / "friction_study" / "run_study.py")
    from blockflow.sweep import sweep_file, sweep_specs

    path = EXPERIMENTS / "friction_study" / "viscosity.sweep.yaml"
    section, _ = sweep_file(path)
    from blockflow.units import parse_si

    values = {s.overrides["fluid.viscosity"] for s in sweep_specs(section, str(path))}
    temps = sorted(study.temperature_of(parse_si(v, "m**2/s")) for v in values)
    assert temps == [float(t) for t in study.TEMPERATURES]


def test_the_predictor_reads_fig11_and_its_overrides():
    pr, pred = he.predict_diagram(FIG11, {"Fc": "1 kN", "gap.c": "20 um"})
    assert (pr.ps, pr.c, pr.Fc, pr.Fs) == pytest.approx((9e6, 5e-6, 1000.0, 1000.0))
    # fig11's fluid viscosity 40 mm^2/s, density 850 kg/m^3, BAF01's sealing length 50 mm
    assert pr.g == pytest.approx(math.pi * D * (20e-6) ** 3 / (12 * 850 * 40e-6 * 0.05))
    assert pred.x_bal == pytest.approx(opening_at(pr, he.balance_pressure(pr)), rel=3e-15)
    with pytest.raises(ValueError, match="area_model: clearance"):
        he.predict_diagram(FIG11, {"at.area_model": "laminar_overlap"})


def test_the_cli_prints_the_prediction_as_json():
    out = subprocess.run(
        [sys.executable, str(EXPERIMENTS / "hold_error.py"), "--set", "Fc=1kN", "--json"],
        capture_output=True,
        text=True,
        check=True,
    )
    got = json.loads(out.stdout)["prediction"]
    assert got["ext"] == pytest.approx(he.predict_diagram(FIG11, {"Fc": "1kN"})[1].ext)
    bad = subprocess.run(
        [sys.executable, str(EXPERIMENTS / "hold_error.py"), "--set", "Fc=60kN"],
        capture_output=True,
        text=True,
    )
    assert bad.returncode == 1 and "needs 0 < p < ps" in bad.stderr


# ---- against fig11 simulated with exact stick-slip friction -------------------------------

EVENTS = {"friction": "events", "experiment.max_step": "1 ms"}


def hold_errors(
    overrides: dict[str, str], backend: str = "compiled", base: dict[str, str] = EVENTS
) -> tuple[float, float]:
    """The mean of e = x_m - x_p over the last 0.1 s of each hold (the study's e_ext, e_ret)."""
    import blockflow

    return window_means(blockflow.run(FIG11, {**base, **overrides}, backend=backend))


def fig11_with_phase(overrides: dict[str, str], backend: str):
    """fig11 run with the piston's phase recorded too."""
    from blockflow import diagram_from_text, simulate
    from blockflow.model import compile_diagram

    text = FIG11.read_text().replace("outputs: [", "outputs: [piston.ph, ", 1)
    model = compile_diagram(diagram_from_text(text, str(FIG11), overrides))
    return simulate(model, backend=backend)


def window_means(tr) -> tuple[float, float]:
    t, e = tr.t, tr["command.y"] - tr["piston.x"]
    out = []
    for end in (tr.parameters["t1"], tr.parameters["t2"]):
        m = (t >= end - 0.1 - 1e-12) & (t <= end + 1e-12)
        out.append(float(np.trapezoid(e[m], t[m]) / (t[m][-1] - t[m][0])))
    return out[0], out[1]


@pytest.mark.parametrize(
    "case",
    [
        {"ps": "9 MPa", "pL": "3 MPa", "c": "5 um", "Fc": "1 kN"},
        {"ps": "5 MPa", "pL": "5 MPa", "c": "2 um", "Fc": "2 kN"},
        {"ps": "7 MPa", "pL": "7 MPa", "c": "10 um", "Fc": "500 N"},
        {"Fc": "1 kN", "gap.c": "20 um", "fluid.viscosity": "11.103 mm^2/s"},  # VG 46 at 80 C
    ],
)
def test_fig11_rests_where_the_predictor_says(case):
    pytest.importorskip("numba")
    ext, ret = hold_errors(case)
    _, pred = he.predict_diagram(FIG11, {**EVENTS, **case})
    # the extension ends on the upper edge of the dead band, the retraction on the lower one
    assert ext > pred.x_bal > ret
    # measured: within 2.7e-7 um of the prediction (the 5/5 MPa extension, still creeping at
    # 1e-10 m/s at the window), the others within 3e-9 um
    assert ext == pytest.approx(pred.ext, abs=3e-12)  # m: 3e-6 um
    assert ret == pytest.approx(pred.ret, abs=3e-12)


def test_fig11_without_piston_leak_ignores_the_viscosity():
    pytest.importorskip("numba")
    # the valve edges are turbulent: the viscosity enters only through laminar paths, and fig11's
    # piston is sealed (gap c = 0); measured: identical to the last bit at 20 C and 100 C
    cold = hold_errors({"Fc": "1 kN", "fluid.viscosity": "133.84 mm^2/s"})
    hot = hold_errors({"Fc": "1 kN", "fluid.viscosity": "6.8 mm^2/s"})
    assert cold == pytest.approx(hot, abs=1e-15)


def test_with_stiction_the_rest_stays_inside_the_static_band():
    pytest.importorskip("numba")
    case = {"Fc": "5 kN", "Fs": "10 kN"}
    ext, ret = hold_errors(case)
    _, pred = he.predict_diagram(FIG11, {**EVENTS, **case})
    # stick-slip during the ramp: the retraction rests far from x(p_bal - Fc/A1) (measured 2.05
    # um off, at 7.0116 um) but, as every stuck piston must, inside x(p_bal -/+ Fs/A1) = [4.354,
    # 7.014] um (measured 2.3e-3 um inside its upper edge)
    assert abs(ret - pred.ret) > 1e-6
    for e in (ext, ret):
        assert pred.band_lo - 1e-9 <= e <= pred.band_hi + 1e-9


def test_python_backend_rests_where_the_predictor_says():
    """fig11's own steps (LSODA, no max_step).  The extension's piston creeps to rest in phase
    'sliding +' and its velocity crossed zero between the last sample before t1 and the time
    event at t1, in the stretch the Python backend integrated again without its event
    functions: no halt, and MECMAS21 kept 'sliding +' through the whole retraction, its Coulomb
    force pushing along the motion (cap pressure 6.2717 MPa at -5 mm/s instead of 6.1722), and
    the retraction rested at the extension's rest (5.7306 um instead of 5.4698 um)."""
    tr = fig11_with_phase({"friction": "events", "Fc": "1 kN"}, "python")
    ext, ret = window_means(tr)
    _, pred = he.predict_diagram(FIG11, {**EVENTS, "Fc": "1 kN"})
    # measured: ext 1.3e-14 m, ret 3.5e-15 m from the prediction
    assert ext == pytest.approx(pred.ext, abs=1.5e-13)
    assert ret == pytest.approx(pred.ret, abs=1.5e-13)
    # a sliding phase never carries a velocity against its direction (1 sliding +, 2 sliding -)
    ph, v = tr["piston.ph"], tr["piston.v"]
    assert not np.any((ph == 1.0) & (v < 0.0)) and not np.any((ph == 2.0) & (v > 0.0))
    # the retraction slides at -5 mm/s against Fc + b |v|: p = p_bal - (Fc + b |v|)/A1, with
    # p_bal = (ps A2 + F_load)/A1 (measured 6.17220 MPa, 1.6e-7 relative off at t = 1.3 s;
    # before the fix 6.27168 MPa, 1.6e-2 off, and 6981 samples in 'sliding +' with v < 0)
    k = int(np.searchsorted(tr.t, 1.3))
    p_slide = (9e6 * A2 + 3e6 * math.pi / 4 * D_L**2 - 1000.0 - 5e4 * abs(tr["piston.v"][k])) / A1
    assert tr["cap.p"][k] == pytest.approx(p_slide, rel=1.6e-6)


@pytest.mark.parametrize("fc", ["200 N", "1 kN"])
def test_fs_equal_to_fc_runs_on_both_backends_to_the_predicted_rests(fc):
    """Fs = Fc with fig11's own steps (no max_step).  The piston creeps into each rest on its
    sliding equilibrium |Fa| = Fc = Fs and its velocity crosses zero only by the solver's error;
    the located halt read |Fa| above Fs (the compiled run at 200 N: by 7.7e-6 N at t = 1.7835 s)
    and MECMAS21 slid on at v = 0, a non-event the compiled integrator found again one ulp
    later until it stopped ('more than 100000 steps since the last sample').  A halt now
    sticks and holds the force it halted under."""
    pytest.importorskip("numba")
    case = {"friction": "events", "Fc": fc}
    _, pred = he.predict_diagram(FIG11, {**EVENTS, "Fc": fc})
    rests = {}
    for backend in ("compiled", "python"):
        ext, ret = window_means(fig11_with_phase(case, backend))
        # measured: within 3.5e-14 m of the prediction (compiled, the retraction), the others
        # within 2.1e-14 m
        assert ext == pytest.approx(pred.ext, abs=3.5e-13)
        assert ret == pytest.approx(pred.ret, abs=3.5e-13)
        rests[backend] = np.array([ext, ret])
    # measured: the backends 3.7e-14 m apart at most
    np.testing.assert_allclose(rests["compiled"], rests["python"], rtol=0, atol=3.7e-13)


@pytest.mark.parametrize("fs", ["200.2 N", "300 N"])
def test_stiction_above_fc_rests_inside_the_band_on_both_backends(fs):
    """Fs > Fc, no max_step: both backends run to the end (Fs = 1.001 Fc was the stall's
    workaround) and every rest lies inside the stiction band x(p_bal -/+ Fs/A1); at 200.2 N the
    band is 5.2e-5 um wide.  A guard for the halt rule of the Fs = Fc fix: with Fs > Fc a halt
    reads |Fa| <= Fc < Fs and sticks as before (these runs are bit for bit those before it)."""
    pytest.importorskip("numba")
    case = {"friction": "events", "Fc": "200 N", "Fs": fs}
    _, pred = he.predict_diagram(FIG11, {**EVENTS, "Fc": "200 N", "Fs": fs})
    for backend in ("compiled", "python"):
        for e in window_means(fig11_with_phase(case, backend)):
            # measured: 1.1e-8 m inside the band at least (300 N), 5.7e-12 m (200.2 N)
            assert pred.band_lo <= e <= pred.band_hi
