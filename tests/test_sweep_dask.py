"""Sweeps on Dask (issue 12): a real scheduler and two workers, each its own process on
127.0.0.1 (ports chosen free by the scheduler, its address read from its scheduler file); the
runs' traces and summaries bit for bit those of the local process pool; a worker killed
(SIGKILL) mid-sweep loses nothing and duplicates nothing; a worker of another blockflow is
refused naming both; a local cluster (--executor dask) and Ctrl-C.  Skipped without
distributed (pip install 'blockflow[dask]')."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")

from blockflow.cli import main  # noqa: E402
from blockflow.sweep import sweep_file, sweep_specs  # noqa: E402
from blockflow.sweep_runs import RunJob, VersionMismatch, fingerprint, run_task  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
QUARTERCAR = ROOT / "diagrams" / "quartercar"
#: the sweep's processes run what the test process runs (tests/conftest.py: the Python backend)
ENV = {**os.environ, "BLOCKFLOW_BACKEND": os.environ.get("BLOCKFLOW_BACKEND", "python")}
#: the cluster's workers would choose otherwise (auto: compiled where numba is installed): the
#: client's choice travels with each run, so the traces are still the local ones bit for bit
WORKER_ENV = {**os.environ, "BLOCKFLOW_BACKEND": "auto"}


class Cluster:
    """A scheduler and ``n`` workers, each a process we started, in ``folder``; :meth:`stop`
    ends exactly those processes.  Without ``nanny`` a killed worker stays dead; with it the
    nanny starts a new one.  ``preload``: a module every worker loads; ``env``: the scheduler's
    extra environment (Dask settings)."""

    def __init__(
        self,
        folder: Path,
        n: int,
        nanny: bool = False,
        preload: Path | None = None,
        env: dict[str, str] | None = None,
    ) -> None:
        self.folder = folder
        folder.mkdir(parents=True, exist_ok=True)
        self.file = folder / "scheduler.json"
        self.log = folder / "scheduler.log"
        self.procs: list[subprocess.Popen] = []
        cmd = [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1"]
        cmd += ["--port", "0", "--no-dashboard", "--scheduler-file", str(self.file)]
        cmd += ["--idle-timeout", "600s"]  # never outlives a forgotten test by long
        self.procs.append(self._start(cmd, self.log, {**WORKER_ENV, **(env or {})}))
        deadline = time.monotonic() + 60
        while not self.file.exists() or not self.file.read_text().strip():
            assert self.procs[0].poll() is None, self.log.read_text()
            assert time.monotonic() < deadline, "the scheduler did not start in 60 s"
            time.sleep(0.1)
        self.address = json.loads(self.file.read_text())["address"]
        assert self.address.startswith("tcp://127.0.0.1:")
        self.workers = []
        for k in range(n):
            cmd = [sys.executable, "-m", "distributed.cli.dask_worker", "--scheduler-file"]
            cmd += [str(self.file), "--nthreads", "1", "--host", "127.0.0.1", "--no-dashboard"]
            cmd += ["--death-timeout", "60", "--name", f"w{k}"]
            cmd += ["--nanny" if nanny else "--no-nanny"]
            cmd += ["--preload", str(preload)] if preload else []
            self.workers.append(self._start(cmd, folder / f"worker{k}.log", WORKER_ENV))
        self.procs += self.workers
        self._wait_for_workers(n)

    def _start(self, cmd: list[str], log: Path, env: dict[str, str]) -> subprocess.Popen:
        with open(log, "w") as fh:  # the child keeps its own copy of the descriptor
            return subprocess.Popen(
                cmd, stdout=fh, stderr=subprocess.STDOUT, cwd=self.folder, env=env
            )

    def _wait_for_workers(self, n: int) -> None:
        from distributed import Client

        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(n, timeout=60)

    def stop(self) -> None:
        """The workers first (a worker whose scheduler is gone waits for it), then the
        scheduler: SIGTERM, then SIGKILL after 10 s."""
        for group in (self.workers, self.procs[:1]):
            for p in group:
                if p.poll() is None:
                    p.terminate()
            for p in group:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=10)


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("dask"), 2)
    yield c
    c.stop()


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as fh:
        return list(csv.DictReader(fh))


def _same_npz(a: Path, b: Path) -> None:
    with np.load(a) as fa, np.load(b) as fb:
        assert sorted(fa.files) == sorted(fb.files)
        for name in fa.files:
            assert np.array_equal(fa[name], fb[name]), (a.name, name)  # bit for bit
    assert a.read_bytes() == b.read_bytes()  # and the whole file


SAMPLED = """\
sweep:
  mode: lhs
  n: 8
  seed: 12
  random:
    suspension.k: normal 1e5 N/m 1e4 N/m
    suspension.c: uniform 150 .. 250 N*s/m
