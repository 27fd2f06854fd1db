"""What the ``blockflow`` command writes: never an input of the run, only with its format's
suffix, atomically (an interrupted write leaves the old file or none), refused before the run
when the options are wrong or the trace too large, and bit-identical for identical runs."""

from __future__ import annotations

import hashlib
import os
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

import blockflow
from blockflow import BlockflowError, Trace
from blockflow.cli import main
from conftest import lag_diagram

TESTS = Path(__file__).resolve().parent

LAG = lag_diagram("out_lag")

# a run of several seconds (500 000 RK4 steps): refusals must come long before it would end
SLOW = LAG.replace("rtol: 1e-9", "solver: rk4, step: 2e-6 s").replace("0.1 s", "1 s")

# 1e7 samples x (t + 10 states + 11 recorded outputs): 2.2e8 values, over the 1e8 default
# (the print grid alone stays within the diagram's own sample limit)
CHAIN = (
    "blockflow: 1\nname: chain\nblocks:\n  src: {type: CONS00, params: {k: 1}}\n"
    + "".join(f"  l{k}: {{type: LAG1, params: {{tau: 1 ms}}}}\n" for k in range(10))
    + "connections:\n  - src.out -> l0.in\n"
    + "".join(f"  - l{k}.out -> l{k + 1}.in\n" for k in range(9))
    + "experiment: {t_end: 10 s, print_interval: 1e-6 s}\n"
)


@pytest.fixture
def slow_file(tmp_path) -> Path:
    p = tmp_path / "slow.yaml"
    p.write_text(SLOW)
    return p


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


# ---- an output is never an input -----------------------------------------------------------
@pytest.mark.parametrize("option", ["--rrd", "-o"])
def test_output_onto_the_diagram_is_refused_and_the_diagram_kept(slow_file, option, capsys):
    before = slow_file.read_bytes()
    t0 = time.perf_counter()
    assert main(["run", str(slow_file), option, str(slow_file)]) == 1
    assert time.perf_counter() - t0 < 2.0  # before the run (which takes seconds)
    assert slow_file.read_bytes() == before
    assert capsys.readouterr().err.startswith("error: ")


