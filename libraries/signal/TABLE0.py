"""TABLE0: replay a recorded signal from a CSV table (blockflow's own block)."""

from bisect import bisect_right

import numpy as np

from blockflow.block import Block, Mode, Out, Param, Port
from blockflow.errors import BlockflowError

INTERPOLATIONS = ("hold", "linear")
MAX_EVENTS = 1_000_000  # the hold with a period has one time event per period


class TableReplay(Block):
    """Signal source that replays a time table ``(t_i, y_i)`` read from a CSV file.

    AMESim: none (blockflow's own block).  It replaces sources whose generator is not public,
    e.g. AMESim's SIGRAND0 random source, by the values AMESim recorded.  SIGRAND0 holds each
    random value for its sample time ``rt``: ``interp: hold, period: rt`` reproduces it exactly
    even where the recorder's print times drift past a jump (AMESim accumulates its print time,
    so after a few seconds a jump can be recorded one print interval late).

    Equations
    ---------
    hold, period = 0:  y(t) = y_i  for t_i <= t < t_(i+1)  (zero-order hold, right-continuous)
    hold, period = T:  y(t) = hold-value at t_0 + (k + 1/2) T  for t_0 + k T <= t < t_0 + (k+1) T
                       (sample and hold, each period read in its middle; t_0 = first table time)
    linear:            y(t) = y_i + (y_(i+1) - y_i) (t - t_i) / (t_(i+1) - t_i)
    outside the table: the first / last value.

    Every instant where the held value may jump (hold) or the slope changes (linear) is a time
    event, so the integrator never steps across one.  In hold mode the current row is a mode
    set at those events: a sample at the jump already gives the new value, and the integrator
    sees the old value up to the jump.  With repeated times (a jump written as two rows) the
    last row wins.

    Sign convention
    ---------------
    None (a plain signal, in the SI unit of the file's column).

    Assumptions
    -----------
    The run starts at or before the first table time (events before ``t_start`` are not
    replayed).  The ``x`` column is time in s.

    Example
    -------
    ``road: {type: TABLE0, params: {table: {file: road.csv.gz, x: time, y: random@random},
    interp: hold, period: 0.1 s}}``
    """

    code = "TABLE0"
    description = "replay a signal from a CSV time table (hold or linear)"
    ports = (Port(1, "out", "signal", "replayed signal", value=Out("y", "the table value")),)
    params = (
        Param(
            "table",
            "",
            None,
            "CSV time table: {file:, x: time column, y: value column}",
            kind="table",
        ),
        Param(
            "interp",
            "",
            "hold",
            "interpolation between rows: hold (zero-order) or linear",
            kind="choice",
            choices=INTERPOLATIONS,
        ),
        Param("period", "s", 0.0, "hold: sample period (0: hold the table's own rows)", ge=0.0),
    )
    modes = (Mode("row", "index of the held row (hold mode)"),)

    @staticmethod
    def outputs(t, row, table, interp, period):
        if interp == 0.0:
            return (table[1][int(row)],)
        return (float(np.interp(t, table[0], table[1])),)

    @staticmethod
    def time_events(t_end, table, interp, period):
        x, y = table
        if interp == 0.0 and period > 0.0:
            n = (t_end - x[0]) / period + 1
            if not n <= MAX_EVENTS:  # one event per period: refuse before building the list
                raise BlockflowError(
                    f"TABLE0: 'period' {period:g} s holds {n:.3g} samples before t_end, more "
                    f"than {MAX_EVENTS} time events; use a longer period, or the rows as they "
                    "are (period 0)"
                )
            return [float(x[0] + k * period) for k in range(int(n) + 1)]
        if interp == 0.0:
            jumps = np.nonzero(np.diff(y) != 0.0)[0] + 1
        else:
            dx = np.diff(x)
            # after the last row its value is held: slope 0, so a last sloped segment ends in
            # a corner there
            slope = np.append(np.diff(y) / np.where(dx > 0, dx, np.inf), 0.0)
            jumps = np.nonzero(np.diff(slope) != 0.0)[0] + 1
        return [float(x[0])] + [float(v) for v in np.unique(x[jumps])]

    @staticmethod
    def at_event(t, kind, row, table, interp, period):
        x = table[0]
        if interp == 0.0 and period > 0.0:
            k = round((t - x[0]) / period)
            t = x[0] + (k + 0.5) * period
        return (float(max(bisect_right(x, t) - 1, 0)),)
