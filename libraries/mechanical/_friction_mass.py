"""The equations of a two-port mass with viscous, Coulomb and static friction and end stops.

Shared by MAS005 (mechanical library) and MECMAS21 (HCD library's spool mass): both classes
take their declarations and functions from here, so the physics exists once.

Phases (the mode ``phase``): 0 stuck, 1 sliding in +x (or moving, with smooth friction),
2 sliding in -x, 3 held at the lower stop, 4 held at the upper stop.  In the held phases the
state derivatives are zero, so ``v = 0`` and ``x`` are exact.

A halt (v reaching 0 while sliding) sticks unless the force exceeds ``Fs`` the other way: the
crossing itself says the mass decelerated, ``m dv/dt = Fa - cv v -/+ Fc`` against the motion at
``v = 0``, so ``|Fa| <= Fc <= Fs`` along it.  A located halt can still read ``|Fa|`` a little
above ``Fs`` when ``Fs = Fc``: a piston creeping into the rest on its sliding equilibrium
``Fa = Fc`` (fig11's holds) crosses zero only by the solver's error, and its force is as exact
as the located state (7.7e-6 N over Fs = 200 N there).  Sliding on from such a halt, at
``v = 0`` with nothing changed, was a non-event that the compiled integrator found again one
ulp later, 100 000 times.  The mode ``Fhold`` is the force the stuck mass holds before it breaks
away: ``Fs``, or the force it halted under where that read larger, so that breakaway is a
crossing of ``|Fa| - Fhold`` and not already past zero when the mass sticks.
"""

from __future__ import annotations

import math

from blockflow.block import In, Internal, Mode, Out, Param, Port, State

G_ACC = 9.80665

STUCK, SLIDE_POS, SLIDE_NEG, AT_LOWER, AT_UPPER = 0.0, 1.0, 2.0, 3.0, 4.0
FRICTION = ("events", "smooth")
STOPS = ("none", "ideal", "elastic")
_EVENTS_FRICTION, _SMOOTH = 0.0, 1.0
_NO_STOPS, _IDEAL, _ELASTIC = 0.0, 1.0, 2.0

PORTS = (
    Port(
        1,
        "p1",
        "mechanical",
        "mass, port 1",
        force=In("F1", "force at port 1 (compresses the neighbour)"),
        velocity=Out("v1", "velocity at port 1 (= v)"),
        displacement=Out("x1", "displacement at port 1 (= x)"),
    ),
    Port(
        2,
        "p2",
        "mechanical",
        "mass, port 2",
        force=In("F2", "force at port 2 (compresses the neighbour)"),
        velocity=Out("v2", "velocity at port 2 (= -v)"),
        displacement=Out("x2", "displacement at port 2 (= -x)"),
    ),
)
INTERNALS = (
    Internal("a", "m/s**2", "acceleration (port 1 direction)"),
    Internal("Ff", "N", "friction force opposing +x (viscous + Coulomb; static when stuck)"),
    Internal("Fstop", "N", "force of the end stops on the mass (+x positive)"),
    Internal("ph", "", "phase: 0 stuck, 1 sliding +, 2 sliding -, 3 at lower, 4 at upper stop"),
)
STATES = (
    State("v", "m/s", "velocity (port 1 direction)", start="v0"),
    State("x", "m", "displacement (port 1 direction)", start="x0"),
)
MODES = (
    Mode("phase", "0 stuck, 1 sliding +, 2 sliding -, 3 at lower stop, 4 at upper stop", 1.0),
    Mode("Fhold", "force a stuck mass holds: Fs, or the force it halted under if larger", "Fs"),
)
EVENTS = (
    "halt_pos",  # sliding + and v falls to 0
    "halt_neg",  # sliding - and v rises to 0
    "breakaway",  # stuck and |net force| exceeds what it holds (Fhold: Fs)
    "hit_lower",  # x reaches xmin (ideal stops)
    "hit_upper",  # x reaches xmax (ideal stops)
    "leave_lower",  # at the lower stop and the net force pulls away (+x) beyond static friction
    "leave_upper",
)
EVENT_DIRECTIONS = (-1, +1, +1, -1, -1, +1, +1)
FEEDTHROUGH = {"a": ("F1", "F2"), "Ff": ("F1", "F2"), "Fstop": ("F1", "F2")}
ALIASES = {"v1": "v", "x1": "x", "v2": "-v", "x2": "-x"}


