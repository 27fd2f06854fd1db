"""Analytic hold error of the digital cylinder: leakage balance, friction dead band, laminar leak.

    python3 diagrams/experiments/hold_error.py [DIAGRAM] [--set NAME=VALUE ...] [--json]

prints, for fig11 (or another diagram of its structure) with the overrides given, the
balance pressure, the balance opening, the valve's pressure gain there, the friction dead band
and the predicted positioning error e = x_m - x_p after each move.  Nothing is simulated: the
numbers follow from the diagram's parameters by the closed forms below (SI throughout).

Derivation
----------
Valve (BAO011/BAO012, ``area_model: clearance``): the P->A and A->T edges have the areas
``A_PA = w sqrt(max(x,0)^2 + c^2)``, ``A_AT = w sqrt(max(-x,0)^2 + c^2)`` (``w = pi d``,
``x = x_v = x_m - x_p`` the opening, ``c`` the radial clearance) and the turbulent law
``Q = Cq A sqrt(2 dp / rho)``; tank at 0.  Write ``K = Cq w sqrt(2/rho)``, ``a_PA = A_PA/w``,
``a_AT = A_AT/w``.  The flow into the cap chamber at pressure ``p`` with the piston at rest is

    Q(x, p) = K [a_PA(x) sqrt(ps - p) - a_AT(x) sqrt(p)] + g (ps - p)

where ``g (ps - p)`` is the laminar leakage through the piston clearance (BAF01: ``g = pi D
c_p^3 (1 + 1.5 ecc^2) / (12 mu L)``, from the annulus, held at supply, into the cap; ``g = 0``
for fig11's sealed piston).  At rest the chamber pressure settles where ``Q = 0`` (the
regularisation below ``dp_tr`` plays no part: both edges see MPa).

1. No friction, no leak (benchmark.md): the piston rests where the cap pressure is the static
   balance ``p_bal = (ps A2 + F_load) / A1``; ``Q = 0`` gives ``(x^2 + c^2)/c^2 =
   p_bal/(ps - p_bal)`` for ``p_bal >= ps/2`` (x >= 0) and ``c^2/(x^2 + c^2) = ...`` mirrored,
   ``x^2 = c^2 (ps - 2 p)/p``, below it (x < 0): the balance opening ``x_bal``.
2. Pressure sensitivity: ``Q = 0`` defines ``p(x)``; without the leak ``p = ps a_PA^2 /
   (a_PA^2 + a_AT^2)``, so ``Kp = dp/dx = 2 ps c^2 |x| / (x^2 + 2 c^2)^2``; it vanishes at
   ``x = 0`` (the clearance makes the area flat there) and peaks at ``|x| = c sqrt(2/3)``.  With
   the leak, by the implicit function theorem ``Kp = -Q_x / Q_p``, ``Q_x = K [a_PA' sqrt(ps-p)
   - a_AT' sqrt(p)]``, ``Q_p = -K [a_PA/(2 sqrt(ps-p)) + a_AT/(2 sqrt(p))] - g``.
3. Coulomb friction Fc (MECMAS21 ``friction: events``): while the piston slides, ``m dv/dt =
   A1 (p - p_bal) - b v -/+ Fc``; as it comes to rest after a move (v -> 0) the flow balance
   ``Q = A1 v -> 0`` and the force balance meet at ``p = p_bal + Fc/A1`` after an extension
   (friction opposes +v, the valve must hold a higher pressure) and ``p = p_bal - Fc/A1``
   after a retraction.  Once stuck (``x_v`` fixed) the pressure relaxes to ``p(x_v)`` and the
   piston stays stuck while ``|A1 (p(x_v) - p_bal)| <= Fs``.  So the extension ends at
   ``e_ext = x(p_bal + Fc/A1)`` and the retraction at ``e_ret = x(p_bal - Fc/A1)``, where
   ``x(p)`` is the opening with ``Q(x, p) = 0``; linearised, ``e = x_bal +/- delta`` with the
   dead band ``delta = Fc / (A1 Kp)``.  Both errors are measured as ``x_m - x_p``: the
   extension ends with the piston short of the command by more, the retraction by less.
   Stiction ``Fs > Fc`` widens the band in which a stopped piston stays stuck to
   ``[x(p_bal - Fs/A1), x(p_bal + Fs/A1)]`` (``band_lo``, ``band_hi``): the piston stick-slips
   during the ramp (the friction drops from Fs to Fc at each breakaway) and the move ends
   wherever it last sticks, anywhere in that band; ``ext`` and
   ``ret`` are then no prediction, the band is the bound every rest obeys.
4. Laminar leak: ``x(p)`` in closed form.  With ``lam = g (ps - p)/K``, at ``x = 0`` the cap
   fills when ``Q0 = c (sqrt(ps-p) - sqrt(p)) + lam > 0``; then the opening is negative,
   ``x = -sqrt((c sqrt(ps-p) + lam)^2 / p - c^2)``; otherwise ``x = sqrt((c sqrt(p) - lam)^2 /
   (ps - p) - c^2)``.  The leak from the supply-held annulus adds inflow, so the valve rests
   less open towards P: the error falls as ``g`` grows, i.e. as the viscosity falls (hotter
   oil) or the piston clearance grows (``g ~ c_p^3 / mu``).
A move cannot end at all when the friction asks for a pressure outside (0, ps): ``Fc >=
A1 (ps - p_bal)`` stalls the extension, ``Fc >= A1 p_bal`` the retraction (ValueError).

Viscosity: fig11's valve edges are turbulent orifices (their leakage through the clearance is
the same turbulent law), so the viscosity enters only through laminar paths: the piston
clearance (BAF01 with ``c > 0``: the leak ``g`` and its film shear, which damps the motion but
does not move a rest), and BAO011's ``area_model: laminar_overlap`` (not covered here).
``iso_vg46_viscosity`` gives the oil's kinematic viscosity from its temperature (ASTM D341).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIG11 = HERE.parent / "fig11_signal_feedback.yaml"


@dataclass(frozen=True)
class HoldProblem:
    """What the hold error depends on, in SI: supply ``ps`` [Pa]; cap and annulus areas ``A1``,
    ``A2`` [m^2]; the load ``F_load`` [N] along -x (against extension when > 0); the valve's
    spool diameter ``d`` [m], radial clearance ``c`` [m], discharge coefficient ``Cq`` and
    density ``rho`` [kg/m^3]; the piston's Coulomb and static friction ``Fc``, ``Fs`` [N]; the
    laminar conductance ``g`` [m^3/(s Pa)] of the piston clearance (annulus -> cap)."""

    ps: float
    A1: float
    A2: float
    F_load: float
    d: float
    c: float
    Cq: float = 0.7
    rho: float = 850.0
    Fc: float = 0.0
    Fs: float = 0.0
    g: float = 0.0

    @property
    def K(self) -> float:
        """Cq w sqrt(2/rho): the valve's flow per unit area-over-w and sqrt(Pa)."""
        return self.Cq * math.pi * self.d * math.sqrt(2.0 / self.rho)


