"""Benchmark (issue 12): a Monte Carlo of fig11 through a Dask LocalCluster and the local process
pool, against one run in one warm process.

    python3 tests/benchmark_montecarlo.py       # 1000 runs, compiled: Dask (the default runs
                                                # per task, 8 here, and 1) on a LocalCluster,
                                                # the process pool
    python3 tests/benchmark_montecarlo.py --runs 200 --backends compiled,python

The design: clearance ``c`` normal 5 um +- 0.5 um, supply ``ps`` uniform 7..9 MPa, load ``pL``
uniform 2..4 MPa (seed 2026), with the paper's positioning errors as metrics; metrics only
(``--no-traces``: 1000 traces of 20001 samples would be 2.4 GB), so each run sends back its
metrics, final values and counts.  Each sweep is the command a user types
(``blockflow sweep ... --executor dask --jobs N --no-traces --backend B``), timed from launch to
exit in a process of its own: Python's start, the checks before any run, the cluster's start,
each worker's first model (compiled once per worker process, from numba's disk cache) and the
summary are all in the wall time.

``single run``: the median wall of a run (load, compile, simulate, as a worker does) in this
process once warm (and, as the workers, with what is alive frozen out of the garbage
collector's scans).  ``overhead per run`` = (wall * workers / runs - single) / single: the time a
worker spends per run beyond the run itself, start-up included; ``steady`` is the same from the
first run's end to the last's (start-up excluded).  Targets: wall under 60 s, overhead under 20 %.
"""

from __future__ import annotations

import argparse
import csv
import gc
import os
import re
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
FIG11 = ROOT / "diagrams" / "fig11_signal_feedback.yaml"
SWEEP = """\
sweep:
  mode: random
  n: {n}
  seed: 2026
  random:
    c:  normal 5 um 0.5 um
    ps: uniform 7 MPa .. 9 MPa
    pL: uniform 2 MPa .. 4 MPa
metrics:
  ext_error: {{of: command.y - piston.x, abs: true, kind: mean, window: [t1 - 0.1 s, t1]}}
  ret_error: {{of: command.y - piston.x, abs: true, kind: mean, window: [t2 - 0.1 s, t2]}}
"""
_ELAPSED = re.compile(r"^\[(\d+)/(\d+)\] .*\((\d+\.\d) s")


