"""The Jacobian through summed inputs: a row that sums many subsystems, by the chain rule.

A state whose derivative reads an input summed from many drivers (a supply line's volume fed by
the flows of N cylinders) has a dense row in the Jacobian, so no two columns can share a
finite-difference group (``sparsity.column_groups``): every Jacobian costs one rhs evaluation
per state, each O(N), and the solve grows as N^2.  Written with the summed input ``u_k`` as a
variable of its own,

    f(x) = F(x, u(x)),   u_k(x) = sum over the drivers d of u_k of v_d(x),

the chain rule gives ``J = F_x + F_u S V_x`` (``S``: which driver sums into which input).  The
columns of ``F_x`` and ``V_x`` (each driver depends on its own subsystem's states) and of
``F_u`` (only the rows that read ``u_k``) are sparse: the *augmented* pattern, rows
``(f, v)`` against columns ``(x, u)``, groups into as many groups as one subsystem has states
plus the shared ones (4 for the bank, for every N).  One evaluation of ``F`` per group, with
the group's states and inputs perturbed and the drivers' values returned beside the
derivatives, gives all of ``F_x``, ``F_u`` and ``V_x``: exact to finite-difference accuracy,
nothing assumed about linearity.

Which inputs (``find_chain``): inputs of at least two drivers that together depend on more than
``SPLIT_MIN_COLUMNS`` states, largest first, each kept only if no driver of a kept input
depends on a kept input (then ``V`` is evaluated with the inputs held and is still the true
``v(x)``); the chain is used only when it needs at most ``1 / MIN_GAIN`` of the plain
pattern's groups.  Models without such an input (every shipped diagram: at most 7 states) keep
today's Jacobian, bit for bit.

Both backends: the Python backend's BDF and Radau get ``jac`` (``ChainJacobian``, forward
differences as scipy's own, a sparse matrix), its LSODA the same as an ndarray (``Dfun``), the
compiled integrator the augmented pattern and groups (``blockflow.compiled.chain_jac``), each
with the model's rhs in a form that holds the inputs and returns the drivers
(``SplitGenerator`` here; ``NumbaGenerator`` there).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.sparse import csc_matrix, csr_matrix

from .codegen import Generator
from .sparsity import (
    _boolean,
    _derivative_rows,
    cached_pattern,
    column_groups,
    output_columns,
)

VarRef = tuple[str, str]

#: an input is a candidate when its drivers depend on more states than this (a narrower row
#: costs no more groups than a subsystem's own)
SPLIT_MIN_COLUMNS = 8
#: the chain is used only when it needs at most 1 / MIN_GAIN of the plain pattern's groups
MIN_GAIN = 2.0
#: attribute of a Model under which its chain (or None) is kept
_CACHE_ATTR = "_blockflow_chain"


@dataclass(frozen=True)
class Chain:
    """The summed inputs taken as variables, and the augmented Jacobian's structure."""

    inputs: tuple[VarRef, ...]  # u_k, k = 0 .. m-1
    drivers: tuple[VarRef, ...]  # v_d, d = 0 .. p-1: input by input, each one's in order
    owner: np.ndarray  # int64[p]: the k that v_d sums into
    #: boolean (n + p) x (n + m), CSC with sorted rows: rows f then v, columns x then u
    pattern: csc_matrix
    groups: np.ndarray  # int64[n + m], structurally orthogonal in ``pattern``
    plain_groups: int  # the groups the plain pattern needs

    @property
    def n_groups(self) -> int:
        return int(self.groups.max()) + 1 if self.groups.size else 0


def find_chain(model: Any) -> Chain | None:
    """The model's chain (computed once per Model), or None where it would not pay."""
    if _CACHE_ATTR not in model.__dict__:
        setattr(model, _CACHE_ATTR, _find_chain(model))
    return model.__dict__[_CACHE_ATTR]