metrics:
  body_peak: {of: body.x, kind: max}
  wheel_rms: {of: wheel.v, kind: rms, window: [4 s, 10 s]}
"""


@pytest.mark.timeout(180)
def test_a_sweep_on_the_cluster_is_bit_for_bit_the_local_one(cluster, tmp_path, capsys):
    """Eight sampled runs of the quarter car with per-run metrics: every .npz and the summary,
    its Parquet copy and statistics identical to the local process pool's."""
    s = tmp_path / "lhs.sweep.yaml"
    s.write_text(SAMPLED)
    d = str(QUARTERCAR / "step.yaml")
    on_dask, local = tmp_path / "dask", tmp_path / "local"
    args = ["sweep", d, "--sweep-file", str(s), "--out"]
    assert main([*args, str(on_dask), "--scheduler", cluster.address]) == 0
    err = capsys.readouterr().err
    assert "[8/8] run" in err and "FAILED" not in err
    assert main([*args, str(local), "--jobs", "2"]) == 0
    batched = tmp_path / "batched"  # three runs per task: groups of 3, 3 and 2
    assert main([*args, str(batched), "--scheduler", cluster.address, "--runs-per-task", "3"]) == 0
    capsys.readouterr()
    files = sorted(p.name for p in local.iterdir())
    assert files == sorted(p.name for p in on_dask.iterdir())
    assert files == sorted(p.name for p in batched.iterdir())
    assert files == [f"run{k}.npz" for k in range(1, 9)] + [
        "summary.csv",
        "summary.parquet",
        "summary_stats.csv",
    ]
    for name in files:
        if name.endswith(".npz"):
            _same_npz(on_dask / name, local / name)
            _same_npz(batched / name, local / name)
        else:
            assert (on_dask / name).read_bytes() == (local / name).read_bytes(), name
            assert (batched / name).read_bytes() == (local / name).read_bytes(), name
    rows = _rows(on_dask / "summary.csv")
    assert [r["status"] for r in rows] == ["ok"] * 8
    specs = sweep_specs(sweep_file(s)[0], str(s))
    for r, spec in zip(rows, specs, strict=True):
        assert r["suspension.k"] == spec.overrides["suspension.k"]  # the sampled value, in SI
        with np.load(on_dask / f"{r['run']}.npz") as f:  # the worker's metric of its own run
            assert float(r["body_peak [m]"]) == f["body.x"].max()
    peaks = [float(r["body_peak [m]"]) for r in rows]
    assert len(set(peaks)) == 8 and all(0.09 < p < 0.12 for p in peaks)  # 92-117 mm measured


def test_a_worker_of_another_blockflow_is_refused_naming_both(
    cluster, tmp_path, monkeypatch, capsys
):
    import blockflow.sweep_dask

    fake = "blockflow 9.9.9 (source 000000000000)"
    monkeypatch.setattr(blockflow.sweep_dask, "fingerprint", lambda: fake)
    s = tmp_path / "g.sweep.yaml"
    s.write_text("sweep: {values: {suspension.k: [1e5 N/m, 2e5 N/m]}}\n")
    out = tmp_path / "out"
    argv = ["sweep", str(QUARTERCAR / "step.yaml"), "--sweep-file", str(s), "--out", str(out)]
    assert main([*argv, "--scheduler", cluster.address]) == 1
    msg = capsys.readouterr().err
    assert "the Dask cluster cannot run this sweep" in msg
    assert msg.count("worker tcp://127.0.0.1:") == 2  # each worker named
    assert f"runs {fingerprint()}, the client {fake}" in msg
    assert "reinstall it there" in msg
    assert sorted(p.name for p in out.iterdir()) == []  # refused before any run


