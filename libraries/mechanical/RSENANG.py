"""RSENANG: rotary angle sensor (inline, signal out)."""

from blockflow.block import Out, Port

from ._rotary_sensor import InlineRotarySensor


class RotaryAngleSensor(InlineRotarySensor):
    """Ideal inline rotary angle sensor: passes the shaft through and emits its angle.

    AMESim: RSENANG (blockflow's name; AMESim's rotary transducers play this role).

    Equations
    ---------
    w2 = w,  theta2 = theta,  T = T2,  signal = theta  [rad]

    Sign convention
    ---------------
    Port 1 goes to the element that produces the motion (an inertia, a fixed end); port 2 to the
    element that receives it (a spring, a screw) or stays free (no torque).  The sensor has no
    length: the motion at both ports is the one the port-1 neighbour produces, positive pointing
    into the sensor, and the torque twisting the sensor is the one its port-2 neighbour
    produces.  The signal is that angle in SI.

    Assumptions
    -----------
    Ideal: no inertia, no friction, no lag.  See RSENSPD for the other variable.

    Example
    -------
    ``s: {type: RSENANG}`` with ``rotor.p2 -> s.p1``, ``s.p2 -> screw.screw`` and
    ``s.out -> gain.in``.
    """

    code = "RSENANG"
    description = "inline rotary angle sensor (signal output)"
    ports = InlineRotarySensor.ports + (
        Port(3, "out", "signal", "measured angle [rad]", value=Out("y", "angle [rad]", unit="rad")),
    )
    feedthrough = {**InlineRotarySensor.feedthrough, "y": ("theta",)}

    @staticmethod
    def outputs(t, w, theta, T2):
        return (T2, w, theta, theta)
