"""MAS005: two-port mass with viscous, Coulomb and static friction and end stops."""

import math

from blockflow.block import Block

from . import _friction_mass as fm
from ._friction_mass import (
    _ELASTIC,
    _IDEAL,
    AT_LOWER,
    AT_UPPER,
    G_ACC,
    SLIDE_NEG,
    SLIDE_POS,
    STUCK,
    applied,
    contact,
    friction_force,
    settle,
    sticks,
)


class FrictionMass(Block):
    """Two-port linear mass with friction (viscous, Coulomb, stiction) and end stops.

    AMESim: MAS005 (mass with friction and end stops, 2 ports).  MECMAS21 is this block with a
    spool's defaults (a subclass).

    Equations
    ---------
    Fa = F2 - F1 + m g sin(theta) [+ elastic stop force]          (net applied force)
    sliding (phase 1 / 2):  m dv/dt = Fa - cv v -/+ Fc,   dx/dt = v
    stuck (phase 0), held at a stop (phase 3 / 4):  dv/dt = 0, dx/dt = 0, v = 0

    State events (``friction: events``, ``stops: ideal``):

    - sliding, v reaches 0: at rest; stuck, unless ``Fa`` exceeds ``Fs`` against the motion
      it halted from (sliding back along ``Fa``): the halt itself shows that the friction held
      the force along the motion (``_friction_mass.py``);
    - stuck, ``|Fa|`` rises through ``Fhold``: sliding along ``Fa`` (breakaway).  The mode
      ``Fhold`` is ``Fs``, or the force the mass halted under where the located halt read it
      above ``Fs`` (by the solver's error, with ``Fs = Fc``);
    - x reaches ``xmin`` / ``xmax``: ``v = 0``, ``x`` set to the limit (inelastic stop); held
      while the net force pushes into the stop (or pulls away by less than ``Fs``);
    - held at a stop, the net force pulls away by more than ``Fs``: sliding away.

    Without dry friction (``Fc = Fs = 0``) nothing sticks: ``friction: events`` is then the
    plain viscous law, with no stick-slip events (one phase, 1).

    Options without events: ``friction: smooth`` uses ``cv v + Fc tanh(v / v_eps)`` (no
    stiction); ``stops: elastic`` adds a push-only contact force
    ``max(kc (xmin - x) - cc v, 0)`` below ``xmin`` (and its mirror above ``xmax``).

    Sign convention
    ---------------
    As MAS002: ``v, x`` positive pointing into the element at port 1; port 2 gives ``-v, -x``;
    forces positive in compression, so the neighbour at port 1 pushes with ``-F1`` and the one
    at port 2 with ``+F2``.  ``Ff`` opposes ``+x``; ``Fstop`` is the stops' force along ``+x``.

    Assumptions
    -----------
    ``Fs >= Fc`` (stiction at least the sliding friction).  Ideal stops absorb the impact
    (no bounce).  Start: ``v0 != 0`` starts sliding; ``v0 = 0`` starts stuck, at a stop or
    sliding, whichever the initial forces give.

    Example
    -------
    ``slider: {type: MAS005, params: {m: 2 kg, Fc: 5 N, Fs: 8 N, cv: 10 N*s/m, stops: ideal,
    xmin: 0 mm, xmax: 20 mm}}``
    """

    code = "MAS005"
    description = "two-port mass with viscous/Coulomb/static friction and end stops"
    ports = fm.PORTS
    internals = fm.INTERNALS
    params = fm.params(m=1.0, xmin=-1.0, xmax=1.0)
    states = fm.STATES
    modes = fm.MODES
    events = fm.EVENTS
    event_directions = fm.EVENT_DIRECTIONS
    feedthrough = fm.FEEDTHROUGH
    aliases = fm.ALIASES

    @staticmethod
    def outputs(t, F1, F2, v, x, phase, Fhold, mass):
        fa = F2 - F1 + mass.m * G_ACC * math.sin(mass.theta)
        fstop = contact(v, x, mass) if mass.stops == _ELASTIC else 0.0
        if phase == SLIDE_POS or phase == SLIDE_NEG:
            ff = friction_force(v, phase, mass)
            a = (fa + fstop - ff) / mass.m
        elif phase == STUCK:
            ff, a = fa + fstop, 0.0
        else:
            ff, a = 0.0, 0.0
            if mass.stops == _IDEAL:
                fstop = -fa
        return (v, x, -v, -x, a, ff, fstop, phase)

    @staticmethod
    def derivatives(t, F1, F2, v, x, phase, Fhold, mass):
        if phase == SLIDE_POS or phase == SLIDE_NEG:
            fa = applied(F1, F2, v, x, mass)
            return ((fa - friction_force(v, phase, mass)) / mass.m, v)
        return (0.0, 0.0)

    @staticmethod
    def zero_crossings(t, F1, F2, v, x, phase, Fhold, mass):
        fa = applied(F1, F2, v, x, mass)
        exact = sticks(mass)
        moving = phase == SLIDE_POS or phase == SLIDE_NEG
        ideal = mass.stops == _IDEAL
        hold = mass.Fs if exact else 0.0
        # inactive functions are constants of the sign that never crosses in their direction
        return (
            v if exact and phase == SLIDE_POS else 1.0,
            v if exact and phase == SLIDE_NEG else -1.0,
            abs(fa) - Fhold if phase == STUCK else -1.0,
            x - mass.xmin if ideal and moving else 1.0,
            mass.xmax - x if ideal and moving else 1.0,
            fa - hold if phase == AT_LOWER else -1.0,
            -fa - hold if phase == AT_UPPER else -1.0,
        )

    @staticmethod
    def at_event(t, kind, F1, F2, v, x, phase, Fhold, mass):
        if kind == 3:
            x = mass.xmin
        elif kind == 4:
            x = mass.xmax
        fa = applied(F1, F2, 0.0, x, mass)
        if kind == 2:
            new = SLIDE_POS if fa > 0.0 else SLIDE_NEG
        elif kind == 5:
            new = SLIDE_POS
        elif kind == 6:
            new = SLIDE_NEG if sticks(mass) else SLIDE_POS
        else:  # halted (0, 1) or hit a stop (3, 4): at rest, decide what holds it
            new = settle(x, fa, mass)
            if (kind == 0 and new == SLIDE_POS) or (kind == 1 and new == SLIDE_NEG):
                # a halt never slides on the way it came (see _friction_mass's docstring)
                new = STUCK
        return (0.0, x, new, max(mass.Fs, abs(fa)) if new == STUCK else mass.Fs)

    @staticmethod
    def event_mask(mass):
        """Stick-slip events only with event friction and some dry friction, stop events only
        with ideal stops: smooth friction, no dry friction and elastic stops need none, and the
        model then integrates without root finding."""
        exact = sticks(mass)
        ideal = mass.stops == _IDEAL
        return (exact, exact, exact, ideal, ideal, ideal, ideal)

    @staticmethod
    def initialize(t, F1, F2, v, x, phase, Fhold, mass):
        """Start states and the consistent start phase (the engine takes modes after states)."""
        if mass.v0 != 0.0 and not sticks(mass):
            return (mass.v0, mass.x0, SLIDE_POS, mass.Fs)
        if mass.v0 > 0.0:
            return (mass.v0, mass.x0, SLIDE_POS, mass.Fs)
        if mass.v0 < 0.0:
            return (mass.v0, mass.x0, SLIDE_NEG, mass.Fs)
        fa = applied(F1, F2, 0.0, mass.x0, mass)
        return (0.0, mass.x0, settle(mass.x0, fa, mass), mass.Fs)
