"""A compiled stiff integrator: RODAS4 with dense output, time and state events, in one numba call.

The whole experiment (every step, every sample, every event) runs inside :func:`integrate`, a
numba function with an explicit signature and ``cache=True``: it compiles once per machine and
loads from the on-disk cache (:func:`blockflow.compiled.configure_numba_cache`) in every later
process.  The model enters as four *first-class functions* typed with the FunctionType
constants below (``RHS_T``, ``REC_T``, ``ZC_T``, ``EVT_T``); pass dispatchers compiled with the
matching ``*_SIG`` signatures (``@numba.njit(RHS_SIG, cache=True)``)::

    rhs(t, y, modes, dydt)          fills dydt (len n)
    rec(t, y, modes, row)           fills one output row (len n_rec)
    zc(t, y, modes, g)              fills the zero-crossing values (len n_zc, may be 0)
    evt(t, kind, index, y, modes)   applies an event in place to y and modes; kind 0: the time
                                    event with id ``index`` (``te_ids``), kind 1: the state event
                                    of zero-crossing function ``index``

:func:`solve` is a small Python wrapper (allocates the outputs, reruns on "buffer full", trims).

The method
----------
RODAS4 (Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed., Springer 1996,
Sect. IV.7, Table 7.2 with the coefficients of ``rodas.f``, ``METH = 1``; the same doubles as
Numerical Recipes' ``StepperRoss``): a 6-stage, order-4, L-stable and stiffly accurate Rosenbrock
method with an embedded order-3 solution and a continuous extension of order 3.  In ``rodas.f``'s
form (stages ``k_i`` are increments), with ``E = I / (gamma h) - J``::

    E k_i = f(t + alpha_i h, y + sum_{j<i} a_ij k_j) + d_i h f_t + sum_{j<i} (c_ij / h) k_j
    y_new = y + sum_i m_i k_i        err = k_6 (y_new minus the embedded solution)
    y(t + s h) = (1 - s) y + s (y_new + (1 - s) (D2 + s D3)),  D2, D3 = sum_j h2_j k_j, h3_j k_j

``J`` is a finite-difference Jacobian (one per accepted step: Rosenbrock needs one at every
step), columns of one group (``groups``) perturbed together, entries only in the CSC pattern
(``jac_indptr``, ``jac_indices``): ``jac_fd = 1`` forward differences, column ``j`` perturbed
by ``sqrt(eps) max(|y_j|, atol_j / rtol)``, one rhs call per group; ``jac_fd = 2`` (the default
of :func:`solve`) central differences with ``eps^(1/3) max(...)``, two calls per group.  A
Rosenbrock method's accuracy rests on J (unlike Radau's or BDF's, where J only steers Newton):
the forward difference's rounding error, ~sqrt(eps) |J|, perturbs the slow eigenvalues of a
stiff system by ~sqrt(eps) times its fastest, and the error test then cuts the step (the test
system with eigenvalues -1 and -1e6: 4319 steps forward, 423 central, at rtol 1e-8).  ``f_t`` is
a forward difference in t with ``sqrt(eps max(1e-5, |t|))`` (``rodas.f``), halved into the
segment when it would pass the next time event.  The linear algebra is two calls,
:func:`_factor` (builds ``I / (gamma h) - J`` and factors it) and
:func:`blockflow.compiled.linalg.lu_solve`, over that module's dense LU.

Step control
------------
``err = sqrt(mean((err_i / (atol_i + rtol max(|y_i|, |y_new_i|)))^2))``; a step is accepted when
``err <= 1``.  ``h_new = h / fac`` with ``fac = clip(err^(1/4) / 0.9, 1/6, 5)`` (``rodas.f``'s
defaults: ``0.2 <= h_new / h <= 6``), Gustafsson's predictive controller after the first accepted
step of a restart, no growth right after a rejection; the first attempt after a start or restart
may shrink by 10.  A non-finite stage or result, or a singular ``E``, rejects the step with
``h / 4`` (``h / 2`` for a singular ``E``).  The first step comes from Hairer's starting-step
algorithm (``h_init <= 0``), else ``h_init``.  Every step is clamped to ``h_max`` and stretched
or cut to land exactly on the next time event or ``t_end`` (``t + 1.0001 h >= t_stop``).

Events and samples
------------------
- ``samples`` (sorted; the caller puts t0, t_end and every time-event instant in it) are filled
  from the dense output; a sample exactly at an instant with events is recorded *after* them
  (samples are right-continuous), also at ``t_end``.
- Time events (``te_times`` sorted, duplicates allowed, ``te_ids`` their ids; instants outside
  ``[t0, t_end]`` are ignored): integrate exactly to the instant, call ``evt(t, 0, id)`` for
  every entry at that instant in table order, then *across the jump*: every zero-crossing
  function whose value crossed (rule below) between before and after the jump fires
  ``evt(t, 1, j)``; then the integrator restarts with the last accepted step size as its guess
  (capped by ``h_max``).
- The rule: ``crossed(g_old, g_new, d) = (d >= 0 and g_old <= 0 < g_new) or
  (d <= 0 and g_old >= 0 > g_new)``: a function that stays exactly at zero does not fire.
- State events: after every accepted step each function compares g(t_old) with g(t_new).  The
  earliest crossing is located on the dense output (Illinois, bracket down to 4 ulps of t); the
  event time is the first point found on the crossed side.  Samples before it are recorded, the
  state moves to the dense output there, and every function that crossed since t_old fires in
  index order (each re-checked after the previous one's event; a fired function is re-checked
  across its own jump), each adding one row at the event time after its event; then restart.
  More than ``MAX_EVENTS_AT_ONE_INSTANT`` state events at one instant: ``CHATTERING``.  The
  functions are compared at ``N_ZC_PROBES`` interior points of the step too (on the dense
  output), so a function that crosses and crosses back within one step is seen when a probe
  falls between; closer double crossings are not seen (as in every step-wise detector).
- A segment between two stops of at most ``TINY_SEGMENT_ULPS`` ulps is one explicit Euler step
  (two sources computing one instant by different float arithmetic leave such segments).

Status codes (the return value; :data:`STATUS_TEXT`)
----------------------------------------------------
``OK``; ``BUFFER_FULL`` (the output arrays filled up: rerun with more rows);
``CHATTERING`` (``stats[ST_ZC_INDEX]`` names the function); ``STUCK`` (more than
``MAX_STEPS_BETWEEN_SAMPLES`` step attempts between two rows of samples); ``NON_FINITE`` (a
derivative or state that is NaN/inf and that step reduction cannot avoid); ``STEP_TOO_SMALL``
(the error test fails down to a step of a few ulps of t); ``BAD_INPUT`` (an argument of the wrong
shape or value, ``stats[ST_DETAIL]`` says which: :data:`BAD_INPUT_TEXT`).  On every failure
``info[INFO_T]`` and ``fail_y`` hold the time and state where it happened (for NON_FINITE the
point whose derivative or value was not finite) so Python can re-evaluate the model there and
name the block.
"""

from __future__ import annotations

import math

import numpy as np

from blockflow.compiled import configure_numba_cache

configure_numba_cache()

import numba  # noqa: E402
from numba import float64, int64, types  # noqa: E402

from blockflow.compiled.chain_jac import check as chain_check  # noqa: E402
from blockflow.compiled.chain_jac import jacobian as chain_jacobian  # noqa: E402
from blockflow.compiled.linalg import lu_factor, lu_solve  # noqa: E402
from blockflow.compiled.sparse_lu import factor as sparse_factor  # noqa: E402
from blockflow.compiled.sparse_lu import solve as sparse_solve  # noqa: E402

