"""The flat model: what a run needs of a diagram, as plain data, between ``Diagram`` and code.

``flatten`` turns a validated Diagram into a ``FlatModel``: every block with its class and
parameter values, every block input with its drivers already listed and its default (the one
rule "an input is the sum of its drivers, else its default" lives in ``FlatInput``), the state
slots, the modes, the block calls in schedule order (all outputs, the ones the derivatives need,
the ones the trace keeps), the zero-crossing functions and the time events, every variable with
its unit, and the trace's names with where each value comes from.

Code generation (``codegen``, ``compiled``), the runtime event helpers (``Model.apply_event``),
the trace (``solve``), ``info``'s schedule and the Jacobian pattern derive from it; none of them
reaches back into the Diagram.  A FlatModel pickles (classes by reference, values as they are).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

VarRef = tuple[str, str]


@dataclass
class StateSlot:
    block: str
    name: str
    start: int
    size: int
    unit: str
    nominal: float
    #: the block functions get a numpy array (declared with a callable size or size > 1,
    #: even when the size evaluates to 1: a first-order TF0)
    vector: bool = False


@dataclass(frozen=True)
class FlatInput:
    """One block input: the outputs that drive it (summed) or, with none, its default."""

    block: str
    name: str
    drivers: tuple[VarRef, ...]
    default: float

    def value(self, values: dict[VarRef, float] | Any, index: dict[VarRef, int] | None = None):
        """The input's value from the outputs' values (a mapping, or a vector and ``index``)."""
        if not self.drivers:
            return self.default
        if index is None:
            return sum(values[p] for p in self.drivers)
        return sum(values[index[p]] for p in self.drivers)


@dataclass(frozen=True)
class Call:
    """One call of a block's ``outputs`` in the schedule, responsible for ``outputs``."""

    block: str
    outputs: tuple[str, ...]
    alias: bool = False  # a copy of a state or an input (``Block.aliases``): no call needed


@dataclass(frozen=True)
class TraceColumn:
    """How one name of the trace is read from a run: a state (``index`` into y), a recorded
    output (``index`` into the record row), or a block input (the sum of recorded columns
    ``drivers``, or ``default`` with none)."""

    name: str
    unit: str
    kind: str  # "state" | "output" | "input"
    index: int = -1
    drivers: tuple[int, ...] = ()
    default: float = 0.0


@dataclass
class FlatModel:
    name: str
    file: str
    #: block id -> its class and its parameter values (declaration order)
    classes: dict[str, type]
    params: dict[str, dict[str, Any]]
    #: every block input, by (block, input), in the blocks' declaration order
    inputs: dict[VarRef, FlatInput]
    states: list[StateSlot]
    y0: np.ndarray
    modes: list[VarRef]
    modes0: list[float]
    #: every block output and internal, in evaluate()'s order, with units
    variables: list[VarRef]
    units: list[str]
    calls: list[Call]  # every output
    live_calls: list[Call]  # the outputs the derivatives need
    record_vars: list[VarRef]
    record_calls: list[Call]
    #: zero-crossing functions that can fire: (block, local index, direction), and per block
    event_owners: list[tuple[str, int, int]]
    active_events: dict[str, list[int]]
    time_events: list[tuple[float, str, int]]  # (time, block, local index), sorted
    trace_columns: list[TraceColumn] = field(default_factory=list)
    #: the unit of every variable a name can refer to (states, inputs, outputs)
    unit_of: dict[VarRef, str] = field(default_factory=dict)
    #: what a Trace keeps of the diagram: its source (as data) and its globals
    source: dict[str, Any] = field(default_factory=dict)
    globals: dict[str, Any] = field(default_factory=dict)

    @property
    def n_states(self) -> int:
        return len(self.y0)

    def block_inputs(self, bid: str) -> list[FlatInput]:
        return [self.inputs[(bid, var.name)] for _, _, var in self.classes[bid].input_vars()]

    def param_values(self, bid: str) -> list[Any]:
        """The block functions' parameter arguments (a group as one named tuple)."""
        return self.classes[bid].param_args(self.params[bid])

    def code(self, bid: str) -> str:
        return self.classes[bid].code

    def mode_index(self) -> dict[VarRef, int]:
        return {m: k for k, m in enumerate(self.modes)}


