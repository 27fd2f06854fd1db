"""Whole-process times of the ``blockflow`` command (a script, not a test).

    python3 tests/benchmark_startup.py [--runs 7] [--only run,sweep]

Times whole processes, each from launch to exit, the cases interleaved (a burst of load hits all
alike) after one warm-up round (file cache, byte code, pint's registry cache, the compiled
model and the run plans in ``~/.cache/blockflow``; PYTHONDONTWRITEBYTECODE is dropped from the
timed processes' environment unless ``--no-bytecode``):

- start-up: ``python -c 'import numpy'`` (the yardstick), ``import blockflow``, ``blockflow
  --help``, ``--version``, ``blockflow check fig11``;
- issue 10's whole-process targets: the shared reference script (``../shared/reference/
  digital_cylinder.py``: fig11's ramp, LSODA rtol 1e-8, the same 2 s), ``blockflow run
  diagrams/fig11_signal_feedback.yaml`` (default backend: compiled) and with ``--backend
  python``, and the A-C sweep (``blockflow sweep fig11 --sweep-file
  diagrams/experiments/paper_abc.sweep.yaml``: 9 runs, traces and summary written into a
  temporary folder, one worker per core).

Prints the median wall time, the fastest, the median CPU time of the process and its children,
and the ratios the targets are stated in.  Targets (2-core machine): --help and --version under
0.3 s, check under 0.8 s (issue 9); ``blockflow run fig11`` <= 1.0x the reference script's
whole process, the A-C sweep <= 1.5x one ``blockflow run fig11`` (issue 10).  On a loaded
machine wall times stretch; the ratios of interleaved medians move less.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = ROOT.parent / "shared" / "reference" / "digital_cylinder.py"
FIG11 = "diagrams/fig11_signal_feedback.yaml"
ABC = "diagrams/experiments/paper_abc.sweep.yaml"
_SCRIPT = Path(sys.executable).with_name("blockflow")  # the installed command, as users run it
CLI = [str(_SCRIPT)] if _SCRIPT.is_file() else [sys.executable, "-m", "blockflow.cli"]


def cases(folder: Path) -> dict[str, tuple[str, list[str]]]:
    """name -> (group, command)"""
    out = str(folder)
    found = {
        "import numpy": ("startup", [sys.executable, "-c", "import numpy"]),
        "import blockflow": ("startup", [sys.executable, "-c", "import blockflow"]),
        "blockflow --help": ("startup", [*CLI, "--help"]),
        "blockflow --version": ("startup", [*CLI, "--version"]),
        "blockflow check fig11": ("startup", [*CLI, "check", FIG11]),
        "reference script": ("run", [sys.executable, str(REFERENCE)]),
        "blockflow run fig11": ("run", [*CLI, "run", FIG11]),
        "run fig11 --backend python": ("run", [*CLI, "run", FIG11, "--backend", "python"]),
        "run fig11 (no plans)": ("run", ["env", "BLOCKFLOW_PLANS=0", *CLI, "run", FIG11]),
        "sweep A-C (9 runs)": ("sweep", [*CLI, "sweep", FIG11, "--sweep-file", ABC, "--out", out]),
        "sweep A-C (no plans)": (
            "sweep",
            ["env", "BLOCKFLOW_PLANS=0", *CLI, "sweep", FIG11, "--sweep-file", ABC, "--out", out],
        ),
    }
    if not REFERENCE.is_file():
        del found["reference script"]
        print(f"note: {REFERENCE} is absent: no reference script ratio")
    return found


TARGETS = {"blockflow --help": 0.3, "blockflow --version": 0.3, "blockflow check fig11": 0.8}
#: case -> (the case its ratio is taken against, the largest ratio allowed)
RATIOS = {
    "blockflow run fig11": ("reference script", 1.0),
    "run fig11 --backend python": ("reference script", None),
    "sweep A-C (9 runs)": ("blockflow run fig11", 1.5),
    "run fig11 (no plans)": ("reference script", None),
    "sweep A-C (no plans)": ("blockflow run fig11", None),
}


def _children_cpu() -> float:
    use = resource.getrusage(resource.RUSAGE_CHILDREN)
    return use.ru_utime + use.ru_stime


#: the environment of the timed processes (``main`` drops PYTHONDONTWRITEBYTECODE: as users run
#: it, Python keeps the byte code of blockflow's modules instead of compiling them at each start)
ENV = dict(os.environ)


def once(cmd: list[str]) -> tuple[float, float, int]:
    """Wall and CPU time (the process and every process it started) and the exit code."""
    c0, t0 = _children_cpu(), time.perf_counter()
    rc = subprocess.run(cmd, cwd=ROOT, capture_output=True, env=ENV).returncode
    return time.perf_counter() - t0, _children_cpu() - c0, rc


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=7, help="runs of each command (default 7)")
    ap.add_argument("--only", help="comma-separated groups: startup, run, sweep (default: all)")
    ap.add_argument(
        "--no-bytecode",
        action="store_true",
        help="keep PYTHONDONTWRITEBYTECODE if set (every start compiles blockflow's sources)",
    )
    a = ap.parse_args()
    if not a.no_bytecode:
        ENV.pop("PYTHONDONTWRITEBYTECODE", None)
    out = Path(tempfile.mkdtemp(prefix="blockflow-startup-")) / "abc"
    chosen = cases(out)
    if a.only:
        groups = set(a.only.split(","))
        chosen = {k: v for k, v in chosen.items() if v[0] in groups or k == "import numpy"}
        if "sweep" in groups:  # its ratio is against one run
            chosen.setdefault("blockflow run fig11", cases(out)["blockflow run fig11"])
    walls: dict[str, list[float]] = {k: [] for k in chosen}
    cpus: dict[str, list[float]] = {k: [] for k in chosen}
    codes: dict[str, set[int]] = {k: set() for k in chosen}
    for _, cmd in chosen.values():  # warm the caches
        once(cmd)
    for _ in range(a.runs):
        for name, (_, cmd) in chosen.items():  # interleaved
            dt, cpu, rc = once(cmd)
            walls[name].append(dt)
            cpus[name].append(cpu)
            codes[name].add(rc)
    med = {k: statistics.median(v) for k, v in walls.items()}
    base = med["import numpy"]
    print(f"{a.runs} runs each (medians of interleaved runs), {' '.join(CLI)}")
    print(f"{'command':<28}{'wall s':>8}{'min s':>8}{'CPU s':>8}{'x numpy':>9}  ratio / target")
    for name in chosen:
        verdict = ""
        if name in TARGETS:
            target = TARGETS[name]
            verdict = f"< {target} s {'ok' if med[name] < target else 'MISSED'}"
        if name in RATIOS and RATIOS[name][0] in med:
            other, limit = RATIOS[name]
            ratio = med[name] / med[other]
            verdict = f"{ratio:.2f}x {other}"
            if limit is not None:
                verdict += f" (target <= {limit}x: {'ok' if ratio <= limit else 'MISSED'})"
        if codes[name] - {0}:
            verdict += f"  (exit codes {sorted(codes[name])})"
        print(
            f"{name:<28}{med[name]:>8.3f}{min(walls[name]):>8.3f}"
            f"{statistics.median(cpus[name]):>8.3f}{med[name] / base:>9.2f}  {verdict}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
