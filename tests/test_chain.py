"""The Jacobian by the chain rule through summed inputs (``blockflow/chain.py``), issue 10.

* The bank of N cylinders on one supply (``diagrams/families/cylinder_bank.py``): the supply
  line's two summed inputs (its flows, its cylinders' swept volumes) become variables of their
  own, and the augmented pattern needs 4 groups for every N >= 3 (the plain pattern: 3 N + 1,
  the supply row holding every state but the N valve drive lags).
* The assembled Jacobian against central differences of the plain ``rhs``, column by column,
  at random states: they agree to forward-difference accuracy, entry by entry against its
  row's largest entry, and nothing falls outside the plain pattern.
* ``rhs_split`` with the inputs not held is ``rhs`` bit for bit; with them held at their sums it
  gives the same derivatives and the drivers' values.
* BDF with the chain's ``jac`` gives the trace of BDF with ``jac_sparsity`` (scipy's grouped
  columns) far within the tolerance, with fewer rhs evaluations.
* LSODA (odeint) with the chain's matrix as ``Dfun`` (dense: ODEPACK's LU is dense or banded,
  and the supply row is dense) gives the trace of LSODA's own finite differences, as close to
  a reference at rtol 1e-11, in fewer rhs evaluations; the dense assembly is the sparse one's.
* Small models (fig11, the bank of 2) have no chain: their runs are unchanged.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from test_sparsity import bank, central_sides, nominals  # the bank, central differences

from blockflow import chain, integrators, solve
from blockflow.chain import ChainJacobian, find_chain, split_rhs
from blockflow.diagram import load_diagram
from blockflow.model import compile_diagram
from blockflow.sparsity import cached_pattern, column_groups

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bank4():
    return bank(4)


def central_jacobian(model, t: float, y: np.ndarray) -> np.ndarray:
    up, down, h = central_sides(model, t, y)
    return (up - down) / (2 * h)


def test_the_bank_splits_the_supply_inputs_into_four_groups_for_every_n():
    """Measured: groups 4 for N = 3, 4, 8, 16 (plain: 10, 13, 25, 49 = 3 N + 1: XVLC01's x
    is an alias of u, so the drive lags reach only their own rows); the drivers are the pump,
    the relief valve and 3 flows per cylinder, and one swept volume per cylinder."""
    for n in (3, 4, 8, 16):
        model = bank(n)
        c = find_chain(model)
        assert c is not None
        assert c.inputs == (("line", "q"), ("line", "Vb"))
        assert len(c.drivers) == 2 + 3 * n + n
        assert c.n_groups == 4
        plain = int(column_groups(cached_pattern(model)).max()) + 1
        assert c.plain_groups == plain == 3 * n + 1 == model.n_states - n
        a = c.pattern.toarray()
        for g in range(c.n_groups):  # structurally orthogonal in the augmented pattern
            assert a[:, c.groups == g].sum(axis=1).max() <= 1


def forward_jacobian(model, t: float, y: np.ndarray, scale: np.ndarray) -> np.ndarray:
    """Plain forward differences of ``rhs``, column by column, with the chain's steps."""
    f0 = np.asarray(model.rhs(t, y))
    out = np.zeros((len(y), len(y)))
    for j in range(len(y)):
        up = y.copy()
        up[j] += np.sqrt(np.finfo(float).eps) * max(abs(y[j]), scale[j])
        out[:, j] = (np.asarray(model.rhs(t, up)) - f0) / (up[j] - y[j])
    return out


def test_chain_jacobian_is_the_finite_difference_jacobian(bank4):
    """At 3 random states and times, the deviation over the row's largest entry: from central
    differences measured 5.4e-7 (tolerance 5e-6), as much as plain forward differences of
    ``rhs`` column by column with the same steps deviate (their truncation error); from
    those forward differences measured 3.5e-8 (tolerance 3e-7).  The chain's entries lie
    inside the plain pattern; one base evaluation and one per group per Jacobian."""
    rng = np.random.default_rng(7)
    scale = nominals(bank4)
    pattern = cached_pattern(bank4).toarray()
    jac = ChainJacobian(bank4, find_chain(bank4), scale)
    central = forward = 0.0
    for t in (0.0, 0.3, 1.2):
        y = bank4.y0 + scale * rng.uniform(-0.3, 0.3, len(scale))
        got = jac(t, y).toarray()
        ref = central_jacobian(bank4, t, y)
        assert not np.any(got[~pattern])
        rows = np.abs(ref).max(axis=1, keepdims=True)
        central = max(central, float(np.max(np.abs(got - ref) / rows)))
        plain = forward_jacobian(bank4, t, y, scale)
        forward = max(forward, float(np.max(np.abs(got - plain) / rows)))
    print(f"deviation: from central {central:.2e}, from forward differences {forward:.2e}")
    assert central < 5e-6
    assert forward < 3e-7
    assert jac.calls[0] == 3 * (1 + 4)


