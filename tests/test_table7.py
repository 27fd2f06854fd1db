"""Issue 11's Table 7 calibration (diagrams/experiments/table7.py) against closed forms.

The closed forms here are written from the physics, independently of the diagram and of
diagrams/experiments/hold_error.py: at a hold the cap pressure p1 is where the flows through the
two clearance-limited edges balance, A_PA^2 (ps - p1) = A_AT^2 p1 with A = w sqrt(x^2 + c^2) on
the open edge and w c on the closed one; the piston rests where p1 A1 - ps A2 - F_load is within
the Coulomb force, so it stops where p1 = p_bal + Fc/A1 after the extension and p_bal - Fc/A1
after the return, unless the cap-end stop at x = 0 catches the return first.
"""

from __future__ import annotations

import csv
import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parent.parent
EXPERIMENTS = ROOT / "diagrams" / "experiments"
RESULTS = EXPERIMENTS / "results"
DIAGRAM = ROOT / "diagrams" / "fig11_signal_feedback.yaml"

# The paper's Table 7 (Ma, Hao, Gao, Sci. Rep. 2025, Table 7; shared/spec/paper-table7.md),
# S1 = the Fig. 11 model, in mm: supply MPa -> (ret, ext)
TABLE7_S1 = {5: (0.00034, 0.0039), 7: (0.0007, 0.0033), 9: (0.0005, 0.002)}
D, D_ROD = 0.160, 0.100
A1 = math.pi / 4 * D**2
A2 = math.pi / 4 * (D**2 - D_ROD**2)
#: the cap-end stop of table7_options.yml: a flat circular contact, k = 2 a E*, steel on steel
K_STOP = 2 * (D / 2) * 210e9 / (2 * (1 - 0.3**2))


