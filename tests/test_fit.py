"""blockflow fit: calibration against targets made with known parameters (synthetic truth).

A step of 1, 2, 3 mm (three sweep rows) through a first-order lag ``k/(1 + tau s)``; the
targets are its metrics (the value at 6 ms, the mean over the run) from runs with tau = 5 ms and
k = 2, written in mm and um.  A second lag (tau2) is in the same ODE but in no metric.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import blockflow
from blockflow import cli
from blockflow.cli import expected_names
from blockflow.errors import BlockflowError, DiagramError
from blockflow.fit import fit
from blockflow.fit_stats import statistics
from blockflow.metrics import diagram_metrics, metric_values
from blockflow.model import compile_diagram
from blockflow.solve import simulate

ROOT = Path(__file__).resolve().parents[1]
LAG = """\
blockflow: 1
name: lagfit
parameters: {tau: 8 ms, k: 1, level: 1 mm, tau2: 3 ms}
blocks:
  src: {type: STEP0, params: {t0: 2 ms, out0: 0, out1: level}}
  lag: {type: LAG1, params: {tau: tau, k: k}}
  other: {type: LAG1, params: {tau: tau2}}
connections:
  - src.out -> lag.in
  - src.out -> other.in
experiment: {t_end: 30 ms, print_interval: 0.5 ms, rtol: 1e-9}
"""
SWEEP = """\
sweep:
  sets:
    r1: {level: 1 mm}
    r2: {level: 2 mm}
    r3: {level: 3 mm}
metrics:
  y_early: {of: lag.y, kind: final, window: [0 s, 6 ms]}
  y_mean: {of: lag.y, kind: mean}
  y_other: {of: other.y, kind: mean}
