"""The compiled integrator's Jacobian by the chain rule through summed inputs (``blockflow.chain``).

``J = F_x + F_u S V_x``: the model's rhs, with the flag slot of its data vector ``M`` at
``HOLD``, reads the chain's inputs ``u`` from ``M`` instead of summing their drivers, and
writes every driver's value ``v`` into ``M`` (at ``SUM`` it sums as usual and writes the
drivers, at 0 it is the plain rhs).  One evaluation per group of the augmented pattern (rows
``f`` then ``v``, columns ``x`` then ``u``; ``chain.Chain``) with the group's states and inputs
perturbed gives columns of ``F_x`` and ``F_u`` (the ``f`` rows) and ``V_x`` (the ``v`` rows);
``V_x``'s rows summed by input give ``U_x = S V_x`` (m x n, dense: m is a few), and the rows that
read an input get ``F_u U_x`` added: the dense supply row, from 5 evaluations instead of n.

``slots = [flag, u_offset, v_offset]`` index ``M``; ``owner[d]`` is the input driver ``d`` sums
into.  Central differences (``fd = 2``) or forward (``fd = 1``) with the integrator's steps for
the states (``rel max(|y_j|, atol_j / rtol)``) and ``rel max(|u_k|, sum_d |v_d|)`` for an input
(1.0 where both are zero); a side whose values are not finite is replaced by the other, one-sided
from the base point, as ``rosenbrock._jacobian`` does.
"""

from __future__ import annotations

import math

import numpy as np

from blockflow.compiled import configure_numba_cache

configure_numba_cache()

import numba  # noqa: E402

#: the flag slot's values: the plain rhs, summed inputs with the drivers written, inputs held
PLAIN, SUM, HOLD = 0.0, 2.0, 1.0

_inner_alloc = numba.njit(cache=False)  # compiled into the integrator, allocates (NRT)


@_inner_alloc
def check(groups, indptr, indices, owner, slots, n, modes_len):
    """0, or 13 when the chain's arrays do not fit: sizes, slots inside ``M``, rows inside the
    augmented pattern, two columns of one group sharing a row."""
    m = groups.shape[0] - n
    p = owner.shape[0]
    if m < 1 or indptr.shape[0] != n + m + 1 or indptr[0] != 0:
        return 13
    if indptr[n + m] != indices.shape[0] or slots.shape[0] != 3:
        return 13
    if slots[0] < 0 or slots[1] < 0 or slots[2] < 0:
        return 13
    if slots[0] >= modes_len or slots[1] + m > modes_len or slots[2] + p > modes_len:
        return 13
    for d in range(p):
        if owner[d] < 0 or owner[d] >= m:
            return 13
    mark = np.full(n + p, -1, np.int64)
    for j in range(n + m):
        if indptr[j + 1] < indptr[j] or groups[j] < 0 or groups[j] >= n + m:
            return 13
    for g in range(n + m):
        for j in range(n + m):
            if groups[j] != g:
                continue
            for q in range(indptr[j], indptr[j + 1]):
                r = indices[q]
                if r < 0 or r >= n + p or (j >= n and r >= n) or mark[r] == g:
                    return 13
                mark[r] = g
    return 0