#: the sources compiled into ``integrate``'s one cache entry besides this file.  numba checks
#: only this file's time stamp when it loads that entry, so a change to them must change this
#: file: tests/test_sparse_lu.py checks that this hash is theirs (update it with them)
DEPENDENCIES = ("linalg.py", "sparse_lu.py", "chain_jac.py")
DEPENDENCIES_SHA256 = "0926f1a9ce0bdca9"

# ---------------------------------------------------------------------------------------------
# the model's functions: signatures (for @njit) and first-class function types (for arguments)

#: rhs(t, y, modes, dydt) -> None
RHS_SIG = types.none(float64, float64[::1], float64[::1], float64[::1])
#: rec(t, y, modes, row) -> None
REC_SIG = types.none(float64, float64[::1], float64[::1], float64[::1])
#: zc(t, y, modes, g) -> None
ZC_SIG = types.none(float64, float64[::1], float64[::1], float64[::1])
#: evt(t, kind, index, y, modes) -> None
EVT_SIG = types.none(float64, int64, int64, float64[::1], float64[::1])
RHS_T = types.FunctionType(RHS_SIG)
REC_T = types.FunctionType(REC_SIG)
ZC_T = types.FunctionType(ZC_SIG)
EVT_T = types.FunctionType(EVT_SIG)

# ---------------------------------------------------------------------------------------------
# status codes, stats and info layout

OK = 0
BUFFER_FULL = 1
CHATTERING = 2
STUCK = 3
NON_FINITE = 4
STEP_TOO_SMALL = 5
BAD_INPUT = 6
STATUS_TEXT = {
    OK: "ok",
    BUFFER_FULL: "buffer full",
    CHATTERING: "chattering",
    STUCK: "stuck",
    NON_FINITE: "non-finite",
    STEP_TOO_SMALL: "step too small",
    BAD_INPUT: "bad input",
}

#: ``stats`` (int64, at least ``N_STATS`` long; zeroed by ``integrate``)
ST_STEPS = 0  #: accepted steps (an Euler step of a tiny segment counts as one)
ST_REJECTED = 1  #: rejected step attempts (error test, non-finite stage, singular matrix)
ST_RHS = 2  #: rhs evaluations, all of them (Jacobian columns, df/dt, starting step included)
ST_JACOBIANS = 3  #: Jacobian evaluations
ST_LU = 4  #: LU factorisations
ST_TIME_EVENTS = 5  #: evt calls of kind 0
ST_STATE_EVENTS = 6  #: evt calls of kind 1
ST_ROWS = 7  #: rows written to out_t, out_y, out_v
ST_ZC_INDEX = 8  #: the zero-crossing function of a CHATTERING failure, else -1
ST_SAMPLES = 9  #: samples recorded (the index of the next sample)
ST_ZC_CALLS = 10  #: zc evaluations (root finding included)
ST_DETAIL = 11  #: BAD_INPUT: which check failed (BAD_INPUT_TEXT), else 0
N_STATS = 12
STATS_NAMES = (
    "steps",
    "rejected",
    "rhs_evaluations",
    "jacobians",
    "lu_factorisations",
    "time_events",
    "state_events",
    "rows",
    "zc_index",
    "samples",
    "zc_evaluations",
    "detail",
)

#: ``info`` (float64, at least ``N_INFO`` long)
INFO_T = 0  #: the time reached (t_end on success) or where the failure happened
INFO_H = 1  #: the step size last proposed (or tried, on a failure)
N_INFO = 2

BAD_INPUT_TEXT = {
    1: "stats or info too short",
    2: "t0 or t_end not finite, or t_end < t0",
    3: "rtol not a positive finite number",
    4: "atol: not len(y0) long, or an entry not positive and finite",
    5: "groups: not len(y0) long, or an id outside 0..n-1",
    6: "jac_indptr/jac_indices: not a CSC pattern of an n x n matrix",
    7: "two columns of one group share a row of the Jacobian pattern",
    8: "te_times/te_ids: lengths differ, or te_times not sorted or not finite",
    9: "samples: not sorted, not finite, or outside [t0, t_end]",
    10: "out_t/out_y/out_v: out_y not (rows, n), or row counts differ",
    11: "fail_y not len(y0) long",
    12: "jac_fd neither 1 (forward) nor 2 (central differences)",
    13: "chain: arrays that do not fit (sizes, slots in modes, rows, groups sharing a row)",
}

# ---------------------------------------------------------------------------------------------
# limits (the same as the Python engine's, blockflow.integrators)

MAX_EVENTS_AT_ONE_INSTANT = 100
MAX_STEPS_BETWEEN_SAMPLES = 100_000
TINY_SEGMENT_ULPS = 64
#: a located event time is within this many ulps of the true first point on the crossed side
ROOT_ULPS = 4.0
#: interior points of every step where the zero-crossing functions are evaluated too (on the
#: dense output): a function that crosses and crosses back within one step is still seen when
#: one of them falls between (a bounce's whole arc within one step: RODAS4 integrates the
#: parabola exactly, its error estimate is zero and the steps grow 6x a step)
N_ZC_PROBES = 3

SAFE = 0.9
FAC_GROW = 6.0  # h_new / h <= 6
FAC_SHRINK = 5.0  # h_new / h >= 1/5
FAC_SHRINK_FIRST = 10.0  # ... >= 1/10 on the first attempt after a (re)start
EPS = float(np.finfo(np.float64).eps)
SQRT_EPS = math.sqrt(EPS)
CBRT_EPS = EPS ** (1.0 / 3.0)

# ---------------------------------------------------------------------------------------------
# RODAS4, rodas.f (Hairer & Wanner), METH = 1

GAMMA = 0.25
N_STAGES = 6
#: stage times alpha_i
ALPHA = np.array([0.0, 0.386, 0.21, 0.63, 1.0, 1.0])
#: a_ij: the stage arguments y + sum a_ij k_j
A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [1.544, 0.0, 0.0, 0.0, 0.0, 0.0],
        [0.9466785280815826, 0.2557011698983284, 0.0, 0.0, 0.0, 0.0],
        [3.314825187068521, 2.896124015972201, 0.9986419139977817, 0.0, 0.0, 0.0],
        [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 0.0, 0.0],
        [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0, 0.0],
    ]
)
#: c_ij: the terms (c_ij / h) k_j of the stage right-hand sides
C = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-5.6688, 0.0, 0.0, 0.0, 0.0, 0.0],
        [-2.430093356833875, -0.2063599157091915, 0.0, 0.0, 0.0, 0.0],
        [-0.1073529058151375, -9.594562251023355, -20.47028614809616, 0.0, 0.0, 0.0],
        [7.496443313967647, -10.24680431464352, -33.99990352819905, 11.70890893206160, 0.0, 0.0],
        [
            8.083246795921522,
            -7.981132988064893,
            -31.52159432874371,
            16.31930543123136,
            -6.058818238834054,
            0.0,
        ],
    ]
)
#: d_i: the terms d_i h f_t (rodas.f's D4 is negative; a sign error there costs the order of
#: non-autonomous problems only)
D = np.array([0.25, -0.1043, 0.1035, -0.3620000000000023e-01, 0.0, 0.0])
#: m_i: y_new = y + sum m_i k_i (stiffly accurate: the last stage's argument plus k_6)
M = np.array(
    [1.221224509226641, 6.019134481288629, 12.53708332932087, -0.6878860361058950, 1.0, 1.0]
)
#: the error estimate: k_6
E_ERR = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
#: the dense output's D2 and D3
H_DENSE = np.array(
    [
        [
            10.12623508344586,
            -7.487995877610167,
            -34.80091861555747,
            -7.992771707568823,
            1.025137723295662,
            0.0,
        ],
        [
            -0.6762803392801253,
            6.087714651680015,
            16.43084320892478,
            24.76722511418386,
            -6.594389125716872,
            0.0,
        ],
    ]
)
#: the exponent of the step controller: 1 / (order of the embedded solution + 1)
ERR_EXPONENT = 0.25