def flatten(d: Any) -> FlatModel:
    """The FlatModel of a validated Diagram (no algebraic loops: ``compile_diagram`` checks)."""
    from .graph import dependency_graph, needed_variables, schedule

    classes = {inst.id: inst.cls for inst in d.instances.values()}
    params = {
        inst.id: {p.name: inst.params[p.name] for p in inst.cls.params}
        for inst in d.instances.values()
    }
    inputs = {
        (inst.id, var.name): FlatInput(
            inst.id, var.name, tuple(d.drivers.get((inst.id, var.name), [])), float(var.default)
        )
        for inst in d.instances.values()
        for _, _, var in inst.cls.input_vars()
    }
    states, y0 = _layout_states(d)
    modes: list[VarRef] = []
    modes0: list[float] = []
    for inst in d.instances.values():
        for m in inst.cls.modes:
            modes.append((inst.id, m.name))
            modes0.append(
                float(inst.params[m.start]) if isinstance(m.start, str) else float(m.start)
            )
    variables = [(i.id, o) for i in d.instances.values() for o in i.cls.output_names()]
    g = dependency_graph(d)
    record_vars = _recorded_variables(d, variables)
    owners: list[tuple[str, int, int]] = []
    active: dict[str, list[int]] = {}
    for inst in d.instances.values():
        active[inst.id] = _active_events(inst)
        dirs = inst.cls.event_directions or (0,) * len(inst.cls.events)
        owners += [(inst.id, k, dirs[k]) for k in active[inst.id]]
    t_events = []
    for inst in d.instances.values():
        if hasattr(inst.cls, "time_events"):
            t_events += _time_events(inst, d.experiment.t_end)
    t_events.sort(key=lambda e: e[0])
    flat = FlatModel(
        d.name,
        d.file,
        classes,
        params,
        inputs,
        states,
        y0,
        modes,
        modes0,
        variables,
        [d.unit_of(b, v) for b, v in variables],
        [_call(c) for c in schedule(d, g)],
        [_call(c) for c in schedule(d, g, only=needed_variables(d, g))],
        record_vars,
        [_call(c) for c in schedule(d, g, only=set(record_vars))],
        owners,
        active,
        t_events,
    )
    flat.unit_of = {
        (bid, name): d.unit_of(bid, name)
        for bid, cls in classes.items()
        for name in (
            *cls.output_names(),
            *cls.input_names(),
            *(s.name for s in cls.states),
        )
    }
    flat.trace_columns = _trace_columns(d, flat)
    flat.source, flat.globals = d.source, dict(d.globals)
    return flat


def _call(c: Any) -> Call:
    return Call(c.block, tuple(c.outputs), c.alias)


def _trace_columns(d: Any, flat: FlatModel) -> list[TraceColumn]:
    """The trace's names (the diagram's ``outputs:``, else every recorded output and state)
    and where each one's values come from."""
    record = {f"{b}.{v}": k for k, (b, v) in enumerate(flat.record_vars)}
    states: dict[str, tuple[int, str]] = {}
    for s in flat.states:
        for j in range(s.size):
            key = f"{s.block}.{s.name}" + (f"[{j}]" if s.size > 1 else "")
            states[key] = (s.start + j, flat.unit_of[(s.block, s.name)])
    wanted = [n for n, _ in d.outputs] if d.outputs is not None else [*record, *states]
    unit = dict(zip(flat.variables, flat.units, strict=True))
    out: list[TraceColumn] = []
    for name in wanted:
        bid, var = name.split(".", 1)
        if name in record:
            out.append(TraceColumn(name, unit[(bid, var)], "output", record[name]))
        elif name in states:
            out.append(TraceColumn(name, states[name][1], "state", states[name][0]))
        elif name + "[0]" in states:
            j = 0
            while f"{name}[{j}]" in states:
                key = f"{name}[{j}]"
                out.append(TraceColumn(key, states[key][1], "state", states[key][0]))
                j += 1
        else:
            inp = flat.inputs[(bid, var)]
            cols = tuple(record[f"{b}.{v}"] for b, v in inp.drivers)
            out.append(TraceColumn(name, flat.unit_of[(bid, var)], "input", -1, cols, inp.default))
    return out


