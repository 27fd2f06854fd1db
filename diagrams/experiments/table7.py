"""Table 7 calibration and the prediction of experiments B and C (issue 11).

    python3 diagrams/experiments/table7.py [--out table7] [--metric hold|after|signed]
                                           [--backend compiled] [--no-python-check]

Fits the globals the paper does not give (``c``, ``dL``) of the Fig. 11 model, with the
options of ``table7_options.yml``, to Table 7's S1 extension column (``table7_paper.csv``, rows
A1-A3 of ``table7.sweep.yaml``) with ``blockflow fit``, then predicts experiments B (9 MPa
supply; load 3/5/7 MPa) and C (5 MPa; 200/400/600 Hz) at the fitted values alone.  Writes into
``./table7/`` unless told otherwise; the committed files are regenerated only on purpose, with
``--out diagrams/experiments/results``:

- ``table7_fit.csv``: the options, the fitted values with standard errors, the residual of each
  fitted row, the out-of-fit check (the retraction column), a fitted point run again on the
  python backend, and the cost;
- ``prediction.csv`` (``row,ps_MPa,pL_MPa,f_Hz,ext_um,ret_um``, rows B1-B3, C1-C3) and
  ``prediction.md``;
- with ``--fit-files``, ``fit/``: the target file the fit read (table7_targets.csv) and
  ``blockflow fit``'s own files (fit.csv, residuals.csv, predicted.csv, fitted.yaml, fit.json).

``--metric`` names the positioning error (table7.sweep.yaml): ``hold``, the settled hold mean
(the default); ``after``, |e| 20 ms after the last pulse; ``signed``, the signed hold mean.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
DIAGRAM = HERE.parent / "fig11_signal_feedback.yaml"
SWEEP = HERE / "table7.sweep.yaml"
OPTIONS = HERE / "table7_options.yml"
PAPER = HERE / "table7_paper.csv"
FREE = ("c=0.5um..20um", "dL=20mm..140mm")
METRICS = ("hold", "after", "signed")
#: the predicted rows and the sweep row that runs each (the sweep file runs a condition once:
#: B1 is A3's, C2 is A1's)
PREDICTED = {"B1": "A3", "B2": "B2", "B3": "B3", "C1": "C1", "C2": "A1", "C3": "C3"}
PREDICTION_COLUMNS = ["row", "ps_MPa", "pL_MPa", "f_Hz", "ext_um", "ret_um"]
#: the row run again on the python backend at the fitted values
CHECK_ROW = "A3"
UM = 1e-6


def read_paper(path: Path = PAPER) -> dict[str, dict[str, float]]:
    """Table 7 (``#`` lines are comments): row -> column -> value as written (mm, MPa)."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.startswith("#")]
    return {
        r["row"]: {k: float(v) for k, v in r.items() if k != "row"} for r in csv.DictReader(lines)
    }


def paper_targets(metric: str) -> dict[str, dict[str, float]]:
    """The fit's targets: Table 7's S1 extension column as the metric ``ext_<metric>`` (m)."""
    return {row: {f"ext_{metric}": v["ext_S1"] * 1e-3} for row, v in read_paper().items()}


def write_targets(targets: dict[str, dict[str, float]], path: Path) -> Path:
    """A target file of ``targets`` (row -> metric -> SI value), written in mm."""
    metrics = sorted({m for values in targets.values() for m in values})
    lines = [f"# targets of the Table 7 fit ({PAPER.name} for the paper's)"]
    lines.append(",".join(["row"] + [f"{m} [mm]" for m in metrics]))
    for row, values in targets.items():
        cells = [f"{values[m] * 1e3:.12g}" if m in values else "" for m in metrics]
        lines.append(",".join([row, *cells]))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")
    return path


def options(extra: dict[str, str] | None = None) -> tuple[dict[str, str], dict[str, Any]]:
    """The chosen model options (``table7_options.yml``, then ``extra``) and where each of
    the file's is written."""
    from blockflow.fit_cli import read_set_file

    sets, origins = read_set_file(OPTIONS)
    return {**sets, **(extra or {})}, {k: v for k, v in origins.items() if k not in (extra or {})}


def run_fit(
    targets: dict[str, dict[str, float]],
    backend: str | None,
    files: Path | None = None,
    free: tuple[str, ...] = FREE,
    extra: dict[str, str] | None = None,
) -> Any:
    """``blockflow fit`` of ``free`` to ``targets`` (row -> metric -> SI value) with the
    options and ``extra`` overrides; with ``files``, the target file and the fit's own files
    are written there."""
    import tempfile

    from blockflow.fit import fit
    from blockflow.fit_cli import report, write_outputs

    sets, origins = options(extra)
    with tempfile.TemporaryDirectory() as tmp:
        target = write_targets(targets, Path(files or tmp) / "table7_targets.csv")
        result = fit(
            DIAGRAM, free, target, SWEEP, sets, origins, backend=backend, progress=_progress
        )
    written = write_outputs(result, files) if files else []
    print(report(result, written))
    return result


def _progress(n: int, cost: float, values: str) -> None:
    print(f"[{n}] cost {cost:.6g}  {values}", file=sys.stderr)


def python_check(result: Any, row: str = CHECK_ROW) -> dict[str, float]:
    """The metrics of one sweep row at the fitted values on the python backend (SI)."""
    from blockflow.fit import Evaluator
    from blockflow.loader import load_file
    from blockflow.sweep import sweep_file, sweep_specs

    sets, origins = options()
    node, extra = sweep_file(SWEEP)
    spec = next(s for s in sweep_specs(node, str(SWEEP)) if s.label == row)
    evaluator = Evaluator(
        str(DIAGRAM), load_file(DIAGRAM), sets, origins, extra, result.free, "python", None
    )
    return evaluator.run(spec, result.x)


def fit_table(result: Any, metric: str, check: dict[str, float] | None) -> list[list[str]]:
    """table7_fit.csv: kind,name,row,unit,value,stderr,paper,residual (errors in um)."""
    paper = read_paper()
    sets, _ = options()
    rows = [["kind", "name", "row", "unit", "value", "stderr", "paper", "residual"]]
    rows += [["option", k, "", "", v, "", "", ""] for k, v in sets.items()]
    rows.append(["option", "metric", "", "", f"ext_{metric}, ret_{metric}", "", "", ""])
    for k, (p, x) in enumerate(zip(result.free, result.x, strict=True)):
        se = result.stats.stderr[k]
        rows.append(["parameter", p.name, "", p.unit, _g(x / p.factor), _g(se / p.factor), "", ""])
    for r in result.residuals:  # the fitted rows: (model - paper)/|paper|
        rows.append(
            [
                "fitted",
                r.metric,
                r.row,
                "um",
                _g(r.model / UM),
                "",
                _g(r.target / UM),
                _g(r.residual),
            ]
        )
    for row, values in paper.items():  # the retraction column: not fitted, the model's check
        model, target = result.predicted[row][f"ret_{metric}"], values["ret_S1"] * 1e-3
        rel = (model - target) / abs(target)
        rows.append(
            ["check", f"ret_{metric}", row, "um", _g(model / UM), "", _g(target / UM), _g(rel)]
        )
    for name, value in (check or {}).items():
        if name.endswith(f"_{metric}"):
            compiled = result.predicted[CHECK_ROW][name]
            rel = (value - compiled) / abs(compiled)
            rows.append(["python", name, CHECK_ROW, "um", _g(value / UM), "", "", _g(rel)])
    rows.append(["cost", "cost", "", "", _g(result.cost), "", "", ""])
    return rows


def prediction_table(result: Any, metric: str) -> list[list[str]]:
    """prediction.csv: the B and C rows at the fitted values, errors in um."""
    from blockflow.sweep import sweep_file, sweep_specs
    from blockflow.units import parse_si

    node, _ = sweep_file(SWEEP)
    specs = {s.label: s for s in sweep_specs(node, str(SWEEP))}
    rows = [PREDICTION_COLUMNS]
    for row, run in PREDICTED.items():
        o = specs[run].overrides
        values = result.predicted[run]
        rows.append(
            [
                row,
                _g(parse_si(o["ps"], "Pa") / 1e6),
                _g(parse_si(o["pL"], "Pa") / 1e6),
                _g(parse_si(o["f"], "Hz")),
                f"{values[f'ext_{metric}'] / UM:.4f}",
                f"{values[f'ret_{metric}'] / UM:.4f}",
            ]
        )
    return rows


def comparison_markdown(fit_rows: list[list[str]]) -> str:
    """Paper against the fitted model in both columns, from table7_fit.csv's rows (um)."""
    head = ["row", "ext, paper S1", "ext, fitted", "residual", "ret, paper S1", "ret, model"]
    cells: dict[str, dict[str, list[str]]] = {}
    for kind, _, row, _, value, _, paper, residual in fit_rows[1:]:
        if kind in ("fitted", "check"):
            cells.setdefault(row, {})[kind] = [paper, value, f"{float(residual):+.1%}"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for row, c in cells.items():
        lines.append("| " + " | ".join([row, *c["fitted"], *c["check"][:2]]) + " |")
    return "\n".join(lines) + "\n"


def prediction_markdown(rows: list[list[str]], result: Any, metric: str) -> str:
    fitted = ", ".join(
        f"{p.name} = {x / p.factor:.4g} {p.unit}"
        for p, x in zip(result.free, result.x, strict=True)
    )
    head = [
        f"Experiments B and C predicted by the Fig. 11 model fitted to Table 7's S1 extension "
        f"column ({fitted}; options: table7_options.yml). Positioning error `{metric}` "
        "(table7.sweep.yaml) after the 3 mm extension (ext) and the return (ret), in um.",
        "",
        "| " + " | ".join(rows[0]) + " |",
        "|" + "---|" * len(rows[0]),
    ]
    return "\n".join(head + ["| " + " | ".join(r) + " |" for r in rows[1:]]) + "\n"


def _g(x: float) -> str:
    return f"{x:.6g}"


def _csv(rows: list[list[str]]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue()


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="table7", help="output folder (default ./table7)")
    ap.add_argument("--metric", default="hold", choices=METRICS, help="the positioning error")
    ap.add_argument("--backend", default="compiled", help="the fit's backend (default compiled)")
    ap.add_argument("--no-python-check", action="store_true", help="skip the python-backend run")
    ap.add_argument(
        "--fit-files", action="store_true", help="also write OUT/fit/ (blockflow fit's)"
    )
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    files = out / "fit" if a.fit_files else None
    result = run_fit(paper_targets(a.metric), a.backend, files)
    check = None if a.no_python_check else python_check(result)
    fit_rows = fit_table(result, a.metric, check)
    (out / "table7_fit.csv").write_text(_csv(fit_rows))
    prediction = prediction_table(result, a.metric)
    (out / "prediction.csv").write_text(_csv(prediction))
    (out / "prediction.md").write_text(prediction_markdown(prediction, result, a.metric))
    for name in ("table7_fit.csv", "prediction.csv", "prediction.md"):
        print(f"wrote {out / name}")
    print("Table 7 (the extension fitted, the return not), um:")
    print(comparison_markdown(fit_rows))
    print((out / "prediction.md").read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
