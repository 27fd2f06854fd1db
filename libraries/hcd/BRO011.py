"""BRO011: spool land with annular orifice in a movable sleeve (motion received at 3 and 5)."""

from blockflow.libraries.hcd._spool import SpoolLandBase, metering

from blockflow.block import In, Internal, Out, Port

SLEEVE_INTERNALS = (Internal("xsl", "m", "sleeve displacement along the own axis e"),)


class SleeveLand(SpoolLandBase):
    """Spool land with annular orifice in a movable sleeve (HCD): opening from relative motion.

    AMESim: BRO011 (HCD spool with annular orifice and movable sleeve).  BRO012 is the same
    element with the mechanical causality of both chains reversed.  AMESim's manual is not
    public in full: these equations are blockflow's.

    Equations
    ---------
    xs = x3,  xsl = x5                           (own axis e: port 3 -> 4 and port 5 -> 6)
    h  = xs - xsl + lap
    A, q, Fh as BAO011 (``Fh``: axial hydraulic force on the spool along +e)
    q1 = -q,  q2 = q
    spool chain:   F3 = F4 - Fh,   v4 = v3,  x4 = x3
    sleeve chain:  F5 = F6 + Fh,   v6 = v5,  x6 = x5          (reaction on the sleeve)

    Sign convention
    ---------------
    Mechanical (blockflow): motion received at ports 3 (spool) and 5 (sleeve) is positive
    pointing *into* this element, both along the same own axis ``e``; the spool moving along
    ``+e`` relative to the sleeve opens the edge.  Rigid massless links: the motions pass to
    ports 4 and 6 unchanged; forces positive compressing the element they act on.  The
    hydraulic force ``Fh`` pushes the spool along ``+e`` and the sleeve along ``-e`` (the
    chambers are between them).  Hydraulic: flows positive entering the chambers.

    Assumptions
    -----------
    As BAO011; the sleeve and the spool share one axis.

    Example
    -------
    ``edge: {type: BRO011, params: {d: 18 mm, c: 5 um}}`` with ``spool.2 -> edge.3``,
    ``edge.4 -> spool_end.1``, ``sleeve.2 -> edge.5``, ``edge.6 -> sleeve_end.1``.
    """

    code = "BRO011"
    description = "spool land in a movable sleeve (HCD), motions received at ports 3 and 5"
    variants = ("BRO012",)
    ports = SpoolLandBase.ports + (
        Port(
            3,
            "m3",
            "mechanical",
            "spool, motion in",
            force=Out("F3", "force on the spool's driving element (F4 - Fh)"),
            velocity=In("v3", "spool velocity into this element"),
            displacement=In("x3", "spool displacement into this element"),
        ),
        Port(
            4,
            "m4",
            "mechanical",
            "spool, motion passed on",
            force=In("F4", "force of the next spool element"),
            velocity=Out("v4", "spool velocity (= v3)"),
            displacement=Out("x4", "spool displacement (= x3)"),
        ),
        Port(
            5,
            "m5",
            "mechanical",
            "sleeve, motion in",
            force=Out("F5", "force on the sleeve's driving element (F6 + Fh)"),
            velocity=In("v5", "sleeve velocity into this element"),
            displacement=In("x5", "sleeve displacement into this element"),
        ),
        Port(
            6,
            "m6",
            "mechanical",
            "sleeve, motion passed on",
            force=In("F6", "force of the next sleeve element"),
            velocity=Out("v6", "sleeve velocity (= v5)"),
            displacement=Out("x6", "sleeve displacement (= x5)"),
        ),
    )
    internals = SpoolLandBase.internals + SLEEVE_INTERNALS
    _hyd = ("p1", "p2", "x3", "x5")
    feedthrough = {
        "q1": _hyd,
        "q2": _hyd,
        "F3": _hyd + ("F4",),
        "v4": ("v3",),
        "x4": ("x3",),
        "F5": _hyd + ("F6",),
        "v6": ("v5",),
        "x6": ("x5",),
        "xs": ("x3",),
        "h": ("x3", "x5"),
        "area": ("x3", "x5"),
        "q": _hyd,
        "Fh": _hyd,
        "xsl": ("x5",),
    }

    @staticmethod
    def outputs(t, p1, p2, v3, x3, F4, v5, x5, F6, land):
        h, area, q, fh = metering(x3 - x5, p1, p2, land)
        return (-q, q, F4 - fh, v3, x3, F6 + fh, v5, x5, x3, h, area, q, fh, x5)