@dataclass(frozen=True)
class HoldPrediction:
    """The prediction, SI: pressures [Pa], openings and errors e = x_m - x_p [m], Kp [Pa/m]."""

    p_bal: float
    x_bal: float  # rest opening without friction (with the leak)
    Kp: float  # dp/dx at x_bal
    band: float  # linearised dead band Fc / (A1 Kp)
    ext: float  # error after an extension: x(p_bal + Fc/A1)
    ret: float  # error after a retraction: x(p_bal - Fc/A1)
    band_hi: float  # the stiction band's upper edge x(p_bal + Fs/A1) (NaN: beyond the supply)
    band_lo: float  # its lower edge x(p_bal - Fs/A1)


def balance_pressure(pr: HoldProblem) -> float:
    """The cap pressure that holds the piston against the annulus and the load."""
    return (pr.ps * pr.A2 + pr.F_load) / pr.A1


def piston_leak_conductance(D: float, c: float, L: float, mu: float, ecc: float = 0.0) -> float:
    """BAF01's laminar conductance pi D c^3 (1 + 1.5 ecc^2) / (12 mu L) [m^3/(s Pa)]."""
    return math.pi * D * c**3 * (1.0 + 1.5 * ecc**2) / (12.0 * mu * L)


def _areas(x: float, c: float) -> tuple[float, float]:
    """a_PA, a_AT: the edges' areas over w (clearance-limited)."""
    return math.hypot(max(x, 0.0), c), math.hypot(max(-x, 0.0), c)