"""
TRUE = {"tau": 5e-3, "k": 2.0}
FREE = ["--free", "tau=1ms..20ms", "--free", "k=0.5..4"]
#: relative error of a recovered parameter: ~10x the worst measured (1.2e-9)
RECOVERED = 1e-8


def truth_rows(diagram: Path) -> list[tuple[str, float, float]]:
    """The metrics y_early [m] and y_mean [m] of each row, run with the true values."""
    rows = []
    for label, level in (("r1", "1 mm"), ("r2", "2 mm"), ("r3", "3 mm")):
        d = blockflow.load_diagram(diagram, {"tau": "5 ms", "k": "2", "level": level})
        model = compile_diagram(d)
        metrics = diagram_metrics(model, expected_names(model), _sweep_metrics(diagram))
        v = metric_values(metrics, simulate(model))
        rows.append((label, v["y_early"], v["y_mean"]))
    return rows


def _sweep_metrics(diagram: Path):
    from blockflow.sweep import sweep_file

    return sweep_file(diagram.parent / "s.yaml")[1]


def write_case(folder: Path, target_lines: list[str] | None = None) -> dict[str, Path]:
    """The diagram, its sweep file and the target table (y_early in mm, y_mean in um)."""
    paths = {"d": folder / "lag.yaml", "s": folder / "s.yaml", "t": folder / "t.csv"}
    paths["d"].write_text(LAG, encoding="utf-8")
    paths["s"].write_text(SWEEP, encoding="utf-8")
    if target_lines is None:
        target_lines = ["row,y_early [mm],y_mean [µm]"] + [
            f"{label},{early * 1e3!r},{mean * 1e6!r}"
            for label, early, mean in truth_rows(paths["d"])
        ]
    paths["t"].write_text("\n".join(target_lines) + "\n", encoding="utf-8")
    return paths


def main(argv: list[str]) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = cli.main([str(a) for a in argv])
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def case(tmp_path_factory) -> dict[str, Path]:
    return write_case(tmp_path_factory.mktemp("fit"))


@pytest.fixture(scope="module")
def fitted(case) -> dict:
    """``blockflow fit ... --json`` from tau = 8 ms, k = 1 (a wrong start within bounds)."""
    out = case["d"].parent / "out"
    argv = ["fit", case["d"], "--sweep-file", case["s"], "--target", case["t"], *FREE]
    code, text, _ = main([*argv, "--out", out, "--json"])
    assert code == 0
    return {"json": json.loads(text), "out": out}


def test_fit_recovers_the_known_parameters(fitted):
    p = {q["name"]: q for q in fitted["json"]["parameters"]}
    assert p["tau"]["start"] == 8 and p["tau"]["unit"] == "ms"  # the diagram's value, in ms
    assert p["k"]["start"] == 1 and p["k"]["unit"] == "1"
    # measured: tau 1.1e-12, k 2.3e-13 relative (exact synthetic targets, python backend); at
    # most 1.2e-9 over four starts and the three residual modes
    assert p["tau"]["si"]["value"] == pytest.approx(TRUE["tau"], rel=RECOVERED)
    assert p["k"]["value"] == pytest.approx(TRUE["k"], rel=RECOVERED)
    assert fitted["json"]["cost"] < 1e-18  # measured 3e-25 (start 1.1)
    assert fitted["json"]["cost_start"] == pytest.approx(1.1, rel=0.1)
    assert fitted["json"]["backend"] == ["python"]
    assert fitted["json"]["runs"] == 3 * fitted["json"]["evaluations"]  # every row, each time


def test_standard_errors_are_small_and_finite(fitted):
    p = {q["name"]: q for q in fitted["json"]["parameters"]}
    for name in ("tau", "k"):
        assert p[name]["identifiable"] and p[name]["note"] is None
        # measured: 8.3e-13 (tau), 4.0e-13 (k) relative, at most 1.2e-9 over starts and modes:
        # the residuals left are the solver's noise
        assert 0 < p[name]["si"]["stderr"] < 1e-8 * abs(p[name]["si"]["value"])
    corr = np.array(fitted["json"]["correlation"]["matrix"])
    assert np.allclose(np.diag(corr), 1.0) and np.allclose(corr, corr.T)
    assert 0.5 < abs(corr[0, 1]) < 0.99  # measured 0.89: tau and k both raise y_early
    assert fitted["json"]["degrees_of_freedom"] == 6 - 2
    assert not fitted["json"]["singular"]


def test_files_and_residuals(fitted, case):
    out = fitted["out"]
    with open(out / "fit.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["name"] for r in rows] == ["tau", "k"]
    assert list(rows[0]) == ["name", "value", "unit", "stderr", "low", "high"]
    assert float(rows[0]["value"]) == pytest.approx(5.0, rel=RECOVERED) and rows[0]["unit"] == "ms"
    assert (float(rows[0]["low"]), float(rows[0]["high"])) == (1.0, 20.0)
    with open(out / "residuals.csv", newline="", encoding="utf-8") as fh:
        res = list(csv.DictReader(fh))
    assert [(r["row"], r["metric"], r["unit"]) for r in res][:2] == [
        ("r1", "y_early", "mm"),
        ("r1", "y_mean", "µm"),
    ]
    truth = {label: (e, m) for label, e, m in truth_rows(case["d"])}
    assert float(res[1]["target"]) == pytest.approx(truth["r1"][1] * 1e6, rel=1e-9)
    assert float(res[5]["model"]) == pytest.approx(truth["r3"][1] * 1e6, rel=1e-7)
    assert max(abs(float(r["residual"])) for r in res) < 1e-10  # measured 8e-13
    with open(out / "predicted.csv", newline="", encoding="utf-8") as fh:
        pred = list(csv.DictReader(fh))
    # y_other has no target: shown in the unit of a column of its unit (y_mean's)
    assert list(pred[0]) == ["row", "y_early [mm]", "y_mean [µm]", "y_other [µm]"]
    # y_other: the mean of the second lag (tau2 = 3 ms), closed form; measured error 4e-5
    # relative (the trapezoid rule on the 0.5 ms grid)
    t, t0, tau2 = 0.03, 0.002, 0.003
    closed = 3e-3 * ((t - t0) - tau2 * (1 - math.exp(-(t - t0) / tau2))) / t
    assert float(pred[2]["y_other [µm]"]) * 1e-6 == pytest.approx(closed, rel=4e-4)
    assert json.loads((out / "fit.json").read_text(encoding="utf-8"))["cost"] < 1e-15


def test_the_overlay_round_trips_through_set_file(fitted, case, tmp_path):
    overlay = fitted["out"] / "fitted.yaml"
    text = overlay.read_text(encoding="utf-8")
    tau = next(line for line in text.splitlines() if line.startswith("tau: "))
    assert tau.endswith(" ms  # ± " + tau.split("± ")[1]) and "e-12 ms" in tau  # measured 4e-12
    assert float(tau.split()[1]) == pytest.approx(5.0, rel=RECOVERED)  # written to 10 digits
    npz = tmp_path / "a.npz"
    assert main(["run", case["d"], "--set-file", overlay, "--set", "level=3 mm", "-o", npz])[0] == 0
    got = blockflow.Trace.load(npz)
    values = dict(line.split(": ")[:2] for line in text.splitlines() if not line.startswith("#"))
    values = {k: v.split("  #")[0] for k, v in values.items()}
    ref = blockflow.run(case["d"], {**values, "level": "3 mm"})
    assert np.array_equal(got["lag.y"], ref["lag.y"])  # the same values, bit for bit
    # the fitted set reproduces the targets: y at 6 ms of the 3 mm row
    assert np.interp(6e-3, got.t, got["lag.y"]) == pytest.approx(truth_rows(case["d"])[2][1])
    # --set wins over the file
    assert main(["run", case["d"], "--set-file", overlay, "--set", "tau=8 ms", "-o", npz])[0] == 0
    slow = blockflow.run(case["d"], {**values, "tau": "8 ms"})
    assert np.array_equal(blockflow.Trace.load(npz)["lag.y"], slow["lag.y"])
    # fit --set-file: the file's value is the start
    argv = ["fit", case["d"], "--sweep-file", case["s"], "--target", case["t"], "--json"]
    argv += ["--set-file", overlay, "--free", "tau=1ms..20ms", "--out", tmp_path / "again"]
    code, out, _ = main(argv)
    start = json.loads(out)["parameters"][0]["start"]
    assert code == 0 and start == pytest.approx(5.0, rel=RECOVERED)


def test_a_parameter_no_metric_depends_on_is_not_identifiable(case, tmp_path):
    r = fit(
        case["d"],
        ["tau=1ms..20ms", "k=0.5..4", "tau2=1ms..10ms"],
        case["t"],
        case["s"],
    )
    assert set(r.stats.notes) == {"tau2"} and "no metric depends on it" in r.stats.notes["tau2"]
    assert r.stats.singular and math.isinf(r.stats.stderr[2])
    # the others are still fitted: measured 4e-11 (tau), 1.8e-11 (k) relative
    assert r.x[0] == pytest.approx(TRUE["tau"], rel=RECOVERED)
    assert r.x[1] == pytest.approx(TRUE["k"], rel=RECOVERED)
    assert all(0 < s < 1e-8 * x for s, x in zip(r.stats.stderr[:2], r.x[:2], strict=True))


@pytest.mark.parametrize("option", ["--log", "--abs"])
def test_log_and_absolute_residuals(case, tmp_path, monkeypatch, option):
    monkeypatch.chdir(tmp_path)  # the default output folder: ./lag_fit/ here
    # both columns in mm: with y_mean in um, --abs weighs y_early 1000x less and tau is only
    # found to 1.5e-3 (its standard error says so: 8.6e-4)
    target = tmp_path / "mm.csv"
    lines = [f"{row},{e * 1e3!r},{m * 1e3!r}" for row, e, m in truth_rows(case["d"])]
    target.write_text("\n".join(["row,y_early [mm],y_mean [mm]", *lines]), encoding="utf-8")
    argv = ["fit", case["d"], "--sweep-file", case["s"], "--target", target, *FREE]
    code, out, err = main([*argv, option])
    assert code == 0, err
    row = next(csv.DictReader(open(tmp_path / "lag_fit" / "fit.csv", encoding="utf-8")))
    # measured 6e-10 (--log), 1.5e-12 (--abs)
    assert float(row["value"]) == pytest.approx(5.0, rel=RECOVERED)
    assert ("ln(model/target)" if option == "--log" else "model - target") in out


def test_statistics_of_a_linear_model():
    """cov = s^2 (J^T J)^-1 in SI (J in scaled parameters, divided by the spans), against
    numpy's inverse; collinear columns are a combination only; a zero column no dependence."""
    rng = np.random.default_rng(3)
    ju = rng.normal(size=(8, 3))
    r = rng.normal(size=8) * 1e-2
    spans = np.array([2.0, 1e-6, 50.0])
    st = statistics(ju, r, spans, ["a", "b", "c"])
    jp = ju / spans
    cov = (r @ r) / (8 - 3) * np.linalg.inv(jp.T @ jp)
    assert np.allclose(st.stderr, np.sqrt(np.diag(cov)), rtol=1e-12)
    corr = cov / np.outer(np.sqrt(np.diag(cov)), np.sqrt(np.diag(cov)))
    assert np.allclose(st.correlation, corr, rtol=1e-10) and not st.notes
    collinear = ju.copy()
    collinear[:, 2] = 3 * collinear[:, 0]
    st = statistics(collinear, r, spans, ["a", "b", "c"])
    assert set(st.notes) == {"a", "c"} and "only a combination of a and c" in st.notes["a"]
    assert math.isinf(st.stderr[0]) and math.isfinite(st.stderr[1])
    # b's own column; 8 residuals - 1 identifiable parameter = 7 degrees of freedom
    alone = math.sqrt((r @ r) / 7) * spans[1] / np.linalg.norm(ju[:, 1])
    assert st.stderr[1] == pytest.approx(alone, rel=1e-12) and st.dof == 7
    zero = ju.copy()
    zero[:, 1] = 0.0
    assert "no metric depends on it" in statistics(zero, r, spans, ["a", "b", "c"]).notes["b"]
    # a column as large as its change with a doubled step is the runs' noise
    noise = np.linalg.norm(ju, axis=0) * [1e-3, 1.1, 1e-3]
    notes = statistics(ju, r, spans, ["a", "b", "c"], noise).notes
    assert list(notes) == ["b"] and "110% of it with a doubled step" in notes["b"]
    assert all(math.isnan(s) for s in statistics(ju[:3], r[:3], spans, "abc").stderr)  # dof 0


