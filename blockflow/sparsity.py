"""The Jacobian's sparsity pattern from the model's structure, and its column groups.

Which state derivatives may depend on which states follows from the diagram alone, without
evaluating anything:

* an output of a block depends on all of the block's states and, through its declared
  ``feedthrough``, on whatever drives those inputs; an output that is an alias of one state
  (a mass's ``v``, a chamber's ``p``) depends on that state only, an alias of an input on the
  input's drivers, an alias of a parameter on nothing;
* an input is the sum of its drivers (``FlatModel.inputs``), so it depends on the union of
  theirs;
* a block's derivatives depend on all of its states and on every input it reads
  (``state_inputs``; all of them when the block does not say).

The pattern is therefore a superset of the true one (a block's derivative that ignores one of
its states still counts it); ``tests/test_sparsity.py`` checks it against finite differences.
``column_groups`` groups structurally orthogonal columns (no row with a nonzero in two columns
of a group: one function evaluation per group gives all their columns), greedily, largest
columns first.  The number of groups is at least the largest number of nonzeros in a row, so a
state whose derivative sums the flows of many subsystems (one supply line feeding N cylinders)
costs one group per column of that row.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.sparse import csc_matrix

VarRef = tuple[str, str]

#: attribute of a Model under which its pattern is kept (structure does not change)
_CACHE_ATTR = "_blockflow_jacobian_pattern"


def output_columns(model: Any, split: tuple[VarRef, ...] = ()) -> dict[VarRef, frozenset[int]]:
    """The columns each block output depends on: state indices, and ``n + k`` for the ``k``-th
    input of ``split`` (a summed input taken as a variable of its own, ``Chain``: what flows
    through it counts as that one column, not as its drivers' columns)."""
    f = model.flat
    n = model.n_states
    block_cols: dict[str, list[int]] = {}
    state_cols: dict[VarRef, range] = {}
    for s in model.states:
        cols = range(s.start, s.start + s.size)
        block_cols.setdefault(s.block, []).extend(cols)
        state_cols[(s.block, s.name)] = cols
    own = {u: n + k for k, u in enumerate(split)}
    deps: dict[VarRef, frozenset[int]] = {}

    def input_columns(bid: str, name: str) -> set[int]:
        if (bid, name) in own:
            return {own[(bid, name)]}
        out: set[int] = set()
        for producer in f.inputs[(bid, name)].drivers:
            out |= deps[producer]
        return out

    # the schedule: every feedthrough driver is computed before what it drives
    for node in [(c.block, var) for c in f.calls for var in c.outputs]:
        bid, var = node
        cls = f.classes[bid]
        alias = cls.aliases.get(var)
        if alias is not None:
            src = alias.lstrip("-")
            if (bid, src) in state_cols:
                cols = set(state_cols[(bid, src)])
            elif src in cls.input_names():
                cols = input_columns(bid, src)
            else:  # a parameter
                cols = set()
        else:
            cols = set(block_cols.get(bid, ()))
            for i in cls.feedthrough.get(var, ()):
                cols |= input_columns(bid, i)
        deps[node] = frozenset(cols)
    return deps


def _derivative_rows(
    model: Any, deps: dict[VarRef, frozenset[int]], split: tuple[VarRef, ...] = ()
) -> list[tuple[int, list[int]]]:
    """``(state row, the columns its derivative depends on)`` for every state."""
    f = model.flat
    n = model.n_states
    own = {u: n + k for k, u in enumerate(split)}
    block_cols: dict[str, list[int]] = {}
    for s in model.states:
        block_cols.setdefault(s.block, []).extend(range(s.start, s.start + s.size))
    out: list[tuple[int, list[int]]] = []
    for bid, mine in block_cols.items():
        cls = f.classes[bid]
        used = cls.input_names() if cls.state_inputs is None else cls.state_inputs
        depend = set(mine)
        for i in used:
            if (bid, i) in own:
                depend.add(own[(bid, i)])
                continue
            for producer in f.inputs[(bid, i)].drivers:
                depend |= deps[producer]
        ordered = sorted(depend)
        out += [(r, ordered) for r in mine]
    return out


def _boolean(rows: list[tuple[int, list[int]]], shape: tuple[int, int]) -> csc_matrix:
    r = [i for i, cols in rows for _ in cols]
    c = [j for _, cols in rows for j in cols]
    return csc_matrix((np.ones(len(r), dtype=bool), (r, c)), shape=shape, dtype=bool)


def jacobian_pattern(model: Any) -> csc_matrix:
    """Boolean ``n x n`` matrix: entry (i, j) may be nonzero in d(dy_i/dt)/dy_j."""
    n = model.n_states
    return _boolean(_derivative_rows(model, output_columns(model)), (n, n))


def cached_pattern(model: Any) -> csc_matrix:
    """``jacobian_pattern(model)``, computed once per Model (kept on the object)."""
    pattern = model.__dict__.get(_CACHE_ATTR)
    if pattern is None:
        pattern = jacobian_pattern(model)
        setattr(model, _CACHE_ATTR, pattern)
    return pattern


def column_groups(pattern: Any) -> np.ndarray:
    """A group index per column (``int64``, 0 .. n_groups - 1): no two columns of a group have
    a nonzero in the same row.  Greedy colouring of the column intersection graph, columns
    with the most nonzeros first (ties by index), each taking the lowest group free of its
    neighbours."""
    a = csc_matrix(pattern, dtype=bool, copy=True)
    a.eliminate_zeros()
    r = a.tocsr()
    n = a.shape[1]
    groups = np.full(n, -1, dtype=np.int64)
    counts = np.diff(a.indptr)
    for j in sorted(range(n), key=lambda c: (-counts[c], c)):
        taken: set[int] = set()
        for i in a.indices[a.indptr[j] : a.indptr[j + 1]]:
            taken.update(groups[r.indices[r.indptr[i] : r.indptr[i + 1]]].tolist())
        g = 0
        while g in taken:
            g += 1
        groups[j] = g
    return groups


def bandwidths(pattern: Any) -> tuple[int, int]:
    """(lower, upper) bandwidth of the pattern in its natural order: the largest ``i - j``
    and ``j - i`` over its nonzeros (0, 0 for a diagonal or empty pattern)."""
    a = pattern.tocoo()
    if a.nnz == 0:
        return 0, 0
    diff = a.row.astype(np.int64) - a.col.astype(np.int64)
    return int(max(diff.max(), 0)), int(max(-diff.min(), 0))


def density(pattern: Any) -> float:
    """Fraction of nonzero entries (1.0 for an empty model)."""
    n = pattern.shape[0]
    return pattern.nnz / (n * n) if n else 1.0