def cap_inflow(pr: HoldProblem, x: float, p: float) -> float:
    """Q(x, p): flow into the cap chamber [m^3/s] at opening x and pressure p, piston at rest."""
    a_pa, a_at = _areas(x, pr.c)
    return pr.K * (a_pa * math.sqrt(pr.ps - p) - a_at * math.sqrt(p)) + pr.g * (pr.ps - p)


def rest_opening(pr: HoldProblem, p: float) -> float:
    """The opening x at which the cap chamber holds pressure p at rest (Q(x, p) = 0)."""
    if not 0.0 < p < pr.ps:
        raise ValueError(
            f"a rest at cap pressure {p / 1e6:.4g} MPa needs 0 < p < ps = {pr.ps / 1e6:.4g} MPa: "
            "the valve cannot hold it (the friction exceeds the force the supply can give)"
        )
    c, lam = pr.c, pr.g * (pr.ps - p) / pr.K
    sp, sq = math.sqrt(pr.ps - p), math.sqrt(p)
    if c * (sp - sq) + lam > 0.0:  # the cap fills at x = 0: the rest opens it towards tank
        return -math.sqrt(max((c * sp + lam) ** 2 / p - c * c, 0.0))
    return math.sqrt(max((c * sq - lam) ** 2 / (pr.ps - p) - c * c, 0.0))


def rest_pressure(pr: HoldProblem, x: float) -> float:
    """p(x): the cap pressure at rest with opening x (Q(x, p) = 0; Q falls with p)."""
    if pr.g == 0.0:
        a_pa, a_at = _areas(x, pr.c)
        return pr.ps * a_pa**2 / (a_pa**2 + a_at**2)
    from scipy.optimize import brentq

    return brentq(lambda p: cap_inflow(pr, x, p), 0.0, pr.ps, xtol=1e-9, rtol=1e-14)


def pressure_gain(pr: HoldProblem, x: float) -> float:
    """Kp = dp/dx [Pa/m] of the rest pressure at opening x (implicit derivative of Q = 0)."""
    p = rest_pressure(pr, x)
    a_pa, a_at = _areas(x, pr.c)
    da_pa = max(x, 0.0) / a_pa
    da_at = -max(-x, 0.0) / a_at
    sp, sq = math.sqrt(pr.ps - p), math.sqrt(p)
    q_x = pr.K * (da_pa * sp - da_at * sq)
    q_p = -pr.K * (a_pa / (2.0 * sp) + a_at / (2.0 * sq)) - pr.g
    return -q_x / q_p


def predict(pr: HoldProblem) -> HoldPrediction:
    """The hold errors after an extension and a retraction (section 3 of the module doc)."""
    if pr.Fs < pr.Fc:
        raise ValueError(f"static friction Fs = {pr.Fs:g} N below Coulomb Fc = {pr.Fc:g} N")
    p_bal = balance_pressure(pr)
    x_bal = rest_opening(pr, p_bal)
    kp = pressure_gain(pr, x_bal)
    return HoldPrediction(
        p_bal=p_bal,
        x_bal=x_bal,
        Kp=kp,
        band=pr.Fc / (pr.A1 * kp) if kp > 0.0 else math.inf,
        ext=rest_opening(pr, p_bal + pr.Fc / pr.A1),
        ret=rest_opening(pr, p_bal - pr.Fc / pr.A1),
        band_hi=_bound(pr, p_bal + pr.Fs / pr.A1),
        band_lo=_bound(pr, p_bal - pr.Fs / pr.A1),
    )


def _bound(pr: HoldProblem, p: float) -> float:
    """A stiction bound: NaN where Fs asks for more than the supply can give (no bound)."""
    try:
        return rest_opening(pr, p)
    except ValueError:
        return math.nan


def iso_vg46_viscosity(t_celsius: float) -> float:
    """Kinematic viscosity [m^2/s] of an ISO VG 46 mineral oil at a temperature [deg C]:
    ASTM D341 (Walther), log10(log10(nu + 0.7)) = A - B log10(T), nu in mm^2/s, T in K, through
    46 mm^2/s at 40 C and 6.8 mm^2/s at 100 C (a typical VG 46 with viscosity index ~100)."""
    t1, t2 = 313.15, 373.15
    w1, w2 = (math.log10(math.log10(nu + 0.7)) for nu in (46.0, 6.8))
    b = (w1 - w2) / (math.log10(t2) - math.log10(t1))
    a = w1 + b * math.log10(t1)
    w = a - b * math.log10(t_celsius + 273.15)
    return (10.0 ** (10.0**w) - 0.7) * 1e-6


