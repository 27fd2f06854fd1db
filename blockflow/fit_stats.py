"""Statistics of a least-squares fit at its solution (``blockflow.fit``): standard errors and
correlations from the residuals' Jacobian, parameters that are not identifiable named, and the
Jacobian's noise from a doubled step.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

#: doubled (noise, not a dependence)
RCOND = 1e-4
#: a component of a near-null vector above this takes part in the undetermined combination
NULL_SHARE = 0.1


@dataclass
class Statistics:
    """At the solution: standard errors (SI; inf: not identifiable, nan: no degree of
    freedom), correlations (nan for the parameters that are not identifiable), why a
    parameter is not identifiable, the residual variance and the degrees of freedom."""

    stderr: list[float]
    correlation: list[list[float]]
    notes: dict[str, str]
    variance: float
    singular: bool
    dof: int


# ---- statistics at the solution -------------------------------------------------------------
def doubled_step_jacobian(
    evaluate: Callable[[np.ndarray], Any], u: np.ndarray, r: np.ndarray, h: float
) -> np.ndarray:
    """Forward differences with step ``h`` (inward at a bound): a column that is the runs'
    numerical noise, not a dependence, changes as much as it is large with the step."""
    cols = []
    for j in range(len(u)):
        v = u.copy()
        v[j] += h if u[j] + h <= 1.0 else -h
        cols.append((evaluate(v)[0] - r) / (v[j] - u[j]))
    return np.column_stack(cols)


def statistics(
    jac_u: np.ndarray,
    r: np.ndarray,
    spans: np.ndarray,
    names: Sequence[str],
    noise: np.ndarray | None = None,
    rcond: float = RCOND,
) -> Statistics:
    """Standard errors and correlations of the parameters from the Jacobian ``jac_u`` of the
    residuals ``r`` in the scaled parameters ``u`` (``p = LOW + u * span``):
    ``cov = s^2 (J^T J)^-1``, ``s^2 = |r|^2 / (m - k)`` (k identifiable).  Parameters whose
    column is not above ``rcond`` of the largest and its ``noise`` (how much it changes with
    the step), or that take part in a near-null direction of the column-normalised Jacobian,
    are not identifiable (stderr inf, their correlations nan); the others' statistics come
    from their own columns.  No degrees of freedom: stderr nan."""
    m, n = jac_u.shape
    norms = np.linalg.norm(jac_u, axis=0)
    noise = np.zeros(n) if noise is None else noise
    big = float(norms.max()) if n else 0.0
    notes: dict[str, str] = {}
    for j in range(n):
        if not norms[j] > max(rcond * big, noise[j]):
            share = f"{norms[j] / big:.1e} of the largest" if big > 0 else "zero"
            change = f", {noise[j] / norms[j]:.0%} of it with a doubled step" if norms[j] else ""
            notes[names[j]] = (
                "no metric depends on it above the runs' numerical noise (its Jacobian column "
                f"is {share}{change})"
            )
    keep = [j for j in range(n) if names[j] not in notes]
    while len(keep) > 1:
        jn = jac_u[:, keep] / norms[keep]
        _, s, vt = np.linalg.svd(jn, full_matrices=False)
        if len(s) == len(keep) and s[-1] > rcond * s[0]:
            break
        v = vt[-1] if len(s) == len(keep) else _null_vector(jn)
        part = [keep[i] for i in np.flatnonzero(np.abs(v) > NULL_SHARE)]
        together = " and ".join(names[j] for j in part)
        for j in part:
            notes[names[j]] = f"only a combination of {together} is determined"
        keep = [j for j in keep if j not in part]
    dof = m - len(keep)  # the parameters the residuals determine
    variance = float(r @ r) / dof if dof > 0 else math.nan
    stderr = [math.inf] * n
    corr = [[math.nan] * n for _ in range(n)]
    if keep:
        jp = jac_u[:, keep] / spans[keep]  # residuals per SI unit of each parameter
        _, s, vt = np.linalg.svd(jp, full_matrices=False)
        inv = (vt.T / s**2) @ vt  # (J^T J)^-1
        diag = np.sqrt(np.diag(inv))
        for a, ja in enumerate(keep):
            stderr[ja] = float(math.sqrt(variance) * diag[a]) if dof > 0 else math.nan
            for b, jb in enumerate(keep):
                corr[ja][jb] = float(inv[a, b] / (diag[a] * diag[b]))
    return Statistics(stderr, corr, notes, variance, bool(notes), dof)


def _null_vector(j: np.ndarray) -> np.ndarray:
    """A direction the columns of ``j`` (fewer rows than columns) cannot see."""
    _, _, vt = np.linalg.svd(j, full_matrices=True)
    return vt[-1]