@_inner_alloc
def jacobian(
    rhs, t, y, f0, modes, atol, rtol, rel, fd, jac, groups, indptr, indices, owner, slots,
    fail_y,
):  # fmt: skip
    """Fill ``jac`` (dense n x n, entries at the plain pattern); returns the number of rhs
    calls, or -1 when both sides of a group are not finite (``fail_y``: that state)."""
    n = y.shape[0]
    m = groups.shape[0] - n
    p = owner.shape[0]
    flag, vo = slots[0], slots[2]
    # the base point: f0 is the plain rhs's; the drivers' values and their sums
    fb = np.empty(n)
    modes[flag] = SUM
    rhs(t, y, modes, fb)
    calls = 1
    v0 = modes[vo : vo + p].copy()
    u0 = np.zeros(m)
    uscale = np.zeros(m)
    for d in range(p):
        u0[owner[d]] += v0[d]
        uscale[owner[d]] += abs(v0[d])
    z0 = np.empty(n + m)
    step = np.empty(n + m)
    for j in range(n):
        z0[j] = y[j]
        step[j] = rel * max(abs(y[j]), atol[j] / rtol)
    for k in range(m):
        z0[n + k] = u0[k]
        s = max(abs(u0[k]), uscale[k])
        step[n + k] = rel * (s if s > 0.0 else 1.0)
    n_groups = 0
    for j in range(n + m):
        n_groups = max(n_groups, groups[j] + 1)
    # rows that read an input: zeroed, then F_x's entries, then F_u U_x added
    for k in range(m):
        for q in range(indptr[n + k], indptr[n + k + 1]):
            r = indices[q]
            for j in range(n):
                jac[r, j] = 0.0
    ux = np.zeros((m, n))
    fu = np.zeros((n, m))
    ytmp = y.copy()
    fplus = np.empty(n)
    fminus = np.empty(n)
    vplus = np.empty(p)
    vminus = np.empty(p)
    dplus = np.empty(n + m)
    dminus = np.empty(n + m)
    for g in range(n_groups):
        plus_ok = _side(
            rhs, t, y, ytmp, z0, step, 1.0, g, groups, modes, slots, fplus, vplus, dplus
        )
        calls += 1
        minus_ok = False
        if fd == 2 or not plus_ok:
            minus_ok = _side(
                rhs, t, y, ytmp, z0, step, -1.0, g, groups, modes, slots, fminus, vminus, dminus
            )
            calls += 1
            if not (plus_ok or minus_ok):
                for i in range(n):
                    fail_y[i] = ytmp[i]
                modes[flag] = PLAIN
                return -1
        for c in range(n + m):
            if groups[c] != g:
                continue
            for q in range(indptr[c], indptr[c + 1]):
                r = indices[q]
                if plus_ok and minus_ok:
                    a = fplus[r] if r < n else vplus[r - n]
                    b = fminus[r] if r < n else vminus[r - n]
                    inv = 1.0 / (dplus[c] + dminus[c])
                elif plus_ok:
                    a = fplus[r] if r < n else vplus[r - n]
                    b = f0[r] if r < n else v0[r - n]
                    inv = 1.0 / dplus[c]
                else:
                    a = f0[r] if r < n else v0[r - n]
                    b = fminus[r] if r < n else vminus[r - n]
                    inv = 1.0 / dminus[c]
                value = (a - b) * inv
                if c >= n:
                    fu[r, c - n] = value
                elif r < n:
                    jac[r, c] = value
                else:
                    ux[owner[r - n], c] += value
        for j in range(n):
            ytmp[j] = y[j]
    modes[flag] = PLAIN
    for k in range(m):
        for q in range(indptr[n + k], indptr[n + k + 1]):
            r = indices[q]
            b = fu[r, k]
            for j in range(n):
                jac[r, j] += b * ux[k, j]
    return calls


@_inner_alloc
def _side(rhs, t, y, ytmp, z0, step, sign, g, groups, modes, slots, f, v, dz):
    """One evaluation with the columns of group ``g`` moved by ``sign`` times their steps
    (states in ``ytmp``, inputs in ``M``); ``dz``: the steps as represented.  True when every
    derivative and driver value is finite."""
    n = y.shape[0]
    m = groups.shape[0] - n
    p = v.shape[0]
    flag, uo, vo = slots[0], slots[1], slots[2]
    for c in range(n + m):
        z = z0[c]
        if groups[c] == g:
            z = z0[c] + sign * step[c]
            dz[c] = abs(z - z0[c])
        if c < n:
            ytmp[c] = z
        else:
            modes[uo + c - n] = z
    modes[flag] = HOLD
    rhs(t, ytmp, modes, f)
    ok = True
    for i in range(n):
        if not math.isfinite(f[i]):
            ok = False
    for d in range(p):
        v[d] = modes[vo + d]
        if not math.isfinite(v[d]):
            ok = False
    return ok
