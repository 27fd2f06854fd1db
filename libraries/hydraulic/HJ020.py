"""HJ020: double-acting jack including the moving mass."""

from blockflow.libraries.hydraulic._jack import (
    JACK,
    START_PRESSURES,
    JackBase,
    areas,
    chamber_rates,
    stop_force,
    volumes,
)

from blockflow.block import In, Internal, Out, Param, Port, State


class JackWithMass(JackBase):
    """Double-acting hydraulic jack whose rod, piston and load mass are inside the element.

    AMESim: HJ020 (double-acting jack with the mass of the moving parts, viscous friction,
    internal leakage and end stops).  AMESim's manual is not public in full: the equations
    below are blockflow's, chosen to match the published behaviour and the benchmark model.
    HJ000 is the same jack without the mass (it receives the rod motion instead).

    Equations
    ---------
    A1 = pi/4 D^2,   A2 = pi/4 (D^2 - d^2)
    V1 = V01 + A1 x,   V2 = V02 + A2 (stroke - x)
    q_leak = k_leak (p1 - p2)                               (across the piston)
    dp1/dt = beta/V1 (q1 - A1 v - q_leak)
    dp2/dt = beta/V2 (q2 + A2 v + q_leak)
    m dv/dt = p1 A1 - p2 A2 - b v - F + F_stop,   dx/dt = v
    F_stop = max(0, -k_stop x - c_stop v)                   for x < 0
           = min(0, -k_stop (x - stroke) - c_stop v)        for x > stroke

    Sign convention
    ---------------
    ``x`` and ``v`` are the extension of the rod (0 = fully retracted).  Port 3 gives
    ``v, x`` positive pointing *into* the element attached to the rod (extension moves the rod
    into its load), and receives the force ``F`` that compresses that element, i.e. the load
    force opposing extension (mechanical convention of blockflow).  Hydraulic ports 1 (cap
    chamber) and 2 (annulus) produce the chamber pressures and take flows positive *entering*
    the chamber; left unconnected they are plugged (zero flow).

    Assumptions
    -----------
    Constant bulk modulus, no cavitation; laminar internal leakage; penalty end stops (no
    discontinuity flag; LSODA resolves the contact); rod and load rigid; the chamber volumes
    are floored at 1e-3 of their dead volumes.

    Example
    -------
    ``jack: {type: HJ020, params: {D: 160 mm, d: 100 mm, stroke: 220 mm, m: 200 kg}}`` with
    ``valve.2 -> jack.1``, ``orf.2 -> jack.2`` (chambers join resistive elements) and
    ``jack.3 -> load.2`` (a FORC load force).
    """

    code = "HJ020"
    description = "double-acting jack with the moving mass, leakage, friction, end stops"
    ports = JackBase.ports + (
        Port(
            3,
            "rod",
            "mechanical",
            "rod end",
            optional=True,
            force=In("F", "load force, positive opposing extension"),
            velocity=Out("v", "rod extension velocity"),
            displacement=Out("x", "rod extension"),
        ),
    )
    internals = (
        Internal("F_stop", "N", "end-stop force along the extension"),
        Internal("q_leak", "m**3/s", "internal leakage from cap to annulus"),
        Internal("V1", "m**3", "cap chamber volume"),
        Internal("V2", "m**3", "annulus chamber volume"),
    )
    params = (
        JACK,
        Param("m", "kg", 200.0, "mass of piston, rod and load", gt=0.0),
        Param("x0", "m", 0.0, "initial extension"),
        Param("v0", "m/s", 0.0, "initial extension velocity"),
        *START_PRESSURES,
    )
    states = (
        *JackBase.states,
        State("vel", "m/s", "extension velocity", start="v0"),
        State("pos", "m", "extension", start="x0"),
    )

    @staticmethod
    def outputs(t, q1, q2, F, pc1, pc2, vel, pos, jack, m, x0, v0, p10, p20):
        a1, a2 = areas(jack)
        vol1, vol2 = volumes(pos, a1, a2, jack)
        fs = stop_force(pos, vel, jack.stroke, jack.k_stop, jack.c_stop)
        return (pc1, pc2, vel, pos, fs, jack.k_leak * (pc1 - pc2), vol1, vol2)

    @staticmethod
    def derivatives(t, q1, q2, F, pc1, pc2, vel, pos, jack, m, x0, v0, p10, p20):
        a1, a2 = areas(jack)
        dp1, dp2 = chamber_rates(q1, q2, pc1, pc2, pos, vel, a1, a2, jack)
        fs = stop_force(pos, vel, jack.stroke, jack.k_stop, jack.c_stop)
        return (dp1, dp2, (pc1 * a1 - pc2 * a2 - jack.b * vel - F + fs) / m, vel)
