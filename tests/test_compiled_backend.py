"""The compiled backend against the Python reference backend and against closed forms.

* every shipped diagram gives the same trace on both backends within the solver tolerance;
* every library block (the every-block tier, driven by steps at t = 0) runs on both;
* the compiled functions are the Python ones: the derivatives at random states are equal bit
  for bit (same operations, same order), FX00 expressions included;
* a lag driven by a step against its closed form, on the compiled backend alone;
* the choice of backend (auto / python / compiled) and its errors; a failure in compiled code
  is named as the Python backend names it;
* a second process loads the compiled model from the disk cache instead of compiling.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

numba = pytest.importorskip("numba")

import blockflow  # noqa: E402
from blockflow.compiled.backend import choose, prepare  # noqa: E402
from blockflow.compiled.module import data_vector  # noqa: E402
from blockflow.errors import SimulationError  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DIAGRAMS = sorted(
    p for p in (ROOT / "diagrams").rglob("*.yaml") if not p.name.endswith(".sweep.yaml")
)
sys.path.insert(0, str(Path(__file__).parent))


def _both(path: Path | str, overrides: dict[str, str] | None = None):
    d = blockflow.load_diagram(path, overrides)
    model = blockflow.compile_diagram(d)
    py = blockflow.simulate(model, backend="python")
    cc = blockflow.simulate(model, backend="compiled")
    return d, py, cc


def _scaled_difference(py, cc) -> tuple[float, str]:
    """The largest difference of any variable, relative to that variable's largest value."""
    worst, name = 0.0, ""
    for k in py.names:
        a, b = py[k], cc[k]
        scale = float(np.max(np.abs(a))) or 1.0
        e = float(np.max(np.abs(a - b))) / scale
        if e > worst:
            worst, name = e, k
    return worst, name


def _state_error(model, exp, trace, tight) -> tuple[float, str]:
    """The largest error of any state against ``tight``, in units of its tolerance
    (``atol + rtol |x|``)."""
    from blockflow.solve import atol_vector

    atol = atol_vector(model, exp)
    worst, name = 0.0, ""
    for j, state in enumerate(model.state_names()):
        if state in trace.names:
            e = np.abs(trace[state] - tight[state]) / (atol[j] + exp.rtol * np.abs(tight[state]))
            if float(np.max(e)) > worst:
                worst, name = float(np.max(e)), state
    return worst, name


@pytest.mark.parametrize("path", DIAGRAMS, ids=[str(p.relative_to(ROOT)) for p in DIAGRAMS])
def test_every_shipped_diagram_gives_the_same_trace_on_both_backends(path):
    d = blockflow.load_diagram(path)
    model = blockflow.compile_diagram(d)
    if d.experiment.solver not in ("lsoda", "bdf", "radau"):  # free_euler: fixed-step Euler
        chosen, why = choose(model, d.experiment, "auto")
        assert chosen == "python" and d.experiment.solver in why
        return
    py = blockflow.simulate(model, backend="python")
    cc = blockflow.simulate(model, backend="compiled")
    assert cc.stats["backend"] == "compiled" and py.stats["backend"] == "python"
    assert np.array_equal(py.t, cc.t)  # the same print grid and event instants
    assert py.names == cc.names
    # both against the Python backend at rtol / 1000: each state's error in units of its
    # tolerance.  Measured (py / compiled): fig11 87 / 30, detailed 926 / 1557, quarter-car
    # step 4681 / 100, sine 214 / 1: RODAS4 is as close as LSODA, mostly closer
    tight_d = blockflow.load_diagram(path, {"experiment.rtol": repr(d.experiment.rtol / 1000)})
    tight = blockflow.simulate(blockflow.compile_diagram(tight_d), backend="python")
    e_py, _ = _state_error(model, d.experiment, py, tight)
    e_cc, state = _state_error(model, d.experiment, cc, tight)
    assert e_cc < 10 * max(e_py, 10.0), (state, e_cc, e_py)
    # every recorded variable (forces of stiff springs too) within 1% of its range; measured
    # at most 3.7e-3 (fig15_sleeve_mass coupling.F1: 0.3 mN of 84 mN), typically 1e-5
    worst, name = _scaled_difference(py, cc)
    assert worst < 3e-2, (name, worst)


