"""Run a Model on the compiled backend: the numba module of its functions (``module``) driven by
the compiled Rosenbrock integrator (``rosenbrock``) in one call for the whole experiment.

What stays in Python, once per run: the time events at the start and the blocks'
``initialize`` (as the Python backend does them), the print grid, the time-event table (each
source's modes after each of its events, from its own ``at_event``), and the Trace.  A failure
inside the compiled loop comes back as a status with the time and state; the Python model then
names the block (``Model.diagnose``), so errors read the same on both backends.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BlockflowError, SimulationError
from .codegen import NotCompilable
from .module import ModelCode, data_vector, load, model_code

#: the solvers whose experiments the compiled backend runs, with its one stiff method (an
#: experiment asking for an explicit or fixed-step method runs on the Python backend)
COMPILED_SOLVERS = ("lsoda", "bdf", "radau")
BACKENDS = ("auto", "python", "compiled")
METHOD = "RODAS4 (compiled)"


@dataclass
class Compiled:
    code: ModelCode
    module: Any


def prepare(model: Any) -> Compiled:
    """The compiled functions of ``model`` (cached on the Model); raises NotCompilable."""
    found = getattr(model, "_compiled", None)
    if found is not None:
        return found
    code = model_code(model)
    compiled = Compiled(code, load(code))
    model._compiled = compiled
    return compiled


#: the environment variable naming the default backend
BACKEND_ENV = "BLOCKFLOW_BACKEND"


def asked_for(exp: Any, backend: str | None = None) -> str:
    """The backend asked for: ``backend``, else the experiment's, else ``$BLOCKFLOW_BACKEND``,
    else ``auto``."""
    import os

    asked = backend or getattr(exp, "backend", None) or os.environ.get(BACKEND_ENV) or "auto"
    return asked.strip().lower()


def python_bodies(exp: Any, backend: str | None = None) -> bool:
    """Whether ``compile_diagram`` should write the block functions' bodies into the Python
    model's code for a run asked to run on ``backend``: only where the run will be on the Python
    backend (asked for, or :func:`unsupported`: a Python-only solver, numba not installed).  The
    bodies make the Python backend about 2x faster and cost ~0.1 s per model (fig11), which a
    compiled run (it calls the Python functions only at its start) and each run of a compiled
    sweep would pay for nothing.  A run that falls back for a block numba cannot compile calls
    the functions instead: the same floats (tests/test_inline_body.py), only slower."""
    return asked_for(exp, backend) == "python" or unsupported(None, exp) is not None


def choose(model: Any, exp: Any, backend: str | None = None) -> tuple[str, str | None]:
    """``("compiled", None)`` or ``("python", why not compiled)`` for a run of ``model``.

    The backend asked for: ``backend``, else the experiment's, else ``$BLOCKFLOW_BACKEND``,
    else ``auto``.  ``auto`` compiles where it can and says why not otherwise; ``compiled``
    where it cannot is an error naming the reason."""
    asked = asked_for(exp, backend)
    if asked not in BACKENDS:
        raise SimulationError(
            f"backend {asked!r} is not one of {', '.join(BACKENDS)}"
            + (
                f" (from ${BACKEND_ENV})"
                if not backend and not getattr(exp, "backend", None)
                else ""
            )
        )
    if asked == "python":
        return "python", None
    why = unsupported(model, exp)
    if why is None:
        try:
            prepare(model)
        except NotCompilable as exc:
            why = str(exc)
    if why is None:
        return "compiled", None
    if asked == "compiled":
        raise SimulationError(
            f"{model.diagram.file}: the compiled backend cannot run this diagram: {why}; "
            "hint: backend: auto (or --backend auto) runs it on the Python backend"
        )
    return "python", why


def unsupported(model: Any, exp: Any) -> str | None:
    """Why ``model`` under ``exp`` cannot run compiled (None: it can), before compiling."""
    from . import numba_available

    if exp.solver not in COMPILED_SOLVERS:
        return f"solver {exp.solver!r} runs on the Python backend only"
    if not numba_available():
        return "numba is not installed (pip install 'blockflow[compiled]')"
    return None


def event_table(model: Any, events: list[tuple[float, str, int]], code: ModelCode) -> np.ndarray:
    """One row per time event still to come: the block's number in the table, then the modes
    its ``at_event`` sets, computed from the modes the previous event of the block left
    (sources have no inputs or states, so nothing else enters)."""
    f = model.flat
    number = {bid: k for k, bid in enumerate(code.table_blocks)}
    current = {
        bid: [model.modes[model.mode_index[(bid, m.name)]] for m in f.classes[bid].modes]
        for bid in code.table_blocks
    }
    table = np.zeros((len(events), code.table_width + 1))
    for row, (te, bid, k) in enumerate(events):
        params = f.param_values(bid)
        new = [float(v) for v in f.classes[bid].at_event(te, -1 - k, *current[bid], *params)]
        current[bid] = new
        table[row, 0] = number[bid]
        table[row, 1 : 1 + len(new)] = new
    return table


def simulate_compiled(model: Any, exp: Any, explicit: bool = False) -> Any:
    """``solve.simulate`` on the compiled backend (same Trace, same errors).

    A compiled run that meets a non-finite value or an exception (a block function raising
    from compiled code) is run again on the Python backend, which names the block, the
    variable and the time as it always does; should that run succeed, its trace is returned
    and says so, unless the compiled backend was asked for by name (``explicit``): then it is
    an error."""
    from .. import solve

    try:
        return _simulate_compiled(model, exp)
    except SimulationError as exc:
        raise solve._in_file(exc, model.diagram.file) from exc
    except BlockflowError:
        raise
    except Exception as exc:  # _Redo, or raised inside compiled code or a block's Python
        why = (
            f"the compiled run stopped: {exc}"
            if isinstance(exc, _Redo)
            else f"the compiled run raised {type(exc).__name__}: {exc}"
        )
    trace = solve.simulate_python(model, exp, why)  # raises the located error, if any
    if explicit:
        raise SimulationError(
            f"{model.diagram.file}: {why}, where the Python backend runs to the end; "
            "hint: --backend python (or auto), or a tighter rtol"
        )
    return trace


class _Redo(Exception):
    """A compiled run to repeat on the Python backend (which locates the failure)."""


@dataclass
class CompiledRun:
    """What the compiled integrator takes for one run besides the model's functions, as plain
    data: the start state (time events at the start and the blocks' ``initialize`` applied),
    the data vector (modes, parameters, the time-event table), tolerances, the print grid and
    the Jacobian's structure.  ``compiled_run`` computes it from a Model; a run plan
    (``blockflow.plan``) keeps it, so that the next process with the same inputs starts here."""

    t_start: float
    t_end: float
    y0: np.ndarray
    data: np.ndarray
    n_rec: int
    directions: np.ndarray
    rtol: float
    atol: np.ndarray
    h_max: float
    te_times: np.ndarray
    samples: np.ndarray
    jac_pattern: Any
    groups: Any
    n_modes: int  # the model's modes at the head of the data vector
    segments: int
    chain: tuple[np.ndarray, ...] | None  # the chain-rule Jacobian's arrays (chain_jac)

    def integrate(self, fns: Any) -> tuple[dict, float]:
        """``rosenbrock.solve``'s result and its wall time."""
        from . import rosenbrock

        wall0 = time.perf_counter()
        result = rosenbrock.solve(
            fns.rhs,
            fns.rec,
            fns.zc,
            fns.evt,
            self.t_start,
            self.t_end,
            self.y0.copy(),
            modes=self.data.copy(),
            n_rec=self.n_rec,
            directions=self.directions,
            rtol=self.rtol,
            atol=self.atol,
            h_max=self.h_max,
            te_times=self.te_times,
            samples=self.samples,
            jac_pattern=self.jac_pattern,
            groups=self.groups,
            chain=self.chain,
        )
        return result, time.perf_counter() - wall0

    def trace(self, flat: Any, exp: Any, result: dict, wall: float) -> Any:
        """The Trace of a run that ended well (``result["status"]`` OK)."""
        from .. import solve

        counts = result["stats"]
        stats = solve.Stats(
            steps=int(counts["steps"]),
            rhs_evaluations=int(counts["rhs_evaluations"]),
            jacobians=int(counts["jacobians"]),
            time_events=int(counts["time_events"]),
            state_events=int(counts["state_events"]),
            segments=self.segments,
            wall_time=wall,
        )
        rec = solve.Recorder(flat)
        rec.t, rec.y, rec.v = [result["t"]], [result["y"]], [result["v"]]
        trace = solve._trace(flat, exp, rec, stats)
        trace.stats["backend"], trace.stats["method"] = "compiled", "rodas4"
        return trace


def compiled_run(model: Any, exp: Any, code: ModelCode) -> CompiledRun:
    """The CompiledRun of ``model`` under ``exp`` (runs the Python start: events at t_start,
    ``initialize``, the time-event table)."""
    from .. import solve

    t_events = solve._merge_instants(model.time_events, exp)
    y, ev_k = solve.start_state(model, exp, t_events)
    later = t_events[ev_k:]
    samples = solve.sample_times(exp, sorted({te for te, _, _ in later}))
    params = {  # the chain's slots (block "") start at 0: the plain rhs
        (b, p): float(model.flat.params[b][p]) if b else 0.0 for b, p in code.generator.param_keys
    }
    data = data_vector(code, list(model.modes), params, event_table(model, later, code))
    h_max = exp.max_step if math.isfinite(exp.max_step) else exp.t_end - exp.t_start
    pattern, groups = _structure(model)
    return CompiledRun(
        exp.t_start,
        exp.t_end,
        y,
        data,
        len(model.record_vars),
        np.array([direction for _, _, direction in code.owners], dtype=np.int64),
        exp.rtol,
        solve.atol_vector(model, exp),
        h_max,
        np.array([te for te, _, _ in later], dtype=float),
        samples,
        pattern,
        groups,
        len(model.modes0),
        len({te for te, _, _ in later if te < exp.t_end}) + 1,
        _chain_arrays(model, code),
    )


def _simulate_compiled(model: Any, exp: Any) -> Any:
    from . import rosenbrock

    compiled = prepare(model)
    code, fns = compiled.code, compiled.module
    run = compiled_run(model, exp, code)
    model._compiled_run = run  # what a run plan keeps (blockflow.plan)
    result, wall = run.integrate(fns)
    model.modes[:] = list(result["modes"][: run.n_modes])
    if result["status"] in (rosenbrock.NON_FINITE, rosenbrock.STEP_TOO_SMALL):
        raise _Redo(f"{result['message']} at t = {float(result['t_fail']):.9g} s")
    if result["status"] != rosenbrock.OK:
        raise _failure(model, code, result)
    return run.trace(model.flat, exp, result, wall)


#: from this many states on, the Jacobian's pattern from the model's structure groups its
#: finite-difference columns and the sparse LU solves on it (``blockflow.sparsity``)
STRUCTURED_MIN_STATES = 12


def _structure(model: Any) -> tuple[Any, Any]:
    """``(pattern, groups)`` for the integrator: None, None (dense) for small models."""
    if model.n_states < STRUCTURED_MIN_STATES:
        return None, None
    from ..sparsity import cached_pattern, column_groups

    found = getattr(model, "_compiled_structure", None)
    if found is None:
        pattern = cached_pattern(model)
        csc = pattern.tocsc()
        csc.sort_indices()
        found = ((csc.indptr.astype(np.int64), csc.indices.astype(np.int64)),
                 column_groups(pattern))  # fmt: skip
        model._compiled_structure = found
    return found


def _chain_arrays(model: Any, code: ModelCode) -> tuple[np.ndarray, ...] | None:
    """The integrator's chain arguments (``chain_jac``) where the model's rhs was written with
    a chain (``blockflow.chain``: a dense row through summed inputs), else None."""
    gen = code.generator
    if gen.chain_slots is None or model.n_states < STRUCTURED_MIN_STATES:
        return None
    c = gen.chain
    return (
        c.groups.astype(np.int64),
        c.pattern.indptr.astype(np.int64),
        c.pattern.indices.astype(np.int64),
        c.owner.astype(np.int64),
        np.array(gen.chain_slots, dtype=np.int64),
    )


def _failure(model: Any, code: ModelCode, result: dict) -> SimulationError:
    """A failed compiled run as the Python backend would report it: the block at fault."""
    t, y = float(result["t_fail"]), np.asarray(result["y_fail"], dtype=float)
    what = result["message"]
    zc_index = int(result["stats"]["zc_index"])
    if zc_index >= 0 and code.owners:
        bid, local, _ = code.owners[zc_index]
        cls = model.flat.classes[bid]
        return SimulationError(
            f"t = {t:.9g} s: event {cls.events[local]!r} of block {bid!r} {what}",
            block=bid,
            time=t,
        )
    names = ", ".join(f"{n}={v:.6g}" for n, v in zip(model.state_names(), y, strict=True))
    return SimulationError(
        f"t = {t:.9g} s: the compiled integrator ({METHOD}) stopped: {what}; state {names}",
        time=t,
    )


__all__ = ["BACKENDS", "COMPILED_SOLVERS", "NotCompilable", "prepare", "simulate_compiled"]