def _find_chain(model: Any) -> Chain | None:
    f = model.flat
    n = model.n_states
    plain = output_columns(model)
    live = {(c.block, o) for c in f.live_calls for o in c.outputs}
    # the blocks whose derivatives have a wide row: every summed input they read is a
    # candidate (the supply line's flows and its cylinders' swept volumes), and so is any
    # input whose drivers alone are wide
    wide = {
        model.states[_slot(model, r)].block
        for r, cols in _derivative_rows(model, plain)
        if len(cols) > SPLIT_MIN_COLUMNS
    }
    candidates = []
    for key, inp in f.inputs.items():
        if len(inp.drivers) < 2 or not all(d in live for d in inp.drivers):
            continue
        width = len(frozenset().union(*(plain[d] for d in inp.drivers)))
        if width > SPLIT_MIN_COLUMNS or (key[0] in wide and width > 1):
            candidates.append((-width, key))
    split: tuple[VarRef, ...] = ()
    for _, key in sorted(candidates):
        trial = (*split, key)
        deps = output_columns(model, trial)
        if all(c < n for u in trial for d in f.inputs[u].drivers for c in deps[d]):
            split = trial
    if not split:
        return None
    rows = _derivative_rows(model, output_columns(model, split), split)
    read = {c - n for _, cols in rows for c in cols if c >= n}
    split = tuple(u for k, u in enumerate(split) if k in read)  # inputs no derivative reads
    if not split:
        return None
    deps = output_columns(model, split)
    rows = _derivative_rows(model, deps, split)
    drivers = [(k, d) for k, u in enumerate(split) for d in f.inputs[u].drivers]
    rows += [(n + i, sorted(deps[d])) for i, (_, d) in enumerate(drivers)]
    pattern = _boolean(rows, (n + len(drivers), n + len(split)))
    pattern.sort_indices()
    groups = column_groups(pattern)
    plain_groups = int(column_groups(cached_pattern(model)).max()) + 1
    if groups.max() + 1 > plain_groups / MIN_GAIN:
        return None
    owner = np.array([k for k, _ in drivers], dtype=np.int64)
    return Chain(split, tuple(d for _, d in drivers), owner, pattern, groups, plain_groups)


def _slot(model: Any, row: int) -> int:
    """The index in ``model.states`` of the slot holding state ``row``."""
    return next(k for k, s in enumerate(model.states) if s.start <= row < s.start + s.size)


class SplitGenerator(Generator):
    """``rhs_split(t, y, u, v)``: the model's derivatives with the chain's inputs read from
    ``u`` (``u is None``: summed as ``rhs`` does, bit for bit), the drivers' values written
    into ``v`` (unless None)."""

    def __init__(self, flat: Any, chain: Chain, inline: bool = True):
        super().__init__(flat, inline)
        self.chain = chain
        self.split = {u: k for k, u in enumerate(chain.inputs)}

    def _input(self, inp, computed: set[VarRef]) -> str:
        plain = super()._input(inp, computed)
        k = self.split.get((inp.block, inp.name))
        if k is None or not all(d in computed for d in inp.drivers):
            return plain  # partial: read by an output that does not depend on it
        return f"(u[{k}] if u is not None else ({plain}))"

    def rhs_split(self, calls: list) -> str:
        self.namespace["concat"] = np.concatenate
        self.namespace["atleast_1d"] = np.atleast_1d
        lines = ["def rhs_split(t, y, u, v):"] + self._unpack_states()
        body, computed = self._calls(calls)
        derivative_lines, ders = self._derivative_calls(computed)
        lines += body + derivative_lines
        lines.append("    if v is not None:")
        lines.append(f"        v[:] = ({', '.join(self.local[d] for d in self.chain.drivers)},)")
        if self.scalar_states:  # as rhs does: a list is built faster than a concatenation
            self.namespace["array"] = np.array
            lines.append(f"    return array([{', '.join(d for _, d in ders)}])")
        else:
            lines.append(f"    return concat(({', '.join(f'atleast_1d({d})' for _, d in ders)},))")
        return "\n".join(lines)


def split_rhs(model: Any, chain: Chain) -> Any:
    """The Python function ``rhs_split`` of ``model`` (``SplitGenerator``)."""
    gen = SplitGenerator(model.flat, chain)
    source = gen.rhs_split(model.flat.live_calls)
    gen.namespace["M"] = model.modes  # the same list the events update in place
    exec(compile(source, f"<blockflow chain {model.flat.name}>", "exec"), gen.namespace)  # noqa: S102
    return gen.namespace["rhs_split"]