def test_free_parameters_with_units(case):
    from blockflow.fit import parse_free

    d = blockflow.load_diagram(case["d"])
    p = parse_free("tau=1..20 ms@5", d)  # bare numbers beside one with a unit take its unit
    assert (p.low, p.high, p.start, p.unit, p.clipped) == (1e-3, 20e-3, 5e-3, "ms", None)
    assert p.override(p.start) == "0.005 second" and p.value_text(p.start) == "5 ms"
    p = parse_free("tau=0.001..0.02", d)  # two bare numbers are SI, shown in the global's unit
    assert (p.low, p.high, p.start, p.show(p.start)) == (1e-3, 0.02, 8e-3, "8 ms")
    p = parse_free("tau=10ms..20ms", d)  # the diagram's 8 ms, clipped into the bounds
    assert (p.start, p.clipped) == (pytest.approx(10e-3), pytest.approx(8e-3))
    p = parse_free("k=0.5..4", d)
    assert (p.unit, p.factor, p.override(2.0), p.pretty) == ("", 1.0, "2.0", "1")


# ---- errors, each located with what was expected and found ---------------------------------
def fit_error(case: dict[str, Path], free: list[str], lines: list[str] | None = None) -> str:
    target = case["t"]
    if lines is not None:
        target = case["d"].parent / "bad.csv"
        target.write_text("\n".join(lines) + "\n", encoding="utf-8")
    with pytest.raises(BlockflowError) as exc:
        fit(case["d"], free, target, case["s"])
    return str(exc.value)