#: a block announcing more time events than this is refused (each one restarts the integrator:
#: a staircase of 1e9 pulses, a cycle of 1e-300 s would never end or exhaust memory)
MAX_TIME_EVENTS = 1_000_000


def _time_events(inst: Any, t_end: float) -> list[tuple[float, str, int]]:
    """The block's time events up to ``t_end`` as ``(time, block, local index)``.  The block's
    sequence (or iterator) is read one item at a time and refused past ``MAX_TIME_EVENTS``
    items, so a program that is too long fails here, located at the block, before a list of
    it is built."""
    from .errors import DiagramError, Problem

    pv = inst.cls.param_args(inst.params)
    out = []
    for k, te in enumerate(inst.cls.time_events(t_end, *pv)):
        if k >= MAX_TIME_EVENTS:
            raise DiagramError(
                [
                    Problem(
                        "blocks.too-many-events",
                        f"block {inst.id!r} ({inst.cls.code})",
                        f"announces more than {MAX_TIME_EVENTS} time events (up to t_end = "
                        f"{t_end:.6g} s)",
                        location=inst.loc,
                        expected=f"at most {MAX_TIME_EVENTS}",
                        got=f"more than {MAX_TIME_EVENTS}",
                        hint="a shorter t_end or a longer period/program step in its "
                        "parameters (each time event restarts the integrator)",
                    )
                ]
            )
        # events before the start are kept: the run applies them at t_start, so a source's
        # mode is right when the run starts in the middle of its program
        if te <= t_end:
            out.append((float(te), inst.id, k))
    return out


def _active_events(inst: Any) -> list[int]:
    """Indices of the block's zero-crossing functions that can fire with its parameters
    (``event_mask``): a friction mass with smooth friction and elastic stops has none, so the
    model keeps the fast integration path."""
    cls = inst.cls
    if not cls.events:
        return []
    if not hasattr(cls, "event_mask"):
        return list(range(len(cls.events)))
    mask = cls.event_mask(*cls.param_args(inst.params))
    return [k for k, on in enumerate(mask) if on]


def _recorded_variables(d: Any, variables: list[VarRef]) -> list[VarRef]:
    """Block outputs that the kept names need: the outputs themselves, the drivers of kept
    inputs; states come straight from the state vector."""
    if d.outputs is None:
        return list(variables)
    known = set(variables)
    wanted: set[VarRef] = set()
    for name, _ in d.outputs:
        bid, var = name.split(".", 1)
        if (bid, var) in known:
            wanted.add((bid, var))
        else:
            wanted.update(d.drivers.get((bid, var), []))
    return [v for v in variables if v in wanted]


def _layout_states(d: Any) -> tuple[list[StateSlot], np.ndarray]:
    slots: list[StateSlot] = []
    y0: list[float] = []
    for inst in d.instances.values():
        for s in inst.cls.states:
            size = s.size(inst.params) if callable(s.size) else s.size
            start = inst.params[s.start] if isinstance(s.start, str) else s.start
            values = np.broadcast_to(np.asarray(start, dtype=float), (size,))
            vector = callable(s.size) or size > 1
            slots.append(StateSlot(inst.id, s.name, len(y0), size, s.unit, s.nominal, vector))
            y0 += list(values)
    return slots, np.array(y0, dtype=float)