# ---------------------------------------------------------------------------------------------
# small numeric helpers

_jit = numba.njit
#: the helpers of ``integrate``: compiled into it (lazily, for the types it calls them with) and
#: stored in its cache entry; only ``integrate`` is cached by itself, because numba loads each
#: cached function separately (~25 ms each), which would make a warm start cost ~0.5 s
_inner = numba.njit(cache=False, _nrt=False)
#: ... compiled without numba's runtime (NRT): none of them allocates, and without it a call
#: does not count references to its array arguments: with it each array argument cost two atomic
#: operations per call (the entry's incref and the exit's decref survive numba's pruning where
#: the body has loops), ~75 per step, which were half the time of a step of a small model
_inner_alloc = numba.njit(cache=False)  # a helper that allocates (with NRT)


@_inner
def _ulp(x):
    """The spacing of doubles at ``x`` (the smallest subnormal at 0)."""
    a = abs(x)
    return np.nextafter(a, np.inf) - a


@_inner
def crossed(g_old, g_new, direction):
    """The one rule for state events (as ``blockflow.integrators.crossed``): a function fires
    when it moves strictly past zero in its direction, from zero or from the other side."""
    rising = g_old <= 0.0 < g_new
    falling = g_old >= 0.0 > g_new
    return (direction >= 0 and rising) or (direction <= 0 and falling)


@_inner
def _finite(v):
    for i in range(v.shape[0]):
        if not math.isfinite(v[i]):
            return False
    return True


@_inner
def _dense(cont, t_a, h, t, out):
    """The continuous output at ``t`` of the step from ``t_a`` of size ``h``: ``cont`` holds
    y_old, y_new, D2, D3 (an Euler step: D2 = D3 = 0, linear)."""
    s = (t - t_a) / h
    s1 = 1.0 - s
    for i in range(out.shape[0]):
        out[i] = cont[0, i] * s1 + s * (cont[1, i] + s1 * (cont[2, i] + s * cont[3, i]))


F1 = float64[::1]
F2 = float64[:, ::1]
I1 = int64[::1]

#: integrate's internal counters (``iw``, int64) and times (``fw``, float64)
IW_NEXT_EVENT = 0  # index of the next time event in te_times
IW_SINCE_SAMPLE = 1  # step attempts since the last sample row
IW_AT_INSTANT = 2  # state events at the instant fw[FW_T_INSTANT]
FW_T_INSTANT = 0


@_inner
def _factor(jac, shift, lu, piv):
    """Build ``lu = shift I - jac`` and factor it: 0, or the singular column + 1.  With
    :func:`blockflow.compiled.linalg.lu_solve` the integrator's whole use of linear algebra (a
    sparse LU replaces both)."""
    n = jac.shape[0]
    for i in range(n):
        for j in range(n):
            lu[i, j] = -jac[i, j]
        lu[i, i] += shift
    return lu_factor(lu, piv)


@_inner
def _fail_point(t, yv, fail_y, info):
    """Where a failure happened: ``info[INFO_T] = t``, ``fail_y = yv``."""
    info[INFO_T] = t
    for i in range(fail_y.shape[0]):
        fail_y[i] = yv[i]


@_inner
def _record_row(rec, t, yv, modes, out_t, out_y, out_v, stats):
    """One output row (t, y, rec's values); BUFFER_FULL when there is no room."""
    r = stats[ST_ROWS]
    if r >= out_t.shape[0]:
        return BUFFER_FULL
    out_t[r] = t
    for i in range(yv.shape[0]):
        out_y[r, i] = yv[i]
    rec(t, yv, modes, out_v[r])
    stats[ST_ROWS] = r + 1
    return OK


@_inner
def _emit_dense(
    rec, samples, limit, inclusive, cont, t_a, h, modes, yint, out_t, out_y, out_v, stats, iw
):
    """The samples before ``limit`` (and at it when ``inclusive``) from the dense output of the
    step from ``t_a`` of size ``h``.  (The row is written here, not by ``_record_row``: a call
    from a helper into another costs two reference-count operations per array argument.)"""
    k = stats[ST_SAMPLES]
    n = yint.shape[0]
    while k < samples.shape[0]:
        s = samples[k]
        if s > limit or (s == limit and not inclusive):
            break
        r = stats[ST_ROWS]
        if r >= out_t.shape[0]:
            return BUFFER_FULL
        th = (s - t_a) / h
        th1 = 1.0 - th
        for i in range(n):
            v = cont[0, i] * th1 + th * (cont[1, i] + th1 * (cont[2, i] + th * cont[3, i]))
            yint[i] = v
            out_y[r, i] = v
        out_t[r] = s
        rec(s, yint, modes, out_v[r])
        stats[ST_ROWS] = r + 1
        k += 1
        stats[ST_SAMPLES] = k
        iw[IW_SINCE_SAMPLE] = 0
    return OK


@_inner
def _emit_at(rec, samples, t, y, modes, out_t, out_y, out_v, stats, iw):
    """The samples at ``t`` (all before it are recorded already) from the current state."""
    k = stats[ST_SAMPLES]
    while k < samples.shape[0] and samples[k] <= t:
        status = _record_row(rec, samples[k], y, modes, out_t, out_y, out_v, stats)
        if status != OK:
            return status
        k += 1
        stats[ST_SAMPLES] = k
        iw[IW_SINCE_SAMPLE] = 0
    return OK


@_inner
def _locate(zc, cont, t_a, h, lo, slo, hi, shi, j, sign, modes, yint, gtmp, stats):
    """The first point on the crossed side of function ``j`` in ``(lo, hi]`` on the dense
    output: Illinois on ``s = sign g_j`` (``s(lo) <= 0 < s(hi)``), bisecting whenever the
    bracket failed to halve twice in a row, down to ``ROOT_ULPS`` ulps.  Returns ``hi``."""
    side = 0
    slow = 0
    width = hi - lo
    for _ in range(400):
        if hi - lo <= ROOT_ULPS * _ulp(hi):
            break
        if slow >= 2:
            tm = lo + 0.5 * (hi - lo)
            slow = 0
        else:
            tm = hi - shi * (hi - lo) / (shi - slo)
        if not (tm > lo and tm < hi):
            tm = lo + 0.5 * (hi - lo)
            if not (tm > lo and tm < hi):
                break
        _dense(cont, t_a, h, tm, yint)
        zc(tm, yint, modes, gtmp)
        stats[ST_ZC_CALLS] += 1
        sm = sign * gtmp[j]
        if sm > 0.0:
            hi = tm
            shi = sm
            if side == 1:
                slo *= 0.5
            side = 1
        else:
            lo = tm
            slo = sm if math.isfinite(sm) else 0.0
            if side == -1:
                shi *= 0.5
            side = -1
        new_width = hi - lo
        slow = slow + 1 if new_width > 0.5 * width else 0
        width = new_width
    return hi


