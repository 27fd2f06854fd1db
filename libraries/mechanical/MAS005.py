"""MAS005: two-port mass with viscous, Coulomb and static friction and end stops."""

from blockflow.block import Block

from . import _friction_mass as fm


class FrictionMass(Block):
    """Two-port linear mass with friction (viscous, Coulomb, stiction) and end stops.

    AMESim: MAS005 (mass with friction and end stops, 2 ports).  The equations are shared with
    MECMAS21 (``_friction_mass.py``).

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

    outputs = staticmethod(fm.outputs)
    derivatives = staticmethod(fm.derivatives)
    zero_crossings = staticmethod(fm.zero_crossings)
    event_mask = staticmethod(fm.event_mask)
    at_event = staticmethod(fm.at_event)
    initialize = staticmethod(fm.initialize)
