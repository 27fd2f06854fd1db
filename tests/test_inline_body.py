"""Whole block functions written into the Python backend's code (blockflow/inline_body.py).

The reference is always the function itself, called: the inlined statements must give the same
floats, bit for bit, on every branch; the parameter tests a run's constants decide are gone."""

from __future__ import annotations

import ast
import math
import re
from pathlib import Path

import numpy as np
import pytest
from blockflow.libraries.hydraulic._jack import stop_force
from blockflow.libraries.hydraulic._orifice import orifice_flow

import blockflow
import blockflow.registry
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


def constant_calls(x):
    """Pure calls of literals (``math``'s, ``abs``, an item of a tuple of numbers) beside
    calls of a variable."""
    return (x * math.sqrt(2.0 / 850.0) + SIGNS[int(2.0)][1] * math.log(x) + abs(-2.5),)


def raising_call(x):
    return (x + math.sqrt(-1.0),)


SIGNS = ((1.0, 1.0), (1.0, -1.0), (-1.0, 1.0))


def test_pure_calls_of_literals_are_computed_once_and_give_the_called_values():
    for x in (0.3, 2.0, 1e5):
        (got,), text = run_inlined(constant_calls, [Arg("x")], 1, {"x": x})
        assert got == constant_calls(x)[0]  # bit for bit
        assert repr(math.sqrt(2.0 / 850.0)) in text and "2.5" in text and "SIGNS" not in text
        assert "sqrt(" not in text and "abs(" not in text and "log(x)" in text
    # a call that raises is kept: it raises when it runs, as the function does
    stmts = BodyInliner({}, {"x"}).block_call(raising_call, [Arg("x")], [(0, "out0")], "b")
    assert "sqrt(-1.0)" in "\n".join(source_lines(stmts))
    with pytest.raises(ValueError, match="math domain error"):
        run_inlined(raising_call, [Arg("x")], 1, {"x": 1.0})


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
    # the constant calls are literals: sqrt(2 / rho), sin(0) of the level piston, JUN3M's signs
    assert "sqrt(2.0 / 850.0)" not in rhs and "sin(" not in rhs and "SIGNS" not in rhs
    for node in ast.walk(ast.parse(rhs)):
        if isinstance(node, ast.If | ast.IfExp):
            assert not isinstance(node.test, ast.Constant), ast.unparse(node.test)
    plain = blockflow.compile_diagram(blockflow.load_diagram(FIG11), inline=False)
    rng = np.random.default_rng(3)
    for _ in range(20):
        y = model.y0 + rng.normal(size=4) * np.array([1e-3, 2e6, 1e-2, 1e-2])
        assert model.rhs(0.3, y) == plain.rhs(0.3, y)


# ---- every shipped diagram and every block: inlined == called, bit for bit ---------------------

ROOT = Path(__file__).resolve().parents[1]
DIAGRAMS = sorted(
    p for p in (ROOT / "diagrams").rglob("*.yaml") if not p.name.endswith(".sweep.yaml")
)


def _outcome(fn, *args):
    """What a model function gives: its floats (NaN equal to NaN), or the exception's type
    (a non-finite derivative is diagnosed the same way on both sides)."""
    try:
        return np.asarray(fn(*args), dtype=float)
    except Exception as exc:  # noqa: BLE001 - compared, not hidden
        return type(exc)


def _same(a, b) -> bool:
    if isinstance(a, type) or isinstance(b, type):
        return a is b
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def _mismatches(fast, plain, seed: int, n: int = 12) -> list[str]:
    """``rhs``, ``record`` and ``zero_crossings`` of the two models at ``n`` random states,
    times and (where the model has modes) mode values 0..4: every state moved by up to its
    magnitude and its nominal (stops, overlaps and flow reversals are crossed)."""
    rng = np.random.default_rng(seed)
    nominal = np.array([s.nominal for s in fast.states for _ in range(s.size)])
    bad = []
    for k in range(n):
        y = fast.y0 * (1 + rng.uniform(-1, 1, fast.n_states)) + nominal * rng.uniform(
            -1, 1, fast.n_states
        )
        t = float(rng.uniform(0.0, 1.0))
        if fast.modes and k % 2:
            values = rng.integers(0, 5, len(fast.modes)).astype(float).tolist()
            fast.modes[:] = plain.modes[:] = values
        pairs = [
            ("rhs", fast.rhs, plain.rhs, (t, y)),
            ("record", fast.record, plain.record, (t, y.tolist())),
        ]
        if fast.zero_crossings is not None:
            pairs.append(("zero_crossings", fast.zero_crossings, plain.zero_crossings, (t, y)))
        for name, f, g, args in pairs:
            a, b = _outcome(f, *args), _outcome(g, *args)
            if not _same(a, b):
                bad.append(f"{name} at t = {t}, y = {y.tolist()}, modes {fast.modes}: {a} != {b}")
    return bad


@pytest.mark.parametrize("path", DIAGRAMS, ids=[str(p.relative_to(ROOT)) for p in DIAGRAMS])
def test_every_shipped_diagram_gives_the_called_values_with_bodies_written_out(path):
    d = blockflow.load_diagram(path)
    fast = blockflow.compile_diagram(d)
    plain = blockflow.compile_diagram(blockflow.load_diagram(path), inline=False)
    assert not _mismatches(fast, plain, seed=11)


def _choice_variants(cls) -> list[dict[str, str]]:
    """The defaults, then each choice parameter at each of its other values in turn (the
    choices are what the inliner folds)."""
    out: list[dict[str, str]] = [{}]
    for p in cls.params:
        if p.kind == "choice":
            out += [{f"ut.{p.name}": c} for c in p.choices if c != p.default]
    return out


def test_every_block_gives_the_called_values_with_bodies_written_out(tmp_path):
    """Every registered block in the every-block tier's diagram (driven by steps), at its
    defaults and at every value of each choice parameter: the Python backend's code with the
    block functions written out and their constant tests folded gives what calling them gives,
    bit for bit.  Measured: 57 blocks, 93 variants, 63 of them with the block's body written
    out (the rest are single expressions, aliases or functions that are called)."""
    import every_block as eb

    scenario = next(s for s in eb.SCENARIOS if s.name == "step_at_0")
    bad, variants, inlined = [], 0, 0
    for code in eb.library_codes():
        path = tmp_path / f"{code}.yaml"
        path.write_text(eb.diagram_text(code, scenario, "lsoda", tmp_path), encoding="utf-8")
        cls = blockflow.registry.block_type(code)
        for over in _choice_variants(cls):
            fast = blockflow.compile_diagram(blockflow.load_diagram(path, over))
            plain = blockflow.compile_diagram(blockflow.load_diagram(path, over), inline=False)
            inlined += "# ut: " in fast.source
            bad += [f"{code} {over}: {m}" for m in _mismatches(fast, plain, seed=len(bad))]
            variants += 1
    print(
        f"{len(eb.library_codes())} blocks, {variants} variants, {inlined} with a body written out"
    )
    assert not bad, "\n".join(bad[:10])
