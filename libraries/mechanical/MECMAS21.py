"""MECMAS21: HCD mass with friction and end stops (a valve spool, a piston)."""

from blockflow.block import Block

from . import _friction_mass as fm


class SpoolMass(Block):
    """Two-port mass with viscous, Coulomb and static friction and end stops (HCD).

    AMESim: MECMAS21 (HCD mass with friction and stops; the spool in the paper's Fig. 7).
    The same equations as MAS005 (``_friction_mass.py``); the defaults are a small spool's
    (20 g, stops at -/+ 2 mm).

    Equations
    ---------
    Fa = F2 - F1 + m g sin(theta) [+ elastic stop force]
    sliding:  m dv/dt = Fa - cv v -/+ Fc,   dx/dt = v;   stuck / held at a stop:  v = 0, x fixed
    State events: halt (v = 0: stuck, or sliding back where ``Fa`` exceeds ``Fs`` against the
    motion), breakaway (``|Fa| > Fhold``, the mode: ``Fs``, or the force the mass halted under
    where the located halt read it larger), stop hit (``x = xmin / xmax``,
    ``v = 0``), stop release (net force pulls away by more than ``Fs``).  ``friction: smooth``
    (``Fc tanh(v / v_eps)``) and ``stops: elastic`` (push-only contact spring-damper) have none;
    neither has ``friction: events`` with no dry friction (``Fc = Fs = 0``: nothing sticks).

    Sign convention
    ---------------
    As MAS002: ``v, x`` positive pointing into the element at port 1, port 2 gives ``-v, -x``;
    forces positive in compression (``-F1`` and ``+F2`` act on the mass along ``+x``).

    Assumptions
    -----------
    ``Fs >= Fc``; inelastic ideal stops; see MAS005 for the start phase.

    Example
    -------
    ``spool: {type: MECMAS21, params: {m: 20 g, cv: 5 N*s/m, Fc: 2 N, Fs: 3 N, stops: ideal,
    xmin: -2 mm, xmax: 2 mm}}``
    """

    code = "MECMAS21"
    description = "HCD spool mass with friction and end stops (same equations as MAS005)"
    ports = fm.PORTS
    internals = fm.INTERNALS
    params = fm.params(m=0.02, xmin=-2e-3, xmax=2e-3)
    states = fm.STATES
    modes = fm.MODES
    events = fm.EVENTS
    event_directions = fm.EVENT_DIRECTIONS
    feedthrough = fm.FEEDTHROUGH
    aliases = fm.ALIASES

    outputs = staticmethod(fm.outputs)
    derivatives = staticmethod(fm.derivatives)
    zero_crossings = staticmethod(fm.zero_crossings)
    event_mask = staticmethod(fm.event_mask)
    at_event = staticmethod(fm.at_event)
    initialize = staticmethod(fm.initialize)
