"""Run plans (``blockflow.plan``): a warm ``blockflow run`` starts from the plan a previous run
with the same inputs left, and its trace is bit for bit a fresh run's; an edited diagram, table
or block file never meets an old plan; a diagram that fails is never planned and keeps its
located errors.  Each run is a fresh ``blockflow`` process on the compiled backend (the suite's
default is the Python one, which never plans), in a folder of the test's own."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from blockflow import plan

pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"
_SCRIPT = Path(sys.executable).with_name("blockflow")
CLI = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "blockflow.cli"]
#: what loading a diagram imports and a run from its plan does not
LOADING = ("pint", "networkx", "blockflow.diagram", "blockflow.graph", "scipy.integrate")

TABLE_DIAGRAM = """\
blockflow: 1
name: table_lag
blocks:
  src: {type: TABLE0, params: {interp: linear, table: {file: road.csv, x: time, y: level}}}
  lag: {type: LAG1, params: {tau: 5 ms}}
connections:
  - src.out -> lag.in
experiment: {t_end: 50 ms, print_interval: 1 ms, rtol: 1e-8}
"""


@pytest.fixture(autouse=True)
def own_plans(tmp_path, monkeypatch):
    """A cache folder of the test's own for the plans, sharing the compiled models and numba's
    cache with the real one (no recompiling): plans of other runs are not this test's."""
    from blockflow.compiled import CACHE_ENV, cache_dir

    real = cache_dir()
    mine = tmp_path / "cache"
    mine.mkdir()
    for name in ("models", "numba"):
        (real / name).mkdir(parents=True, exist_ok=True)
        (mine / name).symlink_to(real / name, target_is_directory=True)
    monkeypatch.setenv(CACHE_ENV, str(mine))
    return mine


def run(folder: Path, *args: str, plans: bool = True) -> tuple[subprocess.CompletedProcess, set]:
    """``blockflow run ARGS`` in ``folder`` on the compiled backend; the modules it imported."""
    env = {k: v for k, v in os.environ.items() if k != "BLOCKFLOW_BACKEND"}
    env["PYTHONPROFILEIMPORTTIME"] = "1"
    env[plan.PLANS_ENV] = "1" if plans else "0"
    r = subprocess.run(
        [*CLI, "run", *args], cwd=folder, capture_output=True, text=True, env=env, timeout=300
    )
    imported = {line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if "|" in line}
    return r, imported


def arrays(path: Path) -> dict[str, np.ndarray]:
    with np.load(path) as z:
        return {k: z[k] for k in z.files if z[k].dtype.kind == "f"}


def same_bits(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a)


@pytest.fixture
def fig11(tmp_path) -> Path:
    """fig11 in a folder of the test's own (its plans are the test's alone)."""
    path = tmp_path / "fig11.yaml"
    shutil.copy(FIG11, path)
    return path


def test_a_planned_run_is_a_fresh_run_bit_for_bit_without_loading_the_diagram(tmp_path):
    diagram = str(FIG11.relative_to(ROOT))  # as users run it (the compiled model is cached)

    def go(name: str, ps: str, plans: bool = True):
        return run(ROOT, diagram, "--set", f"ps={ps}", "-o", str(tmp_path / name), plans=plans)

    fresh, _ = go("fresh.npz", "7 MPa", plans=False)
    assert fresh.returncode == 0, fresh.stderr[-2000:]
    first, loaded = go("first.npz", "7 MPa")
    assert first.returncode == 0, first.stderr[-2000:]
    assert "pint" in loaded  # no plan yet: the diagram was loaded, and the plan written
    warm, imported = go("warm.npz", "7 MPa")
    assert warm.returncode == 0, warm.stderr[-2000:]
    assert imported & set(LOADING) == set(), imported & set(LOADING)
    assert "solver rodas4 (compiled backend)" in warm.stdout
    assert same_bits(arrays(tmp_path / "warm.npz"), arrays(tmp_path / "fresh.npz"))
    assert same_bits(arrays(tmp_path / "first.npz"), arrays(tmp_path / "fresh.npz"))

    def text(r):  # the wall time and the file written are the lines that differ
        return [ln for ln in r.stdout.splitlines() if "wall" not in ln and "wrote" not in ln]

    assert text(warm) == text(fresh)
    # another override is another plan: the cap pressure follows the supply
    other, _ = go("other.npz", "9 MPa")
    assert other.returncode == 0
    p7, p9 = arrays(tmp_path / "warm.npz")["cap.p"], arrays(tmp_path / "other.npz")["cap.p"]
    assert p9.max() - p7.max() > 1e6  # measured: the peak 1.22 MPa higher at 9 MPa


def test_an_edited_diagram_runs_as_edited(fig11):
    folder = fig11.parent
    for _ in range(2):  # the second run is planned
        r, _ = run(folder, fig11.name, "-o", "before.npz")
        assert r.returncode == 0, r.stderr[-2000:]
    fig11.write_text(fig11.read_text().replace("ps: 9 MPa", "ps: 6 MPa"))
    edited, imported = run(folder, fig11.name, "-o", "edited.npz")
    assert "pint" in imported  # not the old plan: loaded again
    fresh, _ = run(folder, fig11.name, "-o", "fresh.npz", plans=False)
    assert edited.returncode == 0 and fresh.returncode == 0
    assert same_bits(arrays(folder / "edited.npz"), arrays(folder / "fresh.npz"))
    assert not same_bits(arrays(folder / "edited.npz"), arrays(folder / "before.npz"))