def test_split_rhs_is_rhs_with_the_inputs_as_arguments(bank4):
    c = find_chain(bank4)
    fn = split_rhs(bank4, c)
    y = bank4.y0 * 1.01
    v = np.zeros(len(c.drivers))
    plain = fn(0.1, y, None, v)
    assert np.array_equal(plain, np.asarray(bank4.rhs(0.1, y)))  # bit for bit
    u = np.bincount(c.owner, weights=v, minlength=len(c.inputs))
    held = fn(0.1, y, u, None)
    np.testing.assert_allclose(held, plain, rtol=1e-12, atol=1e-12 * np.abs(plain).max())
    moved = fn(0.1, y, u + np.array([1e-6, 0.0]), None)  # one more m^3/s into the line
    line = next(s.start for s in bank4.states if s.block == "line")
    assert np.flatnonzero(moved != held).tolist() == [line]


def test_bdf_with_the_chain_gives_the_jac_sparsity_trace(bank4, monkeypatch):
    """The bank of 4 over 0.15 s, BDF rtol 1e-8: measured on the same time grid, pistons
    8.1e-12 m apart, the line 0.16 Pa (of 9 MPa); rhs evaluations 4420 vs 5301."""
    exp = dataclasses.replace(bank4.diagram.experiment, solver="bdf", t_end=0.15)
    opts = integrators.jacobian_options(bank4, "bdf", nominals(bank4))
    assert isinstance(opts["jac"], ChainJacobian)
    with_chain = solve.simulate_python(bank4, exp)
    monkeypatch.setattr(chain, "MIN_GAIN", 1e9)
    bank4.__dict__.pop("_blockflow_chain", None)
    bank4.__dict__.pop("_blockflow_chain_jac", None)
    assert "jac_sparsity" in integrators.jacobian_options(bank4, "bdf", nominals(bank4))
    plain = solve.simulate_python(bank4, exp)
    bank4.__dict__.pop("_blockflow_chain", None)
    assert np.array_equal(with_chain.t, plain.t)
    for k in range(1, 5):
        name = f"c{k}_piston.x"
        assert np.max(np.abs(with_chain[name] - plain[name])) < 1e-10  # of 3 mm
    assert np.max(np.abs(with_chain["line.p"] - plain["line.p"])) < 2.0  # Pa, of 9 MPa
    assert with_chain.stats["rhs_evaluations"] < plain.stats["rhs_evaluations"]


def test_dense_assembly_is_the_sparse_one(bank4):
    """Measured: equal to the last bit at 3 random states (tolerance 1e-14 of the row's
    largest entry); the dense copy keeps its own call count."""
    rng = np.random.default_rng(3)
    scale = nominals(bank4)
    jac = ChainJacobian(bank4, find_chain(bank4), scale)
    dense = jac.as_dense()
    for t in (0.0, 0.4, 1.1):
        y = bank4.y0 + scale * rng.uniform(-0.3, 0.3, len(scale))
        a, b = jac(t, y).toarray(), dense(t, y)
        assert isinstance(b, np.ndarray)
        rows = np.abs(a).max(axis=1, keepdims=True)
        assert np.max(np.abs(a - b) / rows) < 1e-14
    assert jac.calls[0] == dense.calls[0] == 3 * (1 + 4)  # the base point and 4 groups


def test_lsoda_with_the_chain_gives_its_own_jacobians_trace(monkeypatch):
    """The bank of 4 over 0.3 s, odeint's LSODA at fig11's rtol 1e-8: with the chain's Dfun
    measured on the same grid, pistons 1.3e-11 m from LSODA's own Jacobian's trace and 1.0e-11 m
    from an rtol 1e-11 run (as far as that trace is), the line 0.19 Pa apart; rhs evaluations
    (the chain's included) 6170 vs 7122."""
    runs = {}
    for use in (True, False, "reference"):
        monkeypatch.setattr(chain, "MIN_GAIN", 2.0 if use is True else 1e9)
        model = bank(4, t_end="0.3")
        exp = model.diagram.experiment
        assert exp.solver == "lsoda" and model.zero_crossings is None  # odeint's path
        opts = integrators.jacobian_options(model, "lsoda", nominals(model))
        assert (use is True) == isinstance(opts.get("jac"), ChainJacobian)
        if use == "reference":
            exp = dataclasses.replace(exp, rtol=1e-11)
        runs[use] = solve.simulate_python(model, exp)
    a, b, ref = runs[True], runs[False], runs["reference"]
    assert np.array_equal(a.t, b.t) and np.array_equal(a.t, ref.t)
    for k in range(1, 5):
        name = f"c{k}_piston.x"
        assert np.max(np.abs(a[name] - b[name])) < 1e-10  # of 1.2 mm
        assert np.max(np.abs(a[name] - ref[name])) < 1e-10
    assert np.max(np.abs(a["line.p"] - b["line.p"])) < 2.0  # Pa, of 9 MPa
    assert a.stats["rhs_evaluations"] < 0.95 * b.stats["rhs_evaluations"]


def test_small_models_have_no_chain():
    fig11 = compile_diagram(load_diagram(ROOT / "diagrams" / "fig11_signal_feedback.yaml"))
    assert find_chain(fig11) is None
    assert find_chain(bank(2)) is None  # 9 states: 2 cylinders' flows are not wide
    for solver in ("bdf", "radau", "lsoda"):
        assert integrators.jacobian_options(fig11, solver, nominals(fig11)) == {}