@pytest.mark.parametrize("link", ["symlink", "hardlink"])
def test_output_linked_to_the_diagram_is_refused(slow_file, tmp_path, link, capsys):
    out = tmp_path / "out.csv"
    if link == "symlink":
        out.symlink_to(slow_file)
    else:
        os.link(slow_file, out)
    before = slow_file.read_bytes()
    assert main(["run", str(slow_file), "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "is an input of this run" in err and str(slow_file) in err
    assert slow_file.read_bytes() == before


def test_output_onto_a_table_the_diagram_reads_is_refused(tmp_path, capsys):
    table = tmp_path / "road.csv"
    table.write_text("t,z\n0,0\n0.01,1\n0.02,1\n")
    d = tmp_path / "table.yaml"
    d.write_text(
        "blockflow: 1\nblocks:\n  src: {type: TABLE0, params: {table: {file: road.csv, x: t, "
        "y: z}}}\n  lag: {type: LAG1, params: {tau: 10 ms}}\nconnections:\n  - src.out -> "
        "lag.in\nexperiment: {t_end: 20 ms, print_interval: 1 ms}\n"
    )
    before = table.read_bytes()
    (tmp_path / "sub").mkdir()
    assert main(["run", str(d), "-o", str(tmp_path / "sub" / ".." / "road.csv")]) == 1
    assert "is an input of this run" in capsys.readouterr().err
    assert table.read_bytes() == before
    assert main(["run", str(d), "-o", str(tmp_path / "road2.csv")]) == 0  # elsewhere: fine


# ---- options checked before the run -----------------------------------------------------------
@pytest.mark.timeout(30)
@pytest.mark.parametrize(
    ("args", "text"),
    [
        (["-o", "{d}/x.txt"], "unknown format '.txt'; expected .npz or .csv"),
        (["-o", "{d}/x"], "unknown format '(no suffix)'"),
        (["-o", ""], "-o: empty file name"),
        (["-o", "{d}/missing/x.npz"], "no such folder"),
        (["--rrd", "{d}/x.npz"], "expected .rrd"),
        (["--rrd", "{d}/missing/x.rrd"], "no such folder"),
        (["--show", "lag.yy"], "did you mean 'lag.y'"),
        (["--show", ""], "--show: empty variable name"),
        (["--max-values", "abc"], "--max-values 'abc': expected a number"),
    ],
)
def test_bad_options_fail_in_milliseconds_not_after_the_run(slow_file, args, text, capsys):
    d = str(slow_file.parent)
    t0 = time.perf_counter()
    code = main(["run", str(slow_file), *[a.replace("{d}", d) for a in args]])
    took = time.perf_counter() - t0
    err = capsys.readouterr().err
    assert code == 1 and err.startswith("error: ") and text in err, err
    assert took < 2.0, f"{took:.1f} s: the simulation ran before the option was checked"
    assert not list(slow_file.parent.glob("x*")) and not (slow_file.parent / "missing").exists()


def test_the_slow_diagram_really_is_slow(slow_file):
    """The reference for the timing test above: compiling is fast, the run is not."""
    d = blockflow.load_diagram(slow_file)
    assert d.experiment.solver == "rk4" and d.experiment.step == pytest.approx(2e-6)
    assert (d.experiment.t_end - d.experiment.t_start) / d.experiment.step >= 4e5


# ---- the trace size limit ----------------------------------------------------------------------
@pytest.fixture
def chain_file(tmp_path) -> Path:
    p = tmp_path / "chain.yaml"
    p.write_text(CHAIN)
    return p


@pytest.mark.timeout(30)
@pytest.mark.parametrize("command", ["run", "check"])
def test_a_too_large_trace_is_refused_before_the_run(chain_file, command, capsys):
    t0 = time.perf_counter()
    assert main([command, str(chain_file)]) == 1
    assert time.perf_counter() - t0 < 5.0
    err = capsys.readouterr().err
    # 1e7 + 2 samples x (1 + 10 + 11) values: the estimate, its size and how to raise the limit
    assert "~1e+07 samples x 22 recorded values = 2.2e+08 values" in err, err
    assert "GiB" in err and "--max-values N" in err and "print_interval" in err


def test_the_limit_can_be_raised(chain_file, capsys):
    assert main(["check", str(chain_file), "--max-values", "1e9"]) == 0
    assert "trace ~1e+07 samples, 2.2e+08 values" in capsys.readouterr().out
    assert main(["check", str(chain_file), "--max-values", "none"]) == 0


def test_the_api_refuses_too(chain_file):
    with pytest.raises(BlockflowError, match="over the limit of 1e\\+08"):
        blockflow.run(chain_file)
    with pytest.raises(BlockflowError, match="over the limit of 1e\\+03"):
        blockflow.run(chain_file, max_values=1e3)


# ---- atomic writes ---------------------------------------------------------------------------
WRITER = """
import sys, numpy as np
sys.path.insert(0, {tests!r})
from blockflow.trace import Trace
n = 3_000_000
t = np.arange(n) * 1e-3
names = [f"b.v{{k}}" for k in range(4)]
tr = Trace(t, {{n: np.sin(t + k) for k, n in enumerate(names)}}, {{n: "m" for n in names}})
print("writing", flush=True)
tr.save({out!r})
print("done", flush=True)
"""


@pytest.mark.timeout(120)
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"])
@pytest.mark.parametrize("existing", [False, True], ids=["new", "existing"])
def test_an_interrupted_write_leaves_no_truncated_file(tmp_path, sig, existing):
    out = tmp_path / "big.csv"
    if existing:
        out.write_text("old complete file\n")
    proc = subprocess.Popen(
        [sys.executable, "-c", WRITER.format(tests=str(TESTS), out=str(out))],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert proc.stdout.readline().strip() == "writing"
    deadline = time.monotonic() + 30
    while not list(tmp_path.glob(".big.csv.*.part")):  # the write has started
        assert time.monotonic() < deadline and proc.poll() is None
        time.sleep(0.01)
    time.sleep(0.2)
    proc.send_signal(sig)
    proc.communicate(timeout=60)
    assert proc.returncode != 0, "the write finished before the signal: make it larger"
    if existing:
        assert out.read_text() == "old complete file\n"  # untouched
    else:
        assert not out.exists()
    if sig == signal.SIGINT:  # Python ran the cleanup: no temporary file left either
        assert not list(tmp_path.glob(".big.csv.*"))


def test_written_files_are_ordinary_files(lag_file, tmp_path):
    out = tmp_path / "x.npz"
    assert main(["run", str(lag_file), "-o", str(out)]) == 0
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask  # not mkstemp's 0600
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []


# ---- determinism -------------------------------------------------------------------------------
@pytest.mark.parametrize("suffix", [".npz", ".csv"])
def test_identical_runs_write_identical_bytes(lag_file, tmp_path, suffix):
    a, b = tmp_path / f"a{suffix}", tmp_path / f"b{suffix}"
    assert main(["run", str(lag_file), "-o", str(a)]) == 0
    time.sleep(2.1)  # zip dates have a 2 s resolution: a clock in the file would show
    assert main(["run", str(lag_file), "-o", str(b)]) == 0
    assert a.read_bytes() == b.read_bytes()


def test_npz_is_numpy_readable_with_fixed_member_dates(lag_file, tmp_path):
    out = tmp_path / "x.npz"
    assert main(["run", str(lag_file), "-o", str(out)]) == 0
    with zipfile.ZipFile(out) as zf:
        assert {i.date_time for i in zf.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert {i.compress_type for i in zf.infolist()} == {zipfile.ZIP_DEFLATED}
    with np.load(out, allow_pickle=False) as f:  # numpy's own reader, no pickle
        assert np.array_equal(f["t"], blockflow.run(lag_file).t)
    assert "wall_time" not in Trace.load(out).stats


def test_wall_time_only_when_asked_for(lag_file, tmp_path):
    out = tmp_path / "x.npz"
    assert main(["run", str(lag_file), "-o", str(out), "--wall-time"]) == 0
    assert Trace.load(out).stats["wall_time"] > 0


def _rrd_content(path: Path):
    from rerun.chunk import RrdReader

    rows = []
    for ch in RrdReader(path).stream().to_chunks():
        rb = ch.to_record_batch()
        cols = {n: rb.column(n).to_pylist() for n in rb.schema.names if n != "rerun.controls.RowId"}
        rows.append((ch.entity_path, sorted(cols), repr(sorted(cols.items()))))
    return sorted(rows)


def test_rrd_content_is_deterministic_and_has_no_wall_clock(lag_file, tmp_path):
    pytest.importorskip("rerun")
    a, b = tmp_path / "a.rrd", tmp_path / "b.rrd"
    assert main(["run", str(lag_file), "--rrd", str(a)]) == 0
    assert main(["run", str(lag_file), "--rrd", str(b)]) == 0
    ca, cb = _rrd_content(a), _rrd_content(b)
    assert ca == cb and ca
    timelines = {c for _, cols, _ in ca for c in cols}
    assert "log_time" not in timelines and "log_tick" not in timelines
    # the bytes still differ: Rerun stamps every chunk and row id with the clock and a random
    # part (TUIDs, made inside the SDK); see blockflow/rerun_export.py
    from blockflow.rerun_export import recording_id

    tr = blockflow.run(lag_file)
    assert recording_id([(None, tr)], tr.name) == recording_id([(None, tr)], tr.name)
    other = blockflow.run(lag_file, {"tau": "10 ms"})
    assert recording_id([(None, other)], tr.name) != recording_id([(None, tr)], tr.name)


# ---- screenshots -------------------------------------------------------------------------------
class _FakeViewer:
    """Stands in for rerun's headless Viewer: ``write`` says whether a shot appears."""

    write = True

    @classmethod
    def spawn(cls, **kw):
        return cls()

    def open(self, path):
        self.opened = path

    def save_screenshot(self, path):
        if not _FakeViewer.write:
            raise RuntimeError("render failed")
        Path(path).write_bytes(b"\x89PNG fake")

    def quit(self):
        pass


@pytest.fixture
def fake_viewer(monkeypatch):
    rerun = pytest.importorskip("rerun")
    monkeypatch.setattr(rerun, "Viewer", _FakeViewer)
    return _FakeViewer


@pytest.mark.parametrize("works", [True, False])
def test_screenshot_replaces_the_png_only_when_it_succeeds(fake_viewer, tmp_path, works):
    from blockflow.rerun_screenshot import screenshot

    rrd, png = tmp_path / "x.rrd", tmp_path / "x.png"
    rrd.write_bytes(b"recording")
    png.write_bytes(b"previous picture")
    fake_viewer.write = works
    if works:
        screenshot(rrd, png, wait=0)
        assert png.read_bytes() == b"\x89PNG fake"
    else:
        with pytest.raises(BlockflowError, match="render failed"):
            screenshot(rrd, png, wait=0)
        assert png.read_bytes() == b"previous picture"  # not deleted first
    assert sorted(p.name for p in tmp_path.iterdir()) == ["x.png", "x.rrd"]  # no temp file


@pytest.mark.parametrize(
    ("shot", "text"),
    [("x.rrd", "expected .png"), ("x.jpg", "expected .png"), ("nope/x.png", "no such folder")],
)
def test_screenshot_target_checked_first(fake_viewer, tmp_path, shot, text, capsys):
    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"recording")
    assert main(["view", str(rrd), "--screenshot", str(tmp_path / shot)]) == 1
    assert text in capsys.readouterr().err
    assert rrd.read_bytes() == b"recording"


def test_screenshot_onto_its_own_recording_by_link_is_refused(fake_viewer, tmp_path, capsys):
    rrd = tmp_path / "x.rrd"
    rrd.write_bytes(b"recording")
    (tmp_path / "x.png").symlink_to(rrd)
    assert main(["view", str(rrd), "--screenshot", str(tmp_path / "x.png")]) == 1
    assert "is an input of this run" in capsys.readouterr().err
    assert rrd.read_bytes() == b"recording"


@pytest.mark.parametrize(
    ("name", "text"),
    [
        ("a\0b.npz", "cannot hold a NUL character"),
        ("   ", "empty file name"),
        (".npz", "unknown format '(no suffix)'"),  # a hidden file called '.npz' has no suffix
        ("x.NPZ", "unknown format '.NPZ'"),
    ],
)
def test_odd_output_names_are_refused(tmp_path, name, text):
    from blockflow.trace import check_output

    with pytest.raises(BlockflowError, match=text.replace("(", r"\(").replace(")", r"\)")):
        check_output(str(tmp_path / name) if name.strip() else name, (".npz", ".csv"))