def _table7():
    spec = importlib.util.spec_from_file_location("table7", EXPERIMENTS / "table7.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def opening(p1: float, ps: float, c: float) -> float:
    """The valve opening x_v at which the edges' leakage balances at the cap pressure p1."""
    if p1 >= ps / 2:  # P->A open: (x^2 + c^2)(ps - p1) = c^2 p1
        return c * math.sqrt((2 * p1 - ps) / (ps - p1))
    return -c * math.sqrt((ps - 2 * p1) / p1)  # A->T open: c^2 (ps - p1) = (x^2 + c^2) p1


def balance_pressure(ps: float, pl: float, dl: float, load_dir: float = 1.0) -> float:
    return (ps * A2 + load_dir * pl * math.pi / 4 * dl**2) / A1


def hold_errors(ps, pl, c, dl, fc=0.0, k_stop=K_STOP) -> tuple[float, float]:
    """(ext, ret) positioning errors |x_m - x_p| at the settled holds (m)."""
    p_bal = balance_pressure(ps, pl, dl)
    ext = abs(opening(p_bal + fc / A1, ps, c))
    free_rest = opening(p_bal - fc / A1, ps, c)
    if free_rest <= 0:  # the return stops above the cap end: x_p = -x_v > 0
        return ext, -free_rest

    # caught by the stop: k delta = A1 (p_bal - p1(delta)) - Fc, p1 the balance at x_v = delta
    def net(delta):
        p1 = ps * (delta**2 + c**2) / (delta**2 + 2 * c**2)
        return k_stop * delta - (A1 * (p_bal - p1) - fc)

    return ext, brentq(net, 0.0, free_rest, xtol=1e-15)


def _read(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def test_the_data_file_holds_table7_as_the_paper_prints_it():
    paper = _table7().read_paper()
    assert list(paper) == ["A1", "A2", "A3"]
    for values in paper.values():
        ret, ext = TABLE7_S1[int(values["ps_MPa"])]
        assert (values["ret_S1"], values["ext_S1"]) == (ret, ext)
        # the two equivalent models agree to every printed digit (paper.md section 2)
        assert (values["ret_S2"], values["ext_S2"]) == (ret, ext)


def test_the_committed_fit_and_prediction_are_the_leakage_balance_and_the_cap_stop():
    """results/: the fitted c, dL; every error the closed form's at them; the python backend's
    run of a fitted point the compiled one's."""
    fit = _read(RESULTS / "table7_fit.csv")
    par = {r["name"]: r for r in fit if r["kind"] == "parameter"}
    assert par["c"]["unit"] == "µm" and par["dL"]["unit"] == "mm"
    c, dl = float(par["c"]["value"]) * 1e-6, float(par["dL"]["value"]) * 1e-3
    options = {r["name"]: r["value"] for r in fit if r["kind"] == "option"}
    assert options["x_lo"] == "0 mm" and options["Fc"] == "0 N"
    for r in fit:
        if r["kind"] in ("fitted", "check"):
            ps = {"A1": 5e6, "A2": 7e6, "A3": 9e6}[r["row"]]
            ext, ret = hold_errors(ps, 3e6, c, dl)
            want = ext if r["kind"] == "fitted" else ret
            # measured: 6e-6 relative (ext: c is written to 6 digits), 1.3e-4 (ret)
            assert float(r["value"]) * 1e-6 == pytest.approx(want, rel=2e-3)
            paper = TABLE7_S1[int(ps / 1e6)][0 if r["kind"] == "check" else 1] * 1e3
            assert float(r["paper"]) == pytest.approx(paper, rel=1e-12)
        if r["kind"] == "python":  # measured: 3e-8 relative
            assert abs(float(r["residual"])) < 1e-5
    rows = _read(RESULTS / "prediction.csv")
    assert list(rows[0]) == ["row", "ps_MPa", "pL_MPa", "f_Hz", "ext_um", "ret_um"]
    assert [r["row"] for r in rows] == ["B1", "B2", "B3", "C1", "C2", "C3"]
    conditions = [(9, 3, 400), (9, 5, 400), (9, 7, 400), (5, 3, 200), (5, 3, 400), (5, 3, 600)]
    for r, (ps, pl, f) in zip(rows, conditions, strict=True):
        assert (float(r["ps_MPa"]), float(r["pL_MPa"]), float(r["f_Hz"])) == (ps, pl, f)
        ext, ret = hold_errors(ps * 1e6, pl * 1e6, c, dl)
        # measured: ext 1.9e-4 (B3, 0.17 MPa from stalling), 1.3e-5 elsewhere; ret 1.3e-4
        assert float(r["ext_um"]) * 1e-6 == pytest.approx(ext, rel=2e-3)
        assert float(r["ret_um"]) * 1e-6 == pytest.approx(ret, rel=2e-3)
    md = (RESULTS / "prediction.md").read_text()
    for r in rows:
        assert f"| {r['row']} | {r['ps_MPa']} | {r['pL_MPa']} |" in md


@pytest.mark.slow  # two python-backend runs (~10 s each) and, on a cold cache, the compile (~50 s)
def test_coulomb_friction_holds_the_piston_in_its_band_on_both_backends():
    """friction: events with Fc > 0 and the cap stop.  With Fs = Fc the piston creeps to the
    band's edge, p_bal +- Fc/A1 (the return caught by the stop), where the net force is Fc;
    with Fs > Fc (1.25 Fc) the hydraulic mode's overshoot makes v reach 0 before that, and it
    sticks (v = 0 exactly) at a rest between the edges of Fc and Fs.  The backends agree."""
    import blockflow

    table7 = _table7()
    c, dl, fc, ps, pl = 2e-6, 0.090, 3e3, 9e6, 3e6
    base = {"friction": "events", "Fc": "3 kN", "c": "2 um", "dL": "90 mm", "ps": "9 MPa"}
    edge = hold_errors(ps, pl, c, dl, fc)  # the rests at the Coulomb edge
    wide = hold_errors(ps, pl, c, dl, 1.25 * fc)  # at the stiction edge
    assert opening(balance_pressure(ps, pl, dl) - 1.25 * fc / A1, ps, c) > edge[1]  # stop acts
    frictionless = abs(opening(balance_pressure(ps, pl, dl), ps, c))
    errors = {}
    for fs, backends in (("Fc", ("python",)), ("1.25 * Fc", ("compiled", "python"))):
        sets, _ = table7.options({**base, "Fs": fs})
        for backend in backends:
            tr = blockflow.run(DIAGRAM, sets, backend=backend)
            t1, t2 = tr.parameters["t1"], tr.parameters["t2"]
            e = np.abs(tr["command.y"] - tr["piston.x"])
            for k, (a, b) in enumerate(((t1 - 0.1, t1), (t2 - 0.1, t2))):
                hold = (tr.t >= a) & (tr.t <= b)
                v = np.abs(tr["piston.v"][hold])
                if fs == "Fc":  # creeping to the edge: measured 5e-12 (ext), 1.7e-8 m/s (ret)
                    assert v.max() < 2e-7, (backend, k)
                else:  # stuck inside the band: the halt event has set v = 0 exactly
                    assert v.max() == 0.0, (backend, k)
                errors[fs, backend, k] = float(np.mean(e[hold]))
    for k in (0, 1):
        # Fs = Fc: measured 2e-8 (ext) and 5e-5 (ret) relative to the edge's closed form
        assert errors["Fc", "python", k] == pytest.approx(edge[k], rel=1e-3)
        low, high = sorted((edge[k], wide[k]))
        for backend in ("compiled", "python"):
            assert low * (1 - 1e-4) <= errors["1.25 * Fc", backend, k] <= high * (1 + 1e-4)
        # measured: 4.3e-6 (ext), 8.5e-6 (ret) relative between the backends (the halt's time)
        assert errors["1.25 * Fc", "python", k] == pytest.approx(
            errors["1.25 * Fc", "compiled", k], rel=5e-5
        )
    print({key: f"{value * 1e6:.7f} um" for key, value in errors.items()})
    # the dead band: the extension rests beyond the frictionless opening, the return short of it
    assert errors["Fc", "python", 0] > frictionless > errors["Fc", "python", 1]


@pytest.mark.slow  # ~35 fit evaluations of 3 compiled runs: 25-40 s CPU
def test_the_pipeline_recovers_a_synthetic_truth():
    """Targets made by the chosen model (table7_options.yml) at known c and dL, both columns,
    are fitted back from the benchmark's start (5 um, 80 mm) through table7.run_fit, and the
    fitted model's errors are the closed form's at the truth."""
    import blockflow

    table7 = _table7()
    c, dl = 2.5e-6, 0.095
    sets, _ = table7.options({"c": "2.5 um", "dL": "95 mm"})
    targets = {}
    for row, ps in (("A1", 5e6), ("A2", 7e6), ("A3", 9e6)):
        tr = blockflow.run(DIAGRAM, {**sets, "ps": f"{ps} Pa"}, backend="compiled")
        t1, t2 = tr.parameters["t1"], tr.parameters["t2"]
        e = np.abs(tr["command.y"] - tr["piston.x"])
        hold = [(tr.t >= a) & (tr.t <= b) for a, b in ((t1 - 0.1, t1), (t2 - 0.1, t2))]
        targets[row] = {"ext_hold": float(e[hold[0]].mean()), "ret_hold": float(e[hold[1]].mean())}
        # measured: 1e-7 (ext), 1.3e-4 (ret) relative to the closed form
        want = hold_errors(ps, 3e6, c, dl)
        assert [targets[row]["ext_hold"], targets[row]["ret_hold"]] == pytest.approx(want, rel=2e-3)
    result = table7.run_fit(targets, "compiled")
    fitted = dict(zip([p.name for p in result.free], result.x, strict=True))
    # measured: 2.5 um and 95 mm to the 6 digits printed (standard errors 6e-8 um, 1.4e-6 mm)
    assert fitted["c"] == pytest.approx(c, rel=1e-4)
    assert fitted["dL"] == pytest.approx(dl, rel=1e-4)
    assert result.cost < 1e-10  # measured 5e-16


@pytest.mark.slow  # on a cold cache the compile of the event-friction model (~50 s)
def test_the_named_errors_with_the_load_against_the_return():
    """table7.sweep.yaml's *_hold and *_signed with load_dir = -1 (the load opposes the return)
    and Coulomb friction (Fs = 1.25 Fc) at 9 MPa: p_bal sits 35 kPa above ps/2, inside the
    stiction band; the piston sticks where v first reaches 0, somewhere in the band
    |p1 A1 - ps A2 - F_load| <= Fs, whose openings straddle the closed valve."""
    from blockflow.fit import Evaluator
    from blockflow.loader import load_file
    from blockflow.sweep import sweep_file, sweep_specs

    table7 = _table7()
    c, dl, fs, ps = 2e-6, 0.090, 3.75e3, 9e6
    extra = {"load_dir": "-1", "friction": "events", "Fc": "3 kN", "Fs": "1.25 * Fc"}
    sets, origins = table7.options({**extra, "c": "2 um", "dL": "90 mm"})
    node, metrics = sweep_file(table7.SWEEP)
    spec = next(s for s in sweep_specs(node, str(table7.SWEEP)) if s.label == "A3")
    root = load_file(DIAGRAM)
    values = Evaluator(str(DIAGRAM), root, sets, origins, metrics, [], "compiled", None).run(
        spec, []
    )
    p_bal = balance_pressure(ps, 3e6, dl, load_dir=-1.0)
    band = (opening(p_bal - fs / A1, ps, c), opening(p_bal + fs / A1, ps, c))
    assert band[0] < 0 < band[1]  # the frictionless rest is a fraction of a um from closed
    for move in ("ext", "ret"):
        # measured: ext +0.168 um, ret -0.456 um, in the band [-0.528, +0.644] um
        assert band[0] * (1 + 1e-4) <= values[f"{move}_signed"] <= band[1] * (1 + 1e-4)
        # the hold metric is the signed one's magnitude (the piston is at rest in the window)
        assert values[f"{move}_hold"] == pytest.approx(abs(values[f"{move}_signed"]), rel=1e-9)
    # each move stops on its own side of the closed valve: short of the command after the
    # extension, beyond it (above the cap end: no stop contact) after the return
    assert values["ext_signed"] > 0 > values["ret_signed"]