def params(m: float, xmin: float, xmax: float) -> tuple[Param, ...]:
    """The parameter declarations (defaults differ between the two blocks)."""
    return (
        Param("m", "kg", m, "mass", gt=0.0),
        Param("theta", "rad", 0.0, "inclination (+90 degree: port-1 direction points down)"),
        Param("v0", "m/s", 0.0, "initial velocity"),
        Param("x0", "m", 0.0, "initial displacement"),
        Param("cv", "N*s/m", 0.0, "viscous friction coefficient", ge=0.0),
        Param("Fc", "N", 0.0, "Coulomb (sliding) friction force", ge=0.0),
        Param("Fs", "N", 0.0, "static friction (stiction) force, >= Fc", ge=0.0),
        Param(
            "friction",
            "",
            "events",
            "events: exact stick-slip (state events); smooth: Fc tanh(v / v_eps), no events",
            kind="choice",
            choices=FRICTION,
        ),
        Param("v_eps", "m/s", 1e-4, "smooth friction: velocity scale of the tanh", gt=0.0),
        Param(
            "stops",
            "",
            "none",
            "end stops: none, ideal (state events), elastic (contact spring-damper)",
            kind="choice",
            choices=STOPS,
        ),
        Param("xmin", "m", xmin, "lower displacement limit"),
        Param("xmax", "m", xmax, "upper displacement limit"),
        Param("kc", "N/m", 1e8, "elastic stops: contact stiffness", ge=0.0),
        Param("cc", "N*s/m", 1e4, "elastic stops: contact damping (push only)", ge=0.0),
    )


def _applied(F1, F2, v, x, m, theta, stops, xmin, xmax, kc, cc):
    """Net force on the mass without friction (and without ideal-stop reactions)."""
    f = F2 - F1 + m * G_ACC * math.sin(theta)
    if stops == _ELASTIC:
        return f + _contact(v, x, xmin, xmax, kc, cc)
    return f


def _contact(v, x, xmin, xmax, kc, cc):
    if x < xmin:
        return max(kc * (xmin - x) - cc * v, 0.0)
    if x > xmax:
        return -max(kc * (x - xmax) + cc * v, 0.0)
    return 0.0


def _sticks(friction, Fc, Fs) -> bool:
    """Exact stick-slip needs dry friction: without it (Fc = Fs = 0) a mass at rest under zero
    force would sit exactly on its breakaway threshold, and event friction is then the plain
    viscous law, integrated without events."""
    return friction == _EVENTS_FRICTION and (Fc > 0.0 or Fs > 0.0)


def _friction(v, phase, cv, Fc, friction, v_eps):
    if friction == _SMOOTH:
        return cv * v + Fc * math.tanh(v / v_eps)
    return cv * v + (Fc if phase == SLIDE_POS else -Fc)


def _settle(x, fa, Fc, Fs, friction, stops, xmin, xmax):
    """The phase of a mass at rest (v = 0) at ``x`` under the net applied force ``fa``."""
    sticks = _sticks(friction, Fc, Fs)
    hold = Fs if sticks else 0.0
    if stops == _IDEAL:
        if x <= xmin and fa <= hold:
            return AT_LOWER
        if x >= xmax and -fa <= hold:
            return AT_UPPER
    if not sticks:
        return SLIDE_POS
    if abs(fa) <= Fs:
        return STUCK
    return SLIDE_POS if fa > 0.0 else SLIDE_NEG


# The functions below are the blocks' own (argument names are the declarations').
def outputs(
    t,
    F1,
    F2,
    v,
    x,
    phase,
    Fhold,
    m,
    theta,
    v0,
    x0,
    cv,
    Fc,
    Fs,
    friction,
    v_eps,
    stops,
    xmin,
    xmax,
    kc,
    cc,
):
    fa = F2 - F1 + m * G_ACC * math.sin(theta)
    fstop = _contact(v, x, xmin, xmax, kc, cc) if stops == _ELASTIC else 0.0
    if phase == SLIDE_POS or phase == SLIDE_NEG:
        ff = _friction(v, phase, cv, Fc, friction, v_eps)
        a = (fa + fstop - ff) / m
    elif phase == STUCK:
        ff, a = fa + fstop, 0.0
    else:
        ff, a = 0.0, 0.0
        if stops == _IDEAL:
            fstop = -fa
    return (v, x, -v, -x, a, ff, fstop, phase)


