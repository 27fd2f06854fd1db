"""Benchmark: how blockflow's cost grows with the size of the system (issue 10).

    python3 tests/benchmark_scaling.py [--n 1 2 4 8 16 32 64] [--lsoda-max 64] [--bdf-dense]
                                       [--no-compiled] [--no-chain] [--t-end SECONDS] [--repeat 3]

For each N the bank of N fig11 cylinders on one supply (``diagrams/families/cylinder_bank.py``)
is generated and, in a fresh process per N (so the peak memory is that case's own):

* ``load``: ``load_diagram`` of the written YAML file; ``compile``: ``compile_diagram`` (the
  Model build: wiring, graph, schedule, generated code); ``pattern``: ``jacobian_pattern``
  and ``column_groups`` (the groups scipy's BDF would need, and their number);
* ``bdf``: the Python backend's BDF with the Jacobian by the chain rule through the supply's
  summed inputs (``blockflow.chain``, from N = 3; ``jac_sparsity`` below), ``lsoda``: odeint's
  LSODA as today (the bank's pattern is an arrowhead, so LSODA stays dense), ``compiled``: the
  compiled backend (RODAS4, the chain from N = 3; ``jit``: the model's numba compile, ``cold``
  when its module was not in the cache, which is ``$BLOCKFLOW_CACHE_DIR``); optionally
  ``bdf-dense``, BDF with the pattern switched off.  ``--no-chain`` runs every solver with
  the plain grouped Jacobian (the chain switched off), for comparison.  Solve time as CPU
  time of the process (``process_time``; wall time beside it: the machine may be shared),
  steps, rhs calls (finite-difference Jacobian columns included), Jacobians.  Each solve
  runs ``--repeat`` times and the fastest counts (a shared machine slows single runs down by
  up to 10x; ``spread`` is the slowest over the fastest CPU time);
* peak memory: ``tracemalloc`` peak of load + compile (run again under tracemalloc after the
  timed run: tracing slows Python down), and the process's peak RSS after the solves.

Then a table, the log-log slope of every column against N (fitted over all N, and over
N >= 8: the asymptotic exponent), and the solve time per cylinder relative to N = 1.  BLAS is
held to one thread.  The run uses the experiment of fig11 (2 s, print interval 0.1 ms,
rtol 1e-8) unless ``--t-end`` shortens it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "diagrams" / "families"
NS = (1, 2, 4, 8, 16, 32, 64)
ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "BLOCKFLOW_BACKEND": "python",
}


def simulate_python(model, exp):
    """The Python backend's run, whichever backend ``blockflow.simulate`` would choose."""
    from blockflow import solve

    python = getattr(solve, "simulate_python", None)
    return python(model, exp) if python is not None else solve.simulate(model, exp)


