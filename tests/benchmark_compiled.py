"""Benchmark: the compiled backend on fig11 against the shared hand-written reference, one run.

    python3 tests/benchmark_compiled.py [--repeat 7] [--skip-process] [--skip-sweep]
    python3 tests/benchmark_compiled.py --same-driver [--repeat 7]

Not a test; prints ratios.  Each side measured in the same run, interleaved:

0. **Same driver** (``--same-driver``: this part alone): blockflow's Python backend and the
   reference's own rhs, both driven by odeint per segment (``odeint_reference``), CPU time,
   minimum of ``--repeat``, with each side's rhs calls and CPU time per call.
1. **Solve** (model set-up and compilation excluded on every side): the reference
   (``digital_cylinder.simulate``, LSODA rtol 1e-8, its own setting), blockflow's Python backend
   (LSODA rtol 1e-8, the diagram's) and the compiled backend (RODAS4) at several rtol, all
   recording the reference's variables (command, piston x and v, cap pressure).  Each row's
   accuracy: piston displacement on the 0.1 ms grid against a tight reference (DOP853, rtol
   1e-10); "same accuracy" is the issue's criterion, within 0.05 um everywhere.
2. **Whole process**: ``blockflow run diagrams/fig11_signal_feedback.yaml`` (default backend,
   warm cache) against ``python digital_cylinder.py`` (its defaults: the same ramp case).  Byte
   code is written to a temporary prefix as on a user's machine (this sandbox sets
   PYTHONDONTWRITEBYTECODE, which makes every start compile blockflow's sources).
3. **Sweep**: the paper's A-C sweep (9 runs) against one run, whole process each.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from benchmark_fig11 import CASE, SAME_WORK, TOL  # noqa: E402  (the same case and criterion)
from paper_reference import (  # noqa: E402
    FIG11,
    REFERENCE,
    ROOT,
    on_grid,
    reference_module,
    reference_params,
    reference_trace,
)

import blockflow  # noqa: E402
from blockflow.errors import Location  # noqa: E402

COMPILED_RTOLS = ("1e-5", "1e-6", "1e-8")


def _model(form: str, rtol: str):
    d = blockflow.load_diagram(FIG11, {"form": form, "experiment.rtol": rtol})
    d.outputs = [(name, Location("benchmark")) for name in SAME_WORK]
    return blockflow.compile_diagram(d)


def odeint_reference(dc, p, rtol: float = 1e-8, counter: list[int] | None = None) -> float:
    """The reference's right-hand side driven the way blockflow's Python backend drives its
    own: odeint (LSODA) per segment between the input's breakpoints, output at the 0.1 ms
    print grid, the reference's atol.  Returns the wall time; ``counter[0]`` counts the rhs
    calls."""
    from scipy.integrate import odeint

    counter = [0] if counter is None else counter
    rhs = dc.make_rhs_feedback(p, counter)
    bp = dc.breakpoints(p)
    y = dc.initial_state(p)
    atol = np.array([1e-11, 1e-9, 1e-1])
    grid = np.arange(0.0, bp[-1] + 5e-5, 1e-4)
    t0 = time.perf_counter()
    for ta, tb in zip(bp[:-1], bp[1:], strict=True):
        inner = grid[(grid > ta + 1e-12) & (grid < tb - 1e-12)]
        ys = odeint(rhs, y, np.concatenate(([ta], inner, [tb])), rtol=rtol, atol=atol,
                    tfirst=True, mxstep=1_000_000)  # fmt: skip
        y = ys[-1]
    return time.perf_counter() - t0


def _cpu(fn) -> float:
    t0 = time.process_time()
    fn()
    return time.process_time() - t0


def _per_call(rhs, t: float, y, n: int = 20000) -> float:
    """CPU seconds per call of ``rhs(t, y)``, best of 5 loops of ``n`` calls."""
    best = math.inf
    for _ in range(5):
        t0 = time.process_time()
        for _ in range(n):
            rhs(t, y)
        best = min(best, (time.process_time() - t0) / n)
    return best


def same_driver_table(repeat: int) -> None:
    """The Python backend against the reference's rhs on the same driver (odeint per segment,
    LSODA rtol 1e-8): CPU time (``time.process_time``: the machine is shared), interleaved, the
    minimum of ``repeat``; each side's rhs evaluations and CPU time per rhs call at the start
    state, and blockflow's error against the tight reference."""
    dc = reference_module()
    print(f"0. Python backend vs hand-written model on the same driver, CPU time, min of {repeat}")
    print(f"{'input':<10} {'side':<22} {'solve':>9} {'rhs calls':>9} {'us/call':>8} {'error':>10}")
    for form in ("ramp", "staircase"):
        p = reference_params(*CASE, form)
        grid, x_tight = reference_trace(*CASE, form, method="DOP853", rtol=1e-10)
        model = _model(form, "1e-8")
        tr = blockflow.simulate(model, backend="python")  # warm
        cpu_ref, cpu_py = [], []
        for _ in range(repeat):
            cpu_ref.append(_cpu(lambda: odeint_reference(dc, p)))  # noqa: B023
            cpu_py.append(_cpu(lambda: blockflow.simulate(model, backend="python")))  # noqa: B023
        counter = [0]
        odeint_reference(dc, p, counter=counter)
        us_ref = _per_call(dc.make_rhs_feedback(p, [0]), 0.1, dc.initial_state(p)) * 1e6
        us_py = _per_call(model.rhs, 0.1, np.asarray(model.y0)) * 1e6
        e = float(np.max(np.abs(on_grid(tr.t, tr["piston.x"], grid) - x_tight)))
        ref, py = min(cpu_ref), min(cpu_py)
        print(f"{form:<10} {'reference rhs, odeint':<22} {ref * 1e3:>7.1f}ms "
              f"{counter[0]:>9} {us_ref:>8.2f}")  # fmt: skip
        print(f"{'':<10} {'python backend':<22} {py * 1e3:>7.1f}ms "
              f"{tr.stats['rhs_evaluations']:>9} {us_py:>8.2f} {e:>9.1e}m"
              f"   python backend / reference = {py / ref:.2f}")  # fmt: skip


