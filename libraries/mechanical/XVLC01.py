"""XVLC01: signal -> imposed linear displacement (velocity by a lag differentiator)."""

from blockflow.block import Block, In, Out, Param, Port, State


class DisplacementSource(Block):
    """Ideal displacement source driven by a signal; velocity from a first-order differentiator.

    AMESim: XVLC01 (linear displacement and velocity from a displacement signal).

    Equations
    ---------
    x = u                      (exactly the input)
    v = (u - z) / tau,   dz/dt = v,   z(0) = u(0) - tau V0

    so ``v`` is the derivative of ``u`` seen through the lag ``1 / (1 + tau s)``.

    Sign convention
    ---------------
    ``v, x`` are positive pointing *into* the element connected at port 2 (AMESim).  The force
    received there is ignored: the source moves whatever the load.

    Assumptions
    -----------
    ``tau`` must be small against the input's time scales; a step in ``u`` gives a velocity
    pulse of height ``jump / tau`` decaying with ``tau`` (what AMESim gives too).

    Example
    -------
    ``road: {type: XVLC01, params: {tau: 0.1 ms}}`` with ``sine.out -> road.1`` and
    ``road.2 -> tyre.1``.
    """

    code = "XVLC01"
    description = "signal -> linear displacement, velocity by a lag differentiator"
    ports = (
        Port(
            1,
            "in",
            "signal",
            "displacement demand u [m]",
            value=In("u", "displacement [m]", unit="m"),
        ),
        Port(
            2,
            "p2",
            "mechanical",
            "imposed motion",
            force=In("F", "force of the load (ignored)"),
            velocity=Out("v", "velocity (u - z)/tau"),
            displacement=Out("x", "displacement (= u)"),
        ),
    )
    params = (
        Param("tau", "s", 1e-4, "time constant of the velocity differentiator", gt=0.0),
        Param("V0", "m/s", 0.0, "initial velocity"),
    )
    states = (State("z", "m", "lagged displacement (differentiator state)"),)
    feedthrough = {"v": ("u",), "x": ("u",)}
    #: x is the input itself: declared, it depends on u's drivers only (not on the lag state z),
    #: which keeps z out of the Jacobian columns of everything the displacement drives
    aliases = {"x": "u"}
    state_inputs = ("u",)  # the received force does not act on an ideal motion source

    @staticmethod
    def outputs(t, u, F, z, tau, V0):
        return ((u - z) / tau, u)

    @staticmethod
    def derivatives(t, u, F, z, tau, V0):
        return ((u - z) / tau,)

    @staticmethod
    def initialize(t, u, F, z, tau, V0):
        return (u - tau * V0,)
