"""An override of a global (``--set dL=0.08``, a value file, a sweep's row) against the
diagram's own value of that global: both of one dimension.

A global has no declared unit; its value in the diagram is what says it is a length.  A bare
number for it is a pure number, and the error would surface where the global is used
(``p_bal``: a pressure where a force was expected), far from the override that caused it.
Taking the number as SI instead would guess the unit silently (``--set dL=80`` meant in mm
would be 80 m), so an override of another dimension is an error naming the override, with the
value the number would be in SI as the hint.
"""

from __future__ import annotations

from typing import Any

import pint

from .errors import Location, ProblemList
from .units import registry

#: names for the dimensions of the quantities diagrams use (the rest: pint's dimension text)
_NAMED = (
    ("a pure number", "1"),
    ("a length", "m"),
    ("a mass", "kg"),
    ("a time", "s"),
    ("a frequency", "Hz"),
    ("a force", "N"),
    ("a pressure", "Pa"),
    ("a velocity", "m/s"),
    ("an acceleration", "m/s**2"),
    ("an area", "m**2"),
    ("a volume", "m**3"),
    ("a volume flow", "m**3/s"),
    ("a kinematic viscosity", "m**2/s"),
    ("a density", "kg/m**3"),
    ("a stiffness", "N/m"),
    ("a damping coefficient", "N*s/m"),
    ("a torque or an energy", "N*m"),
    ("a power", "W"),
    ("a temperature", "K"),
)


def dimension_name(q: pint.Quantity) -> str:
    """``a length``, ``a pressure``, ... or pint's dimension (``[length] ** 4``)."""
    ureg = registry()
    for name, unit in _NAMED:
        if q.dimensionality == ureg.Quantity(1.0, unit).dimensionality:
            return name
    return f"a quantity of dimension {q.dimensionality}"


def _unit(units: Any) -> str:
    """``mm``, ``m**3``: pint's short form, ASCII (``um`` for the micro sign), as written."""
    text = f"{units:~}".replace("µ", "u").replace("μ", "u")
    return text.replace(" ** ", "**").replace(" * ", "*").replace(" / ", "/")


def _written(q: pint.Quantity) -> str:
    return f"{q.magnitude:.10g} {_unit(q.units)}"


def check_override(
    name: str,
    text: Any,
    value: Any,
    own_text: Any,
    own: Any,
    subject: str,
    where: Location | None,
    problems: ProblemList,
) -> bool:
    """False (one problem recorded) when the override's ``value`` and the diagram's own value
    ``own`` of global ``name`` are quantities of different dimensions, or the override is a
    word where the diagram has a quantity with a unit; True otherwise (also when the diagram's
    value is text, or could not be evaluated: nothing to compare with)."""
    if not isinstance(own, pint.Quantity):
        return True
    if isinstance(value, pint.Quantity) and value.dimensionality == own.dimensionality:
        return True
    if not isinstance(value, pint.Quantity) and own.dimensionless:
        return True  # a word for a pure number: left to where it is used
    expected = f"{dimension_name(own)}, as the diagram's {name}: {own_text}"
    cli = subject.startswith("--set")
    setting = subject if cli else f"the override of {name!r}"

    def written(v: str) -> str:
        return f"--set {name}='{v}'" if cli else f"{name}: {v}"

    if isinstance(value, pint.Quantity) and value.dimensionless:
        si_unit = own.to_base_units().units
        si = registry().Quantity(value.magnitude, si_unit).to(own.units)
        problems.add(
            "globals.override-dimension",
            subject,
            f"a bare number for a global with a unit (not taken as SI: {setting} needs the unit)",
            location=where,
            expected=expected,
            got=f"{text} (a pure number)",
            hint=f"{written(_written(si))}, if {text} was meant in {_unit(si_unit)} (SI)",
        )
    else:
        got = (
            f"{text} ({dimension_name(value)})"
            if isinstance(value, pint.Quantity)
            else f"the word {text!r}"
        )
        problems.add(
            "globals.override-dimension",
            subject,
            "not of the dimension of the diagram's value",
            location=where,
            expected=expected,
            got=got,
            hint=f"{dimension_name(own)}: {written(str(own_text))} is the diagram's own value",
        )
    return False
