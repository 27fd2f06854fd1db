"""Parameter branches of the signal blocks the per-block tests leave unexercised (found by
mutation testing, see ``test_block_branches.py``): TABLE0 in its three modes (zero-order hold
of the rows, sample-and-hold with a period, linear) and its time events, UD00 cyclic profiles
started in a later pass.  Answers are written out by hand (piecewise formulas), not taken from
blockflow; tolerances ~10x the measured error.
"""

from __future__ import annotations

import numpy as np
import pytest

import blockflow
from blockflow.registry import registry

ROWS = [(0.05, 1.0), (0.15, 3.0), (0.3, 3.0), (0.45, -2.0)]  # starts after t = 0


def run(tmp_path, blocks: str, connections: str, t_end: float, dt: float, extra: str = ""):
    (tmp_path / "tab.csv").write_text("t,y\n" + "".join(f"{t!r},{y!r}\n" for t, y in ROWS))
    text = (
        f"blockflow: 1\nname: sig\nblocks:\n{blocks}\nconnections: {connections}\n"
        f"experiment: {{t_end: {t_end}, print_interval: {dt}, rtol: 1e-11{extra}}}\n"
    )
    d = blockflow.diagram_from_text(text, str(tmp_path / "sig.yaml"))
    return blockflow.simulate(blockflow.compile_diagram(d))


def held(t: float) -> float:
    """The zero-order hold of ROWS, right-continuous, the first value before the table and the
    last one after it."""
    value = ROWS[0][1]
    for ti, yi in ROWS:
        if t >= ti:
            value = yi
    return value


def linear(t: float) -> float:
    """ROWS joined by straight lines: 1 until 0.05, 1 -> 3 until 0.15, 3 until 0.3, 3 -> -2
    until 0.45, then -2."""
    if t <= 0.05:
        return 1.0
    if t <= 0.15:
        return 1.0 + 20.0 * (t - 0.05)
    if t <= 0.3:
        return 3.0
    if t <= 0.45:
        return 3.0 - 5.0 * (t - 0.3) / 0.15
    return -2.0


def test_table0_hold_is_right_continuous_at_every_change(tmp_path):
    tr = run(tmp_path, "  tab: {type: TABLE0, params: {table: tab.csv}}", "[]", 0.6, 0.01)
    expected = np.array([held(t) for t in tr.t])
    np.testing.assert_array_equal(tr["tab.y"], expected)
    k = int(np.argmin(np.abs(tr.t - 0.15)))
    assert tr.t[k] == pytest.approx(0.15, abs=1e-15) and tr["tab.y"][k] == 3.0
    k = int(np.argmin(np.abs(tr.t - 0.45)))
    assert tr["tab.y"][k] == -2.0 and tr["tab.y"][k - 1] == 3.0


def test_table0_sample_and_hold_reads_each_period_in_its_middle(tmp_path):
    """period 0.2 s from the first row (0.05 s): [0.05, 0.25) holds the value at 0.15 (3, not
    the 1 at the period's start), [0.25, 0.45) the one at 0.35 (3), [0.45, ...) the one at 0.55
    (-2); before the table the first value (1)."""
    tr = run(
        tmp_path,
        "  tab: {type: TABLE0, params: {table: tab.csv, period: 0.2 s}}",
        "[]",
        0.7,
        0.005,
    )

    def sample_and_hold(t):
        if t < 0.05:
            return 1.0
        k = np.floor((t - 0.05) / 0.2 + 1e-9)
        return held(0.05 + (k + 0.5) * 0.2)

    expected = np.array([sample_and_hold(t) for t in tr.t])
    np.testing.assert_array_equal(tr["tab.y"], expected)
    assert set(expected) == {1.0, 3.0, -2.0}


def test_table0_linear_interpolation_and_its_integral(tmp_path):
    """interp linear: the straight lines between rows; integrated by INT0, the area under them
    (by hand): 0.05 by 0.05 s, 0.25 by 0.15 s, 0.7 by 0.3 s, 0.775 by 0.45 s, then -2 per
    second."""
    tr = run(
        tmp_path,
        "  tab: {type: TABLE0, params: {table: tab.csv, interp: linear}}\n  int: {type: INT0}",
        "[tab.out -> int.in]",
        0.6,
        0.005,
    )
    expected = np.array([linear(t) for t in tr.t])
    np.testing.assert_allclose(tr["tab.y"], expected, rtol=0, atol=1.4e-14)  # measured 1.3e-15

    def area(t):
        if t <= 0.05:
            return t
        if t <= 0.15:
            s = t - 0.05
            return 0.05 + s + 10.0 * s * s
        if t <= 0.3:
            return 0.25 + 3.0 * (t - 0.15)
        if t <= 0.45:
            s = t - 0.3
            return 0.7 + 3.0 * s - 5.0 / 0.3 * s * s
        return 0.775 - 2.0 * (t - 0.45)

    np.testing.assert_allclose(
        tr["int.y"], [area(t) for t in tr.t], rtol=0, atol=5e-10
    )  # measured 5.0e-11


