"""What the inline rotary sensors RSENANG (angle) and RSENSPD (angular velocity) share: the
shaft passes through ports 1 and 2 unchanged; each sensor adds its signal port and outputs."""

from blockflow.block import Block, In, Out, Port


class InlineRotarySensor(Block):
    """Base of the ideal inline rotary sensors (see RSENANG, RSENSPD)."""

    abstract = True
    ports = (
        Port(
            1,
            "p1",
            "rotary",
            "from the motion producer",
            torque=Out("T", "torque passed back (= T2)"),
            speed=In("w", "angular velocity"),
            angle=In("theta", "angle"),
        ),
        Port(
            2,
            "p2",
            "rotary",
            "to the motion receiver (free: no torque)",
            optional=True,
            torque=In("T2", "torque from the port-2 neighbour"),
            speed=Out("w2", "angular velocity passed on (= w)"),
            angle=Out("theta2", "angle passed on (= theta)"),
        ),
    )
    #: the shaft's variables; each sensor adds its signal's
    feedthrough = {"T": ("T2",), "w2": ("w",), "theta2": ("theta",)}
