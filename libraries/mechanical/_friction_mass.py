"""Declarations and helpers of a two-port mass with viscous, Coulomb and static friction and
end stops: MAS005 (``FrictionMass``) declares the block with these; MECMAS21 is a subclass of it
with a spool's defaults, so the physics exists once.  The functions take the parameters as one
group, ``mass`` (``mass.m``, ``mass.Fc``, ...).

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
from typing import Any

from blockflow.block import Group, In, Internal, Mode, Out, Param, Port, State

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


def params(m: float, xmin: float, xmax: float) -> tuple[Group]:
    """The parameter group (its defaults differ between the two blocks)."""
    members = (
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
    return (Group("mass", "mass, friction law and end stops", members),)


def applied(F1: float, F2: float, v: float, x: float, mass: Any) -> float:
    """Net force on the mass without friction (and without ideal-stop reactions)."""
    f = F2 - F1 + mass.m * G_ACC * math.sin(mass.theta)
    if mass.stops == _ELASTIC:
        return f + contact(v, x, mass)
    return f


def contact(v: float, x: float, mass: Any) -> float:
    """The elastic stops' push-only contact force along +x."""
    if x < mass.xmin:
        return max(mass.kc * (mass.xmin - x) - mass.cc * v, 0.0)
    if x > mass.xmax:
        return -max(mass.kc * (x - mass.xmax) + mass.cc * v, 0.0)
    return 0.0


def sticks(mass: Any) -> bool:
    """Exact stick-slip needs dry friction: without it (Fc = Fs = 0) a mass at rest under zero
    force would sit exactly on its breakaway threshold, and event friction is then the plain
    viscous law, integrated without events."""
    return mass.friction == _EVENTS_FRICTION and (mass.Fc > 0.0 or mass.Fs > 0.0)


def friction_force(v: float, phase: float, mass: Any) -> float:
    """Viscous plus Coulomb friction opposing +x while sliding."""
    if mass.friction == _SMOOTH:
        return mass.cv * v + mass.Fc * math.tanh(v / mass.v_eps)
    return mass.cv * v + (mass.Fc if phase == SLIDE_POS else -mass.Fc)


def settle(x: float, fa: float, mass: Any) -> float:
    """The phase of a mass at rest (v = 0) at ``x`` under the net applied force ``fa``."""
    exact = sticks(mass)
    hold = mass.Fs if exact else 0.0
    if mass.stops == _IDEAL:
        if x <= mass.xmin and fa <= hold:
            return AT_LOWER
        if x >= mass.xmax and -fa <= hold:
            return AT_UPPER
    if not exact:
        return SLIDE_POS
    if abs(fa) <= mass.Fs:
        return STUCK
    return SLIDE_POS if fa > 0.0 else SLIDE_NEG
