"""An independent hand-written model of the digital cylinder (shared/spec/benchmark.md).

One monolithic right-hand side in plain Python/numpy, integrated with scipy (odeint's LSODA, or
solve_ivp's Radau / DOP853), restarted at every input corner (ramp) or pulse edge (staircase).
No blockflow block is used: blockflow is only asked for the *values* of a diagram's parameters
(``blockflow.load_diagram(path).globals``, in SI), and :func:`from_diagram` checks that the
blocks of the diagram really use those values with the physics written here (block types,
choices such as the cubic orifice or the clearance-limited area), so a diagram change that this
model does not follow fails loudly instead of passing silently.

Two feedback formulations, the same plant:

* ``"signal"`` (fig11, paper Fig. 11): opening ``x_v = clip(x_m - sigma x_p, +-spool_stroke)``;
* ``"sleeve"`` (fig15, paper Figs. 5, 14, 15): the spool is imposed at ``x_m``, the sleeve at
  ``x_sl``, opening ``x_v = x_m - x_sl``; the sleeve is driven at the velocity
  ``dx_sl/dt = k v_p + (k x_p - x_sl) / tau_sl`` (velocity path plus a displacement pin through
  the two scale-factor gains ``k``), so ``x_sl = k x_p`` whenever it starts there.

Plant (benchmark.md):

* areas with radial clearance ``A_PA = w sqrt(max(x_v,0)^2 + c^2)``,
  ``A_AT = w sqrt(max(-x_v,0)^2 + c^2)``, ``w = pi d_spool``;
* turbulent orifice ``Q = Cd A sqrt(2/rho) sqrt_reg(dp)``, the square root replaced below
  ``dp_tr`` by the odd cubic ``sqrt(dp_tr) (1.25 s - 0.25 s^3)``, ``s = dp / dp_tr``;
* cap chamber ``dp1/dt = beta / (V0 + A1 x_p) (Q_PA - Q_AT - A1 v)``;
* piston ``m dv/dt = p1 A1 - ps A2 - F_load - b v + F_stop``, ``dx_p/dt = v``, with push-only
  elastic end stops at ``x_lo`` and the stroke;
* start ``x_p = 0``, ``v = 0``, ``p1 = (ps A2 + F_load) / A1``.

Input: 240 pulses of ``lead step / 2 pi`` (0.0125 mm) at ``f`` from ``t0 = 0.05 s``, hold until
``t1 = max(1 s, t0 + 240/f + 0.35 s)``, 240 back, hold until ``t2 = max(2 s, t1 + 240/f +
0.4 s)``; ramp (linear at ``f`` pulses/s) or staircase (a jump at each edge ``start + k/f``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from pathlib import Path

import numpy as np
from scipy.integrate import odeint, solve_ivp


@dataclasses.dataclass(frozen=True)
class Params:
    """All SI.  Defaults: benchmark.md, typed from its tables (not read from any diagram)."""

    ps: float = 9e6  # supply
    pL: float = 3e6  # loading-cylinder pressure
    f: float = 400.0  # pulse frequency
    form: str = "ramp"  # ramp | staircase
    pulses: int = 240
    step: float = math.radians(1.5)  # motor step angle
    lead: float = 3e-3  # spool screw pitch
    t0: float = 0.05
    sigma: float = 1.0  # signal feedback coefficient
    k: float = 1.0  # sleeve scale factor
    tau_sl: float = 1e-3  # sleeve drive: decay time of a sleeve/piston mismatch
    D: float = 0.160
    d_rod: float = 0.100
    dL: float = 0.080
    stroke: float = 0.220
    x_lo: float = -1e-3
    d_spool: float = 0.018
    spool_stroke: float = 2e-3
    c: float = 5e-6
    Cd: float = 0.7
    dp_tr: float = 1e4
    beta: float = 1.7e9
    rho: float = 850.0
    mass: float = 200.0
    b: float = 5e4
    V0: float = 0.2e-3
    k_stop: float = 1e9
    c_stop: float = 1e5

    # -- derived quantities, by hand ------------------------------------------------------------
    @property
    def A1(self) -> float:
        return math.pi / 4 * self.D**2

    @property
    def A2(self) -> float:
        return math.pi / 4 * (self.D**2 - self.d_rod**2)

    @property
    def F_load(self) -> float:
        return self.pL * math.pi / 4 * self.dL**2

    @property
    def w(self) -> float:
        return math.pi * self.d_spool

    @property
    def p_bal(self) -> float:
        return (self.ps * self.A2 + self.F_load) / self.A1

    @property
    def x_step(self) -> float:
        """Spool travel per pulse (0.0125 mm)."""
        return self.lead * self.step / (2 * math.pi)

    @property
    def t_move(self) -> float:
        return self.pulses / self.f

    @property
    def t1(self) -> float:
        """Start of the retraction: 1 s, later if the ramp does not leave a 0.35 s hold."""
        return max(1.0, self.t0 + self.t_move + 0.35)

    @property
    def t2(self) -> float:
        """End of the run: 2 s, later if the ramp does not leave a 0.40 s hold."""
        return max(2.0, self.t1 + self.t_move + 0.40)


# ---- reading a diagram's values (the physics stays here) --------------------------------------
#: Params field -> the diagram global it is read from
GLOBALS = {
    "ps": "ps",
    "pL": "pL",
    "f": "f",
    "form": "form",
    "pulses": "pulses",
    "step": "step",
    "lead": "lead",
    "t0": "t0",
    "D": "D",
    "d_rod": "d_rod",
    "dL": "dL",
    "stroke": "stroke",
    "x_lo": "x_lo",
    "d_spool": "d_spool",
    "spool_stroke": "spool_stroke",
    "c": "c",
    "Cd": "Cd",
    "dp_tr": "dp_tr",
    "mass": "mass",
    "b": "b",
    "V0": "V0",
    "k_stop": "k_stop",
    "c_stop": "c_stop",
}


class DiagramMismatch(AssertionError):
    """The diagram no longer has the physics this hand-written model integrates."""


def _choice(inst, name: str) -> str:
    param = next(p for p in inst.cls.params if p.name == name)
    return param.choices[int(inst.params[name])]


def _same(what: str, got, want, rel: float = 1e-12) -> None:
    if isinstance(want, str) or isinstance(got, str):
        ok = got == want
    else:
        ok = math.isclose(float(got), float(want), rel_tol=rel, abs_tol=1e-300)
    if not ok:
        raise DiagramMismatch(f"{what} = {got!r}; tests/cylinder_model.py assumes {want!r}")


def from_diagram(path: str | Path, overrides: dict[str, str] | None = None) -> tuple[Params, str]:
    """(parameters, formulation) of fig11_signal_feedback or fig15_sleeve_followup.

    Values come from the diagram's globals; each block the model stands in for is checked to be
    of the expected type, with the expected choices, and to use those values."""
    import blockflow  # only to read the values

    d = blockflow.load_diagram(path, dict(overrides or {}))
    g, inst = d.globals, d.instances
    name = Path(path).name

    def block(bid: str, code: str):
        if bid not in inst or inst[bid].cls.code != code:
            got = inst[bid].cls.code if bid in inst else "missing"
            raise DiagramMismatch(f"{name}: block {bid} is {got}; the model assumes {code}")
        return inst[bid]

    values = {field: g[key] for field, key in GLOBALS.items()}
    values["pulses"] = int(round(values["pulses"]))
    if "sleeve" in inst:
        formulation = "sleeve"
        values.update(k=g["k"], tau_sl=g["tau_sl"])
        edges = ("BRO011", "BRO012")
    else:
        formulation = "signal"
        values["sigma"] = g["sigma"]
        edges = ("BAO011", "BAO012")
    values["rho"] = inst["pa"].params["rho"]
    values["beta"] = inst["cap"].params["beta"]
    p = Params(**values)

    # the input program
    _same(f"{name}: t1", g["t1"], p.t1)
    _same(f"{name}: t2", g["t2"], p.t2)
    if "experiment.t_end" not in (overrides or {}):
        _same(f"{name}: experiment.t_end", d.experiment.t_end, p.t2)
    motor = block("motor", "STEPPER")
    _same(f"{name}: motor.frequency", motor.params["frequency"], p.f)
    _same(f"{name}: motor.step_angle", motor.params["step_angle"], p.step)
    _same(f"{name}: motor.form", _choice(motor, "form"), p.form)
    moves = motor.params["moves"]
    want = ((p.t0, p.pulses), (p.t1, -p.pulses))
    if len(moves) != 2 or any(
        not math.isclose(a, b, rel_tol=1e-12)
        for m, w in zip(moves, want, strict=True)
        for a, b in zip(m, w, strict=True)
    ):
        raise DiagramMismatch(f"{name}: motor.moves = {moves}; the model assumes {want}")
    _same(f"{name}: command.k", block("command", "GA00").params["k"], p.lead / (2 * math.pi))
    # the feedback path
    if formulation == "signal":
        _same(f"{name}: feedback.k", block("feedback", "GA00").params["k"], p.sigma)
        lim = block("limit", "SAT0").params
        _same(f"{name}: limit.lower", lim["lower"], -p.spool_stroke)
        _same(f"{name}: limit.upper", lim["upper"], p.spool_stroke)
        block("drive", "XVLC01")
        block("position", "XVSG0")
    else:
        block("drive", "XVLC01")
        block("rod", "FVXSG1")
        block("sleeve_sense", "FVXSG1")
        _same(f"{name}: kv.k", block("kv", "GA00").params["k"], p.k)
        _same(f"{name}: kx.k", block("kx", "GA00").params["k"], p.k)
        _same(f"{name}: pin.k", block("pin", "GA00").params["k"], 1.0 / p.tau_sl)
        _same(f"{name}: sleeve.x0", block("sleeve", "VELC02").params["x0"], 0.0)
        block("mismatch", "JUN3M")
        block("sleeve_speed", "JUN3M")
    # the valve edges
    for bid, code in zip(("pa", "at"), edges, strict=True):
        e = block(bid, code).params
        for key, want_v in (
            ("d", p.d_spool),
            ("c", p.c),
            ("Cq", p.Cd),
            ("dp_tr", p.dp_tr),
            ("lap", 0.0),
        ):
            _same(f"{name}: {bid}.{key}", e[key], want_v)
        _same(f"{name}: {bid}.rho", e["rho"], p.rho)
        for key, want_c in (
            ("regime", "cubic"),
            ("area_model", "clearance"),
            ("flow_force", "off"),
        ):
            _same(f"{name}: {bid}.{key}", _choice(inst[bid], key), want_c)
    _same(f"{name}: supply.p_s", block("supply", "PS000").params["p_s"], p.ps)
    _same(f"{name}: tank.p_t", block("tank", "TK000").params["p_t"], 0.0)
    cap = block("cap", "BHC11").params
    _same(f"{name}: cap.V0", cap["V0"], p.V0)
    _same(f"{name}: cap.p0", cap["p0"], p.p_bal)
    # the cylinder
    pis = block("piston", "MECMAS21")
    for key, want_v in (
        ("m", p.mass),
        ("xmin", p.x_lo),
        ("xmax", p.stroke),
        ("kc", p.k_stop),
        ("cc", p.c_stop),
        ("cv", 0.0),
        ("Fc", 0.0),
        ("Fs", 0.0),
        ("theta", 0.0),
        ("x0", 0.0),
        ("v0", 0.0),
    ):
        _same(f"{name}: piston.{key}", pis.params[key], want_v)
    _same(f"{name}: piston.stops", _choice(pis, "stops"), "elastic")
    _same(f"{name}: cap_face.D", block("cap_face", "BAP12").params["D"], p.D)
    gap = block("gap", "BAF01").params
    _same(f"{name}: gap.b", gap["b"], p.b)
    _same(f"{name}: gap.c (no piston leakage)", gap["c"], 0.0)
    rod = block("rod_face", "BAP11").params
    _same(f"{name}: rod_face.D", rod["D"], p.D)
    _same(f"{name}: rod_face.d", rod["d"], p.d_rod)
    _same(f"{name}: load_value.k", block("load_value", "CONS00").params["k"], p.F_load)
    block("load", "FORC")
    return p, formulation


# ---- the input ------------------------------------------------------------------------------
def _move_starts(p: Params) -> tuple[float, float]:
    return p.t0, max(p.t1, p.t0 + p.t_move)


def edges(p: Params) -> tuple[np.ndarray, np.ndarray]:
    """Pulse edge times of the extension and of the retraction (``start + k/f``)."""
    k = np.arange(1, p.pulses + 1)
    s1, s2 = _move_starts(p)
    return s1 + k / p.f, s2 + k / p.f


def pulse_count(t, p: Params):
    """Pulse count n(t): staircase (n jumps at each edge, the new value from the edge on) or
    its ramp (linear between the corners)."""
    t = np.asarray(t, dtype=float)
    if p.form == "staircase":
        e1, e2 = edges(p)
        n = np.searchsorted(e1, t, side="right") - np.searchsorted(e2, t, side="right")
        return n.astype(float)
    s1, s2 = _move_starts(p)
    return p.f * (np.clip(t - s1, 0.0, p.t_move) - np.clip(t - s2, 0.0, p.t_move))


def x_m(t, p: Params):
    """Spool command (input displacement) x_m(t) = n(t) lead step / (2 pi)."""
    return pulse_count(t, p) * p.x_step


def breakpoints(p: Params) -> np.ndarray:
    """Where the input is not smooth: the integrator restarts there."""
    s1, s2 = _move_starts(p)
    if p.form == "staircase":
        inner = np.concatenate(edges(p))
    else:
        inner = np.array([s1, s1 + p.t_move, s2, s2 + p.t_move])
    inner = inner[(inner > 0.0) & (inner < p.t2)]
    return np.concatenate(([0.0], inner, [p.t2]))


# ---- the plant ------------------------------------------------------------------------------
def sqrt_reg(dp: float, dp_tr: float) -> float:
    """sign(dp) sqrt(|dp|), replaced below |dp| = dp_tr by the odd cubic matching it in value
    and slope at dp_tr."""
    if dp >= dp_tr:
        return math.sqrt(dp)
    if dp <= -dp_tr:
        return -math.sqrt(-dp)
    s = dp / dp_tr
    return math.sqrt(dp_tr) * (1.25 * s - 0.25 * s * s * s)


def orifice(area: float, dp: float, p: Params) -> float:
    """Turbulent orifice flow from the high side of ``dp`` (cubic near dp = 0)."""
    return p.Cd * area * math.sqrt(2.0 / p.rho) * sqrt_reg(dp, p.dp_tr)


def areas(xv: float, p: Params) -> tuple[float, float]:
    """Clearance-limited areas of the P->A and A->T edges at opening ``xv``."""
    o_pa = xv if xv > 0.0 else 0.0
    o_at = -xv if xv < 0.0 else 0.0
    return p.w * math.sqrt(o_pa * o_pa + p.c * p.c), p.w * math.sqrt(o_at * o_at + p.c * p.c)


def stop_force(x: float, v: float, p: Params) -> float:
    """Push-only elastic end stops at x_lo and the stroke."""
    if x < p.x_lo:
        return max(p.k_stop * (p.x_lo - x) - p.c_stop * v, 0.0)
    if x > p.stroke:
        return min(-p.k_stop * (x - p.stroke) - p.c_stop * v, 0.0)
    return 0.0


def opening(y, xm: float, p: Params, formulation: str) -> float:
    if formulation == "sleeve":
        return xm - y[3]
    xv = xm - p.sigma * y[0]
    return min(max(xv, -p.spool_stroke), p.spool_stroke)


def rhs(t: float, y, p: Params, formulation: str, n_a: float, t_a: float, rate: float):
    """The whole model: state ``[x_p, v_p, p1]`` (+ ``x_sl`` for the sleeve)."""
    x, v, p1 = y[0], y[1], y[2]
    xm = (n_a + rate * (t - t_a)) * p.x_step
    xv = opening(y, xm, p, formulation)
    a_pa, a_at = areas(xv, p)
    q_pa = orifice(a_pa, p.ps - p1, p)
    q_at = orifice(a_at, p1, p)  # to tank at 0 Pa
    dp1 = p.beta / (p.V0 + p.A1 * x) * (q_pa - q_at - p.A1 * v)
    force = p1 * p.A1 - p.ps * p.A2 - p.F_load - p.b * v + stop_force(x, v, p)
    out = [v, force / p.mass, dp1]
    if formulation == "sleeve":
        out.append(p.k * v + (p.k * x - y[3]) / p.tau_sl)
    return out


def initial_state(p: Params, formulation: str) -> np.ndarray:
    y0 = [0.0, 0.0, p.p_bal]
    if formulation == "sleeve":
        y0.append(0.0)
    return np.array(y0)


SCALES = (1e-3, 1e-2, 1e6, 1e-3)  # m, m/s, Pa, m: absolute tolerance = rtol * scale


def simulate(
    p: Params,
    grid: np.ndarray | None = None,
    formulation: str = "signal",
    method: str = "LSODA",
    rtol: float = 1e-10,
) -> dict[str, np.ndarray]:
    """Integrate from 0 to t2; the states on ``grid`` (default: every 0.1 ms).

    ``method``: ``LSODA`` (scipy's odeint) or a solve_ivp method (``Radau``, ``DOP853``).  The
    integration restarts at every breakpoint, so no step straddles an input jump or corner."""
    if grid is None:
        grid = np.round(np.arange(0.0, p.t2 + 5e-5, 1e-4), 10)
    grid = np.asarray(grid, dtype=float)
    y = initial_state(p, formulation)
    atol = rtol * np.array(SCALES[: len(y)])
    out = np.full((len(grid), len(y)), np.nan)
    out[np.abs(grid) <= 1e-12] = y
    bps = breakpoints(p)
    for ta, tb in zip(bps[:-1], bps[1:], strict=True):
        if tb <= ta:
            continue
        mid = 0.5 * (ta + tb)
        n_mid = float(pulse_count(mid, p))
        if p.form == "staircase":
            n_a, rate = n_mid, 0.0
        else:
            rate = float(pulse_count(tb, p) - pulse_count(ta, p)) / (tb - ta)
            rate = round(rate / p.f) * p.f  # 0 or +-f
            n_a = n_mid - rate * (mid - ta)
        # grid points an ulp from a breakpoint take the (continuous) state there
        inside = (grid > ta + 1e-12) & (grid < tb - 1e-12)
        at_end = np.abs(grid - tb) <= 1e-12
        ts = grid[inside]
        args = (p, formulation, n_a, ta, rate)
        if method == "LSODA":
            times = np.concatenate(([ta], ts, [tb]))
            sol, info = odeint(
                rhs,
                y,
                times,
                args=args,
                tfirst=True,
                rtol=rtol,
                atol=atol,
                mxstep=1_000_000,
                full_output=True,
            )
            if info["message"] != "Integration successful.":
                raise RuntimeError(f"odeint failed on [{ta}, {tb}]: {info['message']}")
            out[inside] = sol[1:-1]
            y = sol[-1]
        else:
            sol = solve_ivp(
                rhs, (ta, tb), y, method=method, args=args, rtol=rtol, atol=atol, dense_output=True
            )
            if not sol.success:
                raise RuntimeError(f"{method} failed on [{ta}, {tb}]: {sol.message}")
            if ts.size:
                out[inside] = sol.sol(ts).T
            y = sol.y[:, -1]
        out[at_end] = y
    names = ["x", "v", "p1", "x_sl"][: len(y)]
    res = {"t": grid, **{k: out[:, i] for i, k in enumerate(names)}}
    res["x_m"] = x_m(grid, p)
    return res


def hold_opening(p: Params) -> float:
    """The analytic steady opening at a hold (leakage balance through the two clearance-limited
    edges, benchmark.md): ``(x_v^2 + c^2) / c^2 = p1 / (ps - p1)`` at ``p1 = p_bal``.

    At rest the flows balance, ``Cd w sqrt(x_v^2 + c^2) sqrt(ps - p1) = Cd w c sqrt(p1)``
    (both drops far above dp_tr), and the piston's force balance fixes ``p1 = p_bal``."""
    p1 = p.p_bal
    return p.c * math.sqrt(p1 / (p.ps - p1) - 1.0)


@functools.cache
def _run(path: str, items: tuple, method: str, rtol: float):
    p, formulation = from_diagram(path, dict(items))
    return p, formulation, simulate(p, formulation=formulation, method=method, rtol=rtol)


def run(
    path: str | Path, overrides: dict[str, str] | None = None, method="LSODA", rtol=1e-10
) -> tuple[Params, str, dict[str, np.ndarray]]:
    """(parameters, formulation, result of :func:`simulate`) for a diagram's values (cached:
    the test files share the runs)."""
    items = tuple(sorted((overrides or {}).items()))
    return _run(str(path), items, method, rtol)