class ChainJacobian:
    """``jac(t, y)`` for scipy's BDF and Radau: forward differences (step ``sqrt(eps)
    max(|y_j|, atol_j / rtol)``; for an input ``sqrt(eps) max(|u_k|, sum |v_d|)``), one
    ``rhs_split`` call per group plus one at ``(t, y)``, assembled by the chain rule into a
    sparse matrix on the plain pattern.  ``calls[0]`` counts the evaluations.  ``dense``: the
    matrix as an ndarray instead (``as_dense``: LSODA's, whose LU is dense or banded)."""

    dense = False

    def __init__(self, model: Any, chain: Chain, threshold: np.ndarray):
        self.model, self.chain = model, chain
        self.fn = split_rhs(model, chain)
        self.n = model.n_states
        self.m, self.p = len(chain.inputs), len(chain.drivers)
        self.threshold = np.asarray(threshold, dtype=float)
        a = chain.pattern
        self.rows = a.indices.astype(np.int64)
        self.cols = np.repeat(np.arange(a.shape[1]), np.diff(a.indptr))
        self.members = [np.flatnonzero(chain.groups == g) for g in range(chain.n_groups)]
        self.entries = [np.flatnonzero(np.isin(self.cols, cols)) for cols in self.members]
        self.sum = csr_matrix(
            (np.ones(self.p), (chain.owner, np.arange(self.p))), shape=(self.m, self.p)
        )
        self.calls = [0]
        # the dense assembly's scatter: F_x entries to J's flat index, V_x rows summed into
        # U = S V_x (m x n), and each F_u entry's row of J gets its value times U's row
        r, c, n = self.rows, self.cols, self.n
        self.fx = np.flatnonzero((r < n) & (c < n))
        self.vx = np.flatnonzero((r >= n) & (c < n))
        self.fu = np.flatnonzero((r < n) & (c >= n))
        self.fx_at = r[self.fx] * n + c[self.fx]
        self.vx_at = chain.owner[r[self.vx] - n] * n + c[self.vx]

    def __call__(self, t: float, y: np.ndarray) -> csc_matrix | np.ndarray:
        n, m, p = self.n, self.m, self.p
        v0 = np.empty(p)
        f0 = self.fn(t, y, None, v0)
        u0 = np.bincount(self.chain.owner, weights=v0, minlength=m)
        scale_u = np.maximum(np.abs(u0), np.bincount(self.chain.owner, np.abs(v0), minlength=m))
        scale = np.concatenate((np.maximum(np.abs(y), self.threshold), scale_u))
        scale[scale == 0.0] = 1.0
        base = np.concatenate((y, u0))
        data = np.empty(self.rows.size)
        v1 = np.empty(p)
        self.calls[0] += 1 + len(self.members)
        for cols, entries in zip(self.members, self.entries, strict=True):
            for sign in (1.0, -1.0):  # the other side where one gives a non-finite value
                z = base.copy()
                z[cols] += sign * np.sqrt(np.finfo(float).eps) * scale[cols]
                h = z - base
                f1 = self.fn(t, z[:n], z[n:], v1)
                diff = np.concatenate((f1 - f0, v1 - v0))
                if np.isfinite(diff).all() or sign < 0:
                    break
                self.calls[0] += 1
            data[entries] = diff[self.rows[entries]] / h[self.cols[entries]]
        if self.dense:
            return self._dense(data)
        aug = csc_matrix((data, self.chain.pattern.indices, self.chain.pattern.indptr),
                         shape=self.chain.pattern.shape)  # fmt: skip
        fx, fu, vx = aug[:n, :n], aug[:n, n:], aug[n:, :n]
        return csc_matrix(fx + fu @ (self.sum @ vx))

    def _dense(self, data: np.ndarray) -> np.ndarray:
        """``F_x + F_u S V_x`` as an ndarray from the augmented entries, by index arithmetic
        (scipy.sparse's products cost more than the few rhs calls at these sizes)."""
        n, m = self.n, self.m
        jac = np.bincount(self.fx_at, data[self.fx], minlength=n * n).reshape(n, n)
        u_x = np.bincount(self.vx_at, data[self.vx], minlength=m * n).reshape(m, n)
        rows, ks = self.rows[self.fu], self.cols[self.fu] - n
        np.add.at(jac, rows, data[self.fu][:, None] * u_x[ks])
        return jac

    def as_dense(self) -> ChainJacobian:
        """This Jacobian returning ndarrays (its own call counter)."""
        found = copy.copy(self)
        found.dense, found.calls = True, [0]
        return found


def chain_jacobian(model: Any, threshold: np.ndarray) -> ChainJacobian | None:
    """The model's ``ChainJacobian`` (built once per Model and threshold), or None."""
    chain = find_chain(model)
    if chain is None:
        return None
    found = model.__dict__.get("_blockflow_chain_jac")
    if found is None or not np.array_equal(found.threshold, threshold):
        found = ChainJacobian(model, chain, threshold)
        model._blockflow_chain_jac = found
    return found