def problem_from_diagram(diagram) -> HoldProblem:
    """A HoldProblem from a loaded diagram of fig11's structure: globals ps, A1, A2, F_load, Fc,
    Fs; the valve edges ``pa`` and ``at`` (BAO011/BAO012, clearance areas, the same d and c);
    the piston clearance ``gap`` (BAF01), whose leak is laminar in the fluid's viscosity."""
    gl, inst = diagram.globals, diagram.instances
    missing = [n for n in ("pa", "at", "gap") if n not in inst]
    missing += [n for n in ("ps", "A1", "A2", "F_load", "Fc", "Fs") if n not in gl]
    if missing:
        raise ValueError(f"{diagram.file}: not of fig11's structure: no {', '.join(missing)}")
    pa, at, gap = (inst[n].params for n in ("pa", "at", "gap"))
    for name, edge in (("pa", pa), ("at", at)):
        if edge["area_model"] != 0.0 or edge["lap"] != 0.0:
            raise ValueError(
                f"{diagram.file}: block {name!r}: the predictor covers area_model: clearance "
                f"with lap 0; found area_model index {edge['area_model']:g}, lap {edge['lap']:g} m"
            )
    for key in ("d", "c", "Cq", "rho"):
        if pa[key] != at[key]:
            raise ValueError(
                f"{diagram.file}: blocks 'pa' and 'at' differ in {key}: "
                f"{pa[key]:g} and {at[key]:g} (the predictor needs a symmetric valve)"
            )
    g = 0.0
    if gap["c"] > 0.0:
        g = piston_leak_conductance(
            gap["D"], gap["c"], gap["L"], gap["rho"] * gap["nu"], gap["ecc"]
        )
    return HoldProblem(
        ps=gl["ps"],
        A1=gl["A1"],
        A2=gl["A2"],
        F_load=gl["F_load"],
        d=pa["d"],
        c=pa["c"],
        Cq=pa["Cq"],
        rho=pa["rho"],
        Fc=gl["Fc"],
        Fs=gl["Fs"],
        g=g,
    )


def predict_diagram(path: str | Path = FIG11, overrides: dict[str, str] | None = None):
    """(problem, prediction) for a diagram file with ``--set``-style overrides."""
    from blockflow.diagram import load_diagram

    pr = problem_from_diagram(load_diagram(str(path), overrides or {}))
    return pr, predict(pr)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("diagram", nargs="?", default=str(FIG11))
    ap.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    ap.add_argument("--json", action="store_true", help="print the prediction as JSON (SI)")
    a = ap.parse_args(argv)
    overrides = {}
    for item in a.set:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            print(f"error: --set {item!r}: expected NAME=VALUE", file=sys.stderr)
            return 2
        overrides[name.strip()] = value.strip()
    try:
        pr, pred = predict_diagram(a.diagram, overrides)
    except Exception as exc:  # a diagram error or an infeasible rest: the message says which
        print(f"error: {exc}", file=sys.stderr)
        return 1
    if a.json:
        print(json.dumps({"problem": asdict(pr), "prediction": asdict(pred)}, indent=2))
        return 0
    um = 1e6
    print(f"balance pressure p_bal     {pred.p_bal / 1e6:.4f} MPa")
    print(f"balance opening x_bal      {pred.x_bal * um:.4f} um")
    print(f"pressure gain Kp at x_bal  {pred.Kp * 1e-6 * 1e-6:.4f} MPa/um")
    print(f"stiffness A1 Kp            {pr.A1 * pred.Kp * 1e-3 * 1e-6:.4f} kN/um")
    print(f"dead band Fc/(A1 Kp)       {pred.band * um:.4f} um  (Fc = {pr.Fc:g} N)")
    for move, e, bound in (
        ("extension ", pred.ext, pred.band_hi),
        ("retraction", pred.ret, pred.band_lo),
    ):
        print(f"error after {move}     {e * um:.4f} um  (stiction band edge {bound * um:.4f} um)")
    print(f"piston leak conductance g  {pr.g:.4g} m^3/(s Pa)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
