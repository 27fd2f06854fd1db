"""Equations shared by the HCD spool-land elements BAO011/BAO012 and BRO011/BRO012.

One metering edge of a spool land in a bore (or sleeve).  Geometry, in the element's own axis
``e`` (from its first to its second mechanical port, see the blocks' sign conventions):

* chamber 1 (hydraulic port 1) lies on the ``-e`` side of the land and pushes on the land face
  (annulus between the land diameter ``d`` and the rod diameter ``d_rod``) along ``+e``;
* chamber 2 (hydraulic port 2) is the bore's groove (the sleeve port) over the metering edge;
  its pressure acts radially (no axial force in this element);
* a displacement ``xs`` along ``+e`` opens the edge: ``h = xs + lap`` (``lap > 0`` underlap,
  ``lap < 0`` overlap).

Area models (``area_model``):

* ``clearance`` (index 0, default): ``A = pi d sqrt(max(h, 0)^2 + c^2)``, the benchmark's
  clearance-limited area; hydraulic diameter ``2 sqrt(max(h,0)^2 + c^2)``.
* ``laminar_overlap`` (index 1): ``A = pi d max(h, 0)`` turbulent, plus laminar leakage through
  the radial clearance over the sealing length ``max(-h, 0) + l_min``:
  ``q_lam = pi d c^3 / (12 mu (max(-h,0) + l_min)) dp``.

The flow force (``flow_force`` = on) is the steady jet force ``rho q^2 cos(theta) / (Cq A)``
(= ``2 Cq A |dp| cos(theta)`` when turbulent), always tending to close the edge (along ``-e``).
"""

from __future__ import annotations

import math
from typing import Any

from blockflow.libraries.hcd._params import AREA_MODELS, LAND, SWITCH
from blockflow.libraries.hydraulic._orifice import flow_force, laminar_annulus, orifice_flow

from blockflow.block import Block, In, Internal, Out, Port

__all__ = ["AREA_MODELS", "SWITCH", "SpoolLandBase", "metering"]


def metering(xs: float, p1: float, p2: float, land: Any) -> tuple[float, float, float, float]:
    """``(h, A, q, Fh)``: opening, area, flow from port 1 to port 2, axial hydraulic force on
    the spool along ``+e``, for the displacement ``xs`` of the edge; ``land`` is the blocks'
    parameter group (``_params.LAND``)."""
    h = xs + land.lap
    hp = h if h > 0.0 else 0.0
    dp = p1 - p2
    d, c, Cq, rho = land.d, land.c, land.Cq, land.rho
    if land.area_model == 0.0:
        r = math.sqrt(hp * hp + c * c)
        area = math.pi * d * r
        q_turb = orifice_flow(
            area, dp, Cq, rho, land.regime, land.dp_tr, land.nu, 2.0 * r, land.lambda_crit
        )
        q = q_turb
    else:
        area = math.pi * d * hp
        q_turb = orifice_flow(
            area, dp, Cq, rho, land.regime, land.dp_tr, land.nu, 2.0 * hp, land.lambda_crit
        )
        seal = (-h if h < 0.0 else 0.0) + land.l_min
        q = q_turb + laminar_annulus(d, c, seal, rho * land.nu, 0.0) * dp
    fh = p1 * 0.25 * math.pi * (d * d - land.d_rod * land.d_rod)
    if land.flow_force != 0.0:
        fh -= flow_force(q_turb, area, Cq, rho, math.cos(land.theta))
    return h, area, q, fh


class SpoolLandBase(Block):
    """What the four HCD spool lands share: the two chambers, the internals and the ``land``
    parameter group (each land adds its mechanical ports and its ``outputs``)."""

    abstract = True
    ports = (
        Port(
            1,
            "p1",
            "hydraulic",
            "chamber on the land face (-e side)",
            pressure=In("p1", "pressure of chamber 1"),
            flow=Out("q1", "flow entering chamber 1 (= -q)"),
        ),
        Port(
            2,
            "p2",
            "hydraulic",
            "groove (sleeve port) over the metering edge",
            pressure=In("p2", "pressure of chamber 2"),
            flow=Out("q2", "flow entering chamber 2 (= q)"),
        ),
    )
    internals = (
        Internal("xs", "m", "spool displacement along the element's own axis e"),
        Internal("h", "m", "opening xs + lap (negative: covered)"),
        Internal("area", "m**2", "orifice area"),
        Internal("q", "m**3/s", "flow from port 1 to port 2"),
        Internal("Fh", "N", "axial hydraulic force on the spool along +e"),
    )
    params = (LAND,)
