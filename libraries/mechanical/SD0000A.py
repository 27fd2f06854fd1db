"""SD0000A: linear spring-damper between two motion producers."""

from blockflow.block import Block, In, Internal, Out, Param, Port

STIFFNESS_MODES = ("rate", "geometry")


class SpringDamper(Block):
    """Linear spring with viscous damper in parallel, force-producing (between two masses).

    AMESim: SD0000A (simple linear spring damper).

    Equations
    ---------
    x   = x1 + x2                                   (compression)
    k   = srate                  if stiffmode = rate
        = G d^4 / (8 n D^3)      if stiffmode = geometry  (d = wdiam, D = sdiam, n = ncoils)
    Fs  = force0 + k x                              (spring force)
    F1  = Fs + c (v1 + v2),   F2 = F1

    Sign convention
    ---------------
    At each port ``v, x`` are positive pointing *into* the spring (AMESim), so ``x1 + x2`` is
    the compression; a positive force compresses the spring and pushes both neighbours away.
    ``force0`` is the force at zero compression (preload, positive in compression).

    Assumptions
    -----------
    Massless, linear, no free length or contact loss (the spring also pulls).  The geometric
    stiffness is the helical-spring formula; the AMESim validation runs do not exercise it.

    Example
    -------
    ``tyre: {type: SD0000A, params: {k: 300000 N/m, c: 1000 N*s/m}}``
    """

    code = "SD0000A"
    description = "linear spring-damper (force from the motions of both ends)"
    ports = (
        Port(
            1,
            "p1",
            "mechanical",
            "end 1",
            force=Out("F1", "force at port 1 (positive compressing)"),
            velocity=In("v1", "velocity of end 1 (into the spring)"),
            displacement=In("x1", "displacement of end 1 (into the spring)"),
        ),
        Port(
            2,
            "p2",
            "mechanical",
            "end 2",
            force=Out("F2", "force at port 2 (= F1)"),
            velocity=In("v2", "velocity of end 2 (into the spring)"),
            displacement=In("x2", "displacement of end 2 (into the spring)"),
        ),
    )
    internals = (
        Internal("Fs", "N", "spring force force0 + k x (without damping)"),
        Internal("x", "m", "spring compression x1 + x2"),
        Internal("kval", "N/m", "spring stiffness used"),
    )
    params = (
        Param("force0", "N", 0.0, "spring force at zero compression (preload)"),
        Param("k", "N/m", 1000.0, "spring rate (stiffmode = rate)", ge=0.0),
        Param("c", "N*s/m", 10.0, "damper rating", ge=0.0),
        Param(
            "stiffmode",
            "",
            "rate",
            "stiffness from the rate k or from the coil geometry",
            kind="choice",
            choices=STIFFNESS_MODES,
        ),
        Param("G", "Pa", 85.7e9, "shear modulus of the wire (stiffmode = geometry)", gt=0.0),
        Param("sdiam", "m", 0.02, "mean coil diameter (stiffmode = geometry)", gt=0.0),
        Param("wdiam", "m", 0.002, "wire diameter (stiffmode = geometry)", gt=0.0),
        Param("ncoils", "1", 10.0, "number of active coils (stiffmode = geometry)", gt=0.0),
    )
    feedthrough = {
        "F1": ("v1", "x1", "v2", "x2"),
        "F2": ("v1", "x1", "v2", "x2"),
        "Fs": ("x1", "x2"),
        "x": ("x1", "x2"),
    }

    @staticmethod
    def outputs(t, v1, x1, v2, x2, force0, k, c, stiffmode, G, sdiam, wdiam, ncoils):
        if stiffmode == 0.0:
            kval = k
        else:
            kval = G * wdiam**4 / (8.0 * ncoils * sdiam**3)
        x = x1 + x2
        fs = force0 + kval * x
        f = fs + c * (v1 + v2)
        return (f, f, fs, x, kval)
