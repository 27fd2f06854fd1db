"""Equations shared by the double-acting jacks HJ000 (massless rod) and HJ020 (with the mass)."""

from __future__ import annotations

import math
from typing import Any

from blockflow.block import Block, Group, In, Out, Param, Port, State

#: the parameters both jacks' functions take as one argument, ``jack``
JACK = Group(
    "jack",
    "bore, rod, stroke, dead volumes, friction, leakage, end stops, bulk modulus",
    (
        Param("D", "m", 0.16, "piston (bore) diameter", gt=0.0),
        Param("d", "m", 0.1, "rod diameter", ge=0.0),
        Param("stroke", "m", 0.22, "stroke length", gt=0.0),
        Param("V01", "m**3", 2e-4, "cap chamber dead volume", gt=0.0),
        Param("V02", "m**3", 2e-4, "annulus chamber dead volume", gt=0.0),
        Param("b", "N*s/m", 0.0, "viscous friction coefficient", ge=0.0),
        Param("k_leak", "m**3/(s*Pa)", 0.0, "internal leakage conductance", ge=0.0),
        Param("k_stop", "N/m", 1e9, "end-stop contact stiffness", ge=0.0),
        Param("c_stop", "N*s/m", 1e5, "end-stop contact damping", ge=0.0),
        Param("beta", "Pa", 1.7e9, "bulk modulus", gt=0.0, fluid="bulk_modulus"),
    ),
)
START_PRESSURES = (
    Param("p10", "Pa", 0.0, "initial cap pressure"),
    Param("p20", "Pa", 0.0, "initial annulus pressure"),
)


#: the two chamber ports (C elements: any number of resistive elements join them)
CHAMBER_PORTS = (
    Port(
        1,
        "cap",
        "hydraulic",
        "cap-end chamber (any number of connections)",
        optional=True,
        multi=True,
        pressure=Out("p1", "cap chamber pressure"),
        flow=In("q1", "flow entering the cap chamber"),
    ),
    Port(
        2,
        "annulus",
        "hydraulic",
        "rod-end (annulus) chamber (any number of connections)",
        optional=True,
        multi=True,
        pressure=Out("p2", "annulus chamber pressure"),
        flow=In("q2", "flow entering the annulus chamber"),
    ),
)

CHAMBER_STATES = (
    State("pc1", "Pa", "cap chamber pressure", start="p10"),
    State("pc2", "Pa", "annulus chamber pressure", start="p20"),
)


def areas(jack: Any) -> tuple[float, float]:
    """Cap (full bore) and annulus areas."""
    a1 = 0.25 * math.pi * jack.D * jack.D
    return a1, a1 - 0.25 * math.pi * jack.d * jack.d


def stop_force(x: float, v: float, stroke: float, k_stop: float, c_stop: float) -> float:
    """Push-only end-stop force on the rod along the extension direction.

    Penalty contact: stiffness ``k_stop`` and damping ``c_stop`` beyond ``x < 0`` (fully
    retracted) or ``x > stroke`` (fully extended); the contact never pulls (no adhesion).
    """
    if x < 0.0:
        f = -k_stop * x - c_stop * v
        return f if f > 0.0 else 0.0
    if x > stroke:
        f = -k_stop * (x - stroke) - c_stop * v
        return f if f < 0.0 else 0.0
    return 0.0


def chamber_rates(
    q1: float, q2: float, p1: float, p2: float, x: float, v: float, a1: float, a2: float, jack: Any
) -> tuple[float, float]:
    """``dp1/dt, dp2/dt`` with ``V1 = V01 + A1 x``, ``V2 = V02 + A2 (stroke - x)``, each
    floored at 1e-3 of its dead volume, and the leak ``k_leak (p1 - p2)``."""
    v1, v2 = volumes(x, a1, a2, jack)
    q_leak = jack.k_leak * (p1 - p2)
    return (
        jack.beta / v1 * (q1 - a1 * v - q_leak),
        jack.beta / v2 * (q2 + a2 * v + q_leak),
    )


def volumes(x: float, a1: float, a2: float, jack: Any) -> tuple[float, float]:
    """The chamber volumes at the extension ``x``, floored at 1e-3 of the dead volumes."""
    v1 = jack.V01 + a1 * x
    v2 = jack.V02 + a2 * (jack.stroke - x)
    return (
        v1 if v1 > 1e-3 * jack.V01 else 1e-3 * jack.V01,
        v2 if v2 > 1e-3 * jack.V02 else 1e-3 * jack.V02,
    )


class JackBase(Block):
    """What HJ000 and HJ020 share: the two chambers (ports, pressure states) and, in every
    function, the ``jack`` parameter group; each jack adds its rod port and its functions."""

    abstract = True
    ports = CHAMBER_PORTS
    states = CHAMBER_STATES
