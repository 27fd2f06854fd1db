"""BAO012: spool land with annular orifice (motion received at port 4)."""

from blockflow.libraries.hcd._spool import SpoolLandBase, metering

from blockflow.block import In, Out, Port


class SpoolLandReversed(SpoolLandBase):
    """Spool land with annular metering orifice, mechanical causality reversed (HCD).

    AMESim: BAO012 (HCD spool with annular orifice; BAO011 with ports 3 and 4 interchanged in
    causality).  The geometry is BAO011's in the element's own axis ``e`` (port 3 -> port 4);
    the motion arrives at port 4, so the element sits the other way round in the spool chain.

    Equations
    ---------
    xs = -x4                           (x4 points into the element, i.e. along -e)
    h  = xs + lap,   A, q, Fh exactly as BAO011
    q1 = -q,  q2 = q
    F4 = F3 + Fh,   v3 = v4,   x3 = x4                         (massless rigid link)

    Sign convention
    ---------------
    Mechanical (blockflow): the motion received at port 4 is positive pointing *into* this
    element, which is along ``-e``; hence ``xs = -x4``.  In the chain
    ``drive -> BAO011 (3->4) -> BAO012 (4->3) -> free end`` both lands move together and the
    BAO012 edge sees ``xs = -x``: it opens for a negative drive displacement (the A->T edge of
    a three-way valve).  Force positive compressing the element it acts on:
    ``F4 = F3 + Fh`` (``Fh`` along ``+e``).  Hydraulic as BAO011 (flows positive entering the
    chambers; chamber 1 on the land face, chamber 2 the groove).

    Assumptions
    -----------
    As BAO011.

    Example
    -------
    ``at: {type: BAO012, params: {d: 18 mm, c: 5 um}}`` with ``pa.4 -> at.4``,
    ``at.3 -> free.1``, ``tank.1 -> at.1``, ``at.2 -> cap.1``.
    """

    code = "BAO012"
    description = "spool land with annular orifice (HCD), motion received at port 4"
    variants = ("BAO011",)
    ports = SpoolLandBase.ports + (
        Port(
            3,
            "m3",
            "mechanical",
            "spool, motion passed on",
            force=In("F3", "force of the next element"),
            velocity=Out("v3", "spool velocity into the next element (= v4)"),
            displacement=Out("x3", "spool displacement into the next element (= x4)"),
        ),
        Port(
            4,
            "m4",
            "mechanical",
            "spool, motion in",
            force=Out("F4", "force on the driving element (F3 + Fh)"),
            velocity=In("v4", "spool velocity into this element"),
            displacement=In("x4", "spool displacement into this element"),
        ),
    )
    aliases = {"v3": "v4", "x3": "x4", "xs": "-x4"}
    feedthrough = {
        "q1": ("p1", "p2", "x4"),
        "q2": ("p1", "p2", "x4"),
        "v3": ("v4",),
        "x3": ("x4",),
        "F4": ("p1", "p2", "x4", "F3"),
        "xs": ("x4",),
        "h": ("x4",),
        "area": ("x4",),
        "q": ("p1", "p2", "x4"),
        "Fh": ("p1", "p2", "x4"),
    }

    @staticmethod
    def outputs(t, p1, p2, F3, v4, x4, land):
        h, area, q, fh = metering(-x4, p1, p2, land)
        return (-q, q, v4, x4, F3 + fh, -x4, h, area, q, fh)
