"""Whole block functions written into the Python backend's code (blockflow/inline_body.py).

The reference is always the function itself, called: the inlined statements must give the same
floats, bit for bit, on every branch; the parameter tests a run's constants decide are gone."""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest
from blockflow.libraries.hydraulic._jack import stop_force
from blockflow.libraries.hydraulic._orifice import orifice_flow

import blockflow
from blockflow.inline_body import Arg, BodyInliner, body_of, source_lines


def stop_block(x, v, stroke, k, c):
    """A block-like function (a tuple of outputs) that calls the helper under test."""
    return (stop_force(x, v, stroke, k, c),)


def orifice_block(area, dp, cq, rho, regime, dp_tr, nu, d_h, lam):
    q = orifice_flow(area, dp, cq, rho, regime, dp_tr, nu, d_h, lam)
    return (q,)


FIG11 = Path(__file__).resolve().parents[1] / "diagrams" / "fig11_signal_feedback.yaml"


def run_inlined(fn, args: list[Arg], n_out: int, env: dict) -> tuple:
    """Inline ``fn(*args)`` into a small function of the names in ``env`` and run it."""
    namespace: dict = {}
    inliner = BodyInliner(namespace, set(env))
    targets = [(k, f"out{k}") for k in range(n_out)]
    stmts = inliner.block_call(fn, args, targets, "b")
    assert stmts is not None, f"{fn.__name__} was not inlined"
    params = ", ".join(env)
    outs = ", ".join(name for _, name in targets)
    text = "\n".join([f"def f({params}):", *source_lines(stmts), f"    return ({outs},)"])
    exec(compile(text, "<test>", "exec"), namespace)  # noqa: S102 - the code under test
    return namespace["f"](*env.values()), text


def test_early_returns_become_branches_and_give_the_called_values():
    """``stop_force`` returns from inside two ifs: every path of the inlined body gives what
    the call gives, and the push-only contact law (-k x - c v below 0, 0 between the stops)."""
    k, c, stroke = 1e9, 1e5, 0.22
    for x, v in [(-1e-4, 0.1), (-1e-4, -3.0), (0.1, 0.5), (0.2201, -0.2), (0.2201, 0.3)]:
        args = [Arg("x"), Arg("v"), Arg(repr(stroke), stroke), Arg(repr(k), k), Arg(repr(c), c)]
        (got,), text = run_inlined(stop_block, args, 1, {"x": x, "v": v})
        assert got == stop_force(x, v, stroke, k, c)  # bit for bit
        body = text.splitlines()[1:-1]
        assert not any("return" in line or "stop_force(" in line for line in body)
    assert run_inlined(stop_block, args, 1, {"x": -1e-4, "v": 0.1})[0][0] == (
        pytest.approx(k * 1e-4 - c * 0.1, rel=1e-15)
    )


def test_constant_parameter_tests_keep_only_the_branch_taken():
    """``orifice_flow`` with ``regime`` a literal: the cubic branch alone is written (no tanh,
    no test of the regime), and it matches the closed form Cq A sqrt(2 dp / rho)."""
    values = [1e-6, 4e5, 0.7, 850.0, 0.0, 1e4, 4e-5, 1e-3, 100.0]
    args = [Arg("area"), Arg("dp")] + [Arg(repr(v), v) for v in values[2:]]
    (q,), text = run_inlined(orifice_block, args, 1, {"area": 1e-6, "dp": 4e5})
    assert "tanh" not in text and "0.0 == 0.0" not in text
    assert q == orifice_flow(*values)
    assert q == pytest.approx(0.7 * 1e-6 * np.sqrt(2 * 4e5 / 850.0), rel=1e-15)
    # the flow-number regime: the other branch, tanh and all
    values[4] = 1.0
    args = [Arg("area"), Arg("dp")] + [Arg(repr(v), v) for v in values[2:]]
    (q1,), text = run_inlined(orifice_block, args, 1, {"area": 1e-6, "dp": 4e5})
    assert "tanh" in text and q1 == orifice_flow(*values)


def test_functions_the_inliner_cannot_write_out_are_called():
    def with_loop(x):
        s = 0.0
        for k in range(3):
            s += k * x
        return (s,)

    def raising(x):
        if x < 0.0:
            raise ValueError("negative")
        return (x,)

    def returns_inside_without_else(x):
        if x > 0.0:
            if x > 1.0:
                return (1.0,)
        return (x,)

    for fn in (with_loop, raising, returns_inside_without_else):
        assert body_of(fn) is None, fn.__name__


def test_fig11_rhs_has_no_block_calls_and_no_constant_tests():
    """fig11's rhs on the Python backend: every block's function is written out (no
    ``outputs_<block>(`` call is left), the spool lands' regime/area-model/flow-force tests are
    folded, and the derivatives are the ones calling every block gives (bit for bit)."""
    model = blockflow.compile_diagram(blockflow.load_diagram(FIG11))
    rhs = next(f for f in model.source.split("\n\n") if f.startswith("def rhs("))
    assert not re.search(r"\b(outputs|derivatives)_\w+\(", rhs)
    assert "laminar_annulus(" not in rhs and "flow_force" not in rhs
    for node in ast.walk(ast.parse(rhs)):
        if isinstance(node, ast.If | ast.IfExp):
            assert not isinstance(node.test, ast.Constant), ast.unparse(node.test)
    plain = blockflow.compile_diagram(blockflow.load_diagram(FIG11), inline=False)
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = model.y0 + rng.normal(size=4) * np.array([1e-3, 2e6, 1e-2, 1e-2])
        assert model.rhs(0.3, y) == plain.rhs(0.3, y)
