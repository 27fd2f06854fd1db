"""Parameter declarations shared by the HCD spool-land elements (one group, four blocks)."""

import math

from blockflow.libraries.hydraulic._orifice import REGIMES

from blockflow.block import Group, Param

AREA_MODELS = ("clearance", "laminar_overlap")
SWITCH = ("off", "on")

LAND_PARAMS = (
    Param("d", "m", 0.018, "spool (land) diameter; area gradient w = pi d", gt=0.0),
    Param("d_rod", "m", 0.0, "rod diameter on the port-1 side (land face area)", ge=0.0),
    Param("lap", "m", 0.0, "underlap (> 0) or overlap (< 0) at zero displacement"),
    Param("c", "m", 5e-6, "radial clearance", ge=0.0),
    Param("Cq", "1", 0.7, "discharge coefficient (maximum, for flow_number)", gt=0.0),
    Param("regime", "", "cubic", "regularisation near dp = 0", kind="choice", choices=REGIMES),
    Param("dp_tr", "Pa", 1e4, "transition pressure of the cubic regularisation", gt=0.0),
    Param("lambda_crit", "1", 100.0, "critical flow number (flow_number)", gt=0.0),
    Param(
        "area_model",
        "",
        "clearance",
        "clearance-limited area or laminar overlap leakage",
        kind="choice",
        choices=AREA_MODELS,
    ),
    Param("l_min", "m", 1e-4, "minimum sealing length (laminar_overlap)", gt=0.0),
    Param("flow_force", "", "off", "steady flow force on the spool", kind="choice", choices=SWITCH),
    Param("theta", "rad", 69.0 * math.pi / 180.0, "jet angle of the flow force", ge=0.0),
    Param("rho", "kg/m**3", 850.0, "fluid density", gt=0.0, fluid="density"),
    Param("nu", "m**2/s", 4.6e-5, "kinematic viscosity", gt=0.0, fluid="viscosity"),
)

#: the lands' functions take these as one argument, ``land`` (``land.d``, ``land.Cq``, ...)
LAND = Group("land", "metering edge: geometry, orifice law, flow force, fluid", LAND_PARAMS)
