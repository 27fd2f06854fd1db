"""STEPPER: stepper-motor pulse source (cumulative step angle)."""

import functools
import math

from blockflow.block import Block, Internal, Mode, Out, Param, Port
from blockflow.errors import BlockflowError

FORMS = ("staircase", "ramp")
MAX_EVENTS = 1_000_000  # a staircase program has one time event per pulse


@functools.lru_cache(maxsize=64)
def pulse_schedule(frequency: float, moves: tuple, form: float) -> tuple[tuple[float, ...], ...]:
    """Every event of the program as ``(time, n0, t_c, rate)``: after it the pulse count is
    ``n0 + rate (t - t_c)``.  Staircase: one event per pulse edge (rate 0).  Ramp: one event at
    each corner (start and end of a move; rate +-f during the move)."""
    if moves and all(isinstance(m, float) for m in moves):
        if len(moves) % 2:
            raise BlockflowError(
                f"STEPPER: 'moves' must be [start time, pulse count] pairs; "
                f"got {len(moves)} numbers"
            )
        pairs = tuple(tuple(moves[i : i + 2]) for i in range(0, len(moves), 2))
    else:
        pairs = tuple(tuple(m) if isinstance(m, tuple) else (m,) for m in moves)
        bad = [list(p) for p in pairs if len(p) != 2]
        if bad:
            raise BlockflowError(
                f"STEPPER: every move must be [start time, signed pulse count]; got {bad}"
            )
    if form < 0.5:
        total = sum(abs(c) for _, c in pairs)
        if not total <= MAX_EVENTS:
            raise BlockflowError(
                f"STEPPER: 'moves' program of {total:g} pulses in staircase form is more than "
                f"{MAX_EVENTS} time events; use form: ramp for long moves"
            )
    events: list[tuple[float, ...]] = []
    n = 0.0
    free_at = -math.inf  # end of the previous move: a move waits for it
    for ts, count in pairs:
        pulses = int(round(abs(count)))
        if pulses == 0:
            continue
        sign = 1.0 if count > 0 else -1.0
        start = ts if ts >= free_at else free_at
        if form < 0.5:  # staircase: edges one period apart, the first one period after start
            for k in range(1, pulses + 1):
                te = start + k / frequency
                events.append((te, n + sign * k, te, 0.0))
        else:
            te = start + pulses / frequency
            events.append((start, n, start, sign * frequency))
            events.append((te, n + sign * pulses, te, 0.0))
        n += sign * pulses
        free_at = start + pulses / frequency
    return tuple(events)


class StepperPulseSource(Block):
    """Stepper-motor pulse source: a program of moves at a pulse frequency; the output is the
    cumulative shaft angle ``n * step_angle`` as a staircase (one step per pulse) or as its ramp
    equivalent.

    AMESim: none.  STEPPER is blockflow's own block, not an AMESim sub-model code: the paper
    builds the stepper input from a signal source whose slope sets the pulse rate (its Fig. 10);
    this block gives that source and its pulse-by-pulse staircase in one place.

    Equations
    ---------
    A move ``[ts, N]`` starts at ``s = max(ts, end of the previous move)`` and has its pulse
    edges at ``s + k/f``, ``k = 1 .. |N|`` (the first edge one period after ``s``); it ends at
    ``s + |N|/f``.  With ``n_s`` the count before the move and ``sigma = sign(N)``:

    staircase:  n(t) = n_s + sigma k   for s + k/f <= t < s + (k+1)/f
    ramp:       n(t) = n_s + sigma f (t - s)   for s <= t <= s + |N|/f
    theta = n step_angle

    Staircase: one time event per pulse edge (n jumps by +-1, kept in the mode ``n0``).
    Ramp: time events only at the corners ``s`` and ``s + |N|/f``.  Both forms agree at every
    pulse edge.

    Sign convention
    ---------------
    A positive pulse count turns the shaft in the positive direction (theta increases).

    Assumptions
    -----------
    Pulse counts are rounded to whole pulses; moves run in the order listed, a move that starts
    before the previous one has finished waits for it.  The count starts at 0.  ``theta`` is a
    plain signal in rad; a GA00 with ``k = pitch / (2 pi)`` turns it into screw travel
    (1.5 deg on a 3 mm pitch: 0.0125 mm per pulse).

    Example
    -------
    ``motor: {type: STEPPER, params: {frequency: 400 Hz, step_angle: 1.5 deg,
    moves: [[0.05 s, 240], [1 s, -240]], form: staircase}}``
    """

    code = "STEPPER"
    description = "stepper-motor pulse source: cumulative step angle (staircase or ramp)"
    ports = (
        Port(1, "out", "signal", "shaft angle", value=Out("theta", "cumulative angle", unit="rad")),
    )
    internals = (Internal("n", "", "pulse count (continuous in the ramp form)"),)
    params = (
        Param("frequency", "Hz", 400.0, "pulse frequency", gt=0.0),
        Param("step_angle", "rad", math.radians(1.5), "angle per pulse (write e.g. '1.5 deg')"),
        Param(
            "moves",
            "",
            ((0.05, 240.0), (1.0, -240.0)),
            "program: [start time in s, signed pulse count] pairs",
            kind="vector",
        ),
        Param("form", "", "staircase", "staircase or ramp", kind="choice", choices=FORMS),
    )
    modes = (
        Mode("n0", "pulse count at the last event"),
        Mode("t_c", "time of the last event [s]"),
        Mode("rate", "pulse rate since the last event [1/s] (0 in the staircase form)"),
    )

    @staticmethod
    def outputs(t, n0, t_c, rate, frequency, step_angle, moves, form):
        n = n0 + rate * (t - t_c)
        return (n * step_angle, n)

    @staticmethod
    def time_events(t_end, frequency, step_angle, moves, form):
        return tuple(e[0] for e in pulse_schedule(frequency, moves, form))

    @staticmethod
    def at_event(t, kind, n0, t_c, rate, frequency, step_angle, moves, form):
        return pulse_schedule(frequency, moves, form)[-1 - kind][1:]