def single_run(backend: str, sweep_path: Path, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time of ``repeats`` runs of the design's first samples, after two
    warm-ups."""
    import blockflow
    from blockflow.sweep import sweep_file, sweep_specs

    specs = sweep_specs(sweep_file(sweep_path)[0], str(sweep_path))
    for spec in specs[:2]:
        blockflow.run(FIG11, spec.overrides, backend=backend)
    gc.collect()
    gc.freeze()  # as the sweep's workers do after their first run (sweep_runs): a like baseline
    walls, cpus = [], []
    for spec in specs[2 : 2 + repeats]:
        t0, c0 = time.perf_counter(), time.process_time()
        blockflow.run(FIG11, spec.overrides, backend=backend)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


def sweep(executor: str, backend: str, workers: int, sweep_path: Path, out: Path) -> dict:
    """One ``blockflow sweep`` in its own process: wall, CPU, the runs' ends, the statuses.
    ``executor``: ``processes``, ``dask`` (the default runs per task: 8 for 1000 runs) or
    ``dask/K`` (K runs per task)."""
    cmd = [sys.executable, "-m", "blockflow.cli", "sweep", str(FIG11), "--sweep-file"]
    cmd += [str(sweep_path), "--out", str(out), "--no-traces", "--backend", backend]
    cmd += ["--jobs", str(workers)]
    if executor.startswith("dask"):
        cmd += ["--executor", "dask"]
        per_task = executor.partition("/")[2]
        if per_task:
            cmd += ["--runs-per-task", per_task]
    env = {k: v for k, v in os.environ.items() if k != "BLOCKFLOW_BACKEND"}
    t0, c0 = time.perf_counter(), _children_cpu()
    r = subprocess.run(cmd, capture_output=True, text=True, env=env, cwd=out.parent)
    wall = time.perf_counter() - t0
    cpu = _children_cpu() - c0  # the sweep and every process it started (workers, cluster)
    if r.returncode not in (0, 1):
        raise SystemExit(f"{' '.join(cmd)} failed ({r.returncode}):\n{r.stderr[-3000:]}")
    ends = [float(m.group(3)) for m in map(_ELAPSED.match, r.stderr.splitlines()) if m]
    with open(out / "summary.csv", newline="", encoding="utf-8") as fh:
        status = [row["status"] for row in csv.DictReader(fh)]
    return {
        "wall": wall,
        "cpu": cpu,
        "first": ends[0] if ends else float("nan"),
        "last": ends[-1] if ends else float("nan"),
        "ok": status.count("ok"),
        "failed": len(status) - status.count("ok"),
        "stdout": r.stdout,
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--runs", type=int, default=1000)
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--backends", default="compiled", help="comma-separated: compiled,python")
    p.add_argument(
        "--executors",
        default="dask,dask/1,processes",
        help="comma-separated: dask (the default runs per task), dask/K (K runs per task), "
        "processes",
    )
    p.add_argument("--repeats", type=int, default=30, help="single runs timed (median)")
    a = p.parse_args()
    folder = Path(tempfile.mkdtemp(prefix="blockflow-montecarlo-"))
    sweep_path = folder / "mc.sweep.yaml"
    sweep_path.write_text(SWEEP.format(n=a.runs))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"fig11 Monte Carlo: {a.runs} runs, {a.workers} workers, {os.cpu_count()} cores, "
          f"load average {load:.1f} at the start")  # fmt: skip
    header = (
        f"{'executor':<18}{'backend':<9}{'runs':>5}{'failed':>7}{'wall [s]':>9}{'runs/s':>7}"
        f"{'single [s]':>11}{'overhead':>9}{'1st end [s]':>12}{'steady':>7}"
        f"{'CPU [s]':>8}{'single CPU':>11}{'CPU ovh':>8}"
    )
    rows = []
    for backend in a.backends.split(","):
        results = []
        before = single_run(backend, sweep_path, a.repeats)
        for executor in a.executors.split(","):
            out = folder / f"{executor.replace('/', '_')}_{backend}"
            results.append((executor, sweep(executor, backend, a.workers, sweep_path, out)))
        after = single_run(backend, sweep_path, a.repeats)
        # the machine's other load comes and goes: the faster of the two medians (the larger
        # overhead), both shown
        single, single_cpu = min(before[0], after[0]), min(before[1], after[1])
        print(
            f"{backend}: single run {before[0]:.4f} s before the sweeps, {after[0]:.4f} s after "
            f"(CPU {before[1]:.4f} s, {after[1]:.4f} s)"
        )
        for executor, r in results:
            overhead = (r["wall"] * a.workers / a.runs - single) / single
            steady_runs = a.runs - 1
            steady = (r["last"] - r["first"]) * a.workers / steady_runs if steady_runs else 0.0
            cpu_overhead = (r["cpu"] / a.runs - single_cpu) / single_cpu
            name = "process pool"
            if executor.startswith("dask"):
                name = f"Dask, {executor.partition('/')[2] or 'default'}/task"
            rows.append(
                f"{name:<18}{backend:<9}{r['ok']:>5}{r['failed']:>7}{r['wall']:>9.1f}"
                f"{a.runs / r['wall']:>7.1f}{single:>11.4f}{overhead:>9.1%}{r['first']:>12.1f}"
                f"{(steady - single) / single:>7.0%}{r['cpu']:>8.1f}{single_cpu:>11.4f}"
                f"{cpu_overhead:>8.1%}"
            )
            if executor == "dask":
                print(r["stdout"].rstrip())  # the sweep's statistics table
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"\nload average {load:.1f} at the end (other processes share the cores)")
    print(header)
    print("\n".join(rows))
    print(
        "overhead = (wall * workers / runs - single) / single; steady: the same between the "
        "first and the last run's end; CPU: the sweep's and its children's CPU time, CPU ovh = "
        "(CPU / runs - single CPU) / single CPU (start-up included: imports, cluster, compiling "
        "once per worker); targets: wall < 60 s, overhead < 20 %"
    )


if __name__ == "__main__":  # the LocalCluster's workers re-import this module: guard
    main()
