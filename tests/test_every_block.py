"""A block that exists runs (issue 8): every registered block, in a minimal diagram generated
from its declarations (``every_block.py``: each port closed by a library block of the opposite
causality), under every solver and every scenario (free ends; STEP0s at t = 0, between two
samples, exactly at t_end; a print interval longer than the run).

Each case either runs to t_end (first sample at t_start, last exactly at t_end, strictly
increasing times, the print grid present, every value finite) or is refused with a
``BlockflowError`` that names the diagram file and a block of the diagram (and, for a run that
failed, the time).  Any other exception fails the test with its traceback; a hang fails it
through pytest-timeout.  ``python tests/every_block.py`` prints the whole outcome table.
"""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from every_block import SCENARIOS, T_END, library_codes, located_problems, run_case

from blockflow.diagram import SOLVERS
from blockflow.registry import registry

CODES = library_codes()


def test_every_registered_block_is_in_the_tier():
    assert set(CODES) == {c for c in registry() if not c.startswith("ZZT")}
    assert len(CODES) >= 50


def _check_trace(outcome, scenario) -> list[str]:
    tr = outcome.trace
    out = []
    t = np.asarray(tr.t)
    if t.size < 2 or t[0] != 0.0 or t[-1] != T_END:
        out.append(f"times {t[:3]} .. {t[-3:]}: expected 0 .. {T_END} exactly")
    if np.any(np.diff(t) <= 0):
        out.append("sample times not strictly increasing")
    dt = scenario.print_interval
    grid = dt * np.arange(int(round(T_END / dt)) + 1) if dt <= T_END else np.array([0.0])
    grid = np.append(grid[grid < T_END - 1e-12], T_END)
    missing = [g for g in grid if not np.any(np.abs(t - g) <= 1e-12)]
    if missing:
        out.append(f"print samples missing: {missing[:5]}")
    if scenario.t_step is not None and scenario.t_step < T_END:
        if not np.any(t == scenario.t_step):
            out.append(f"no sample at the event t = {scenario.t_step}")
    for name in tr.names:
        v = np.asarray(tr[name], dtype=float)
        if v.shape[0] != t.size:
            out.append(f"{name}: {v.shape[0]} values for {t.size} times")
        elif not np.all(np.isfinite(v)):
            out.append(f"{name} is not finite at t = {t[~np.isfinite(v)][0]}")
    return out


@pytest.mark.timeout(60)
@pytest.mark.parametrize("scenario", SCENARIOS, ids=[s.name for s in SCENARIOS])
@pytest.mark.parametrize("code", CODES)
def test_block_runs_or_is_refused_with_a_located_error(code, scenario, tmp_path, record_property):
    bad = []
    record = {}
    for solver in SOLVERS:
        outcome = run_case(code, scenario, solver, tmp_path)
        record[solver] = outcome.status + (f": {outcome.reason}" if outcome.reason else "")
        if outcome.status == "ran":
            bad += [f"{solver}: {p}" for p in _check_trace(outcome, scenario)]
        else:
            ids = list(yaml.safe_load(outcome.path.read_text())["blocks"])
            problems = located_problems(outcome, outcome.path.name, ids)
            bad += [f"{solver}: refusal {p}: {outcome.message}" for p in problems]
    record_property("outcomes", record)
    assert not bad, f"{code} ({scenario.name}):\n  " + "\n  ".join(bad)


def test_the_free_tier_runs_every_block_under_the_stiff_solvers(tmp_path):
    """A block with default parameters and free/fixed ends is the simplest diagram it can be
    in: it must run, not just be refused cleanly, under the stiff integrators."""
    free = next(s for s in SCENARIOS if s.name == "free")
    refused = []
    for code in CODES:
        for solver in ("lsoda", "bdf", "radau"):
            o = run_case(code, free, solver, tmp_path / code)
            if o.status != "ran":
                refused.append(f"{code}/{solver}: {o.message}")
    assert not refused, "\n".join(refused)
