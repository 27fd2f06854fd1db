"""``units.parse_si`` remembers the value of a text that names no global (a sweep's worker reads
the same literals each run) and never one that does: a global's new value is used, a failing
text is reported with the globals it could have meant."""

from __future__ import annotations

import pytest

from blockflow.units import UnitProblem, _literal_si, parse_si, quantity


def test_a_literal_is_parsed_once_and_keeps_its_value():
    _literal_si.cache_clear()
    assert parse_si("9 MPa", "Pa") == 9e6
    assert parse_si("9 MPa", "Pa", {"ps": quantity("7 MPa")}) == 9e6  # names no global
    assert _literal_si.cache_info().hits == 1
    assert parse_si("160 mm", "m") == pytest.approx(0.16, rel=1e-15)


def test_a_text_naming_a_global_uses_its_value_each_time():
    _literal_si.cache_clear()
    assert parse_si("2 * k", "1", {"k": quantity("3")}) == 6.0
    assert parse_si("2 * k", "1", {"k": quantity("4")}) == 8.0
    assert parse_si("ps / 2", "Pa", {"ps": quantity("9 MPa")}) == 4.5e6
    assert _literal_si.cache_info().currsize == 0


def test_a_failing_text_is_reported_with_the_globals():
    with pytest.raises(UnitProblem) as info:
        parse_si("2 * strok", "m", {"stroke": quantity("3 mm")})
    assert "strok" in str(info.value) and "stroke" in str(info.value.hint)  # did you mean
