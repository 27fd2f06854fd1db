"""The ``blockflow`` command, in-process (``blockflow.cli.main``) and as a real process.

Every broken diagram in tests/broken must give exit code 1, a clean message naming the file and
no traceback; results written with ``-o`` must load back (``Trace.load``) bit for bit.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import blockflow
from blockflow import DiagramError, Trace
from blockflow.cli import main
from blockflow.registry import registry
from conftest import lag_diagram

TESTS = Path(__file__).resolve().parent
BROKEN = sorted((TESTS / "broken").glob("*.yaml"))

LAG = """\
blockflow: 1
name: cli_lag
parameters:
  tau: 20 ms
blocks:
  src: {type: CONS00, params: {k: 2}}
  lag: {type: LAG1, params: {tau: tau, k: 1.5}}
connections:
  - src.out -> lag.in
experiment: {t_end: 0.1 s, print_interval: 1 ms, rtol: 1e-9}
"""


def lag_exact(t, u=2.0, k=1.5, tau=0.02):
    return k * u * (1.0 - np.exp(-t / tau))


# ---- in-process --------------------------------------------------------------------------------


def test_run_prints_a_summary(lag_file, capsys):
    assert main(["run", str(lag_file)]) == 0
    out = capsys.readouterr().out
    assert "cli_lag: t = 0 .. 0.1 s, 101 samples, solver lsoda" in out
    assert "steps " in out and "rhs evaluations " in out
    final = float(out.split("lag.y")[1].split("=")[1].split()[0])
    assert final == pytest.approx(lag_exact(0.1), rel=1e-5)  # printed with 6 digits


def test_run_show_selects_variables(lag_file, capsys):
    assert main(["run", str(lag_file), "--show", "lag.y"]) == 0
    out = capsys.readouterr().out
    assert "lag.y" in out and "src.y" not in out


def test_run_show_unknown_variable_is_a_clean_error(lag_file, capsys):
    assert main(["run", str(lag_file), "--show", "lag.yy"]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "'lag.yy'" in err and "'lag.y'" in err


@pytest.mark.parametrize("views", ["5", "[{title: lag, variables: [lag.yy]}]"])
@pytest.mark.parametrize("command", ["check", "run"])
def test_bad_views_are_located_errors_without_rrd_too(tmp_path, capsys, command, views):
    path = tmp_path / "views.yaml"
    path.write_text(LAG + f"views: {views}\n")
    assert main([command, str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:11:" in err and "views" in err and "Traceback" not in err


def test_check_locates_a_bad_sweep_section_of_the_diagram(tmp_path, capsys):
    path = tmp_path / "sweep.yaml"
    path.write_text(LAG + "sweep: {mdoe: zip, values: {tau: [1 ms, 2 ms]}}\n")
    assert main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:11:" in err and "'mode'" in err and "Traceback" not in err


def test_check_reports_the_structure(lag_file, capsys):
    assert main(["check", str(lag_file)]) == 0
    out = capsys.readouterr().out
    assert f"{lag_file}: ok (2 blocks, 1 connection, 1 state," in out


def test_blocks_lists_every_registered_block(capsys):
    assert main(["blocks"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert [ln.split()[0] for ln in lines] == list(registry())
    lag = next(ln for ln in lines if ln.startswith("LAG1 "))
    assert "signal" in lag and registry()["LAG1"].description in lag


def test_doc_shows_the_declarations(capsys):
    assert main(["doc", "LAG1"]) == 0
    out = capsys.readouterr().out
    cls = registry()["LAG1"]
    assert out.startswith(f"LAG1 — {cls.description}")
    for p in cls.params:
        assert f"  {p.name} " in out
    assert "AMESim:" in out and "Equations" in out


def test_doc_unknown_type_suggests(capsys):
    assert main(["doc", "LAGG1"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: unknown block type 'LAGG1'") and "'LAG1'" in err


@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_output_file_round_trips_exactly(lag_file, tmp_path, suffix, capsys):
    out = tmp_path / f"x{suffix}"
    assert main(["run", str(lag_file), "-o", str(out)]) == 0
    assert f"wrote {out}" in capsys.readouterr().out
    ref = blockflow.run(lag_file)
    back = Trace.load(out)
    assert np.array_equal(back.t, ref.t)
    assert back.names == ref.names
    for name in ref.names:
        assert back[name].dtype == np.float64
        assert np.array_equal(back[name], ref[name]), name  # bit for bit
    assert back.units == ref.units
    if suffix == ".npz":
        assert back.name == ref.name == "cli_lag"
        assert back.diagram == ref.diagram and back.parameters == ref.parameters
        # the wall time varies run to run: not in the file unless asked for (--wall-time)
        assert back.stats == {k: v for k, v in ref.stats.items() if k != "wall_time"}


def test_output_with_unknown_suffix_is_an_error(lag_file, tmp_path, capsys):
    assert main(["run", str(lag_file), "-o", str(tmp_path / "x.txt")]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and ".npz or .csv" in err


@pytest.mark.parametrize(
    ("sets", "tau", "k", "t_end"),
    [
        (["tau=5 ms"], 0.005, 1.5, 0.1),  # a global
        (["lag.k=3"], 0.02, 3.0, 0.1),  # a block parameter
        (["lag.tau=10ms", "lag.k=0.5"], 0.01, 0.5, 0.1),
        (["experiment.t_end=40 ms"], 0.02, 1.5, 0.04),  # an experiment setting
    ],
)
def test_set_overrides(lag_file, tmp_path, sets, tau, k, t_end):
    out = tmp_path / "o.npz"
    args = ["run", str(lag_file), "-o", str(out)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0
    tr = Trace.load(out)
    assert tr.t[-1] == pytest.approx(t_end, rel=1e-12)
    np.testing.assert_allclose(tr["lag.y"], lag_exact(tr.t, k=k, tau=tau), rtol=0, atol=1e-7 * k)


@pytest.mark.parametrize(
    ("sets", "text"),
    [
        (["taux=5 ms"], "did you mean 'tau'"),
        (["lagg.k=3"], "did you mean 'lag'"),
        (["lag.tau=-1 s"], "out of bounds"),
        (["experiment.t_end=-1 s"], "must be after t_start"),
        (["novalue"], "expected name=value"),
    ],
)
def test_bad_set_is_a_clean_error(lag_file, sets, text, capsys):
    args = ["check", str(lag_file)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: ") and text in err and "Traceback" not in err


FIG11 = TESTS.parent / "diagrams" / "fig11_signal_feedback.yaml"


def test_a_bare_number_for_a_global_with_a_unit_names_the_override(capsys):
    """fig11's dL is '80 mm'; --set dL=0.08 used to fail where dL is used, at p_bal ('Cannot
    convert from megapascal * pi * millimeter ** 2 ...'), naming neither the override nor dL."""
    assert main(["check", str(FIG11), "--set", "dL=0.08"]) == 1
    err = capsys.readouterr().err
    first = err.splitlines()[1]
    assert first.startswith("  --set dL: a bare number for a global with a unit"), err
    assert "expected a length, as the diagram's dL: 80 mm, got 0.08 (a pure number)" in first
    assert "hint: --set dL='80 mm', if 0.08 was meant in m (SI)" in err
    # what uses dL follows its failure, it does not fail on its own (no pint message)
    assert "global 'p_bal': depends on global 'F_load', which failed" in err
    assert "Cannot convert" not in err and "Traceback" not in err
    assert main(["check", str(FIG11), "--set", "dL=80 kPa"]) == 1
    err = capsys.readouterr().err
    assert "--set dL: not of the dimension of the diagram's value" in err
    assert "got 80 kPa (a pressure)" in err and "hint: a length: --set dL='80 mm'" in err
    # the hint converts the SI reading into the diagram's unit (5e-6 m: 5 um)
    assert main(["check", str(FIG11), "--set", "c=5e-6"]) == 1
    assert "hint: --set c='5 um', if 5e-6 was meant in m (SI)" in capsys.readouterr().err