def one_case(
    n: int, solvers: list[str], t_end: float | None, repeat: int = 1, use_chain: bool = True
) -> dict:
    """Every measurement of one N, in this process."""
    import dataclasses
    import resource
    import tracemalloc

    sys.path.insert(0, str(FAMILY))
    from cylinder_bank import cylinder_bank

    from blockflow import chain, integrators
    from blockflow.diagram import load_diagram
    from blockflow.model import compile_diagram
    from blockflow.sparsity import column_groups, density, jacobian_pattern

    out: dict = {"n": n}
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"cylinder_bank_{n}.yaml"
        c0 = time.process_time()
        text = cylinder_bank(n)
        out["generate"] = time.process_time() - c0
        if t_end is not None:  # in the diagram: the time events are announced up to t_end
            text = text.replace("t_end: t2", f"t_end: {t_end!r}")
        path.write_text(text, encoding="utf-8")
        c0 = time.process_time()
        d = load_diagram(path)
        out["load"] = time.process_time() - c0
        c0 = time.process_time()
        model = compile_diagram(d)
        out["compile"] = time.process_time() - c0
        tracemalloc.start()
        compile_diagram(load_diagram(path))
        out["mem_build_mb"] = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    c0 = time.process_time()
    pattern = jacobian_pattern(model)
    groups = column_groups(pattern)
    out["pattern"] = time.process_time() - c0
    if not use_chain:
        chain.MIN_GAIN = float("inf")
    found = chain.find_chain(model)
    out.update(
        chain_groups=found.n_groups if found is not None else 0,
        blocks=len(d.instances),
        states=model.n_states,
        nnz=int(pattern.nnz),
        density=density(pattern),
        groups=int(groups.max()) + 1,
    )
    for solver in solvers:
        name, dense = solver, solver == "bdf-dense"
        if solver == "compiled":
            out.update(_jit(model))
        exp = dataclasses.replace(d.experiment, solver="bdf" if dense else solver)
        if solver == "compiled":
            exp = d.experiment
        keep = integrators.SPARSE_MIN_STATES
        if dense:
            integrators.SPARSE_MIN_STATES = 10**9
        cpus, walls = [], []
        try:
            for _ in range(repeat):
                w0, c0 = time.perf_counter(), time.process_time()
                trace = run(model, exp, compiled=solver == "compiled")
                cpus.append(time.process_time() - c0)
                walls.append(time.perf_counter() - w0)
        finally:
            integrators.SPARSE_MIN_STATES = keep
        s = trace.stats
        out[name] = {
            "cpu": min(cpus),
            "wall": min(walls),
            "spread": max(cpus) / min(cpus),
            "steps": s["steps"],
            "rhs": s["rhs_evaluations"],
            "jacobians": s["jacobians"],
            "p_min_mpa": float(np.min(trace["line.p"])) / 1e6,
        }
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _jit(model) -> dict:
    """The compiled model's build: numba compile (cold) or cache load (warm), CPU time."""
    from blockflow.compiled import backend, cache_dir
    from blockflow.compiled.module import model_code

    code = model_code(model)
    cold = not (cache_dir() / "models" / f"m_{code.key}.py").exists()
    c0 = time.process_time()
    backend.prepare(model)
    return {"jit": time.process_time() - c0, "jit_cold": cold}


def run(model, exp, compiled: bool = False):
    """One run on the Python backend or, ``compiled``, the compiled one (errors raised)."""
    if not compiled:
        return simulate_python(model, exp)
    from blockflow.compiled import backend

    return backend.simulate_compiled(model, exp, explicit=True)


def slope(ns, values) -> float:
    ns, values = np.asarray(ns, float), np.asarray(values, float)
    ok = values > 0
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns[ok]), np.log(values[ok]), 1)[0])


BUILD_COLUMNS = (
    ("blocks", "blocks", "{:d}"),
    ("states", "states", "{:d}"),
    ("nnz", "pattern nnz", "{:d}"),
    ("groups", "groups", "{:d}"),
    ("chain_groups", "chain groups", "{:d}"),
    ("load", "load s", "{:.3f}"),
    ("compile", "compile s", "{:.3f}"),
    ("pattern", "pattern s", "{:.4f}"),
    ("jit", "jit s", "{:.2f}"),
    ("mem_build_mb", "build MiB", "{:.1f}"),
    ("peak_rss_mb", "peak RSS MiB", "{:.0f}"),
)
SOLVE_COLUMNS = (
    ("cpu", "cpu s", "{:.2f}"),
    ("wall", "wall s", "{:.2f}"),
    ("steps", "steps", "{:d}"),
    ("rhs", "rhs calls", "{:d}"),
    ("jacobians", "Jacobians", "{:d}"),
    ("spread", "spread", "{:.2f}"),
)


