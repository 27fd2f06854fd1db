"""PU001: fixed displacement pump at an imposed shaft speed."""

import math

from blockflow.block import Block, In, Internal, Out, Param, Port


class FixedDisplacementPump(Block):
    """Fixed displacement pump turning at an imposed shaft speed: a flow source between two
    chambers (a tank at its inlet, a line volume at its outlet).

    AMESim: PU001 (fixed displacement pump).  AMESim's pump is driven through a rotary shaft
    port by a prime mover; here the shaft speed is a parameter (the prime mover folded in), so
    this shaft-less form is blockflow's choice under AMESim's name.

    Equations
    ---------
    q_th = Dp n / (2 pi)             (displacement per revolution x revolutions per second)
    q    = eta_v q_th                (delivered flow, volumetric efficiency)
    q1   = -q,   q2 = +q             (drawn from the inlet chamber, delivered into the outlet)
    dp   = p2 - p1
    T    = Dp dp / (2 pi eta_m)      for dp >= 0 (pumping: the shaft supplies the losses)
         = Dp dp eta_m / (2 pi)      for dp < 0  (the fluid drives the shaft, minus the losses)
    P    = T n                       (shaft power)

    Sign convention
    ---------------
    Hydraulic: ``q1``/``q2`` are positive *entering* the chamber at that port, so the pump
    takes ``q`` out of the port-1 chamber and puts it into the port-2 chamber (``q1 + q2 = 0``,
    no storage).  ``T`` and ``P`` are positive when the prime mover drives the pump.

    Assumptions
    -----------
    Constant speed and efficiencies, no leakage that depends on pressure, no flow ripple, no
    inertia; the delivered flow does not depend on the pressures (an ideal flow source), so it
    must feed a chamber (HV000/BHC11) protected by a relief valve (RV000).  ``Dp`` is per
    revolution, as AMESim's cc/rev: write ``10 cm**3/rev`` (``10 cm**3`` is refused, it carries no
    angle; so is ``25 Hz`` for the speed), the speed in ``rpm``, ``rev/min`` or ``rad/s``.

    Example
    -------
    ``pump: {type: PU001, params: {Dp: 10 cm**3/rev, n: 1500 rpm, eta_v: 0.95}}`` with
    ``tank.1 -> pump.1`` and ``pump.2 -> line.1``.
    """

    code = "PU001"
    description = "fixed displacement pump at an imposed shaft speed (flow source)"
    ports = (
        Port(
            1,
            "p1",
            "hydraulic",
            "inlet (suction)",
            pressure=In("p1", "inlet pressure"),
            flow=Out("q1", "flow entering the inlet chamber (= -q)"),
        ),
        Port(
            2,
            "p2",
            "hydraulic",
            "outlet (delivery)",
            pressure=In("p2", "outlet pressure"),
            flow=Out("q2", "flow entering the outlet chamber (= q)"),
        ),
    )
    internals = (
        Internal("q", "m**3/s", "delivered flow eta_v Dp n / (2 pi)"),
        Internal("T", "N*m", "shaft torque supplied by the prime mover"),
        Internal("P", "W", "shaft power T n"),
    )
    params = (
        Param(
            "Dp",
            "m**3/rev",
            1e-5,
            "displacement per revolution (write e.g. '10 cm**3/rev')",
            gt=0.0,
        ),
        Param("n", "rad/s", 50.0 * math.pi, "shaft speed (write e.g. '1500 rpm')", ge=0.0),
        Param("eta_v", "1", 1.0, "volumetric efficiency", gt=0.0, le=1.0),
        Param("eta_m", "1", 1.0, "mechanical (hydro-mechanical) efficiency", gt=0.0, le=1.0),
    )
    feedthrough = {"T": ("p1", "p2"), "P": ("p1", "p2")}

    @staticmethod
    def outputs(t, p1, p2, Dp, n, eta_v, eta_m):
        q = eta_v * Dp * n / (2.0 * math.pi)
        dp = p2 - p1
        torque = Dp * dp / (2.0 * math.pi) * (1.0 / eta_m if dp >= 0.0 else eta_m)
        return (-q, q, q, torque, torque * n)