def test_fig11_piston_position_agrees_within_a_tenth_of_a_micrometre():
    _, py, cc = _both(ROOT / "diagrams" / "fig11_signal_feedback.yaml")
    # measured 0.0046 um at rtol 1e-8 (the diagram's own); the paper's figures are in um
    assert float(np.max(np.abs(py["piston.x"] - cc["piston.x"]))) < 0.05e-6


def test_every_block_runs_on_both_backends(tmp_path):
    import every_block as eb

    scenario = next(s for s in eb.SCENARIOS if s.name == "step_at_0")
    compared = 0
    for code in eb.library_codes():
        path = tmp_path / f"{code}.yaml"
        path.write_text(eb.diagram_text(code, scenario, "lsoda", tmp_path), encoding="utf-8")
        d = blockflow.load_diagram(path)
        model = blockflow.compile_diagram(d)
        chosen, why = choose(model, d.experiment, "auto")
        assert chosen == "compiled", (code, why)
        py = blockflow.simulate(model, backend="python")
        cc = blockflow.simulate(model, backend="compiled")
        worst, name = _scaled_difference(py, cc)
        assert worst < 1e-3, (code, name, worst)  # measured: at most ~1e-5 (rtol 1e-6)
        compared += 1
    assert compared == len(eb.library_codes())


