"""MECMAS21: HCD mass with friction and end stops (a valve spool, a piston)."""

from . import _friction_mass as fm
from .MAS005 import FrictionMass


class SpoolMass(FrictionMass):
    """Two-port mass with viscous, Coulomb and static friction and end stops (HCD).

    AMESim: MECMAS21 (HCD mass with friction and stops; the spool in the paper's Fig. 7).
    MAS005 with a small spool's defaults (20 g, stops at -/+ 2 mm): a subclass, the equations
    and declarations are MAS005's.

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
    params = fm.params(m=0.02, xmin=-2e-3, xmax=2e-3)
