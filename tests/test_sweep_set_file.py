"""``blockflow sweep --set-file FILE.yaml``: a value file (a fit's ``fitted.yaml``) applied to
every run, as ``run --set-file`` and ``fit --set-file`` apply it; ``--set`` wins over it; its
problems are reported at the file's lines before any run."""

from __future__ import annotations

import csv
import math

import pytest
from test_info import SWEEP_LAG  # a lag swept over tau (10 ms, 20 ms), globals tau and k

from blockflow.cli import main


def sweep(tmp_diagram, tmp_path, values_text: str, *extra: str):
    """``blockflow sweep`` of SWEEP_LAG with a value file: exit code, out folder, value file."""
    path = tmp_diagram(SWEEP_LAG, "lag.yaml")
    values = tmp_path / "fitted.yaml"
    values.write_text(values_text)
    out = tmp_path / "out"
    argv = ["sweep", str(path), "--jobs", "1", "--out", str(out), "--set-file", str(values)]
    return main([*argv, *extra]), out, str(values)


def finals(out) -> list[tuple[str, float]]:
    rows = list(csv.DictReader((out / "summary.csv").open()))
    assert [r["status"] for r in rows] == ["ok", "ok"]
    return [(r["k"], float(r["final lag.y [1]"])) for r in rows]


def test_a_set_file_applies_to_every_run(tmp_diagram, tmp_path):
    rc, out, _ = sweep(tmp_diagram, tmp_path, "k: 3\nsrc.k: 0.5\n")
    assert rc == 0
    for (k, y), tau in zip(finals(out), (0.01, 0.02), strict=True):
        # y = k * src.k * (1 - exp(-t / tau)) at t = 0.1 s; measured within 1e-10 of it
        assert k == "3" and y == pytest.approx(3 * 0.5 * (1 - math.exp(-0.1 / tau)), rel=1e-8)


def test_set_wins_over_the_set_file(tmp_diagram, tmp_path):
    rc, out, _ = sweep(tmp_diagram, tmp_path, "k: 3\n", "--set", "k=4")
    assert rc == 0
    for (k, y), tau in zip(finals(out), (0.01, 0.02), strict=True):
        assert k == "4" and y == pytest.approx(4 * 2 * (1 - math.exp(-0.1 / tau)), rel=1e-8)


def refused(tmp_diagram, tmp_path, capsys, values_text: str) -> tuple[str, str]:
    """A sweep with a value file that fails before any run: its stderr, the value file."""
    rc, out, values = sweep(tmp_diagram, tmp_path, values_text)
    assert rc == 1 and not out.exists()
    err = capsys.readouterr().err
    assert "[1/2]" not in err, err
    return err, values


def test_a_bad_value_is_reported_at_its_line_before_any_run(tmp_diagram, tmp_path, capsys):
    err, values = refused(tmp_diagram, tmp_path, capsys, "# fitted\nk: 3\nsrc.k: 7 MPaa\n")
    assert f"{values}:3:" in err and "MPaa" in err, err


def test_a_name_the_sweep_varies_is_refused_at_the_file_line(tmp_diagram, tmp_path, capsys):
    err, values = refused(tmp_diagram, tmp_path, capsys, "k: 3\ntau: 5 ms\n")
    assert f"{values}:2:" in err and "--set-file tau: the sweep varies it" in err, err


def test_the_set_file_is_never_an_output(tmp_diagram, tmp_path, capsys):
    path = tmp_diagram(SWEEP_LAG, "lag.yaml")
    out = tmp_path / "out"
    out.mkdir()
    values = out / "summary.csv"
    values.write_text("k: 3\n")
    assert main(["sweep", str(path), "--out", str(out), "--set-file", str(values)]) == 1
    assert "--out" in capsys.readouterr().err
    assert values.read_text() == "k: 3\n"
