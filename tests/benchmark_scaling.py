"""Benchmark: how blockflow's cost grows with the size of the system (issue 10), one command.

    python3 tests/benchmark_scaling.py [--n 1 2 4 8 16 32 64] [--repeat 5] [--t-end SECONDS]
                                       [--only compiled lsoda bdf] [--no-chain] [--json FILE]

The bank of N fig11 cylinders on one supply (``diagrams/families/cylinder_bank.py``) on each
backend with the bank's own solver (fig11's experiment: LSODA, 2 s, print interval 0.1 ms,
rtol 1e-8): ``compiled`` (the compiled backend's RODAS4, which runs an ``lsoda`` experiment),
``lsoda`` (the Python backend: odeint's LSODA) and ``bdf`` (the Python backend's BDF, the
experiment's solver replaced); ``bdf-dense`` (BDF without any pattern) on request.  Every
(round, N, solver) is a fresh process, so its peak RSS is that case's own, and the rounds are
interleaved (round 1 runs every N and solver, then round 2 ...): a shared machine's load
falls on all cases alike, and the fastest of ``--repeat`` rounds counts.  Per case:

* ``load``: ``load_diagram`` of the written YAML file; ``compile``: ``compile_diagram`` (the
  Model build: wiring, graph, schedule, generated code); ``groups``: the finite-difference
  groups of the plain pattern (``column_groups``), ``chain``: of the augmented pattern where
  the Jacobian goes by the chain rule through the supply's summed inputs (``blockflow.chain``,
  0: none; ``--no-chain`` switches it off everywhere);
* ``jit`` (compiled): the model's numba module, ``cold`` in the first round (its cache entries
  removed first: numba compiles it) and ``warm`` in the others (loaded from the cache, which is
  ``$BLOCKFLOW_CACHE_DIR`` or ``--cache-dir``; the integrator itself is compiled once before);
* ``solve``: CPU time of the run (``process_time``; the compiled backend's after one untimed
  run, so the integrator's load from the cache is not in it), steps, rhs calls (the Jacobian's
  included), and the solve per cylinder relative to N = 1;
* peak RSS of the process (the cold round's apart for the compiled backend: numba's compiler).

Then one table per solver and the log-log slopes (exponents) of every column against N, over
N >= 8 (the asymptote) and over all N.  BLAS is held to one thread.

Known artefact: the Python backend's time at a given N depends on the call depth at which the
generated rhs runs (bank of 32, BDF, 0.1 s: 1.3 s to 12.9 s CPU for 0 .. 9 extra caller frames,
measured): its frame (thousands of locals) crosses CPython 3.11's 16 kB frame-stack chunk and
every call allocates and frees a chunk.  This benchmark's BDF at N = 32 shows it.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
FAMILY = ROOT / "diagrams" / "families"
NS = (1, 2, 4, 8, 16, 32, 64)
SOLVERS = ("compiled", "lsoda", "bdf", "bdf-dense")
ENV = {
    "OMP_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "BLOCKFLOW_BACKEND": "python",
}


def one_case(n: int, solver: str, t_end: float | None, cold: bool, use_chain: bool) -> dict:
    """Every measurement of one N and solver, in this process."""
    import dataclasses
    import resource

    sys.path.insert(0, str(FAMILY))
    from cylinder_bank import cylinder_bank

    from blockflow import chain, integrators, solve
    from blockflow.compiled import cache_dir
    from blockflow.diagram import load_diagram
    from blockflow.model import compile_diagram
    from blockflow.sparsity import cached_pattern, column_groups

    out: dict = {"n": n, "solver": solver}
    # a fixed path: the compiled module's cache key includes the diagram's file (its first
    # line), so a temporary folder per case would make every jit a cold one
    folder = cache_dir() / "benchmark_scaling"
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"cylinder_bank_{n}{'' if t_end is None else f'_{t_end!r}s'}.yaml"
    text = cylinder_bank(n)
    if t_end is not None:  # in the diagram: the time events are announced up to t_end
        text = text.replace("t_end: t2", f"t_end: {t_end!r}")
    path.write_text(text, encoding="utf-8")
    c0 = time.process_time()
    d = load_diagram(path)
    out["load"] = time.process_time() - c0
    c0 = time.process_time()
    model = compile_diagram(d)
    out["compile"] = time.process_time() - c0
    if not use_chain:
        chain.MIN_GAIN = float("inf")
    found = chain.find_chain(model)
    out.update(
        states=model.n_states,
        groups=int(column_groups(cached_pattern(model)).max()) + 1,
        chain=found.n_groups if found is not None else 0,
    )
    exp = d.experiment
    if solver == "compiled":
        from blockflow.compiled import backend

        out.update(_jit(model, cold))
        run = lambda: backend.simulate_compiled(model, exp, explicit=True)  # noqa: E731
        run()  # the integrator's load from numba's cache is not the solve
    else:
        exp = dataclasses.replace(exp, solver="bdf" if solver.startswith("bdf") else solver)
        if solver == "bdf-dense":
            integrators.SPARSE_MIN_STATES = 10**9
        run = lambda: solve.simulate_python(model, exp)  # noqa: E731
    w0, c0 = time.perf_counter(), time.process_time()
    trace = run()
    out["cpu"] = time.process_time() - c0
    out["wall"] = time.perf_counter() - w0
    s = trace.stats
    out.update(steps=s["steps"], rhs=s["rhs_evaluations"], jacobians=s["jacobians"])
    out["p_min_mpa"] = float(np.min(trace["line.p"])) / 1e6
    out["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return out


def _jit(model, cold: bool) -> dict:
    """The compiled model's build (numba compile, or load from the cache), CPU time; ``cold``
    removes the model's cache entries first (the integrator's stay)."""
    from blockflow.compiled import backend, cache_dir, configure_numba_cache
    from blockflow.compiled.module import model_code

    key = model_code(model).key
    if cold:
        (cache_dir() / "models" / f"m_{key}.py").unlink(missing_ok=True)
        for f in configure_numba_cache().glob(f"*/m_{key}.*"):
            f.unlink()
    c0 = time.process_time()
    backend.prepare(model)
    return {"jit": time.process_time() - c0, "cold": cold}


def slope(ns, values) -> float:
    """The log-log slope of ``values`` against ``ns`` (least squares; nan below 2 points)."""
    ns, values = np.asarray(ns, float), np.asarray(values, float)
    ok = np.isfinite(values) & (values > 0)
    if ok.sum() < 2:
        return float("nan")
    return float(np.polyfit(np.log(ns[ok]), np.log(values[ok]), 1)[0])


def combine(runs: list[dict]) -> dict:
    """One (N, solver)'s rounds: times the fastest round's (jit cold from the cold round,
    warm the fastest other), counts from the first round (they do not vary), RSS the largest
    of the warm rounds (and the cold one's)."""
    warm = [r for r in runs if not r.get("cold")] or runs
    out = dict(runs[0])
    for k in ("load", "compile", "cpu", "wall"):
        out[k] = min(r[k] for r in runs)
    out["spread"] = max(r["cpu"] for r in runs) / out["cpu"]
    out["rounds"] = len(runs)
    out["peak_rss_mb"] = max(r["peak_rss_mb"] for r in warm)
    if "jit" in out:
        cold = [r for r in runs if r.get("cold")]
        out["jit_cold"] = cold[0]["jit"] if cold else float("nan")
        out["rss_cold_mb"] = cold[0]["peak_rss_mb"] if cold else float("nan")
        out["jit_warm"] = min((r["jit"] for r in runs if not r.get("cold")), default=float("nan"))
    return out


COLUMNS = (  # key, header, format; None where a solver has no such column
    ("states", "states", "{:d}"),
    ("groups", "FD groups", "{:d}"),
    ("chain", "chain groups", "{:d}"),
    ("load", "load s", "{:.3f}"),
    ("compile", "compile s", "{:.3f}"),
    ("jit_cold", "jit cold s", "{:.2f}"),
    ("jit_warm", "jit warm s", "{:.3f}"),
    ("cpu", "solve CPU s", "{:.3f}"),
    ("per_cyl", "solve/cyl vs N=1", "{:.2f}"),
    ("steps", "steps", "{:d}"),
    ("rhs", "rhs calls", "{:d}"),
    ("peak_rss_mb", "peak RSS MiB", "{:.0f}"),
    ("rss_cold_mb", "RSS cold MiB", "{:.0f}"),
    ("spread", "spread", "{:.2f}"),
)
NO_SLOPE = ("per_cyl", "spread", "chain")


def table(rows: list[dict]) -> list[str]:
    """One solver's rows (N ascending) as a Markdown table with the slopes below."""
    base = next((r["cpu"] for r in rows if r["n"] == 1), None)
    for r in rows:
        r["per_cyl"] = r["cpu"] / r["n"] / base if base else float("nan")
    cols = [c for c in COLUMNS if any(c[0] in r for r in rows)]
    head = ["N"] + [h for _, h, _ in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---:|" * len(head)]
    for r in rows:
        cells = [str(r["n"])] + [f.format(r[k]) if k in r else "-" for k, _, f in cols]
        lines.append("| " + " | ".join(cells) + " |")
    for label, lo in (("exponent, N >= 8", 8), ("exponent, all N", 1)):
        sub = [r for r in rows if r["n"] >= lo]
        ns = [r["n"] for r in sub]
        cells = [label] + [
            "" if k in NO_SLOPE else f"{slope(ns, [r.get(k, np.nan) for r in sub]):.2f}"
            for k, _, _ in cols
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def report(rows: list[dict], solvers: list[str]) -> str:
    lines = []
    for s in solvers:
        mine = sorted((r for r in rows if r["solver"] == s), key=lambda r: r["n"])
        if not mine:
            continue
        lines += ["", f"solver: {s} ({mine[0]['rounds']} rounds, the fastest counts)", ""]
        lines += table(mine)
        big = mine[-1]
        if big["n"] > 1 and mine[0]["n"] == 1:
            lines.append(
                f"solve per cylinder at N = {big['n']}: {big['per_cyl']:.2f}x N = 1 "
                f"({'within' if big['per_cyl'] <= 1.5 else 'over'} issue 10's 1.5x)"
            )
    p = ", ".join(f"N={r['n']}: {r['p_min_mpa']:.3f}" for r in rows if r["solver"] == solvers[0])
    lines += ["", f"supply minimum [MPa] ({solvers[0]}): {p}"]
    return "\n".join(lines)


def _load() -> str:
    try:
        return ", ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        return "unknown"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=list(NS), help="bank sizes")
    ap.add_argument("--repeat", type=int, default=5, help="interleaved rounds (fastest counts)")
    ap.add_argument("--t-end", type=float, default=None, help="shorter runs [s]")
    ap.add_argument("--only", nargs="+", choices=SOLVERS, default=list(SOLVERS[:3]))
    ap.add_argument("--no-chain", action="store_true", help="the plain grouped Jacobian")
    ap.add_argument("--cache-dir", type=Path, help="compiled cache (default: blockflow's)")
    ap.add_argument("--json", type=Path, help="also write every round's rows as JSON")
    ap.add_argument("--case", type=int, help=argparse.SUPPRESS)  # one N, in this process
    ap.add_argument("--solver", help=argparse.SUPPRESS)
    ap.add_argument("--cold", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.case is not None:
        print(json.dumps(one_case(a.case, a.solver, a.t_end, a.cold, not a.no_chain)))
        return 0
    env = {**os.environ, **ENV}
    if a.cache_dir is not None:
        env["BLOCKFLOW_CACHE_DIR"] = str(a.cache_dir)
        env.pop("NUMBA_CACHE_DIR", None)

    def case(n: int, solver: str, cold: bool = False, t_end: float | None = a.t_end) -> dict:
        cmd = [sys.executable, __file__, "--case", str(n), "--solver", solver]
        cmd += ["--cold"] if cold else []
        cmd += ["--no-chain"] if a.no_chain else []
        cmd += ["--t-end", str(t_end)] if t_end is not None else []
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"N = {n}, {solver}: {done.stderr}")
        return json.loads(done.stdout.strip().splitlines()[-1])

    print(f"load average at the start: {_load()} ({os.cpu_count()} cores)", flush=True)
    if "compiled" in a.only:  # the integrator compiled (or loaded) before any case is timed
        case(1, "compiled", t_end=0.01)
    runs: dict[tuple[int, str], list[dict]] = {}
    raw = []
    for k in range(a.repeat):
        w0 = time.perf_counter()
        for n in a.n:
            for s in a.only:
                row = case(n, s, cold=s == "compiled" and k == 0)
                row["round"] = k
                raw.append(row)
                runs.setdefault((n, s), []).append(row)
        print(f"round {k + 1}/{a.repeat}: {time.perf_counter() - w0:.0f} s, load {_load()}",
              file=sys.stderr, flush=True)  # fmt: skip
    if a.json is not None:
        a.json.write_text(json.dumps(raw, indent=1), encoding="utf-8")
    rows = [combine(v) for v in runs.values()]
    print(report(rows, a.only))
    print(f"\nload average at the end: {_load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