@_inner
def _settle(
    zc, evt, rec, t, y, modes, directions, g_ref, g_cur, out_t, out_y, out_v, fail_y, info,
    stats, iw, fw,
):  # fmt: skip
    """Fire, at ``t``, every zero-crossing function that crossed since ``g_ref`` (the values
    before the jump, or at the step's start), lowest index first, re-evaluating after each
    event; a fired function's reference becomes its value just before its own event, so it
    fires again only if that event moves it back across zero.  One row per event."""
    n_zc = directions.shape[0]
    while True:
        zc(t, y, modes, g_cur)
        stats[ST_ZC_CALLS] += 1
        k = -1
        for j in range(n_zc):
            if crossed(g_ref[j], g_cur[j], directions[j]):
                k = j
                break
        if k < 0:
            return OK
        if fw[FW_T_INSTANT] == t:
            iw[IW_AT_INSTANT] += 1
        else:
            fw[FW_T_INSTANT] = t
            iw[IW_AT_INSTANT] = 1
        if iw[IW_AT_INSTANT] > MAX_EVENTS_AT_ONE_INSTANT:
            stats[ST_ZC_INDEX] = k
            _fail_point(t, y, fail_y, info)
            return CHATTERING
        g_ref[k] = g_cur[k]
        evt(t, 1, k, y, modes)
        stats[ST_STATE_EVENTS] += 1
        if not _finite(y):
            _fail_point(t, y, fail_y, info)
            return NON_FINITE
        status = _record_row(rec, t, y, modes, out_t, out_y, out_v, stats)
        if status != OK:
            _fail_point(t, y, fail_y, info)
            return status


@_inner
def _instant(
    zc, evt, rec, t, y, modes, directions, te_times, te_ids, samples, g_ref, g_cur, g_old,
    out_t, out_y, out_v, fail_y, info, stats, iw, fw,
):  # fmt: skip
    """A stop at ``t``: the time events at ``t`` in table order, the state events across their
    jump, then the samples at ``t`` (after the events)."""
    n_zc = directions.shape[0]
    n_te = te_times.shape[0]
    ie = iw[IW_NEXT_EVENT]
    if ie < n_te and te_times[ie] == t:
        if n_zc > 0:
            zc(t, y, modes, g_ref)
            stats[ST_ZC_CALLS] += 1
        while ie < n_te and te_times[ie] == t:
            evt(t, 0, te_ids[ie], y, modes)
            stats[ST_TIME_EVENTS] += 1
            ie += 1
        iw[IW_NEXT_EVENT] = ie
        if not _finite(y):
            _fail_point(t, y, fail_y, info)
            return NON_FINITE
        if n_zc > 0:
            status = _settle(
                zc, evt, rec, t, y, modes, directions, g_ref, g_cur, out_t, out_y, out_v,
                fail_y, info, stats, iw, fw,
            )  # fmt: skip
            if status != OK:
                return status
            zc(t, y, modes, g_old)
            stats[ST_ZC_CALLS] += 1
    status = _emit_at(rec, samples, t, y, modes, out_t, out_y, out_v, stats, iw)
    if status != OK:
        _fail_point(t, y, fail_y, info)
    return status


@_inner
def _jacobian(
    rhs, t, y, f0, modes, atol, rtol, gptr, gcols, indptr, indices, fd, jac, ytmp, fplus,
    fminus, dplus, dminus, stats, fail_y, info,
):  # fmt: skip
    """Finite differences, the columns of one group perturbed together, entries only at the
    pattern's rows.  ``fd = 1``: forward, step ``sqrt(eps) max(|y_j|, atol_j / rtol)``, one rhs
    call per group; ``fd = 2``: central, step ``eps^(1/3) max(...)``, two calls per group.  A
    side whose derivative is not finite is replaced by the other side (one-sided, with f0);
    both sides not finite: NON_FINITE at the perturbed state."""
    n = y.shape[0]
    for i in range(n):
        ytmp[i] = y[i]
    rel = CBRT_EPS if fd == 2 else SQRT_EPS
    for g in range(gptr.shape[0] - 1):
        if gptr[g] == gptr[g + 1]:
            continue
        for p in range(gptr[g], gptr[g + 1]):
            j = gcols[p]
            step = rel * max(abs(y[j]), atol[j] / rtol)
            yj = y[j] + step
            dplus[j] = yj - y[j]
            ytmp[j] = yj
        rhs(t, ytmp, modes, fplus)
        stats[ST_RHS] += 1
        plus_ok = True
        for i in range(n):
            if not math.isfinite(fplus[i]):
                plus_ok = False
        minus_ok = False
        if fd == 2 or not plus_ok:
            for p in range(gptr[g], gptr[g + 1]):
                j = gcols[p]
                step = rel * max(abs(y[j]), atol[j] / rtol)
                yj = y[j] - step
                dminus[j] = y[j] - yj
                ytmp[j] = yj
            rhs(t, ytmp, modes, fminus)
            stats[ST_RHS] += 1
            minus_ok = True
            for i in range(n):
                if not math.isfinite(fminus[i]):
                    minus_ok = False
            if not (plus_ok or minus_ok):
                _fail_point(t, ytmp, fail_y, info)
                return NON_FINITE
        for p in range(gptr[g], gptr[g + 1]):
            j = gcols[p]
            if plus_ok and minus_ok:
                inv = 1.0 / (dplus[j] + dminus[j])
                for q in range(indptr[j], indptr[j + 1]):
                    i = indices[q]
                    jac[i, j] = (fplus[i] - fminus[i]) * inv
            elif plus_ok:
                inv = 1.0 / dplus[j]
                for q in range(indptr[j], indptr[j + 1]):
                    i = indices[q]
                    jac[i, j] = (fplus[i] - f0[i]) * inv
            else:
                inv = 1.0 / dminus[j]
                for q in range(indptr[j], indptr[j + 1]):
                    i = indices[q]
                    jac[i, j] = (f0[i] - fminus[i]) * inv
            ytmp[j] = y[j]
    stats[ST_JACOBIANS] += 1
    return OK


