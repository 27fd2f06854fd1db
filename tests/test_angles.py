"""Angles in units (``blockflow.angles``): pint counts radians as dimensionless, so without the
rule ``25 Hz`` becomes 25 rad/s and ``10 cm**3/turn`` a displacement 2 pi too small, silently.
The expected numbers are hand conversions (1 rev = 2 pi rad, 1 min = 60 s, 1 deg = pi/180 rad)."""

from __future__ import annotations

import math

import pytest

from blockflow.units import UnitProblem, parse_si


@pytest.mark.parametrize(
    ("text", "unit", "si"),
    [
        ("1500 rpm", "rad/s", 1500 * 2 * math.pi / 60),
        ("1500 rev/min", "rad/s", 1500 * 2 * math.pi / 60),
        ("2 rev/s", "rad/s", 4 * math.pi),
        ("90 deg", "rad", math.pi / 2),
        ("100 N*m/deg", "N*m/rad", 100 * 180 / math.pi),
        ("10 cm**3", "m**3", 1e-5),
        ("400 Hz", "Hz", 400.0),
        ("3.5", "rad/s", 3.5),  # a bare number is SI already
    ],
)
def test_matching_angles_convert(text, unit, si):
    assert parse_si(text, unit) == pytest.approx(si, rel=1e-12)


@pytest.mark.parametrize(
    ("text", "unit", "hint"),
    [
        ("25 Hz", "rad/s", "rev/s"),  # pint alone: 25.0, not 157.08
        ("6.28 rad/s", "Hz", "Hz"),  # pint alone: 6.28, not 1.0
        ("10 cm**3/rev", "m**3", "10 cm**3"),  # pint alone: 1.59e-6, not 1e-5
        ("100 N*m", "N*m/rad", "'100 m*N/rev'"),
        ("10 cm**3", "m**3/rev", "'10 cm**3/rev'"),
        ("50 %", "rad", "deg"),
    ],
)
def test_differing_angles_are_refused_with_a_hint(text, unit, hint):
    with pytest.raises(UnitProblem, match="angle units disagree") as e:
        parse_si(text, unit)
    assert hint in e.value.hint
    assert text.split()[0] in e.value.got


def test_a_diagram_parameter_with_the_wrong_angle_is_located(tmp_diagram, capsys):
    from blockflow.cli import main

    path = tmp_diagram(
        "blockflow: 1\nname: angles\nblocks:\n"
        "  sine: {type: SIN0, params: {f: 6.28 rad/s, a: 1}}\n"
        "  lag: {type: LAG1, params: {tau: 10 ms}}\n"
        "connections:\n  - sine.out -> lag.in\n"
        "experiment: {t_end: 0.1 s, print_interval: 1 ms}\n"
    )
    assert main(["check", str(path)]) == 1
    err = capsys.readouterr().err
    assert f"{path}:4:34: block 'sine' parameter 'f': angle units disagree" in err
    assert "expected a value in Hz (no angle), got 6.28 rad/s" in err