GOOD = ["tau=1ms..20ms"]


def test_unknown_metric_in_the_target_file(case):
    text = fit_error(case, GOOD, ["row,y_early [mm],y_erly [mm]", "r1,2,3"])
    assert "bad.csv:1:18: column 'y_erly [mm]': no metric of that name" in text
    assert "expected one of y_early, y_mean, y_other, got y_erly" in text
    assert "hint: did you mean 'y_early'" in text


def test_a_row_not_in_the_sweep(case):
    text = fit_error(case, GOOD, ["row,y_early [mm]", "r1,2", "r4,3"])
    assert "bad.csv:3:1: row 'r4': not a run of" in text and "expected r1, r2, r3" in text


def test_bad_units_and_cells_in_the_target_file(case):
    text = fit_error(case, GOOD, ["row,y_early [mmm],y_mean [MPa]", "r1,2,x"])
    assert (
        "bad.csv:1:5: column 'y_early [mmm]': unit: unknown unit 'mmm'; expected a unit of "
        "the metric's dimension (m), got mmm\n    hint: did you mean 'mm'" in text
    )
    assert "bad.csv:1:19: column 'y_mean [MPa]': the unit does not fit the metric; " in text
    text = fit_error(case, GOOD, ["row,y_early [mm]", "r1,x"])
    assert (
        "bad.csv:2:4: row 'r1', column 'y_early': not a number; expected a number, got 'x'" in text
    )
    text = fit_error(case, GOOD, ["row,y_early [mm]", "r1,0"])
    assert "a relative residual needs a target != 0 (use --abs)" in text


