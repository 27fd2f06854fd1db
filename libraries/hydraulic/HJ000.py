"""HJ000: double-acting jack without mass (receives the rod motion)."""

from blockflow.libraries.hydraulic._jack import (
    JACK,
    START_PRESSURES,
    JackBase,
    areas,
    chamber_rates,
    stop_force,
    volumes,
)

from blockflow.block import In, Internal, Out, Param, Port


class Jack(JackBase):
    """Double-acting hydraulic jack with a massless rod: the motion comes from the load mass.

    AMESim: HJ000 (double-acting jack; the moving mass is a separate mass element).  AMESim's
    manual is not public in full: the equations are blockflow's and identical to HJ020's
    except that the mass is outside (HJ000 + MAS002 reproduces HJ020, see the tests).

    Equations
    ---------
    x = x0 - x3,   v = -v3                                  (extension)
    A1 = pi/4 D^2,   A2 = pi/4 (D^2 - d^2)
    V1 = V01 + A1 x,   V2 = V02 + A2 (stroke - x),   q_leak = k_leak (p1 - p2)
    dp1/dt = beta/V1 (q1 - A1 v - q_leak),   dp2/dt = beta/V2 (q2 + A2 v + q_leak)
    F = p1 A1 - p2 A2 - b v + F_stop       (F_stop as in HJ020)

    Sign convention
    ---------------
    Port 3 *receives* the rod motion, so (mechanical convention) ``v3, x3`` are positive
    pointing *into the jack*, i.e. retraction: the extension is ``x = x0 - x3``.  ``F`` is
    positive when it compresses the element at port 3: the jack pushes its load in the
    extension direction with ``F``.  On a MAS002 attached by its port 1 (``mass.1 -> jack.3``),
    the mass's own ``x`` is the retraction.  Hydraulic ports as HJ020 (flow positive entering
    the chamber; free ports are plugged).

    Assumptions
    -----------
    As HJ020: constant bulk modulus, laminar leakage, penalty end stops, floored volumes.

    Example
    -------
    ``jack: {type: HJ000, params: {D: 160 mm, d: 100 mm, stroke: 220 mm}}`` with
    ``mass.1 -> jack.3`` and ``valve.2 -> jack.1``.
    """

    code = "HJ000"
    description = "double-acting jack, massless rod (motion received from a mass)"
    ports = JackBase.ports + (
        Port(
            3,
            "rod",
            "mechanical",
            "rod end",
            force=Out("F", "force on the load along the extension (compressing it)"),
            velocity=In("v3", "rod velocity into the jack (retraction)"),
            displacement=In("x3", "rod displacement into the jack (retraction)"),
        ),
    )
    internals = (
        Internal("x", "m", "extension x0 - x3"),
        Internal("v", "m/s", "extension velocity -v3"),
        Internal("F_stop", "N", "end-stop force along the extension"),
        Internal("V1", "m**3", "cap chamber volume"),
        Internal("V2", "m**3", "annulus chamber volume"),
    )
    params = (
        JACK,
        Param("x0", "m", 0.0, "extension when the received displacement x3 is 0"),
        *START_PRESSURES,
    )
    feedthrough = {
        "F": ("v3", "x3"),
        "x": ("x3",),
        "v": ("v3",),
        "F_stop": ("v3", "x3"),
        "V1": ("x3",),
        "V2": ("x3",),
    }

    @staticmethod
    def outputs(t, q1, q2, v3, x3, pc1, pc2, jack, x0, p10, p20):
        a1, a2 = areas(jack)
        x = x0 - x3
        v = -v3
        fs = stop_force(x, v, jack.stroke, jack.k_stop, jack.c_stop)
        vol1, vol2 = volumes(x, a1, a2, jack)
        return (pc1, pc2, pc1 * a1 - pc2 * a2 - jack.b * v + fs, x, v, fs, vol1, vol2)

    @staticmethod
    def derivatives(t, q1, q2, v3, x3, pc1, pc2, jack, x0, p10, p20):
        a1, a2 = areas(jack)
        return chamber_rates(q1, q2, pc1, pc2, x0 - x3, -v3, a1, a2, jack)