def _table(rows: list[dict], columns, get) -> list[str]:
    """Rows of ``get(row, key)`` (None: not run), then the log-log slopes over all N and
    over N >= 8."""
    head = ["N"] + [h for _, h, _ in columns]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    have = [r for r in rows if get(r, columns[0][0]) is not None]
    for r in have:
        cells = [str(r["n"])] + [f.format(get(r, k)) for k, _, f in columns]
        lines.append("| " + " | ".join(cells) + " |")
    for label, lo in (("slope, all N", 0), ("slope, N >= 8", 8)):
        sub = [r for r in have if r["n"] >= lo]
        ns = [r["n"] for r in sub]
        cells = [label] + [f"{slope(ns, [get(r, k) for r in sub]):.2f}" for k, _, _ in columns]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def report(rows: list[dict], solvers: list[str]) -> str:
    lines = ["model build (load, compile, pattern; memory)", ""]
    lines += _table(rows, BUILD_COLUMNS, lambda r, k: r.get(k, float("nan")))
    cold = [str(r["n"]) for r in rows if r.get("jit_cold")]
    if cold:
        lines.append(f"jit: numba compiled the model (cold cache) for N = {', '.join(cold)}")
    for s in solvers:
        lines += ["", f"solve: {s}", ""]
        lines += _table(rows, SOLVE_COLUMNS, lambda r, k, s=s: r[s][k] if s in r else None)
        base = next((r[s]["cpu"] for r in rows if r["n"] == 1 and s in r), None)
        if base:
            per = ", ".join(
                f"N={r['n']}: {r[s]['cpu'] / r['n'] / base:.2f}" for r in rows if s in r
            )
            lines.append(f"solve CPU time per cylinder relative to N = 1: {per}")
    lines.append("")
    lines.append(
        "supply minimum [MPa]: "
        + ", ".join(
            f"N={r['n']}: {min(r[s]['p_min_mpa'] for s in solvers if s in r):.3f}" for r in rows
        )
    )
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=list(NS), help="bank sizes")
    ap.add_argument("--lsoda-max", type=int, default=max(NS), help="largest N run with LSODA")
    ap.add_argument("--bdf-dense", action="store_true", help="also BDF without the pattern")
    ap.add_argument("--bdf-dense-max", type=int, default=max(NS))
    ap.add_argument("--t-end", type=float, default=None, help="shorter runs [s]")
    ap.add_argument("--repeat", type=int, default=3, help="runs per solve (the fastest counts)")
    ap.add_argument("--case", type=int, help=argparse.SUPPRESS)  # one N, in this process
    ap.add_argument("--solvers", nargs="*", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--json", type=Path, help="also write the rows as JSON")
    ap.add_argument(
        "--only", nargs="+", choices=("compiled", "bdf", "lsoda"), help="these solvers only"
    )
    ap.add_argument("--no-chain", action="store_true", help="the plain grouped Jacobian")
    a = ap.parse_args()
    if a.case is not None:
        case = one_case(a.case, a.solvers or [], a.t_end, a.repeat, not a.no_chain)
        print(json.dumps(case))
        return 0
    rows = []
    wanted = a.only or ["compiled", "bdf", "lsoda"]
    all_solvers = [s for s in ("compiled", "bdf", "lsoda") if s in wanted]
    all_solvers += ["bdf-dense"] if a.bdf_dense else []
    for n in a.n:
        solvers = [s for s in ("compiled", "bdf") if s in wanted]
        if n <= a.lsoda_max and "lsoda" in wanted:
            solvers.append("lsoda")
        if a.bdf_dense and n <= a.bdf_dense_max:
            solvers.append("bdf-dense")
        cmd = [sys.executable, __file__, "--case", str(n), "--solvers", *solvers]
        cmd += ["--no-chain"] if a.no_chain else []
        if a.t_end is not None:
            cmd += ["--t-end", str(a.t_end)]
        cmd += ["--repeat", str(a.repeat)]
        w0 = time.perf_counter()
        done = subprocess.run(
            cmd, capture_output=True, text=True, env={**os.environ, **ENV}, check=False
        )
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return 1
        rows.append(json.loads(done.stdout.strip().splitlines()[-1]))
        print(f"N = {n}: {time.perf_counter() - w0:.1f} s", file=sys.stderr, flush=True)
    if a.json is not None:
        a.json.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    print(report(rows, all_solvers))
    if a.lsoda_max < max(a.n):
        print(f"LSODA run up to N = {a.lsoda_max} only (--lsoda-max)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
