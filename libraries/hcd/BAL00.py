"""BAL00: laminar leakage path between two chambers (HCD)."""

from blockflow.libraries.hydraulic._orifice import laminar_annulus

from blockflow.block import Block, In, Internal, Out, Param, Port

MODES = ("geometry", "coefficient")


class LaminarLeakage(Block):
    """Laminar leakage between two chambers: an annular gap or a given conductance (HCD).

    AMESim: BAL00 (blockflow's code for the HCD annular leakage element; AMESim's own BAL
    sub-models are not public in full).

    Equations
    ---------
    g = pi d c^3 (1 + 1.5 ecc^2) / (12 mu L),  mu = rho nu     (mode = geometry)
      = k                                                      (mode = coefficient)
    q = g (p1 - p2),   q1 = -q,   q2 = q

    Sign convention
    ---------------
    Hydraulic: ``q1``, ``q2`` positive entering the chambers (``q1 + q2 = 0``); the internal
    ``q`` is positive from port 1 to port 2.

    Assumptions
    -----------
    Fully developed laminar flow, constant viscosity, no wall motion (BAF01 adds the Couette
    term of a moving piston).

    Example
    -------
    ``leak: {type: BAL00, params: {d: 18 mm, c: 5 um, L: 2 mm}}`` with ``cap.1 -> leak.1``
    and ``leak.2 -> tank.1``.
    """

    code = "BAL00"
    description = "laminar leakage (annular gap or conductance) between two chambers"
    ports = (
        Port(
            1,
            "p1",
            "hydraulic",
            "port 1",
            pressure=In("p1", "pressure at port 1"),
            flow=Out("q1", "flow entering the chamber at port 1 (= -q)"),
        ),
        Port(
            2,
            "p2",
            "hydraulic",
            "port 2",
            pressure=In("p2", "pressure at port 2"),
            flow=Out("q2", "flow entering the chamber at port 2 (= q)"),
        ),
    )
    internals = (Internal("q", "m**3/s", "leakage from port 1 to port 2"),)
    params = (
        Param(
            "mode",
            "",
            "geometry",
            "conductance from the gap geometry or given",
            kind="choice",
            choices=MODES,
        ),
        Param("d", "m", 0.018, "gap diameter (geometry)", gt=0.0),
        Param("c", "m", 5e-6, "radial clearance (geometry)", ge=0.0),
        Param("L", "m", 1e-3, "leakage length (geometry)", gt=0.0),
        Param("ecc", "1", 0.0, "relative eccentricity (geometry)", ge=0.0, le=1.0),
        Param("k", "m**3/(s*Pa)", 1e-12, "conductance (coefficient)", ge=0.0),
        Param("rho", "kg/m**3", 850.0, "fluid density", gt=0.0, fluid="density"),
        Param("nu", "m**2/s", 4.6e-5, "kinematic viscosity", gt=0.0, fluid="viscosity"),
    )
    feedthrough = {"q1": ("p1", "p2"), "q2": ("p1", "p2"), "q": ("p1", "p2")}

    @staticmethod
    def outputs(t, p1, p2, mode, d, c, L, ecc, k, rho, nu):
        g = laminar_annulus(d, c, L, rho * nu, ecc) if mode == 0.0 else k
        q = g * (p1 - p2)
        return (-q, q, q)
