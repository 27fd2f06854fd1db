"""The compiled integrator's Jacobian by the chain rule (``blockflow/compiled/chain_jac.py``).

* A linear hub of 6 stiff spokes (time constants 0.1 s .. 1 us) whose derivative sums the
  spokes' flows: RODAS4 with the chain (2 groups) ends at the matrix exponential's solution
  within the tolerance, like the plain grouped Jacobian (7 groups), with fewer rhs calls; a
  chain whose groups share a row is refused as bad input.
* The bank of 4 cylinders on the compiled backend: with the chain (written into the model's
  rhs, ``NumbaGenerator``) the trace is the plain Jacobian's (same steps, the same time grid)
  far within the tolerance, in fewer rhs calls.
"""

from __future__ import annotations

import numpy as np
import pytest

numba = pytest.importorskip("numba")

from scipy.linalg import expm  # noqa: E402
from scipy.sparse import csc_matrix  # noqa: E402
from test_sparsity import bank  # noqa: E402

from blockflow import chain  # noqa: E402
from blockflow.compiled import backend  # noqa: E402
from blockflow.compiled import rosenbrock as rb  # noqa: E402
from blockflow.sparsity import column_groups  # noqa: E402

SPOKES = 6
RATES = 10.0 ** np.arange(1, SPOKES + 1)  # 10 .. 1e6 1/s
LEAK, GAIN = 1.0, 3.0


@numba.njit(rb.RHS_SIG)
def hub_rhs(t, y, m, d):
    """y[0] the hub, y[1:] the spokes; m = [flag, u, v_1 .. v_6] (the chain's slots)."""
    u = 0.0
    for j in range(1, y.shape[0]):
        v = GAIN * (y[j] - y[0])  # a spoke's flow into the hub
        if m[0] != 0.0:
            m[1 + j] = v
        u += v
    if m[0] == 1.0:
        u = m[1]
    d[0] = -LEAK * y[0] + u
    for j in range(1, y.shape[0]):
        d[j] = -RATES[j - 1] * (y[j] - y[0])


@numba.njit(rb.REC_SIG)
def rec_none(t, y, m, row):
    return


@numba.njit(rb.ZC_SIG)
def zc_none(t, y, m, g):
    return


@numba.njit(rb.EVT_SIG)
def evt_none(t, kind, index, y, m):
    return


def hub_matrix() -> np.ndarray:
    n = SPOKES + 1
    a = np.zeros((n, n))
    a[0, 0] = -LEAK - GAIN * SPOKES
    a[0, 1:] = GAIN
    for j in range(1, n):
        a[j, j], a[j, 0] = -RATES[j - 1], RATES[j - 1]
    return a


def hub_chain():
    """Augmented pattern: rows f_0..f_6, v_1..v_6; columns x_0..x_6, u."""
    n = SPOKES + 1
    aug = np.zeros((n + SPOKES, n + 1), dtype=bool)
    aug[:n, :n] = hub_matrix() != 0
    aug[0, 1:n] = False  # the hub's row reads the spokes through u only
    aug[0, n] = True
    for d in range(SPOKES):
        aug[n + d, 0] = aug[n + d, 1 + d] = True
    a = csc_matrix(aug)
    a.sort_indices()
    groups = column_groups(a)
    owner = np.zeros(SPOKES, np.int64)
    return groups, a.indptr, a.indices, owner, np.array([0, 1, 2])


def hub_run(use_chain: bool, chain_args=None):
    y0 = np.concatenate(([1.0], np.linspace(-1.0, 1.0, SPOKES)))
    plain = hub_matrix() != 0
    return rb.solve(
        hub_rhs, rec_none, zc_none, evt_none, 0.0, 0.5, y0,
        modes=np.zeros(2 + SPOKES), rtol=1e-8, atol=1e-10,
        jac_pattern=plain, groups=column_groups(csc_matrix(plain)),
        chain=(chain_args or hub_chain()) if use_chain else None,
    )  # fmt: skip


def test_hub_with_the_chain_ends_at_the_exact_solution():
    """Measured: chain 2 groups, plain 7; error at t = 0.5 s against expm 6.9e-10 for both
    (tolerance 5e-9; rtol 1e-8, atol 1e-10), the same 366 steps; rhs calls per step 12.0 vs
    21.0 (per Jacobian 1 + 2 x 2 against 2 x 7)."""
    groups = hub_chain()[0]
    assert groups.max() + 1 == 2
    y0 = np.concatenate(([1.0], np.linspace(-1.0, 1.0, SPOKES)))
    exact = expm(hub_matrix() * 0.5) @ y0
    runs = {c: hub_run(c) for c in (True, False)}
    for c, r in runs.items():
        assert r["status"] == rb.OK, r["message"]
        err = float(np.max(np.abs(r["y"][-1] - exact)))
        print(f"chain={c}: error {err:.2e}, stats {r['stats']}")
        assert err < 5e-9
    with_chain, plain = runs[True]["stats"], runs[False]["stats"]
    assert with_chain["steps"] == plain["steps"]
    per_step = {c: r["stats"]["rhs_evaluations"] / r["stats"]["jacobians"] for c, r in runs.items()}
    assert per_step[True] < per_step[False] - 8  # 2 x 7 columns against 1 + 2 x 2


def test_a_chain_whose_groups_share_a_row_is_bad_input():
    groups, indptr, indices, owner, slots = hub_chain()
    merged = np.zeros_like(groups)  # the hub's column with the spokes': rows f_j shared
    r = hub_run(True, (merged, indptr, indices, owner, slots))
    assert r["status"] == rb.BAD_INPUT
    assert "chain" in r["message"]
    r = hub_run(True, (groups, indptr, indices, owner, np.array([0, 1, 99])))  # v outside M
    assert r["status"] == rb.BAD_INPUT


def test_compiled_bank_with_the_chain_gives_the_plain_jacobians_trace(monkeypatch):
    """The bank of 4, 0.3 s, rtol 1e-8: measured the same 1009 steps and time grid, pistons
    6.9e-13 m apart, the line 1.4e-3 Pa (of 9 MPa); rhs calls 18708 vs 41915."""
    traces = {}
    for use in (True, False):
        monkeypatch.setattr(chain, "MIN_GAIN", 2.0 if use else 1e9)
        model = bank(4, t_end="0.3")
        assert (model.n_states >= backend.STRUCTURED_MIN_STATES) and (
            (chain.find_chain(model) is not None) == use
        )
        traces[use] = backend._simulate_compiled(model, model.diagram.experiment)
    a, b = traces[True], traces[False]
    assert a.stats["steps"] == b.stats["steps"] and np.array_equal(a.t, b.t)
    for k in range(1, 5):
        assert np.max(np.abs(a[f"c{k}_piston.x"] - b[f"c{k}_piston.x"])) < 1e-11
    assert np.max(np.abs(a["line.p"] - b["line.p"])) < 0.02
    assert a.stats["rhs_evaluations"] < 0.6 * b.stats["rhs_evaluations"]
