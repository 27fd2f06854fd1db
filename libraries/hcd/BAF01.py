"""BAF01: piston/bore annular clearance (leakage between two chambers, viscous friction)."""

import math

from blockflow.libraries.hcd._spool import SWITCH
from blockflow.libraries.hydraulic._orifice import laminar_annulus

from blockflow.block import Block, In, Internal, Out, Param, Port


class PistonClearance(Block):
    """Annular clearance between a piston and its bore (HCD): laminar leakage and friction.

    AMESim: BAF01 (HCD; the public material only shows it between BAP12 and BAP11 in a
    cylinder).  blockflow reads it as the piston/bore clearance element: laminar (Poiseuille +
    Couette) leakage between the two chambers the piston separates, and viscous friction.

    Equations
    ---------
    xs = x3,  vs = v3                                   (own axis e: port 3 -> port 4)
    g  = pi D c^3 (1 + 1.5 ecc^2) / (12 mu L),   mu = rho nu
    q  = g (p1 - p2) + pi D c vs / 2                    (from chamber 1 to chamber 2)
    q1 = -q,   q2 = q
    b_tot = b + [mu pi D L / c  if shear = on and c > 0]
    F3 = F4 + b_tot vs,   v4 = v3,   x4 = x3            (massless rigid link)

    Sign convention
    ---------------
    Mechanical (blockflow): motion received at port 3 is positive pointing *into* this element,
    along its own axis ``e`` (port 3 -> port 4).  Chamber 1 (hydraulic port 1) is on the
    port-3 side (``-e``), chamber 2 on the port-4 side (``+e``); the piston moving along
    ``+e`` drags fluid from chamber 1 towards chamber 2 (Couette term).  Friction opposes the
    motion: the element at port 3 is compressed by ``b_tot vs`` more than the one at port 4.
    Hydraulic: ``q1``, ``q2`` positive entering the chambers.

    Assumptions
    -----------
    Laminar flow in a thin annulus (``c << D``), constant viscosity; ``c = 0`` means a sealed
    piston (no leakage; only the friction ``b``).  The Couette flow and the film shear are one
    effect: with ``shear: on`` (the default) the element dissipates at every state; ``shear:
    off`` keeps the flow without its drag (for a shear already lumped into ``b``), which with
    too small a ``b`` pumps fluid for free (``g dp^2 + pi D c v dp / 2 < 0`` for ``v dp < 0``).

    Example
    -------
    ``gap: {type: BAF01, params: {D: 160 mm, c: 0, b: 5e4 N*s/m}}`` with ``cap_face.2 -> gap.3``,
    ``gap.4 -> rod_face.2``, ``gap.1 -> cap.1``, ``gap.2 -> supply.1``.
    """

    code = "BAF01"
    description = "piston/bore clearance (HCD): laminar leakage between chambers, friction"
    ports = (
        Port(
            1,
            "p1",
            "hydraulic",
            "chamber on the port-3 side",
            pressure=In("p1", "pressure of chamber 1"),
            flow=Out("q1", "flow entering chamber 1 (= -q)"),
        ),
        Port(
            2,
            "p2",
            "hydraulic",
            "chamber on the port-4 side",
            pressure=In("p2", "pressure of chamber 2"),
            flow=Out("q2", "flow entering chamber 2 (= q)"),
        ),
        Port(
            3,
            "m3",
            "mechanical",
            "piston, motion in",
            force=Out("F3", "force on the driving element (F4 + b_tot v)"),
            velocity=In("v3", "piston velocity into this element"),
            displacement=In("x3", "piston displacement into this element"),
        ),
        Port(
            4,
            "m4",
            "mechanical",
            "piston, motion passed on",
            force=In("F4", "force of the next element"),
            velocity=Out("v4", "piston velocity (= v3)"),
            displacement=Out("x4", "piston displacement (= x3)"),
        ),
    )
    internals = (
        Internal("q", "m**3/s", "leakage from chamber 1 to chamber 2"),
        Internal("Ff", "N", "friction force on the piston along +e (= -b_tot v)"),
    )
    params = (
        Param("D", "m", 0.16, "piston diameter", gt=0.0),
        Param("c", "m", 0.0, "radial clearance (0: sealed)", ge=0.0),
        Param("L", "m", 0.05, "sealing length of the piston", gt=0.0),
        Param("ecc", "1", 0.0, "relative eccentricity (0 concentric, 1 touching)", ge=0.0, le=1.0),
        Param("b", "N*s/m", 0.0, "viscous friction coefficient (seals)", ge=0.0),
        Param(
            "shear",
            "",
            "on",
            "add the film shear mu pi D L / c to b (off: not passive with c > 0)",
            kind="choice",
            choices=SWITCH,
        ),
        Param("rho", "kg/m**3", 850.0, "fluid density", gt=0.0, fluid="density"),
        Param("nu", "m**2/s", 4.6e-5, "kinematic viscosity", gt=0.0, fluid="viscosity"),
    )
    aliases = {"v4": "v3", "x4": "x3"}
    feedthrough = {
        "q1": ("p1", "p2", "v3"),
        "q2": ("p1", "p2", "v3"),
        "F3": ("v3", "F4"),
        "v4": ("v3",),
        "x4": ("x3",),
        "q": ("p1", "p2", "v3"),
        "Ff": ("v3",),
    }

    @staticmethod
    def outputs(t, p1, p2, v3, x3, F4, D, c, L, ecc, b, shear, rho, nu):
        mu = rho * nu
        q = laminar_annulus(D, c, L, mu, ecc) * (p1 - p2) + 0.5 * math.pi * D * c * v3
        b_tot = b
        if shear != 0.0 and c > 0.0:
            b_tot += mu * math.pi * D * L / c
        return (-q, q, F4 + b_tot * v3, v3, x3, q, -b_tot * v3)
