"""BRO012: spool land in a movable sleeve, causality reversed (motion received at 4 and 6)."""

from blockflow.libraries.hcd._spool import SpoolLandBase, metering
from blockflow.libraries.hcd.BRO011 import SLEEVE_INTERNALS

from blockflow.block import In, Out, Port


class SleeveLandReversed(SpoolLandBase):
    """Spool land in a movable sleeve with both mechanical chains reversed (HCD).

    AMESim: BRO012 (BRO011 with the causality of the mechanical ports interchanged).  The
    geometry is BRO011's in the own axis ``e`` (port 3 -> 4, port 5 -> 6); the motions arrive
    at ports 4 and 6, i.e. along ``-e``.

    Equations
    ---------
    xs = -x4,  xsl = -x6
    h  = xs - xsl + lap,   A, q, Fh as BAO011,   q1 = -q,  q2 = q
    spool chain:   F4 = F3 + Fh,   v3 = v4,  x3 = x4
    sleeve chain:  F6 = F5 - Fh,   v5 = v6,  x5 = x6

    Sign convention
    ---------------
    Mechanical (blockflow): motion received at ports 4 and 6 is positive pointing *into* this
    element, along ``-e``.  Placed the other way round in its chains, the edge sees the
    opposite relative displacement (the mirrored edge of BRO011).  Forces positive compressing
    the element they act on; ``Fh`` pushes the spool along ``+e``, the sleeve along ``-e``.
    Hydraulic: flows positive entering the chambers.

    Assumptions
    -----------
    As BRO011.

    Example
    -------
    ``edge2: {type: BRO012}`` with ``edge1.4 -> edge2.4``, ``edge2.3 -> free.1``,
    ``edge1.6 -> edge2.6``, ``edge2.5 -> free2.1``.
    """

    code = "BRO012"
    description = "spool land in a movable sleeve (HCD), motions received at ports 4 and 6"
    variants = ("BRO011",)
    ports = SpoolLandBase.ports + (
        Port(
            3,
            "m3",
            "mechanical",
            "spool, motion passed on",
            force=In("F3", "force of the next spool element"),
            velocity=Out("v3", "spool velocity (= v4)"),
            displacement=Out("x3", "spool displacement (= x4)"),
        ),
        Port(
            4,
            "m4",
            "mechanical",
            "spool, motion in",
            force=Out("F4", "force on the spool's driving element (F3 + Fh)"),
            velocity=In("v4", "spool velocity into this element"),
            displacement=In("x4", "spool displacement into this element"),
        ),
        Port(
            5,
            "m5",
            "mechanical",
            "sleeve, motion passed on",
            force=In("F5", "force of the next sleeve element"),
            velocity=Out("v5", "sleeve velocity (= v6)"),
            displacement=Out("x5", "sleeve displacement (= x6)"),
        ),
        Port(
            6,
            "m6",
            "mechanical",
            "sleeve, motion in",
            force=Out("F6", "force on the sleeve's driving element (F5 - Fh)"),
            velocity=In("v6", "sleeve velocity into this element"),
            displacement=In("x6", "sleeve displacement into this element"),
        ),
    )
    internals = SpoolLandBase.internals + SLEEVE_INTERNALS
    _hyd = ("p1", "p2", "x4", "x6")
    feedthrough = {
        "q1": _hyd,
        "q2": _hyd,
        "v3": ("v4",),
        "x3": ("x4",),
        "F4": _hyd + ("F3",),
        "v5": ("v6",),
        "x5": ("x6",),
        "F6": _hyd + ("F5",),
        "xs": ("x4",),
        "h": ("x4", "x6"),
        "area": ("x4", "x6"),
        "q": _hyd,
        "Fh": _hyd,
        "xsl": ("x6",),
    }

    @staticmethod
    def outputs(t, p1, p2, F3, v4, x4, F5, v6, x6, land):
        h, area, q, fh = metering(x6 - x4, p1, p2, land)
        return (-q, q, v4, x4, F3 + fh, v6, x6, F5 - fh, -x4, h, area, q, fh, -x6)