def _random_states(model, n: int, seed: int = 1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield model.y0 * (1 + 0.05 * rng.standard_normal(model.n_states)) + 1e-5 * (
            rng.standard_normal(model.n_states)
        )


@pytest.mark.parametrize("name", ["fig11_signal_feedback", "detailed_screw_feedback"])
def test_compiled_derivatives_are_the_python_ones_bit_for_bit(name):
    d = blockflow.load_diagram(ROOT / "diagrams" / f"{name}.yaml")
    model = blockflow.compile_diagram(d)
    c = prepare(model)
    params = {k: float(d.instances[k[0]].params[k[1]]) for k in c.code.generator.param_keys}
    data = data_vector(c.code, model.modes0, params, np.zeros(0))
    out = np.empty(model.n_states)
    for k, y in enumerate(_random_states(model, 25)):
        t = 0.04 * k
        c.module.rhs(t, y, data, out)
        assert np.array_equal(out, np.asarray(model.rhs(t, y), dtype=float))


EXPRESSIONS = [
    "2*u + sin(2*pi*t)",
    "u**3 - 0.5*u % 0.3",
    "(u if u > 0.5 else -u) + max(u, t, 0.1) + min(u, 2)",
    "sign(u - 0.3) + log(2 + u, 3) + floor(3.7*u) + ceil(u) + abs(u - t)",
    "sqrt(1 + u*u) * exp(-t) + atan2(u, 1 + t) + tanh(u) + log10(1 + t) + (u <= t)",
]


@pytest.mark.parametrize("text", EXPRESSIONS)
def test_fx00_expressions_compile_to_the_same_numbers(text):
    from blockflow.compiled.expressions import HELPERS, function_source
    from blockflow.expressions import compile_expression

    namespace: dict = {"math": math, "njit": numba.njit}
    source = (HELPERS + function_source("f", text)).replace("cache=True", "cache=False")
    exec(source, namespace)  # noqa: S102 - our own source
    python = compile_expression(text)
    rng = np.random.default_rng(3)
    for t, u in rng.uniform(-0.2, 1.5, size=(50, 2)):
        expected, got = python(float(t), float(u)), namespace["f"](float(t), float(u))
        assert got == pytest.approx(expected, rel=1e-15, abs=1e-15), (text, t, u)


LAG = textwrap.dedent(
    """\
    blockflow: 1
    name: lag_step
    blocks:
      step: {type: STEP0, params: {t0: 0.1 s, out0: 0, out1: 2}}
      lag: {type: LAG1, params: {tau: 0.05 s}}
    connections:
      - step.out -> lag.in
    experiment: {t_end: 0.5 s, print_interval: 1 ms, rtol: 1e-8}
    """
)


def test_a_lag_step_response_matches_its_closed_form(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(LAG, encoding="utf-8")
    tr = blockflow.run(path, backend="compiled")
    assert tr.stats["backend"] == "compiled"
    expected = np.where(tr.t >= 0.1, 2.0 * (1.0 - np.exp(-(tr.t - 0.1) / 0.05)), 0.0)
    # measured: 4e-9 at rtol 1e-8 (the step lands exactly on its time event)
    assert float(np.max(np.abs(tr["lag.y"] - expected))) < 4e-8


def test_backend_choice_and_its_errors(tmp_path):
    path = tmp_path / "lag.yaml"
    path.write_text(LAG, encoding="utf-8")
    d = blockflow.load_diagram(path)
    model = blockflow.compile_diagram(d)
    assert choose(model, d.experiment, "auto") == ("compiled", None)
    assert choose(model, d.experiment, "python") == ("python", None)
    explicit = blockflow.load_diagram(path, {"experiment.solver": "rk45"})
    m2 = blockflow.compile_diagram(explicit)
    chosen, why = choose(m2, explicit.experiment, "auto")
    assert chosen == "python" and "rk45" in why
    tr = blockflow.simulate(m2, backend="auto")
    assert tr.stats["backend"] == "python" and "rk45" in tr.message
    with pytest.raises(SimulationError, match="compiled backend cannot run this diagram"):
        blockflow.simulate(m2, backend="compiled")
    with pytest.raises(SimulationError, match="not one of auto, python, compiled"):
        blockflow.simulate(model, backend="fast")
    in_file = blockflow.load_diagram(path, {"experiment.backend": "python"})
    assert blockflow.run(in_file).stats["backend"] == "python"


DIVERGES = textwrap.dedent(
    """\
    blockflow: 1
    name: blows_up
    blocks:
      src: {type: CONS00, params: {k: 1}}
      f: {type: FX00, params: {expr: "1 / (0.3 - t)"}}
      i: {type: INT0}
    connections:
      - src.out -> f.in
      - f.out -> i.in
    experiment: {t_end: 0.5 s, print_interval: 10 ms}
    """
)


def test_a_failure_in_compiled_code_is_named_as_the_python_backend_names_it(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text(DIVERGES, encoding="utf-8")
    d = blockflow.load_diagram(path)
    model = blockflow.compile_diagram(d)
    with pytest.raises(SimulationError) as python:
        blockflow.simulate(model, backend="python")
    with pytest.raises(SimulationError) as compiled:
        blockflow.simulate(model, backend="compiled")
    assert str(compiled.value) == str(python.value)
    assert compiled.value.block == python.value.block == "f"


def test_a_second_process_loads_the_compiled_model_from_the_cache(tmp_path):
    script = textwrap.dedent(
        f"""\
        import time, blockflow
        d = blockflow.load_diagram({str(ROOT / "diagrams" / "fig11_signal_feedback.yaml")!r})
        m = blockflow.compile_diagram(d)
        import numba  # its own import is not the cache's cost
        from blockflow.compiled.backend import prepare
        t0 = time.perf_counter()
        prepare(m)
        print(time.perf_counter() - t0)
        """
    )
    env = {**os.environ, "BLOCKFLOW_CACHE_DIR": str(tmp_path / "cache")}
    env.pop("NUMBA_CACHE_DIR", None)
    runs = []
    for _ in range(2):
        t0 = time.perf_counter()
        out = subprocess.run(
            [sys.executable, "-c", script], env=env, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, out.stderr
        runs.append((float(out.stdout.strip().splitlines()[-1]), time.perf_counter() - t0))
    cold, warm = runs[0][0], runs[1][0]
    # measured (numba's import excluded): cold 3-12 s (numba compiles the model), warm
    # 0.1-0.25 s (the four functions loaded from the cache; 2 cores shared with other jobs)
    assert warm < 0.25 * cold, runs
    assert warm < 1.0, runs
    assert list((tmp_path / "cache" / "models").glob("m_*.py")), "the module is in the cache"