def test_an_edited_table_file_runs_as_edited(tmp_path):
    (tmp_path / "d.yaml").write_text(TABLE_DIAGRAM)
    (tmp_path / "road.csv").write_text("time,level\n0,1.0\n0.05,1.0\n")
    for _ in range(2):
        r, imported = run(tmp_path, "d.yaml", "-o", "a.npz")
        assert r.returncode == 0, r.stderr[-2000:]
        assert "compiled backend" in r.stdout
    assert "pint" not in imported  # planned
    # y = level (1 - exp(-t / tau)) at t = 50 ms, tau = 5 ms: 1 - e^-10
    assert arrays(tmp_path / "a.npz")["lag.y"][-1] == pytest.approx(1 - np.exp(-10), rel=1e-6)
    (tmp_path / "road.csv").write_text("time,level\n0,2.0\n0.05,2.0\n")
    r, imported = run(tmp_path, "d.yaml", "-o", "b.npz")
    assert r.returncode == 0, r.stderr[-2000:]
    assert "pint" in imported  # the plan's table hash no longer matches: loaded again
    assert arrays(tmp_path / "b.npz")["lag.y"][-1] == pytest.approx(2 * (1 - np.exp(-10)), 1e-6)


def test_the_key_changes_with_any_block_or_engine_source(tmp_path):
    """An edited block file changes the source stamp, which every plan key holds; the stamp
    covers the installed block library's folder and the engine's."""
    roots = [Path(p) for p in plan._source_roots()]
    library = Path(__import__("blockflow.libraries").libraries.__file__).parent.resolve()
    engine = Path(plan.__file__).parent.resolve()
    assert library in roots and engine in roots
    copy = tmp_path / "libraries"
    shutil.copytree(library, copy, ignore=shutil.ignore_patterns("__pycache__"))
    before = plan.source_stamp([copy])
    lag = copy / "signal" / "LAG1.py"
    lag.write_text(lag.read_text() + "\n# an edit\n")
    assert plan.source_stamp([copy]) != before
    assert plan.source_stamp([engine, library]) == plan.source_stamp()


def test_a_failing_diagram_is_never_planned_and_keeps_its_located_error(fig11):
    folder = fig11.parent
    fig11.write_text(fig11.read_text().replace("ps: 9 MPa", "ps: 9 MPaa"))
    for _ in range(2):
        r, imported = run(folder, fig11.name)
        assert r.returncode == 1
        assert "fig11.yaml:" in r.stderr and "MPaa" in r.stderr, r.stderr[-1500:]
        assert "pint" in imported
    assert plan.find(str(fig11), {}) is None


def test_a_plan_that_does_not_fit_the_options_runs_the_full_path():
    diagram = str(FIG11.relative_to(ROOT))
    for _ in range(2):
        r, _ = run(ROOT, diagram)
        assert r.returncode == 0
    r, _ = run(ROOT, diagram, "--show", "piston.xx")
    assert r.returncode == 1 and "--show 'piston.xx'" in r.stderr and "piston.x" in r.stderr
    r, _ = run(ROOT, diagram, "--max-values", "1000")
    assert r.returncode == 1 and "over the limit of 1e+03" in r.stderr


def test_the_key_covers_sources_backend_and_overrides(monkeypatch):
    """Every input of a plan's contents enters its key: the engine's and library's sources (a
    changed stamp), the default backend, each override's name and value."""
    diagram = str(FIG11)
    monkeypatch.setenv("BLOCKFLOW_BACKEND", "compiled")
    base = plan.plan_key(diagram, {"ps": "7 MPa"})
    assert base is not None and base == plan.plan_key(diagram, {"ps": "7 MPa"})
    assert plan.plan_key(diagram, {"ps": "7.0 MPa"}) != base
    assert plan.plan_key(diagram, {"pL": "7 MPa"}) != base
    assert plan.plan_key(diagram, {"ps": "7 MPa", "c": "5 um"}) != base
    monkeypatch.setenv("BLOCKFLOW_BACKEND", "python")
    assert plan.plan_key(diagram, {"ps": "7 MPa"}) != base
    monkeypatch.setenv("BLOCKFLOW_BACKEND", "compiled")
    plan._environment_stamp.cache_clear()
    with monkeypatch.context() as m:
        m.setattr(plan, "source_stamp", lambda roots=None: "an edited block")
        try:
            assert plan.plan_key(diagram, {"ps": "7 MPa"}) != base
        finally:
            plan._environment_stamp.cache_clear()
    assert plan.plan_key(diagram, {"ps": "7 MPa"}) == base


def test_the_oldest_plans_go_beyond_the_limit(tmp_path):
    folder = tmp_path / "plans"
    folder.mkdir()
    for k in range(6):
        path = folder / f"p_{k}.pickle"
        path.write_bytes(b"x")
        os.utime(path, (1000 + k, 1000 + k))
    plan._prune(folder, keep=4)
    assert sorted(p.name for p in folder.iterdir()) == [f"p_{k}.pickle" for k in (2, 3, 4, 5)]