@pytest.mark.parametrize(
    ("extra", "says"),
    [
        (["--runs-per-task", "2"], "--runs-per-task applies to Dask"),
        (["--executor", "dask", "--runs-per-task", "0"], "--runs-per-task 0: expected 1 or more"),
        (["--retries", "1"], "--retries applies to Dask"),
        (["--executor", "dask", "--retries", "-1"], "--retries -1: expected 0 or more"),
        (["--scheduler", "tcp://h:1", "--jobs", "2"], "--jobs with --scheduler"),
        (["--scheduler", "tcp://h:1", "--executor", "processes"], "--scheduler runs on Dask"),
        (["--executor", "threads"], "--executor 'threads': expected one of processes, dask"),
    ],
)
def test_dask_options_are_checked_before_anything_runs(tmp_path, capsys, extra, says):
    s = tmp_path / "g.sweep.yaml"
    s.write_text("sweep: {values: {suspension.k: [1e5 N/m, 2e5 N/m]}}\n")
    out = tmp_path / "out"
    argv = ["sweep", str(QUARTERCAR / "step.yaml"), "--sweep-file", str(s), "--out", str(out)]
    t0 = time.perf_counter()
    assert main([*argv, *extra]) == 1
    assert time.perf_counter() - t0 < 1.0  # no cluster, no run
    assert says in capsys.readouterr().err
    assert not out.exists()


def test_a_task_from_another_blockflow_is_refused_by_the_worker():
    """A worker that joins after the check: each task carries the client's fingerprint."""
    job = RunJob(str(QUARTERCAR / "step.yaml"), {}, fingerprint="blockflow 0.0 (source x)")
    with pytest.raises(VersionMismatch, match=r"this worker runs blockflow .*, the client "):
        run_task(job)


def test_a_worker_that_cannot_read_the_diagram_is_refused(cluster, tmp_path, monkeypatch, capsys):
    """The workers read the client's paths; a diagram only the client has is refused."""
    import blockflow.sweep_dask

    real = blockflow.sweep_dask.worker_facts
    gone = tmp_path / "only_here.yaml"
    gone.write_text((QUARTERCAR / "step.yaml").read_text())

    def facts(paths, dask_worker=None):  # the workers see another file system
        moved = {p: p.replace("only_here", "elsewhere") for p in paths}
        found = real(list(moved.values()), dask_worker)
        found["files"] = {p: found["files"][q] for p, q in moved.items()}
        return found

    monkeypatch.setattr(blockflow.sweep_dask, "worker_facts", facts)
    s = tmp_path / "g.sweep.yaml"
    s.write_text("sweep: {values: {suspension.k: [1e5 N/m, 2e5 N/m]}}\n")
    argv = ["sweep", str(gone), "--sweep-file", str(s), "--out", str(tmp_path / "o")]
    assert main([*argv, "--scheduler", cluster.address]) == 1
    msg = capsys.readouterr().err
    assert f"reads {gone}: cannot read it: No such file or directory" in msg, msg
    assert "the same checkout in the same place, or a shared file system" in msg


# explicit Euler on a lag: stable for step < 2 tau, growing by |1 - h / tau| per step beyond
FAILING = """\
blockflow: 1
name: euler_lag
parameters: {tau: 20 ms}
blocks:
  src: {type: CONS00, params: {k: 2}}
  lag: {type: LAG1, params: {tau: tau}}
connections:
  - src.out -> lag.in
experiment: {t_end: 1 s, print_interval: 10 ms, solver: euler, step: 1 ms}
"""


@pytest.mark.timeout(120)
def test_a_failing_run_is_reported_while_the_others_complete(cluster, tmp_path, capsys):
    d, s, out = tmp_path / "amp.yaml", tmp_path / "s.sweep.yaml", tmp_path / "out"
    d.write_text(FAILING)
    s.write_text("sweep: {sets: {one: {tau: 20 ms}, blowup: {tau: 0.1 ms}, two: {tau: 40 ms}}}\n")
    args = ["sweep", str(d), "--sweep-file", str(s), "--out", str(out)]
    assert main([*args, "--scheduler", cluster.address, "--no-traces"]) == 1
    err = capsys.readouterr().err
    assert "error: 1 of 3 runs failed:\n  blowup: " in err
    # x_n = 2 (1 - (-9)^n): dx/dt = 2 (-9)^n / 0.1 ms passes 1.8e308 at n = 319 (odd: -inf);
    # the diagram's path as the user gave it, not the absolute one the workers were sent
    says = f"\n  blowup: {d}: t = 0.319 s: block 'lag' (LAG1) derivative of 'x' is -inf"
    assert says in err, err
    rows = {r["run"]: r for r in _rows(out / "summary.csv")}
    assert [rows[k]["status"] for k in ("one", "two")] == ["ok", "ok"]
    assert rows["blowup"]["status"].startswith("failed: ")
    # Euler: y_n = 2 (1 - (1 - h / tau)^n) after n = 1000 steps of h = 1 ms (rounding only:
    # measured 1.1e-15 relative)
    for label, tau in (("one", 0.02), ("two", 0.04)):
        lag = float(rows[label]["final lag.y [1]"])
        assert lag == pytest.approx(2 * (1 - (1 - 0.001 / tau) ** 1000), rel=1e-14)
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv"]  # --no-traces: no .npz


