"""A warm ``blockflow sweep``: its checks (``plan.SweepCheck``) and every run (``plan.RunPlan``)
come from what the same sweep kept before, the pool's workers inherit the compiled model from
the parent, and every trace and the summary are byte for byte a fresh sweep's; an edited sweep
file or diagram runs as edited.  Each sweep is a fresh process on the compiled backend."""

from __future__ import annotations

import os
import subprocess
from pathlib import Path

import pytest
from test_plan import CLI, FIG11, LOADING, ROOT, own_plans  # noqa: F401 - a fixture

from blockflow import plan

pytest.importorskip("numba")

SWEEP = """\
sweep:
  sets:
    low: {ps: 7 MPa}
    high: {ps: 9 MPa}
metrics:
  ext_error: {of: command.y - piston.x, abs: true, kind: mean, window: [t1 - 0.1 s, t1]}
"""


def sweep(folder: Path, sweep_file: Path, out: str, plans: bool = True):
    """``blockflow sweep fig11 --sweep-file S --out OUT`` (2 workers): the process and the
    modules it and its workers imported."""
    env = {k: v for k, v in os.environ.items() if k != "BLOCKFLOW_BACKEND"}
    env["PYTHONPROFILEIMPORTTIME"] = "1"
    env[plan.PLANS_ENV] = "1" if plans else "0"
    cmd = [*CLI, "sweep", str(FIG11.relative_to(ROOT)), "--sweep-file", str(sweep_file)]
    cmd += ["--out", str(folder / out), "--jobs", "2"]
    r = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    # every process's imports, the forked workers' too (a module twice: two processes loaded it)
    return r, [line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if "|" in line]


def files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir())}


def test_a_warm_sweep_is_a_fresh_sweep_byte_for_byte(tmp_path):
    s = tmp_path / "s.sweep.yaml"
    s.write_text(SWEEP)
    sweep(tmp_path, s, "fresh", plans=False)
    _, loaded = sweep(tmp_path, s, "cold")
    assert "pint" in loaded and loaded.count("blockflow.compiled.rosenbrock") >= 1  # workers
    _, imported = sweep(tmp_path, s, "warm")
    assert set(imported) & set(LOADING) == set(), set(imported) & set(LOADING)
    # the workers forked from the parent after it had loaded the integrator and the model
    assert imported.count("blockflow.compiled.rosenbrock") == 1
    fresh = files(tmp_path / "fresh")
    assert sorted(fresh) == ["high.npz", "low.npz", "summary.csv"]
    assert files(tmp_path / "warm") == fresh
    assert files(tmp_path / "cold") == fresh


def test_an_edited_sweep_file_runs_as_edited(tmp_path):
    s = tmp_path / "s.sweep.yaml"
    s.write_text(SWEEP)
    sweep(tmp_path, s, "a")
    sweep(tmp_path, s, "b")
    s.write_text(SWEEP.replace("high: {ps: 9 MPa}", "high: {ps: 8 MPa}"))
    _, imported = sweep(tmp_path, s, "edited")
    assert "pint" in imported  # the checks are not the old sweep's
    sweep(tmp_path, s, "fresh", plans=False)
    edited, before = files(tmp_path / "edited"), files(tmp_path / "b")
    assert edited == files(tmp_path / "fresh")
    assert edited["low.npz"] == before["low.npz"]  # the unchanged run: its plan, same bytes
    assert edited["high.npz"] != before["high.npz"]
    summary = edited["summary.csv"].decode()
    assert "8 MPa" in summary and "9 MPa" not in summary