def test_table0_time_events_at_value_and_slope_changes():
    cls = registry()["TABLE0"]
    tab = (np.array([t for t, _ in ROWS]), np.array([y for _, y in ROWS]))
    assert cls.time_events(1.0, tab, 0.0, 0.0) == [0.05, 0.15, 0.45]  # value changes
    assert cls.time_events(1.0, tab, 1.0, 0.0)[:3] == [0.05, 0.15, 0.3]  # slope changes
    events = cls.time_events(0.7, tab, 0.0, 0.2)  # every period from the first row to t_end
    np.testing.assert_allclose(events[:4], [0.05, 0.25, 0.45, 0.65], atol=1e-15)
    assert all(e < 0.7 + 0.2 for e in events)

    def table(rows):
        return (np.array([t for t, _ in rows]), np.array([y for _, y in rows]))

    # a change at consecutive rows; equal slopes with different steps (no kink); a slope change
    # of exactly 1; a jump written as two rows at one time (linear: steps at 0.1 both sides)
    assert cls.time_events(1.0, table([(0, 1), (1, 3), (2, -2), (3, -2)]), 0.0, 0.0) == [0, 1, 2]
    assert 0.5 not in cls.time_events(5.0, table([(0, 0), (0.5, 1), (1.5, 3)]), 1.0, 0.0)
    assert cls.time_events(5.0, table([(0, 0), (1, 1), (2, 3)]), 1.0, 0.0)[:2] == [0.0, 1.0]
    jump = table([(0, 0), (0.1, 1), (0.1, 3), (0.2, 3)])
    assert cls.time_events(5.0, jump, 1.0, 0.0)[:2] == [0.0, 0.1]
    # sample-and-hold: the periods run from the first row up to t_end, however far the rows
    sparse = cls.time_events(0.7, table([(0.05, 1), (0.5, 3)]), 0.0, 0.2)
    assert np.any(np.isclose(sparse, 0.65, rtol=0, atol=1e-15))


def test_table0_linear_has_a_time_event_at_the_last_row():
    """The slope also changes at the last row (its value is held after it).  Found by this
    test (time_events left x[-1] out); fixed in 1f6baf7."""
    cls = registry()["TABLE0"]
    tab = (np.array([t for t, _ in ROWS]), np.array([y for _, y in ROWS]))
    assert 0.45 in cls.time_events(1.0, tab, 1.0, 0.0)


# ---- UD00: cyclic profiles started later ------------------------------------------------------


def cyclic(t: float, t0: float, stages) -> float:
    period = sum(d for _, _, d in stages)
    if t < t0:
        return 0.0
    s = (t - t0) % period
    for a, b, d in stages:
        if s < d:
            return a + (b - a) * s / d
        s -= d
    raise AssertionError


def test_ud00_boundary_at_t_end_is_applied_to_the_last_sample(tmp_path):
    """A stage boundary exactly at t_end = 1 s (0 -> 1 over 1 s, then 5 -> 7): the last sample
    is right-continuous, the new stage's start value 5 (not the old stage's end 1).  Found by
    this test (the engine did not apply a time event at exactly t_end to the last sample, STEP0
    alike); fixed in 1f6baf7."""
    tr = run(
        tmp_path,
        "  ud: {type: UD00, params: {stages: [[0, 1, 1 s], [5, 7, 1 s]]}}",
        "[]",
        1.0,
        0.1,
    )
    assert tr.t[-1] == 1.0 and tr["ud.y"][-1] == 5.0


@pytest.mark.parametrize("t_start", [0.0, 2.05])
def test_ud00_cyclic_profile_started_in_a_later_pass(tmp_path, t_start):
    """stages 0 -> 1 over 0.3 s then 5 -> 7 over 0.5 s (period 0.8 s < 1 s), t0 = 0.1 s,
    cyclic; started at 0 or at 2.05 s (the third pass): y = the stage's line at (t - t0) mod P
    (hand formula), exactly the stage's start value at each boundary."""
    stages = [(0.0, 1.0, 0.3), (5.0, 7.0, 0.5)]
    tr = run(
        tmp_path,
        "  ud: {type: UD00, params: {t0: 0.1 s, cyclic: true, "
        "stages: [[0, 1, 0.3 s], [5, 7, 0.5 s]]}}",
        "[]",
        4.0,
        0.01,
        extra=f", t_start: {t_start}",
    )
    assert tr.t[0] == t_start
    expected = np.array([cyclic(t, 0.1, stages) for t in tr.t])
    near = np.array([min(abs(((t - 0.1) % 0.8) - b) for b in (0.0, 0.3, 0.8)) < 1e-9 for t in tr.t])
    np.testing.assert_allclose(tr["ud.y"][~near], expected[~near], rtol=0, atol=9e-15)  # 8.9e-16
    for b, value in ((0.1 + 0.8 * 3, 0.0), (0.1 + 0.8 * 3 + 0.3, 5.0)):
        k = int(np.argmin(np.abs(tr.t - b)))
        assert tr.t[k] == pytest.approx(b, abs=1e-12) and tr["ud.y"][k] == value