def test_a_free_name_that_is_no_global(case):
    text = fit_error(case, ["taux=1ms..20ms"])
    assert "--free taux=1ms..20ms: 'taux' is no global of" in text and "did you mean 'tau'" in text
    assert "parameters: {tau: 5 ms}" in fit_error(case, ["lag.tau=1ms..20ms"])  # a block's


def test_low_not_below_high(case):
    text = fit_error(case, ["tau=20ms..1ms"])
    assert (
        "--free tau=20ms..1ms: LOW must be below HIGH; expected LOW < HIGH, got 20ms..1ms" in text
    )


def test_a_bad_unit_in_the_bounds(case):
    text = fit_error(case, ["tau=1 mss..20 ms"])
    assert "--free tau=1 mss..20 ms: bounds: unknown unit 'mss'" in text
    assert "did you mean 'ms'" in text
    text = fit_error(case, ["tau=1 MPa..2 MPa"])
    assert "'tau' is 8 ms in the diagram ([time])" in text and "got 1 MPa..2 MPa" in text
    text = fit_error(case, ["tau=1ms..20ms@30ms"])
    assert "START outside the bounds; expected LOW <= START <= HIGH, got 30ms" in text


def test_a_free_parameter_the_sweep_varies(case):
    text = fit_error(case, ["level=1mm..5mm"])
    assert "the sweep sets 'level' in its rows (" in text and "s.yaml:3:" in text


def test_a_bad_value_in_the_set_file_is_located(case, tmp_path):
    bad = tmp_path / "v.yaml"
    bad.write_text("k: 2\ntau: 5 mss\n", encoding="utf-8")
    code, _, err = main(["run", case["d"], "--set-file", bad])
    assert code == 1 and f"{bad}:2:6: global 'tau': unknown unit 'mss'" in err, err
    assert "hint: did you mean 'ms'?" in err
    # --set wins over the file (its bad value is never read)
    assert main(["run", case["d"], "--set-file", bad, "--set", "tau=3 ms"])[0] == 0
    bad.write_text("tau: [5 ms]\n", encoding="utf-8")
    with pytest.raises(DiagramError, match=r"v.yaml:1:6: tau: a value is a number or a quantity"):
        from blockflow.fit_cli import read_set_file

        read_set_file(bad)


def test_fit_help_loads_no_heavy_package():
    probe = (
        "import contextlib, io, sys\nimport blockflow.cli\n"
        "with contextlib.redirect_stdout(io.StringIO()) as out:\n"
        "    try:\n        blockflow.cli.main(['fit', '--help'])\n"
        "    except SystemExit as exc:\n        assert exc.code == 0\n"
        "assert '--set-file' in out.getvalue() and '--free' in out.getvalue()\n"
        "heavy = {'numpy', 'scipy', 'pint', 'networkx', 'yaml', 'rerun', 'matplotlib'}\n"
        "print(sorted({m.split('.')[0] for m in sys.modules} & heavy))\n"
    )
    r = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True)
    assert r.returncode == 0, r.stats.stderr
    assert r.stdout.strip() == "[]"
