"""RSENSPD: rotary angular velocity sensor (inline, signal out)."""

from blockflow.block import Out, Port

from ._rotary_sensor import InlineRotarySensor


class RotarySpeedSensor(InlineRotarySensor):
    """Ideal inline rotary speed sensor: passes the shaft through and emits its angular velocity.

    AMESim: RSENSPD (blockflow's name; AMESim's rotary transducers play this role).

    Equations
    ---------
    w2 = w,  theta2 = theta,  T = T2,  signal = w  [rad/s]

    Sign convention
    ---------------
    Port 1 goes to the element that produces the motion (an inertia, a fixed end); port 2 to the
    element that receives it (a spring, a screw) or stays free (no torque).  The sensor has no
    length: the motion at both ports is the one the port-1 neighbour produces, positive pointing
    into the sensor, and the torque twisting the sensor is the one its port-2 neighbour
    produces.  The signal is that angular velocity in SI.

    Assumptions
    -----------
    Ideal: no inertia, no friction, no lag.  See RSENANG for the other variable.

    Example
    -------
    ``s: {type: RSENSPD}`` with ``rotor.p2 -> s.p1``, ``s.p2 -> screw.screw`` and
    ``s.out -> gain.in``.
    """

    code = "RSENSPD"
    description = "inline rotary angular velocity sensor (signal output)"
    ports = InlineRotarySensor.ports + (
        Port(
            3,
            "out",
            "signal",
            "measured angular velocity [rad/s]",
            value=Out("y", "angular velocity [rad/s]", unit="rad/s"),
        ),
    )
    feedthrough = {**InlineRotarySensor.feedthrough, "y": ("w",)}

    @staticmethod
    def outputs(t, w, theta, T2):
        return (T2, w, theta, w)