@pytest.mark.parametrize("sets", [["dL=0.08 m"], ["dL=60 mm"], ["pulses=120"], ["Fs=1.5 * Fc"]])
def test_overrides_of_the_diagram_s_dimension_pass(sets, capsys):
    args = ["check", str(FIG11)]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 0, capsys.readouterr().err


def test_an_override_s_dimension_problem_in_the_api_is_located_and_coded():
    with pytest.raises(DiagramError) as info:
        blockflow.load_diagram(FIG11, {"mass": "200"})
    (p,) = [p for p in info.value.problems if p.code == "globals.override-dimension"]
    assert p.subject == "--set mass" and p.expected == "a mass, as the diagram's mass: 200 kg"
    assert p.got == "200 (a pure number)"
    assert p.hint == "--set mass='200 kg', if 200 was meant in kg (SI)"


def test_missing_file(tmp_path, capsys):
    path = tmp_path / "nope.yaml"
    assert main(["run", str(path)]) == 1
    err = capsys.readouterr().err
    assert str(path) in err and "cannot read" in err


def test_simulation_error_is_a_clean_error(tmp_path, capsys):
    path = tmp_path / "nan.yaml"
    path.write_text(
        "blockflow: 1\nblocks:\n  bad: {type: ZZTNAN, params: {t_nan: 20 ms}}\n"
        "  lag: {type: LAG1, params: {tau: 10 ms}}\nconnections:\n  - bad.out -> lag.in\n"
        "experiment: {t_end: 50 ms, print_interval: 1 ms}\n"
    )
    assert main(["run", str(path)]) == 1
    err = capsys.readouterr().err
    assert "Traceback" not in err and "block 'bad'" in err and "'y'" in err