def derivatives(
    t,
    F1,
    F2,
    v,
    x,
    phase,
    Fhold,
    m,
    theta,
    v0,
    x0,
    cv,
    Fc,
    Fs,
    friction,
    v_eps,
    stops,
    xmin,
    xmax,
    kc,
    cc,
):
    if phase == SLIDE_POS or phase == SLIDE_NEG:
        fa = _applied(F1, F2, v, x, m, theta, stops, xmin, xmax, kc, cc)
        return ((fa - _friction(v, phase, cv, Fc, friction, v_eps)) / m, v)
    return (0.0, 0.0)


def zero_crossings(
    t,
    F1,
    F2,
    v,
    x,
    phase,
    Fhold,
    m,
    theta,
    v0,
    x0,
    cv,
    Fc,
    Fs,
    friction,
    v_eps,
    stops,
    xmin,
    xmax,
    kc,
    cc,
):
    fa = _applied(F1, F2, v, x, m, theta, stops, xmin, xmax, kc, cc)
    exact = _sticks(friction, Fc, Fs)
    moving = phase == SLIDE_POS or phase == SLIDE_NEG
    ideal = stops == _IDEAL
    hold = Fs if exact else 0.0
    # inactive functions are constants of the sign that never crosses in their direction
    return (
        v if exact and phase == SLIDE_POS else 1.0,
        v if exact and phase == SLIDE_NEG else -1.0,
        abs(fa) - Fhold if phase == STUCK else -1.0,
        x - xmin if ideal and moving else 1.0,
        xmax - x if ideal and moving else 1.0,
        fa - hold if phase == AT_LOWER else -1.0,
        -fa - hold if phase == AT_UPPER else -1.0,
    )


def at_event(
    t,
    kind,
    F1,
    F2,
    v,
    x,
    phase,
    Fhold,
    m,
    theta,
    v0,
    x0,
    cv,
    Fc,
    Fs,
    friction,
    v_eps,
    stops,
    xmin,
    xmax,
    kc,
    cc,
):
    if kind == 3:
        x = xmin
    elif kind == 4:
        x = xmax
    fa = _applied(F1, F2, 0.0, x, m, theta, stops, xmin, xmax, kc, cc)
    if kind == 2:
        new = SLIDE_POS if fa > 0.0 else SLIDE_NEG
    elif kind == 5:
        new = SLIDE_POS
    elif kind == 6:
        new = SLIDE_NEG if _sticks(friction, Fc, Fs) else SLIDE_POS
    else:  # halted (0, 1) or hit a stop (3, 4): at rest, decide what holds it
        new = _settle(x, fa, Fc, Fs, friction, stops, xmin, xmax)
        if (kind == 0 and new == SLIDE_POS) or (kind == 1 and new == SLIDE_NEG):
            # a halt never slides on the way it came (see the module's docstring)
            new = STUCK
    return (0.0, x, new, max(Fs, abs(fa)) if new == STUCK else Fs)


def event_mask(m, theta, v0, x0, cv, Fc, Fs, friction, v_eps, stops, xmin, xmax, kc, cc):
    """Stick-slip events only with event friction and some dry friction, stop events only with
    ideal stops: smooth friction, no dry friction and elastic stops need none, and the model then
    integrates without root finding."""
    exact = _sticks(friction, Fc, Fs)
    ideal = stops == _IDEAL
    return (exact, exact, exact, ideal, ideal, ideal, ideal)


def initialize(
    t,
    F1,
    F2,
    v,
    x,
    phase,
    Fhold,
    m,
    theta,
    v0,
    x0,
    cv,
    Fc,
    Fs,
    friction,
    v_eps,
    stops,
    xmin,
    xmax,
    kc,
    cc,
):
    """Start states and the consistent start phase (the engine takes modes after states)."""
    if v0 != 0.0 and not _sticks(friction, Fc, Fs):
        return (v0, x0, SLIDE_POS, Fs)
    if v0 > 0.0:
        return (v0, x0, SLIDE_POS, Fs)
    if v0 < 0.0:
        return (v0, x0, SLIDE_NEG, Fs)
    fa = _applied(F1, F2, 0.0, x0, m, theta, stops, xmin, xmax, kc, cc)
    return (0.0, x0, _settle(x0, fa, Fc, Fs, friction, stops, xmin, xmax), Fs)