@_inner
def _hinit(rhs, t, y, f0, modes, atol, rtol, h_cap, ytmp, ftmp, stats):
    """Hairer's starting step (Solving ODEs I, II.4; ``hinit`` of dopri5/rodas): a probe
    explicit Euler step estimates the second derivative; never more than ``h_cap``."""
    n = y.shape[0]
    nn = max(n, 1)
    d0 = 0.0
    d1 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / nn)
    d1 = math.sqrt(d1 / nn)
    h0 = 0.01 * d0 / d1 if (d0 >= 1e-5 and d1 >= 1e-5) else 1e-6
    h0 = min(h0, 0.5 * h_cap)
    for i in range(n):
        ytmp[i] = y[i] + h0 * f0[i]
    rhs(t + h0, ytmp, modes, ftmp)
    stats[ST_RHS] += 1
    d2 = 0.0
    for i in range(n):
        sc = atol[i] + rtol * abs(y[i])
        d2 += ((ftmp[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / nn) / h0
    if not math.isfinite(d2):
        return h0
    big = max(d1, d2)
    h1 = max(1e-6, h0 * 1e-3) if big <= 1e-15 else (0.01 / big) ** ERR_EXPONENT
    return min(100.0 * h0, h1, h_cap)


@_inner
def _check_inputs(
    t0, t_end, y0, rtol, atol, groups, jac_indptr, jac_indices, te_times, te_ids, samples,
    out_t, out_y, out_v, fail_y,
):  # fmt: skip
    """0, or the number of the first failed check (BAD_INPUT_TEXT)."""
    n = y0.shape[0]
    if not (math.isfinite(t0) and math.isfinite(t_end) and t_end >= t0):
        return 2
    if not (rtol > 0.0 and math.isfinite(rtol)):
        return 3
    if atol.shape[0] != n:
        return 4
    for i in range(n):
        if not (atol[i] > 0.0 and math.isfinite(atol[i])):
            return 4
    if groups.shape[0] != n:
        return 5
    for i in range(n):
        if groups[i] < 0 or groups[i] >= n:
            return 5
    if jac_indptr.shape[0] != n + 1 or jac_indptr[0] != 0 or jac_indptr[n] != jac_indices.shape[0]:
        return 6
    for j in range(n):
        if jac_indptr[j + 1] < jac_indptr[j]:
            return 6
    for q in range(jac_indices.shape[0]):
        if jac_indices[q] < 0 or jac_indices[q] >= n:
            return 6
    if te_ids.shape[0] != te_times.shape[0]:
        return 8
    for i in range(te_times.shape[0]):
        if not math.isfinite(te_times[i]) or (i > 0 and te_times[i] < te_times[i - 1]):
            return 8
    for i in range(samples.shape[0]):
        s = samples[i]
        if not (s >= t0 and s <= t_end) or (i > 0 and s < samples[i - 1]):
            return 9
    cap = out_t.shape[0]
    if out_y.shape[0] != cap or out_y.shape[1] != n or out_v.shape[0] != cap:
        return 10
    if fail_y.shape[0] != n:
        return 11
    return 0


@_inner_alloc
def _group_columns(groups, jac_indptr, jac_indices, gptr, gcols):
    """Columns by group (CSR-like: group g owns gcols[gptr[g]:gptr[g+1]]); 0, or 7 when two
    columns of one group share a row of the pattern."""
    n = groups.shape[0]
    for g in range(gptr.shape[0]):
        gptr[g] = 0
    for j in range(n):
        gptr[groups[j] + 1] += 1
    for g in range(gptr.shape[0] - 1):
        gptr[g + 1] += gptr[g]
    fill = gptr[:-1].copy()
    for j in range(n):
        g = groups[j]
        gcols[fill[g]] = j
        fill[g] += 1
    mark = np.full(n, -1, np.int64)
    for g in range(gptr.shape[0] - 1):
        for p in range(gptr[g], gptr[g + 1]):
            j = gcols[p]
            for q in range(jac_indptr[j], jac_indptr[j + 1]):
                i = jac_indices[q]
                if mark[i] == g:
                    return 7
                mark[i] = g
    return 0


#: integrate's numba signature
INTEGRATE_SIG = int64(
    RHS_T, REC_T, ZC_T, EVT_T,  # the model
    float64, float64, F1, F1,  # t0, t_end, y0, modes
    float64, F1, float64, float64,  # rtol, atol, h_max, h_init
    I1, I1, I1, int64,  # groups, jac_indptr, jac_indices, jac_fd
    I1, F1, I1, F1,  # directions, te_times, te_ids, samples
    F1, F2, F2, F1, F1, I1,  # out_t, out_y, out_v, fail_y, info, stats
    I1, I1, I1, I1, I1, I1,  # sparse LU plan (sparse_lu.Plan; empty arrays: dense LU)
    I1, I1, I1, I1, I1,  # the chain (chain_jac; empty arrays: none)
)  # fmt: skip


@_jit(INTEGRATE_SIG, cache=True)
def integrate(
    rhs, rec, zc, evt, t0, t_end, y0, modes, rtol, atol, h_max, h_init, groups, jac_indptr,
    jac_indices, jac_fd, directions, te_times, te_ids, samples, out_t, out_y, out_v, fail_y,
    info, stats, sp_perm, sp_indptr, sp_indices, sp_diag, sp_jac_pos, sp_diag_pos, ch_groups,
    ch_indptr, ch_indices, ch_owner, ch_slots,
):  # fmt: skip
    """Integrate from ``t0`` to ``t_end`` with every sample, time event and state event; returns
    the status (``OK``, ``BUFFER_FULL``, ...: the module's docstring).

    Arguments (arrays C-contiguous; n = len(y0), n_zc = len(directions), n_rec = out_v.shape[1]):

    - ``rhs, rec, zc, evt``: the model, dispatchers compiled with ``RHS_SIG``, ``REC_SIG``,
      ``ZC_SIG``, ``EVT_SIG``;
    - ``t0, t_end``: float; ``y0``: float64[n], not modified; ``modes``: float64[any], the
      model's discrete state, updated in place by ``evt`` (its final value on return);
    - ``rtol``: float > 0; ``atol``: float64[n], each > 0; ``h_max``: the largest step
      (``<= 0`` or inf: none); ``h_init``: the first step (``<= 0``: Hairer's estimate);
    - ``groups``: int64[n], the group id (0..n-1) of each Jacobian column, columns of one group
      perturbed together (their pattern rows must be disjoint); ``jac_indptr``: int64[n+1],
      ``jac_indices``: int64[nnz]: the CSC pattern, rows that may be nonzero in column j
      (``arange(n)``, a full pattern: the plain dense finite-difference Jacobian);
      ``jac_fd``: 1 forward differences (one rhs call per group), 2 central (two calls per
      group, a Jacobian ~1e3 times more accurate: Rosenbrock's accuracy needs it on stiff
      problems whose eigenvalues spread over decades, see the module's docstring);
    - ``directions``: int64[n_zc], each function's direction (+1 rising, -1 falling, 0 both);
    - ``te_times``: float64[n_te] sorted, ``te_ids``: int64[n_te], the time-event table;
    - ``samples``: float64[n_s] sorted in [t0, t_end] (with t0, t_end and every time-event
      instant in it, to have a row there);
    - outputs, capacity R rows (len(samples) + the state events expected):
      ``out_t``: float64[R], ``out_y``: float64[R, n], ``out_v``: float64[R, n_rec];
      ``fail_y``: float64[n], the state where a failure happened; ``info``: float64[N_INFO]
      (``INFO_T``: the time reached or of the failure, ``INFO_H``: the last step size);
      ``stats``: int64[N_STATS] (``ST_*``; ``stats[ST_ROWS]`` rows were written);
    - the sparse LU's plan (``sparse_lu.Plan``; six empty arrays: the dense LU);
    - the chain (``chain_jac``; five empty arrays: none): ``ch_groups``: int64[n + m] the
      groups of the augmented columns, ``ch_indptr``, ``ch_indices``: its CSC pattern (rows
      0..n+p-1), ``ch_owner``: int64[p], ``ch_slots``: int64[3] (flag, u and v offsets in
      ``modes``).  The plain pattern and groups still give the LU its pattern.
    """
    if stats.shape[0] < N_STATS or info.shape[0] < N_INFO:
        if stats.shape[0] > ST_DETAIL:
            stats[ST_DETAIL] = 1
        return BAD_INPUT
    for i in range(stats.shape[0]):
        stats[i] = 0
    stats[ST_ZC_INDEX] = -1
    for i in range(info.shape[0]):
        info[i] = 0.0
    info[INFO_T] = t0
    bad = _check_inputs(
        t0, t_end, y0, rtol, atol, groups, jac_indptr, jac_indices, te_times, te_ids, samples,
        out_t, out_y, out_v, fail_y,
    )  # fmt: skip
    n = y0.shape[0]
    n_groups = 0
    if bad == 0:
        for j in range(n):
            n_groups = max(n_groups, groups[j] + 1)
    gptr = np.zeros(n_groups + 1, np.int64)
    gcols = np.zeros(n, np.int64)
    if bad == 0:
        bad = _group_columns(groups, jac_indptr, jac_indices, gptr, gcols)
    if bad == 0 and jac_fd != 1 and jac_fd != 2:
        bad = 12
    chain = ch_slots.shape[0] > 0
    if bad == 0 and chain:
        bad = chain_check(ch_groups, ch_indptr, ch_indices, ch_owner, ch_slots, n, modes.shape[0])
    if bad != 0:
        stats[ST_DETAIL] = bad
        return BAD_INPUT
    n_zc = directions.shape[0]
    n_te = te_times.shape[0]
    hmax = h_max if h_max > 0.0 else np.inf

    # work arrays, once per call
    y = y0.copy()
    f0 = np.zeros(n)
    ft = np.zeros(n)
    ytmp = np.zeros(n)
    ftmp = np.zeros(n)
    fminus = np.zeros(n)
    dminus = np.zeros(n)
    ynew = np.zeros(n)
    yint = np.zeros(n)
    delta = np.zeros(n)
    K = np.zeros((N_STAGES, n))
    bvec = np.zeros(n)
    jac = np.zeros((n, n))
    sparse = n > 0 and sp_perm.shape[0] == n
    lu = np.zeros((0, 0)) if sparse else np.zeros((n, n))
    piv = np.zeros(n, np.int64)
    sp_values = np.zeros(sp_indices.shape[0])
    sp_work = np.zeros(n)
    cont = np.zeros((4, n))
    g_old = np.zeros(n_zc)
    g_new = np.zeros(n_zc)
    g_ref = np.zeros(n_zc)
    g_cur = np.zeros(n_zc)
    g_a = np.zeros(n_zc)
    g_b = np.zeros(n_zc)
    iw = np.zeros(3, np.int64)
    fw = np.full(1, np.nan)

    t = t0
    h_next = h_init if h_init > 0.0 else 0.0
    if not _finite(y):
        _fail_point(t, y, fail_y, info)
        return NON_FINITE
    ie = 0
    while ie < n_te and te_times[ie] < t0:
        ie += 1
    iw[IW_NEXT_EVENT] = ie
    if n_zc > 0:
        zc(t, y, modes, g_old)
        stats[ST_ZC_CALLS] += 1
    status = _instant(
        zc, evt, rec, t, y, modes, directions, te_times, te_ids, samples, g_ref, g_cur, g_old,
        out_t, out_y, out_v, fail_y, info, stats, iw, fw,
    )  # fmt: skip
    if status != OK:
        info[INFO_H] = h_next
        return status

    n_acc = 0  # accepted steps since the last (re)start: the controller's memory
    h_acc = 0.0
    err_acc = 1.0
    while t < t_end:
        ie = iw[IW_NEXT_EVENT]
        t_stop = te_times[ie] if (ie < n_te and te_times[ie] < t_end) else t_end
        while t < t_stop:
            span = t_stop - t
            if span <= TINY_SEGMENT_ULPS * _ulp(max(abs(t), abs(t_stop))):
                # ---- a tiny segment: one explicit Euler step
                euler = True
                iw[IW_SINCE_SAMPLE] += 1
                if iw[IW_SINCE_SAMPLE] > MAX_STEPS_BETWEEN_SAMPLES:
                    _fail_point(t, y, fail_y, info)
                    info[INFO_H] = span
                    return STUCK
                rhs(t, y, modes, f0)
                stats[ST_RHS] += 1
                if not _finite(f0):
                    _fail_point(t, y, fail_y, info)
                    info[INFO_H] = span
                    return NON_FINITE
                for i in range(n):
                    ynew[i] = y[i] + span * f0[i]
                    cont[0, i] = y[i]
                    cont[1, i] = ynew[i]
                    cont[2, i] = 0.0
                    cont[3, i] = 0.0
                if not _finite(ynew):
                    _fail_point(t_stop, ynew, fail_y, info)
                    info[INFO_H] = span
                    return NON_FINITE
                stats[ST_STEPS] += 1
                t_new = t_stop
                h = span
            else:
                # ---- a Rosenbrock step: f, df/dt, J at (t, y), then attempts until accepted
                euler = False
                rhs(t, y, modes, f0)
                stats[ST_RHS] += 1
                if not _finite(f0):
                    _fail_point(t, y, fail_y, info)
                    info[INFO_H] = h_next
                    return NON_FINITE
                dt = math.sqrt(EPS * max(1e-5, abs(t)))
                if dt > 0.5 * span:
                    dt = 0.5 * span
                t_dt = t + dt
                dt = t_dt - t
                rhs(t_dt, y, modes, ftmp)
                stats[ST_RHS] += 1
                if not _finite(ftmp):
                    _fail_point(t_dt, y, fail_y, info)
                    info[INFO_H] = h_next
                    return NON_FINITE
                for i in range(n):
                    ft[i] = (ftmp[i] - f0[i]) / dt
                if chain:
                    calls = chain_jacobian(
                        rhs, t, y, f0, modes, atol, rtol, CBRT_EPS if jac_fd == 2 else SQRT_EPS,
                        jac_fd, jac, ch_groups, ch_indptr, ch_indices, ch_owner, ch_slots, fail_y,
                    )  # fmt: skip
                    status = OK
                    if calls < 0:  # fail_y holds the perturbed state
                        info[INFO_T] = t
                        status = NON_FINITE
                    else:
                        stats[ST_RHS] += calls
                        stats[ST_JACOBIANS] += 1
                else:
                    status = _jacobian(
                        rhs, t, y, f0, modes, atol, rtol, gptr, gcols, jac_indptr, jac_indices,
                        jac_fd, jac, ytmp, ftmp, fminus, delta, dminus, stats, fail_y, info,
                    )  # fmt: skip
                if status != OK:
                    info[INFO_H] = h_next
                    return status
                if not (h_next > 0.0):
                    h_next = _hinit(
                        rhs, t, y, f0, modes, atol, rtol, min(hmax, span), ytmp, ftmp, stats
                    )
                h = min(h_next, hmax)
                reject_prev = False
                nonfinite = False
                while True:
                    h_free = h
                    landing = t + 1.0001 * h >= t_stop
                    if landing:
                        h = span
                    t_new = t_stop if landing else t + h
                    if not landing and (h < 8.0 * _ulp(t) or t_new == t):
                        if not nonfinite:
                            _fail_point(t, y, fail_y, info)
                        info[INFO_H] = h
                        return NON_FINITE if nonfinite else STEP_TOO_SMALL
                    iw[IW_SINCE_SAMPLE] += 1
                    if iw[IW_SINCE_SAMPLE] > MAX_STEPS_BETWEEN_SAMPLES:
                        _fail_point(t, y, fail_y, info)
                        info[INFO_H] = h
                        return STUCK
                    stats[ST_LU] += 1
                    if sparse:
                        singular = sparse_factor(
                            jac, jac_indptr, jac_indices, 1.0 / (GAMMA * h), sp_perm, sp_indptr,
                            sp_indices, sp_diag, sp_jac_pos, sp_diag_pos, sp_values, sp_work,
                        )  # fmt: skip
                    else:
                        singular = _factor(jac, 1.0 / (GAMMA * h), lu, piv)
                    if singular != 0:
                        stats[ST_REJECTED] += 1
                        reject_prev = True
                        h = 0.5 * h
                        continue
                    ok = True
                    inv_h = 1.0 / h
                    for s in range(N_STAGES):
                        if s == 0:
                            hd = h * D[0]
                            for i in range(n):
                                bvec[i] = f0[i] + hd * ft[i]
                        else:
                            for i in range(n):
                                acc = y[i]
                                for j in range(s):
                                    acc += A[s, j] * K[j, i]
                                ytmp[i] = acc
                            t_s = t_new if ALPHA[s] == 1.0 else t + ALPHA[s] * h
                            rhs(t_s, ytmp, modes, ftmp)
                            stats[ST_RHS] += 1
                            if not _finite(ftmp):
                                _fail_point(t_s, ytmp, fail_y, info)
                                ok = False
                                break
                            hd = h * D[s]
                            for i in range(n):
                                acc = ftmp[i] + hd * ft[i]
                                for j in range(s):
                                    acc += C[s, j] * inv_h * K[j, i]
                                bvec[i] = acc
                        if sparse:
                            sparse_solve(
                                sp_perm, sp_indptr, sp_indices, sp_diag, sp_values, bvec, sp_work
                            )
                        else:
                            lu_solve(lu, piv, bvec)
                        for i in range(n):
                            K[s, i] = bvec[i]
                    err = 0.0
                    if ok:
                        for i in range(n):
                            yn = y[i]
                            e = 0.0
                            for j in range(N_STAGES):
                                yn += M[j] * K[j, i]
                                e += E_ERR[j] * K[j, i]
                            ynew[i] = yn
                            sc = atol[i] + rtol * max(abs(y[i]), abs(yn))
                            err += (e / sc) ** 2
                        err = math.sqrt(err / max(n, 1))
                        if not (math.isfinite(err) and _finite(ynew)):
                            _fail_point(t_new, ynew, fail_y, info)
                            ok = False
                    if not ok:
                        stats[ST_REJECTED] += 1
                        nonfinite = True
                        reject_prev = True
                        h = 0.25 * h
                        continue
                    nonfinite = False
                    shrink = FAC_SHRINK_FIRST if n_acc == 0 else FAC_SHRINK
                    fac = min(shrink, max(1.0 / FAC_GROW, err**ERR_EXPONENT / SAFE))
                    if err <= 1.0:
                        if n_acc > 0:  # Gustafsson's predictive controller (rodas.f, PRED)
                            fgus = (h_acc / h) * (err * err / err_acc) ** ERR_EXPONENT / SAFE
                            fac = max(fac, min(FAC_SHRINK, max(1.0 / FAC_GROW, fgus)))
                        h_acc = h
                        err_acc = max(1e-2, err)
                        h_new = h / fac
                        if reject_prev:
                            h_new = min(h_new, h)
                        if landing:  # a step cut to land keeps the guess it was cut from
                            h_new = max(h_new, h_free)
                        h_next = h_new
                        n_acc += 1
                        stats[ST_STEPS] += 1
                        break
                    stats[ST_REJECTED] += 1
                    reject_prev = True
                    h = h / fac
                for i in range(n):
                    cont[0, i] = y[i]
                    cont[1, i] = ynew[i]
                    d2 = 0.0
                    d3 = 0.0
                    for j in range(N_STAGES):
                        d2 += H_DENSE[0, j] * K[j, i]
                        d3 += H_DENSE[1, j] * K[j, i]
                    cont[2, i] = d2
                    cont[3, i] = d3
            # ---- the step from t to t_new (dense output in cont) is accepted: state events?
            # g is compared over the step's sub-intervals between N_ZC_PROBES interior points
            j_ev = -1
            te = t_new
            if n_zc > 0:
                zc(t_new, ynew, modes, g_new)
                stats[ST_ZC_CALLS] += 1
                t_a = t
                for j in range(n_zc):
                    g_a[j] = g_old[j]
                n_sub = 1 if euler else N_ZC_PROBES + 1
                for q in range(1, n_sub + 1):
                    if q < n_sub:
                        t_b = t + h * (q / n_sub)
                        _dense(cont, t, h, t_b, yint)
                        zc(t_b, yint, modes, g_b)
                        stats[ST_ZC_CALLS] += 1
                    else:
                        t_b = t_new
                        for j in range(n_zc):
                            g_b[j] = g_new[j]
                    te = t_b
                    for j in range(n_zc):
                        if crossed(g_a[j], g_b[j], directions[j]):
                            sgn = 1.0 if g_b[j] > 0.0 else -1.0
                            if j_ev < 0:
                                te = _locate(
                                    zc, cont, t, h, t_a, sgn * g_a[j], t_b, sgn * g_b[j], j,
                                    sgn, modes, yint, g_cur, stats,
                                )  # fmt: skip
                                j_ev = j
                            else:  # an earlier root of this one?
                                _dense(cont, t, h, te, yint)
                                zc(te, yint, modes, g_cur)
                                stats[ST_ZC_CALLS] += 1
                                if sgn * g_cur[j] > 0.0:
                                    te = _locate(
                                        zc, cont, t, h, t_a, sgn * g_a[j], te, sgn * g_cur[j],
                                        j, sgn, modes, yint, g_cur, stats,
                                    )  # fmt: skip
                                    j_ev = j
                    if j_ev >= 0:
                        break
                    t_a = t_b
                    for j in range(n_zc):
                        g_a[j] = g_b[j]
            if j_ev >= 0:
                status = _emit_dense(
                    rec, samples, te, False, cont, t, h, modes, yint, out_t, out_y, out_v,
                    stats, iw,
                )  # fmt: skip
                if status != OK:
                    _fail_point(t, y, fail_y, info)
                    info[INFO_H] = h_next
                    return status
                if te == t_new:
                    for i in range(n):
                        y[i] = ynew[i]
                else:
                    _dense(cont, t, h, te, y)
                t = te
                for j in range(n_zc):
                    g_ref[j] = g_a[j]
                status = _settle(
                    zc, evt, rec, t, y, modes, directions, g_ref, g_cur, out_t, out_y, out_v,
                    fail_y, info, stats, iw, fw,
                )  # fmt: skip
                if status == OK and t < t_stop:
                    status = _emit_at(rec, samples, t, y, modes, out_t, out_y, out_v, stats, iw)
                    if status != OK:
                        _fail_point(t, y, fail_y, info)
                if status != OK:
                    info[INFO_H] = h_next
                    return status
                zc(t, y, modes, g_old)
                stats[ST_ZC_CALLS] += 1
                n_acc = 0
            else:
                k_s = stats[ST_SAMPLES]
                status = OK
                if k_s < samples.shape[0] and samples[k_s] <= t_new:
                    status = _emit_dense(
                        rec, samples, t_new, t_new < t_stop, cont, t, h, modes, yint, out_t,
                        out_y, out_v, stats, iw,
                    )  # fmt: skip
                if status != OK:
                    _fail_point(t, y, fail_y, info)
                    info[INFO_H] = h_next
                    return status
                for i in range(n):
                    y[i] = ynew[i]
                t = t_new
                for j in range(n_zc):
                    g_old[j] = g_new[j]
        # ---- at the stop: its time events, the state events across their jump, its samples
        if iw[IW_NEXT_EVENT] < n_te and te_times[iw[IW_NEXT_EVENT]] == t:
            n_acc = 0
        status = _instant(
            zc, evt, rec, t, y, modes, directions, te_times, te_ids, samples, g_ref, g_cur,
            g_old, out_t, out_y, out_v, fail_y, info, stats, iw, fw,
        )  # fmt: skip
        if status != OK:
            info[INFO_H] = h_next
            return status
    info[INFO_T] = t
    info[INFO_H] = h_next
    return OK


# ---------------------------------------------------------------------------------------------
# Python side: patterns, groups, messages and a convenience driver


#: the sparse-LU arguments of ``integrate`` that select the dense LU
DENSE_PLAN = tuple(np.zeros(0, np.int64) for _ in range(6))
#: the chain arguments of ``integrate`` that select the plain grouped Jacobian
NO_CHAIN = tuple(np.zeros(0, np.int64) for _ in range(5))
#: below this many states the dense LU is as fast (its loops are shorter than the plan's)
SPARSE_MIN_STATES = 40


def use_sparse(nnz: int, n: int) -> bool:
    """The sparse LU pays from ``SPARSE_MIN_STATES`` states on, for a pattern under half full."""
    return n >= SPARSE_MIN_STATES and nnz < 0.5 * n * n


def sparse_plan(indptr: np.ndarray, indices: np.ndarray, n: int) -> tuple[np.ndarray, ...]:
    """``integrate``'s sparse-LU arguments for a CSC pattern (``sparse_lu.plan``)."""
    from blockflow.compiled.sparse_lu import plan

    p = plan(indptr, indices, n)
    return (p.perm, p.indptr, p.indices, p.diag, p.jac_pos, p.diag_pos)


def csc_pattern(pattern, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(jac_indptr, jac_indices)`` of a Jacobian pattern: ``None`` (dense), a boolean
    ``(n, n)`` array (``[i, j]``: row i of column j may be nonzero), or such a pair already."""
    if pattern is None:
        indptr = np.arange(0, n * n + 1, max(n, 1), dtype=np.int64)  # n = 0: [0]
        indices = np.tile(np.arange(n, dtype=np.int64), n)
        return indptr, indices
    if isinstance(pattern, tuple):
        indptr, indices = pattern
        return np.ascontiguousarray(indptr, np.int64), np.ascontiguousarray(indices, np.int64)
    mask = np.asarray(pattern, dtype=bool)
    if mask.shape != (n, n):
        raise ValueError(f"jac_pattern: shape {mask.shape}, expected ({n}, {n})")
    counts = mask.sum(axis=0)
    indptr = np.concatenate(([0], np.cumsum(counts))).astype(np.int64)
    indices = np.concatenate([np.nonzero(mask[:, j])[0] for j in range(n)] or [[]])
    return indptr, np.ascontiguousarray(indices, np.int64)


def column_groups(jac_indptr, jac_indices, n: int) -> np.ndarray:
    """Greedy column grouping (Curtis, Powell & Reid 1974): each column joins the lowest group
    none of whose columns shares a row with it.  ``int64[n]`` group ids for ``integrate``."""
    groups = np.zeros(n, np.int64)
    rows_of_group: list[set] = []
    for j in range(n):
        rows = set(int(i) for i in jac_indices[jac_indptr[j] : jac_indptr[j + 1]])
        for g, taken in enumerate(rows_of_group):
            if not (taken & rows):
                taken |= rows
                groups[j] = g
                break
        else:
            groups[j] = len(rows_of_group)
            rows_of_group.append(rows)
    return groups


def status_message(status: int, stats, info) -> str:
    """The status as text, with what the compiled run left in ``stats`` and ``info``."""
    t = float(info[INFO_T])
    if status == OK:
        return "ok"
    if status == BUFFER_FULL:
        return f"buffer full at t = {t:.9g} s after {int(stats[ST_ROWS])} rows"
    if status == CHATTERING:
        return (
            f"chattering: zero-crossing function {int(stats[ST_ZC_INDEX])} fired more than "
            f"{MAX_EVENTS_AT_ONE_INSTANT} times at t = {t:.9g} s"
        )
    if status == STUCK:
        return (
            f"stuck at t = {t:.9g} s: more than {MAX_STEPS_BETWEEN_SAMPLES} steps since the "
            f"last sample, step size {float(info[INFO_H]):.3g} s"
        )
    if status == NON_FINITE:
        return f"non-finite derivative or state at t = {t:.9g} s"
    if status == STEP_TOO_SMALL:
        return f"step size too small at t = {t:.9g} s: {float(info[INFO_H]):.3g} s"
    if status == BAD_INPUT:
        return f"bad input: {BAD_INPUT_TEXT.get(int(stats[ST_DETAIL]), 'unknown')}"
    return f"status {status}"


def solve(
    rhs,
    rec,
    zc,
    evt,
    t0: float,
    t_end: float,
    y0,
    *,
    modes=None,
    n_rec: int = 0,
    directions=None,
    rtol: float = 1e-6,
    atol=1e-9,
    h_max: float = 0.0,
    h_init: float = 0.0,
    groups=None,
    jac_pattern=None,
    jac_fd: int = 2,
    te_times=None,
    te_ids=None,
    samples=None,
    max_state_events: int = 1000,
    max_rows: int = 10_000_000,
    sparse: bool | None = None,
    chain=None,
) -> dict:
    """:func:`integrate` with the outputs allocated, rerun with 4x the rows on ``BUFFER_FULL``
    (up to ``max_rows``), the rows trimmed.

    ``samples`` defaults to t0, t_end and every time-event instant in between; given, it is
    used as it is.  ``atol``: scalar or per state; ``directions``: one per zero-crossing
    function (default: none); ``te_ids`` default to ``arange(len(te_times))``; ``groups``
    default to one column per group; ``jac_pattern``: see :func:`csc_pattern`; ``sparse``: the
    linear solves by the sparse LU on the pattern (``sparse_lu``; None: when the pattern is
    sparse enough to pay, ``use_sparse``) or the dense one; ``chain``: None, or the five
    chain arrays of :func:`integrate` (``groups, indptr, indices, owner, slots``).

    Returns a dict: ``t, y, v`` (rows), ``status`` (int), ``message`` (text), ``stats`` (a dict
    by ``STATS_NAMES``), ``modes`` (final), ``t_fail, y_fail`` (where a failure happened),
    ``h`` (last step size), ``runs`` (calls of integrate)."""
    y0 = np.ascontiguousarray(y0, dtype=np.float64).reshape(-1)
    n = y0.size
    modes0 = np.ascontiguousarray(
        np.zeros(0) if modes is None else np.asarray(modes, np.float64).reshape(-1)
    )
    atol_v = np.array(np.broadcast_to(np.asarray(atol, np.float64), (n,)), dtype=np.float64)
    dirs = np.ascontiguousarray(
        np.zeros(0, np.int64) if directions is None else np.asarray(directions, np.int64)
    ).reshape(-1)
    te_t = np.ascontiguousarray(
        np.zeros(0) if te_times is None else np.asarray(te_times, np.float64)
    ).reshape(-1)
    te_i = np.ascontiguousarray(
        np.arange(te_t.size, dtype=np.int64) if te_ids is None else np.asarray(te_ids, np.int64)
    ).reshape(-1)
    if samples is None:
        inside = te_t[(te_t >= t0) & (te_t <= t_end)]
        samples = np.union1d(np.array([t0, t_end], dtype=np.float64), inside)
    samp = np.ascontiguousarray(samples, dtype=np.float64).reshape(-1)
    indptr, indices = csc_pattern(jac_pattern, n)
    grp = np.ascontiguousarray(
        np.arange(n, dtype=np.int64) if groups is None else np.asarray(groups, np.int64)
    ).reshape(-1)
    if sparse is None:
        sparse = use_sparse(indices.size, n)
    lu_plan = sparse_plan(indptr, indices, n) if sparse and n else DENSE_PLAN
    chain_args = (
        NO_CHAIN
        if chain is None
        else tuple(np.ascontiguousarray(a, np.int64).reshape(-1) for a in chain)
    )
    cap = samp.size + max(int(max_state_events), 0)
    runs = 0
    while True:
        runs += 1
        out_t = np.zeros(cap)
        out_y = np.zeros((cap, n))
        out_v = np.zeros((cap, int(n_rec)))
        fail_y = np.zeros(n)
        info = np.zeros(N_INFO)
        stats = np.zeros(N_STATS, np.int64)
        md = modes0.copy()
        status = integrate(
            rhs, rec, zc, evt, float(t0), float(t_end), y0, md, float(rtol), atol_v,
            float(h_max), float(h_init), grp, indptr, indices, int(jac_fd), dirs, te_t, te_i, samp,
            out_t, out_y, out_v, fail_y, info, stats, *lu_plan, *chain_args,
        )  # fmt: skip
        if status == BUFFER_FULL and cap < max_rows:
            cap = min(4 * cap, int(max_rows))
            continue
        break
    rows = int(stats[ST_ROWS])
    return {
        "t": out_t[:rows].copy(),
        "y": out_y[:rows].copy(),
        "v": out_v[:rows].copy(),
        "status": int(status),
        "message": status_message(status, stats, info),
        "stats": {name: int(stats[i]) for i, name in enumerate(STATS_NAMES)},
        "modes": md,
        "t_fail": float(info[INFO_T]),
        "y_fail": fail_y,
        "h": float(info[INFO_H]),
        "runs": runs,
    }