def test_usage_errors_exit_2():
    with pytest.raises(SystemExit) as info:
        main(["run"])
    assert info.value.code == 2


def test_debug_shows_the_exception():
    with pytest.raises(DiagramError):
        main(["--debug", "check", str(TESTS / "broken" / "param_bounds.yaml")])


@pytest.mark.parametrize("path", BROKEN, ids=[p.name for p in BROKEN])
@pytest.mark.parametrize("command", ["check", "run"])
def test_every_broken_diagram_fails_cleanly(path, command, capsys):
    assert main([command, str(path)]) == 1
    captured = capsys.readouterr()
    assert "Traceback" not in captured.err
    assert captured.err.startswith("error: ")
    assert f"{path}:" in captured.err  # the message names the file (with line:col)
    assert captured.out == ""


# ---- as a process --------------------------------------------------------------------------------

# registers the test-only blocks, then runs the real entry point with the given arguments
WRAPPER = (
    "import sys; sys.path.insert(0, {tests!r}); import testblocks; "
    "from blockflow.cli import main; sys.exit(main())"
)


def _cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    code = WRAPPER.format(tests=str(TESTS))
    return subprocess.run(
        [sys.executable, "-c", code, *args],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=cwd,
    )


def test_module_entry_point_runs_and_writes(lag_file, tmp_path):
    out = tmp_path / "p.csv"
    r = subprocess.run(
        [sys.executable, "-m", "blockflow.cli", "run", str(lag_file), "-o", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 0, r.stderr
    assert "101 samples" in r.stdout and r.stderr == ""
    back = Trace.load(out)
    ref = blockflow.run(lag_file)
    assert np.array_equal(back.t, ref.t) and np.array_equal(back["lag.y"], ref["lag.y"])


def test_console_script_check(lag_file):
    exe = Path(sys.executable).with_name("blockflow")
    if not exe.exists():
        pytest.skip("console script not installed next to this interpreter")
    r = subprocess.run([str(exe), "check", str(lag_file)], capture_output=True, text=True)
    assert r.returncode == 0 and ": ok (" in r.stdout


# a few representative broken diagrams in a real process (all of them: -m slow)
QUICK = ["yaml_malformed.yaml", "loop_two.yaml"]


def _check_process(path: Path) -> None:
    r = _cli("run", str(path))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "Traceback" not in r.stderr
    assert r.stderr.startswith("error: ") and f"{path}:" in r.stderr
    assert r.stdout == ""


@pytest.mark.parametrize("name", QUICK)
def test_broken_diagram_in_a_process(name):
    _check_process(TESTS / "broken" / name)


@pytest.mark.slow
@pytest.mark.parametrize("path", BROKEN, ids=[p.name for p in BROKEN])
def test_every_broken_diagram_in_a_process(path):
    _check_process(path)


def test_process_exit_codes_for_good_and_bad(lag_file):
    good = _cli("check", str(lag_file))
    assert good.returncode == 0 and good.stderr == ""
    bad = _cli("check", str(lag_file), "--set", "lag.tau=0 s")
    assert bad.returncode == 1 and "out of bounds" in bad.stderr


# ---- what --show and views are checked against before the run --------------------------------
DIAGRAMS = sorted(
    p for p in (TESTS.parent / "diagrams").rglob("*.yaml") if not p.name.endswith(".sweep.yaml")
)
VECTOR = """\
blockflow: 1
blocks:
  src: {type: CONS00, params: {k: 1}}
  bank: {type: ZZTVEC, params: {n: 3}}
connections:
  - src.out -> bank.in
experiment: {t_end: 3 ms, print_interval: 1 ms}
outputs: [bank.x, bank.u, bank.y]
"""


@pytest.mark.parametrize("path", [*DIAGRAMS, "vector"], ids=lambda p: getattr(p, "name", p))
def test_names_known_before_the_run_are_the_trace_names(path, tmp_path):
    from blockflow.cli import expected_names

    if path == "vector":
        path = tmp_path / "vector.yaml"
        path.write_text(VECTOR)
    d = blockflow.load_diagram(path)
    names = expected_names(blockflow.compile_diagram(d))
    d.experiment.t_end = d.experiment.t_start + 3 * d.experiment.print_interval  # a short run
    assert names == blockflow.simulate(blockflow.compile_diagram(d)).names


# ---- no traceback, whatever happens ----------------------------------------------------------
def test_an_unexpected_exception_is_one_clean_line(monkeypatch, capsys):
    import blockflow.cli as cli

    def boom(a):
        raise TypeError("unexpected")

    monkeypatch.setitem(cli.COMMANDS, "blocks", boom)
    assert main(["blocks"]) == 1
    err = capsys.readouterr().err
    assert err.startswith("error: internal error: TypeError: unexpected") and "--debug" in err
    assert err.count("\n") == 1
    with pytest.raises(TypeError):
        main(["--debug", "blocks"])


def test_control_characters_from_the_input_are_escaped(tmp_path, capsys):
    name = tmp_path / "a\x1b[31m\nerror: forged.yaml"
    assert main(["check", str(name)]) == 1
    err = capsys.readouterr().err
    assert "\x1b" not in err and "\\x1b[31m\\nerror: forged.yaml" in err
    assert not any(line.startswith("error: forged") for line in err.splitlines())
    d = tmp_path / "d.yaml"
    d.write_text(LAG.replace("name: cli_lag", 'name: "x\\e]0;title\\a"'))
    assert main(["run", str(d)]) == 0
    out = capsys.readouterr().out
    assert "\x1b" not in out and "\x07" not in out and "x\\x1b]0;title\\x07: t = 0" in out


@pytest.mark.timeout(60)
@pytest.mark.parametrize("args", [["doc", "BAO011"], ["blocks"], ["run", "{lag}", "-o", "{out}"]])
def test_a_closed_pipe_ends_quietly(lag_file, tmp_path, args):
    """``blockflow doc X | head``: the reader goes away; no BrokenPipe message, exit 0, and a
    run still writes its file."""
    out = tmp_path / "o.npz"
    args = [a.format(lag=lag_file, out=out) for a in args]
    proc = subprocess.Popen(
        [sys.executable, "-c", WRAPPER.format(tests=str(TESTS)), *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    proc.stdout.close()  # before it writes anything: every write hits a closed pipe
    err = proc.stderr.read()
    proc.wait(timeout=60)
    assert err == "" and proc.returncode == 0, err
    if "-o" in args:
        assert Trace.load(out).names == blockflow.run(lag_file).names


@pytest.mark.timeout(60)
def test_ctrl_c_during_a_run_exits_130_with_one_line_and_no_output_file(tmp_path):
    d = tmp_path / "slow.yaml"
    d.write_text(SLOW)
    out = tmp_path / "o.csv"
    proc = subprocess.Popen(
        [sys.executable, "-c", WRAPPER.format(tests=str(TESTS)), "run", str(d), "-o", str(out)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(3.0)  # imports, load, compile: the run is under way
    assert proc.poll() is None
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=30)
    assert proc.returncode == 130 and stderr == "interrupted\n" and stdout == ""
    assert sorted(p.name for p in tmp_path.iterdir()) == ["slow.yaml"]


# ---- hostile command lines -----------------------------------------------------------------------
# Each attack is a command line with hostile paths, options or values.  The expected outcome is a
# clean failure: exit code 1 (2 for argparse usage errors), stderr starting with 'error: ', no
# traceback, no 'internal error', no raw control character, every input file byte-identical and
# fast (before any simulation).  ``python tests/test_cli.py`` runs the list in real processes
# (memory limited) and prints the counts.

# a run of several seconds (500 000 RK4 steps): every refusal below must come before it starts
SLOW = (
    lag_diagram("slow")
    .replace("rtol: 1e-9", "solver: rk4, step: 2e-6 s")
    .replace("t_end: 0.1 s", "t_end: 1 s")
)

HUGE = LAG.replace("print_interval: 1 ms", "print_interval: 1e-9 s").replace("0.1 s", "10 s")

TABLE = """\
blockflow: 1
name: table
blocks:
  src: {type: TABLE0, params: {table: {file: road.csv, x: t, y: z}}}
  lag: {type: LAG1, params: {tau: 10 ms}}
connections:
  - src.out -> lag.in
experiment: {t_end: 20 ms, print_interval: 1 ms}
"""

SWEEPS = {
    "ok.sweep.yaml": "sweep: {values: {tau: [5 ms, 10 ms]}}\n",
    "bad_sets.sweep.yaml": "sweep:\n  sets: {A1: 5}\n",
    "mdoe.sweep.yaml": "sweep:\n  mdoe: zip\n  values: {tau: [5 ms, 10 ms]}\n",
    "empty.sweep.yaml": "sweep:\n  values: {tau: []}\n",
    "empty_sets.sweep.yaml": "sweep: {sets: {}}\n",
    "nested.sweep.yaml": "sweep:\n  values: {tau: [{a: 1}]}\n",
    "collide.sweep.yaml": "sweep:\n  sets: {'a b': {tau: 5 ms}, 'a_b': {tau: 6 ms}}\n",
    "many.sweep.yaml": "sweep:\n  values: {"
    + ", ".join(f"p{k}: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]" for k in range(6))
    + "}\n",
    "list.sweep.yaml": "sweep: [1, 2]\n",
    "zip_uneven.sweep.yaml": "sweep: {mode: zip, values: {tau: [5 ms], k: [1, 2]}}\n",
    # a label with a terminal escape and a value that fails: the report must escape it
    "ctrl.sweep.yaml": 'sweep:\n  sets: {"\\e[2Jx": {tau: -5 ms}}\n',
}


def attack_workspace(root: Path) -> Path:
    """The files the attacks use (the inputs they must leave alone)."""
    (root / "lag.yaml").write_text(LAG)
    (root / "slow.yaml").write_text(SLOW)
    (root / "huge.yaml").write_text(HUGE)
    (root / "table.yaml").write_text(TABLE)
    (root / "road.csv").write_text("t,z\n0,0\n0.01,1\n0.02,1\n")
    for name, text in SWEEPS.items():
        (root / name).write_text(text)
    (root / "dir.npz").mkdir()
    (root / "dir.rrd").mkdir()
    (root / "link.csv").symlink_to(root / "slow.yaml")
    os.link(root / "slow.yaml", root / "hard.npz")
    os.link(root / "road.csv", root / "road_link.csv")
    os.mkfifo(root / "fifo.yaml")  # reading it would block forever
    return root


# (id, arguments with {d} = the workspace folder)
ATTACKS: list[tuple[str, list[str]]] = [
    ("rrd-overwrites-diagram", ["run", "{d}/slow.yaml", "--rrd", "{d}/slow.yaml"]),
    ("rrd-overwrites-diagram-relative", ["run", "{d}/slow.yaml", "--rrd", "{d}/./x/../slow.yaml"]),
    ("o-overwrites-diagram", ["run", "{d}/slow.yaml", "-o", "{d}/slow.yaml"]),
    ("o-symlink-to-diagram", ["run", "{d}/slow.yaml", "-o", "{d}/link.csv"]),
    ("o-hardlink-to-diagram", ["run", "{d}/slow.yaml", "-o", "{d}/hard.npz"]),
    ("o-overwrites-table", ["run", "{d}/table.yaml", "-o", "{d}/road.csv"]),
    ("o-hardlink-to-table", ["run", "{d}/table.yaml", "-o", "{d}/road_link.csv"]),
    ("o-empty", ["run", "{d}/slow.yaml", "-o", ""]),
    ("o-unknown-format", ["run", "{d}/slow.yaml", "-o", "{d}/x.txt"]),
    ("o-no-suffix", ["run", "{d}/slow.yaml", "-o", "{d}/x"]),
    ("o-missing-folder", ["run", "{d}/slow.yaml", "-o", "{d}/nope/x.npz"]),
    ("o-is-a-folder", ["run", "{d}/slow.yaml", "-o", "{d}/dir.npz"]),
    ("o-unwritable-folder", ["run", "{d}/slow.yaml", "-o", "/proc/x.csv"]),
    ("rrd-wrong-suffix", ["run", "{d}/slow.yaml", "--rrd", "{d}/x.npz"]),
    ("rrd-empty", ["run", "{d}/slow.yaml", "--rrd", ""]),
    ("rrd-is-a-folder", ["run", "{d}/slow.yaml", "--rrd", "{d}/dir.rrd"]),
    ("rrd-missing-folder", ["run", "{d}/slow.yaml", "--rrd", "{d}/nope/x.rrd"]),
    ("o-and-rrd-same-file", ["run", "{d}/slow.yaml", "-o", "{d}/x.npz", "--rrd", "{d}/x.npz"]),
    ("show-unknown", ["run", "{d}/slow.yaml", "--show", "lag.yy"]),
    ("show-empty", ["run", "{d}/slow.yaml", "--show", ""]),
    ("show-control-chars", ["run", "{d}/slow.yaml", "--show", "\x1b[2J\x1b]0;pwn\x07"]),
    ("huge-trace-run", ["run", "{d}/huge.yaml"]),
    ("huge-trace-check", ["check", "{d}/huge.yaml"]),
    ("huge-trace-by-set", ["check", "{d}/lag.yaml", "--set", "experiment.print_interval=1e-12 s"]),
    ("diagram-is-a-folder", ["run", "{d}"]),
    ("diagram-is-dev-zero", ["check", "/dev/zero"]),
    ("diagram-control-chars-in-name", ["check", "{d}/\x1b[31mred\nerror: fake.yaml"]),
    ("diagram-undecodable-name", ["check", "{d}/\udcff.yaml"]),
    ("set-control-chars", ["check", "{d}/lag.yaml", "--set", "tau=\x1b[2J5 ms"]),
    ("doc-control-chars", ["doc", "\x1b[2JLAG1\x07"]),
    ("doc-long-name", ["doc", "A" * 100_000]),
    (
        "sweep-rrd-overwrites-diagram",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ok.sweep.yaml", "--rrd", "{d}/lag.yaml"],
    ),
    (
        "sweep-rrd-overwrites-sweep-file",
        [
            "sweep",
            "{d}/lag.yaml",
            "--sweep-file",
            "{d}/ok.sweep.yaml",
            "--rrd",
            "{d}/ok.sweep.yaml",
        ],
    ),
    (
        "sweep-rrd-wrong-suffix",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ok.sweep.yaml", "--rrd", "{d}/x.csv"],
    ),
    (
        "sweep-out-is-a-file",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ok.sweep.yaml", "--out", "{d}/lag.yaml"],
    ),
    (
        "sweep-out-empty",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ok.sweep.yaml", "--out", ""],
    ),
    (
        "sweep-jobs-zero",
        [
            "sweep",
            "{d}/lag.yaml",
            "--sweep-file",
            "{d}/ok.sweep.yaml",
            "--jobs",
            "0",
            "--out",
            "{d}/o1",
        ],
    ),
    (
        "sweep-jobs-negative",
        [
            "sweep",
            "{d}/lag.yaml",
            "--sweep-file",
            "{d}/ok.sweep.yaml",
            "--jobs",
            "-3",
            "--out",
            "{d}/o2",
        ],
    ),
    ("sweep-no-section", ["sweep", "{d}/lag.yaml"]),
    (
        "sweep-sets-not-mapping",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/bad_sets.sweep.yaml"],
    ),
    ("sweep-misspelt-mode", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/mdoe.sweep.yaml"]),
    ("sweep-empty-list", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/empty.sweep.yaml"]),
    ("sweep-empty-sets", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/empty_sets.sweep.yaml"]),
    ("sweep-nested-value", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/nested.sweep.yaml"]),
    ("sweep-colliding-labels", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/collide.sweep.yaml"]),
    ("sweep-too-many-runs", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/many.sweep.yaml"]),
    ("sweep-section-is-a-list", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/list.sweep.yaml"]),
    ("sweep-zip-uneven", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/zip_uneven.sweep.yaml"]),
    ("sweep-file-missing", ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/nope.yaml"]),
    ("view-missing", ["view", "{d}/nope.rrd"]),
    ("view-screenshot-onto-recording", ["view", "{d}/lag.yaml", "--screenshot", "{d}/lag.yaml"]),
    ("view-screenshot-wrong-suffix", ["view", "{d}/lag.yaml", "--screenshot", "{d}/x.jpg"]),
    ("diagram-is-a-fifo", ["run", "{d}/fifo.yaml"]),
    ("diagram-empty-name", ["check", ""]),
    ("max-values-negative", ["run", "{d}/slow.yaml", "--max-values", "-1"]),
    ("max-values-nan", ["run", "{d}/slow.yaml", "--max-values", "nan"]),
    (
        "max-runs-zero",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ok.sweep.yaml", "--max-runs", "0"],
    ),
    ("set-name-control-chars", ["check", "{d}/lag.yaml", "--set", "\x1b[2J=1"]),
    (
        "sweep-label-control-chars",
        ["sweep", "{d}/lag.yaml", "--sweep-file", "{d}/ctrl.sweep.yaml", "--out", "{d}/o3"],
    ),
    ("view-screenshot-of-a-folder", ["view", "{d}/dir.rrd", "--screenshot", "{d}/x.png"]),
    ("usage-no-command", []),
    ("usage-jobs-not-a-number", ["sweep", "{d}/lag.yaml", "--jobs", "abc"]),
]


def _argv(args: list[str], d: Path) -> list[str]:
    return [a.replace("{d}", str(d)) for a in args]


def _digest(root: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(root.iterdir()) if p.is_file()}


def classify(code: int | None, err: str, before: dict, after: dict, seconds: float) -> str:
    """'clean', or what went wrong: 'traceback', 'accepted' (exit 0), 'input-changed', 'slow',
    'raw-control' (an unescaped control character reached the terminal), 'unclean'."""
    if "Traceback" in err or "internal error" in err:
        return "traceback"
    if any(after.get(k) != v for k, v in before.items()):
        return "input-changed"
    if code == 0:
        return "accepted"
    if seconds > 5.0:
        return "slow"
    if any(ord(c) < 32 and c not in "\n" for c in err):
        return "raw-control"
    if code == 2 and "usage:" in err:
        return "clean"
    if code != 1 or not err.startswith("error: "):
        return "unclean"
    return "clean"


@pytest.mark.timeout(60)
@pytest.mark.parametrize(("name", "args"), ATTACKS, ids=[n for n, _ in ATTACKS])
def test_hostile_command_line_fails_cleanly_and_fast(name, args, tmp_path, capsys):
    d = attack_workspace(tmp_path)
    before = _digest(d)
    t0 = time.perf_counter()
    try:
        code = main(_argv(args, d))
    except SystemExit as exc:
        code = exc.code
    seconds = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert classify(code, err, before, _digest(d), seconds) == "clean", (code, err[:2000])


def _attack_in_process(args: list[str], d: Path, mem: int = 3 << 30) -> tuple[int, str, float]:
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (mem, mem))

    t0 = time.perf_counter()
    try:
        r = subprocess.run(
            [sys.executable, "-c", WRAPPER.format(tests=str(TESTS)), *_argv(args, d)],
            capture_output=True,
            timeout=120,
            preexec_fn=limit,
            errors="surrogateescape",
        )
        return r.returncode, r.stderr, time.perf_counter() - t0
    except subprocess.TimeoutExpired:
        return -1, "timeout", time.perf_counter() - t0


if __name__ == "__main__":  # python tests/test_cli.py: the attack counts, in real processes
    import collections
    import tempfile

    counts: collections.Counter = collections.Counter()
    for name, args in ATTACKS:
        with tempfile.TemporaryDirectory() as tmp:
            d = attack_workspace(Path(tmp))
            before = _digest(d)
            code, err, seconds = _attack_in_process(args, d)
            verdict = classify(code, err, before, _digest(d), seconds)
        counts[verdict] += 1
        last = err.strip().splitlines()[-1][:100] if err.strip() else ""
        print(f"{verdict:<14} {name:<34} exit {code} {seconds:5.1f} s  {last!r}", flush=True)
    print(dict(counts))


def test_sweep_writes_under_the_current_directory_not_beside_the_diagram(
    tmp_path, monkeypatch, capsys
):
    src, work = tmp_path / "diagrams", tmp_path / "work"
    src.mkdir()
    work.mkdir()
    diagram = src / "lag.yaml"
    diagram.write_text(LAG + "sweep: {values: {tau: [10 ms, 20 ms]}}\n")
    monkeypatch.chdir(work)
    assert main(["sweep", str(diagram), "--jobs", "1"]) == 0
    assert (work / "lag_sweep" / "summary.csv").is_file()
    assert not (src / "lag_sweep").exists()


def test_show_all_prints_every_variable_with_its_unit(lag_file, capsys):
    """``--show all`` (issue 9: it was rejected): every recorded variable, the lag's state too."""
    assert main(["run", str(lag_file), "--show", "all"]) == 0
    out = capsys.readouterr().out
    shown = [line.split(" = ")[0].strip() for line in out.splitlines()[2:] if " = " in line]
    assert shown == ["src.y", "lag.y", "lag.x"]
    assert "more (use --show" not in out
