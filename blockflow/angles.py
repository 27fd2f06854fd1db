"""The angle in a unit: pint counts radians as dimensionless, so a turn converts to 2 pi of
anything and a frequency in Hz converts to an angular speed in rad/s unchanged (2 pi off).
blockflow refuses a value whose power of angle differs from the expected unit's, and says what
to write instead: ``25 Hz`` for a speed in rad/s, ``10 cm**3/turn`` for a displacement per
revolution declared in m**3, ``100 N*m`` for a torsional stiffness in N*m/rad.

A bare number is SI already (radians) and needs no angle; a signal takes any unit.
"""

from __future__ import annotations

import functools
from typing import Any

from .unit_text import pretty


def angle_power(units: Any) -> float:
    """The power of the angle in pint ``units`` (rad, deg, rpm: 1; N*m/rad: -1; sr: 2)."""
    root = (1.0 * units).to_root_units()
    return float(dict(root.unit_items()).get("radian", 0))


@functools.lru_cache(maxsize=256)
def _expected_power(unit: str) -> float:
    from .units import registry

    return angle_power(registry().Unit(unit))


def _angle_words(power: float) -> str:
    if power == 0:
        return "no angle"
    if power == 1:
        return "an angle (rad, deg, rev/min, rpm)"
    if power == -1:
        return "per angle (per rad, per revolution)"
    return f"angle to the power {power:g}"


def check_angle(q: Any, unit: str) -> None:
    """Raise ``UnitProblem`` when the quantity ``q`` (not a bare number) carries another power of
    angle than the expected ``unit``."""
    from .units import UnitProblem

    want, have = _expected_power(unit), angle_power(q.units)
    if want == have:
        return
    if want == 1 and have == 0:
        hint = (
            "a frequency in Hz or 1/s is cycles, not radians: write an angular speed as "
            "'... rev/s', '... rpm' or '... rad/s' (1 Hz = 1 rev/s = 2 pi rad/s)"
            if q.dimensionality == {"[time]": -1}
            else "write the angle's unit (rad, deg, revolution)"
        )
    elif want == 0 and have == 1 and q.dimensionality == {"[time]": -1}:
        hint = "write a frequency as '... Hz' (cycles per second), not as an angular speed"
    elif want == 0:
        hint = (
            f"{pretty(unit)} is meant per revolution or per radian by the parameter itself "
            "(see its description): write the value without the angle, e.g. '10 cm**3' for a "
            "displacement per revolution"
        )
    elif want == -1 and have == 0:
        hint = f"write it per revolution (or per radian), e.g. '{q.magnitude:g} {q.units:~C}/rev'"
    else:
        hint = f"write the value in {pretty(unit)}"
    raise UnitProblem(
        "angle units disagree (pint would convert them silently, a factor 2 pi off)",
        expected=f"a value in {pretty(unit)} ({_angle_words(want)})",
        got=f"{q:~P} ({_angle_words(have)})",
        hint=hint,
    )
