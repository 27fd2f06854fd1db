"""OR000: fixed orifice (by area or by diameter)."""

import math

from blockflow.libraries.hydraulic._orifice import REGIMES, orifice_flow

from blockflow.block import Block, In, Internal, Out, Param, Port

SPECS = ("area", "diameter")


class FixedOrifice(Block):
    """Fixed turbulent orifice between two chambers, regularised near zero pressure drop.

    AMESim: OR000 (hydraulic fixed orifice).

    Equations
    ---------
    A   = A_or                          (spec = area)
        = pi/4 d^2                      (spec = diameter)
    q   = Cq A sqrt(2 |p1 - p2| / rho) sign(p1 - p2)       from port 1 to port 2
    q1  = -q,   q2 = +q

    Near ``p1 = p2`` the square root is regularised (``regime``): ``cubic`` (default) replaces
    it below ``dp_tr`` by the odd cubic matching value and slope; ``flow_number`` uses
    ``Cq = Cq_max tanh(2 lambda / lambda_crit)``, ``lambda = d_h/nu sqrt(2|dp|/rho)`` with the
    hydraulic diameter ``d_h = sqrt(4 A / pi)``.  See ``libraries/hydraulic/_orifice.py``.

    Sign convention
    ---------------
    Hydraulic: ``q1``/``q2`` are positive *entering* the chamber at that port, so
    ``q1 + q2 = 0`` (no storage).  The internal ``q`` is positive from port 1 to port 2.

    Assumptions
    -----------
    Incompressible flow through the restriction, constant ``Cq`` (cubic) or the flow-number
    law; density and viscosity from the diagram's ``fluid:`` section unless given.

    Example
    -------
    ``orf: {type: OR000, params: {spec: diameter, d: 1 mm, Cq: 0.7}}`` with
    ``supply.1 -> orf.1`` and ``orf.2 -> cap.1``.
    """

    code = "OR000"
    description = "fixed orifice (turbulent, regularised near dp = 0)"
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
    internals = (
        Internal("q", "m**3/s", "flow from port 1 to port 2"),
        Internal("area", "m**2", "orifice area"),
    )
    params = (
        Param(
            "spec",
            "",
            "area",
            "orifice given by its area or its diameter",
            kind="choice",
            choices=SPECS,
        ),
        Param("A", "m**2", 1e-6, "orifice area (spec = area)", gt=0.0),
        Param("d", "m", 1e-3, "orifice diameter (spec = diameter)", gt=0.0),
        Param("Cq", "1", 0.7, "discharge coefficient (maximum, for flow_number)", gt=0.0),
        Param("regime", "", "cubic", "regularisation near dp = 0", kind="choice", choices=REGIMES),
        Param("dp_tr", "Pa", 1e4, "transition pressure of the cubic regularisation", gt=0.0),
        Param("lambda_crit", "1", 100.0, "critical flow number (flow_number)", gt=0.0),
        Param("rho", "kg/m**3", 850.0, "fluid density", gt=0.0, fluid="density"),
        Param(
            "nu", "m**2/s", 4.6e-5, "kinematic viscosity (flow_number)", gt=0.0, fluid="viscosity"
        ),
    )
    feedthrough = {"q1": ("p1", "p2"), "q2": ("p1", "p2"), "q": ("p1", "p2")}

    @staticmethod
    def outputs(t, p1, p2, spec, A, d, Cq, regime, dp_tr, lambda_crit, rho, nu):
        if spec == 0.0:
            area = A
            d_h = math.sqrt(4.0 * A / math.pi)
        else:
            area = 0.25 * math.pi * d * d
            d_h = d
        q = orifice_flow(area, p1 - p2, Cq, rho, regime, dp_tr, nu, d_h, lambda_crit)
        return (-q, q, q, area)
