"""BAO011: spool land with annular orifice (motion received at port 3)."""

from blockflow.libraries.hcd._spool import SpoolLandBase, metering

from blockflow.block import In, Out, Port


class SpoolLand(SpoolLandBase):
    """Spool land with annular metering orifice, one edge of a spool valve (HCD).

    AMESim: BAO011 (HCD spool with annular orifice).  BAO012 is the same element with the
    mechanical causality reversed (motion received at port 4): connected the other way round
    in a spool chain it sees the opposite displacement, which makes the mirrored edge of a
    three-way valve.  AMESim's manual is not public in full: these equations are blockflow's.

    Equations
    ---------
    xs = x3                            (own axis e points from port 3 to port 4)
    h  = xs + lap
    A  = pi d sqrt(max(h,0)^2 + c^2)                         (area_model = clearance)
    q  = Cq A sqrt(2|p1 - p2|/rho) sign(p1 - p2), regularised (regime; see _orifice.py)
    q1 = -q,  q2 = q
    Fh = p1 pi/4 (d^2 - d_rod^2) - [flow force rho q^2 cos(theta)/(Cq A), if flow_force on]
    F3 = F4 - Fh,   v4 = v3,   x4 = x3                         (massless rigid link)

    ``area_model = laminar_overlap`` uses ``A = pi d max(h,0)`` plus the laminar leakage
    ``pi d c^3/(12 mu (max(-h,0) + l_min)) dp`` through the covered clearance.

    Sign convention
    ---------------
    Mechanical (blockflow): motion received at port 3 is positive pointing *into* this element;
    the element's own axis ``e`` points from port 3 to port 4, and a displacement along ``+e``
    opens the edge (underlap ``lap > 0``, overlap ``lap < 0``).  The element is a rigid massless
    link: the motion passes to port 4 unchanged (positive into the next element), and a force
    is positive when it compresses the element it acts on, so ``F3 = F4 - Fh`` (``Fh`` pushes
    the spool along ``+e``).  Hydraulic: ``q1``, ``q2`` positive entering the chambers.
    Chamber 1 presses on the land face (along ``+e``); chamber 2 is the groove (radial).

    Assumptions
    -----------
    Full annular port (area gradient ``pi d``), constant ``Cq``, flow force off by default (the
    benchmark), no inertia (attach a mass in the chain for spool dynamics).

    Example
    -------
    Three-way valve: ``drive.2 -> pa.3``, ``pa.4 -> at.4``, ``at.3 -> free.1`` with
    ``pa: {type: BAO011}`` (port 1 = P, 2 = A) and ``at: {type: BAO012}`` (port 1 = T, 2 = A).
    """

    code = "BAO011"
    description = "spool land with annular orifice (HCD), motion received at port 3"
    variants = ("BAO012",)
    ports = SpoolLandBase.ports + (
        Port(
            3,
            "m3",
            "mechanical",
            "spool, motion in",
            force=Out("F3", "force on the driving element (F4 - Fh)"),
            velocity=In("v3", "spool velocity into this element"),
            displacement=In("x3", "spool displacement into this element"),
        ),
        Port(
            4,
            "m4",
            "mechanical",
            "spool, motion passed on",
            force=In("F4", "force of the next element"),
            velocity=Out("v4", "spool velocity into the next element (= v3)"),
            displacement=Out("x4", "spool displacement into the next element (= x3)"),
        ),
    )
    aliases = {"v4": "v3", "x4": "x3", "xs": "x3"}
    feedthrough = {
        "q1": ("p1", "p2", "x3"),
        "q2": ("p1", "p2", "x3"),
        "F3": ("p1", "p2", "x3", "F4"),
        "v4": ("v3",),
        "x4": ("x3",),
        "xs": ("x3",),
        "h": ("x3",),
        "area": ("x3",),
        "q": ("p1", "p2", "x3"),
        "Fh": ("p1", "p2", "x3"),
    }

    @staticmethod
    def outputs(t, p1, p2, v3, x3, F4, land):
        h, area, q, fh = metering(x3, p1, p2, land)
        return (-q, q, F4 - fh, v3, x3, x3, h, area, q, fh)