# ---- a worker killed mid-sweep -----------------------------------------------------------------
SLOW_GRID = "sweep: {values: {body.m: [380 kg, 400 kg, 420 kg, 440 kg]}}\n"


@pytest.mark.timeout(300)
def test_a_worker_killed_mid_sweep_loses_no_run_and_duplicates_none(tmp_path):
    """quartercar/free_euler runs 1e5 Euler steps (about 1.2 s on the Python backend): with
    four runs on two workers each worker holds runs in flight.  When the first result is back,
    one worker is SIGKILLed; the scheduler hands its runs to the other, and every run ends
    exactly once, bit for bit the run of blockflow.run."""
    from distributed import Client

    import blockflow

    c = Cluster(tmp_path / "cluster", 2)
    try:
        s, out = tmp_path / "grid.sweep.yaml", tmp_path / "out"
        s.write_text(SLOW_GRID)
        d = str(QUARTERCAR / "free_euler.yaml")
        proc = subprocess.Popen(
            [sys.executable, "-m", "blockflow.cli", "sweep", d, "--sweep-file", str(s)]
            + ["--out", str(out), "--scheduler", c.address],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=ENV,
            cwd=tmp_path,
        )
        lines = []
        labels = [f"body.m={m} kg" for m in (380, 400, 420, 440)]
        try:
            while not any(line.startswith("[1/4]") for line in lines):
                line = proc.stderr.readline()
                assert line, "".join(lines)
                lines.append(line)
            with Client(c.address, timeout=30) as watcher:  # what w0 holds as it dies
                workers = watcher.scheduler_info()["workers"]
                address = next(a for a, w in workers.items() if w["name"] == "w0")
                held = watcher.processing()[address]
                os.kill(c.workers[0].pid, signal.SIGKILL)
            c.workers[0].wait(timeout=10)
            stdout, rest = proc.communicate(timeout=240)
        finally:
            if proc.poll() is None:
                proc.kill()
        lost = [labels[int(str(key).split("-")[2])] for key in held]
        err = "".join(lines) + rest
        # the fault test's output (pytest -s shows it)
        print(f"killed w0 ({address}) after the first result, holding: {', '.join(lost)}")
        print(err + stdout)
        assert lost, "w0 held no run when it was killed"
        assert proc.returncode == 0, err
        assert stdout.startswith("4 runs -> ")
        done = [x.split("] ", 1)[1].split("  ")[0] for x in err.splitlines() if x[:1] == "["]
        assert sorted(done) == sorted(labels) and len(done) == 4  # each exactly once
        rows = _rows(out / "summary.csv")
        assert [r["run"] for r in rows] == labels and {r["status"] for r in rows} == {"ok"}
        assert sorted(p.name for p in out.iterdir() if p.suffix == ".npz") == sorted(
            f"body.m={m}_kg.npz" for m in (380, 400, 420, 440)
        )
        log = c.log.read_text()
        assert f"Remove worker addr: {address} name: w0" in log, log[-3000:]
        for m in (380, 440):  # the first run and the last, against blockflow.run's
            ref = blockflow.run(d, {"body.m": f"{m} kg"})
            back = np.load(out / f"body.m={m}_kg.npz")
            assert np.array_equal(back["body.x"], ref["body.x"])
    finally:
        c.stop()


# a worker plugin that ends its worker's process when it starts run 1 (index 1) of a sweep
LETHAL = """\
import os

from distributed import WorkerPlugin


class Lethal(WorkerPlugin):
    def transition(self, key, start, finish, **kwargs):
        if finish == "executing" and str(key).startswith("blockflow-run-1-"):
            os._exit(1)


async def dask_setup(worker):
    await worker.plugin_add(Lethal(), name="lethal")
"""