def solve_table(repeat: int) -> None:
    dc = reference_module()
    print(f"1. solve, median of {repeat}; error = max |x_p - x_p(DOP853 1e-10)| on the 0.1 ms grid")
    print(f"{'input':<10} {'side':<26} {'solve':>9} {'ref/side':>9} {'steps':>6} {'error':>10}")
    for form in ("ramp", "staircase"):
        p = reference_params(*CASE, form)
        grid, x_tight = reference_trace(*CASE, form, method="DOP853", rtol=1e-10)
        _, x_ref = reference_trace(*CASE, form)
        sides = {"python backend, rtol 1e-8": (_model(form, "1e-8"), "python")}
        for rtol in COMPILED_RTOLS:
            sides[f"compiled, rtol {rtol}"] = (_model(form, rtol), "compiled")
        for model, backend in sides.values():  # compile (and warm) outside the timing
            blockflow.simulate(model, backend=backend)
        walls: dict[str, list[float]] = {"reference": [], "same driver": []}
        walls.update({k: [] for k in sides})
        traces = {}
        for _ in range(repeat):
            walls["reference"].append(dc.simulate(p, method="LSODA", rtol=1e-8)["wall"])
            walls["same driver"].append(odeint_reference(dc, p))
            for name, (model, backend) in sides.items():
                traces[name] = blockflow.simulate(model, backend=backend)
                walls[name].append(traces[name].stats["wall_time"])
        ref = statistics.median(walls["reference"])
        e_ref = float(np.max(np.abs(x_ref - x_tight)))
        print(f"{form:<10} {'reference LSODA 1e-8':<26} {ref * 1e3:>7.1f}ms {1.0:>9.2f} "
              f"{'':>6} {e_ref * 1e6:>8.4f}um")  # fmt: skip
        same = statistics.median(walls["same driver"])
        py = statistics.median(walls["python backend, rtol 1e-8"])
        print(f"{'':<10} {'ref. rhs via odeint':<26} {same * 1e3:>7.1f}ms {ref / same:>9.1f} "
              f"{'':>6}   python backend / this = {py / same:.2f}")  # fmt: skip
        for name, tr in traces.items():
            w = statistics.median(walls[name])
            e = float(np.max(np.abs(on_grid(tr.t, tr["piston.x"], grid) - x_tight)))
            flag = "" if e < TOL else "  (misses 0.05 um)"
            print(f"{'':<10} {name:<26} {w * 1e3:>7.1f}ms {ref / w:>9.1f} "
                  f"{tr.stats['steps']:>6} {e * 1e6:>8.4f}um{flag}")  # fmt: skip


def _env(prefix: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = prefix
    env.pop("BLOCKFLOW_BACKEND", None)
    return env


def _timed(cmd: list[str], env: dict[str, str], cwd: str) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, cwd=cwd, check=True, capture_output=True)
    return time.perf_counter() - t0


def process_table(repeat: int, with_sweep: bool) -> None:
    exe = Path(sys.executable).parent / "blockflow"
    with tempfile.TemporaryDirectory() as tmp:
        env = _env(str(Path(tmp) / "pyc"))
        cmds = {
            "reference script": [sys.executable, str(REFERENCE)],
            "blockflow run (default)": [str(exe), "run", str(FIG11)],
            "blockflow run --backend python": [str(exe), "run", str(FIG11), "--backend", "python"],
        }
        if with_sweep:
            sweep_file = ROOT / "diagrams" / "experiments" / "paper_abc.sweep.yaml"
            cmds["blockflow sweep A-C (9 runs)"] = [
                str(exe), "sweep", str(FIG11), "--sweep-file", str(sweep_file),
                "--out", str(Path(tmp) / "sweep"),
            ]  # fmt: skip
        for cmd in cmds.values():  # warm: byte code, compiled-model cache
            _timed(cmd, env, tmp)
        walls: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(repeat):
            for name, cmd in cmds.items():
                walls[name].append(_timed(cmd, env, tmp))
        med = {k: statistics.median(v) for k, v in walls.items()}
        print(f"\n2./3. whole process, median of {repeat} (warm byte code and model cache)")
        ref, one = med["reference script"], med["blockflow run (default)"]
        for name, w in med.items():
            extra = f"  {w / one:.2f} x one blockflow run" if "sweep" in name else ""
            print(f"{name:<32} {w:>7.3f} s  {w / ref:>5.2f} x reference{extra}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--skip-process", action="store_true", help="only the solve table")
    ap.add_argument("--skip-sweep", action="store_true", help="no A-C sweep timing")
    ap.add_argument("--same-driver", action="store_true",
                    help="only the Python backend vs the reference's rhs, CPU time")  # fmt: skip
    a = ap.parse_args()
    if not REFERENCE.is_file():
        print(f"{REFERENCE} not found: this benchmark needs the shared reference model",
              file=sys.stderr)  # fmt: skip
        return 2
    same_driver_table(a.repeat)
    if a.same_driver:
        return 0
    solve_table(a.repeat)
    if not a.skip_process:
        process_table(max(3, a.repeat // 2), not a.skip_sweep)
    return 0


if __name__ == "__main__":
    sys.exit(main())