@pytest.mark.timeout(300)
def test_a_run_that_kills_every_worker_it_runs_on_is_reported_and_the_rest_complete(
    tmp_path, capsys
):
    """Run 1 ends each worker that starts it; the nannies start new workers; after two deaths
    (the scheduler's allowed-failures: 1) Dask gives up on it (KilledWorker): that run is
    reported with the error, the three others complete.  Worker saturation 1: a worker holds
    only the run it executes, so no other run is on a worker when it dies."""
    lethal = tmp_path / "lethal.py"
    lethal.write_text(LETHAL)
    allowed = {
        "DASK_DISTRIBUTED__SCHEDULER__ALLOWED_FAILURES": "1",
        "DASK_DISTRIBUTED__SCHEDULER__WORKER_SATURATION": "1.0",
    }
    c = Cluster(tmp_path / "cluster", 2, nanny=True, preload=lethal, env=allowed)
    try:
        s, out = tmp_path / "g.sweep.yaml", tmp_path / "out"
        s.write_text("sweep: {values: {suspension.k: [1e5 N/m, 2e5 N/m, 3e5 N/m, 4e5 N/m]}}\n")
        argv = ["sweep", str(QUARTERCAR / "step.yaml"), "--sweep-file", str(s), "--out", str(out)]
        assert main([*argv, "--scheduler", c.address]) == 1
    finally:
        c.stop()
    err = capsys.readouterr().err
    print(err)
    assert (
        "error: 1 of 4 runs failed:\n  suspension.k=2e5 N/m: its worker died each time it ran"
        in err
    )
    assert "KilledWorker" in err or "workers died" in err
    rows = {r["run"]: r["status"] for r in _rows(out / "summary.csv")}
    assert [rows[f"suspension.k={k}e5 N/m"] for k in (1, 3, 4)] == ["ok"] * 3
    assert rows["suspension.k=2e5 N/m"].startswith("failed: its worker died each time it ran")
    assert sorted(p.name for p in out.iterdir() if p.suffix == ".npz") == [
        f"suspension.k={k}e5_N_m.npz" for k in (1, 3, 4)
    ]


# ---- a local cluster -----------------------------------------------------------------------------
@pytest.mark.timeout(180)
def test_a_local_cluster_runs_the_sweep_and_ctrl_c_keeps_the_finished_runs(tmp_path):
    """--executor dask starts a LocalCluster (two workers); Ctrl-C to the whole process group
    after two results (q1, q2: 200 and 300 Euler steps) cancels the rest (s1-s3: 5e6 steps,
    about a minute each), closes the cluster and writes the summary of the two."""
    s, out = tmp_path / "grid.sweep.yaml", tmp_path / "out"
    s.write_text(
        "sweep:\n  sets:\n    q1: {experiment.t_end: 0.2 s}\n    q2: {experiment.t_end: 0.3 s}\n"
        "    s1: {experiment.step: 20 us}\n    s2: {experiment.step: 21 us}\n"
        "    s3: {experiment.step: 22 us}\n"
    )
    d = str(QUARTERCAR / "free_euler.yaml")
    proc = subprocess.Popen(
        [sys.executable, "-m", "blockflow.cli", "sweep", d, "--sweep-file", str(s)]
        + ["--out", str(out), "--executor", "dask", "--jobs", "2"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        cwd=tmp_path,
        start_new_session=True,  # its own process group, as a terminal's foreground job
    )
    try:
        lines = []
        while sum(line.startswith("[") for line in lines) < 2:
            line = proc.stderr.readline()
            assert line, "".join(lines)
            lines.append(line)
        time.sleep(0.5)
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        stdout, rest = proc.communicate(timeout=60)
        took = time.monotonic() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    err = "".join(lines) + rest
    assert proc.returncode == 130, err
    assert took < 20, f"{took:.1f} s to stop"
    assert "Traceback" not in err, err
    assert f"interrupted: 2 of 5 runs finished, kept in {out / 'summary.csv'}" in rest
    rows = {r["run"]: r["status"] for r in _rows(out / "summary.csv")}
    assert [rows[k] for k in ("q1", "q2")] == ["ok", "ok"]
    assert {rows[k] for k in ("s1", "s2", "s3")} == {"not run (interrupted)"}
    assert sorted(p.name for p in out.iterdir()) == ["q1.npz", "q2.npz", "summary.csv"]
    deadline = time.monotonic() + 10
    while _group_alive(proc.pid):  # the cluster's worker processes are gone too
        assert time.monotonic() < deadline, "a worker of the local cluster outlived the sweep"
        time.sleep(0.1)


def _group_alive(pgid: int) -> bool:
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    return True


@pytest.mark.parametrize(
    ("runs", "size"), [(1, 1), (4, 1), (127, 1), (128, 2), (300, 4), (1000, 8)]
)
def test_large_sweeps_batch_their_runs_by_default(runs, size):
    """Without --runs-per-task: a task per run below 128 runs, then runs/64 up to 8 (the
    1000-run Monte Carlo: 230 % overhead per run with a task per run, 6.3 % with 8)."""
    from blockflow.sweep_cli import default_runs_per_task

    assert default_runs_per_task(runs) == size
