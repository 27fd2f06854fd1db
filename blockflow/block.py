"""The block API: a block type is a small declarative class checked when it is defined.

A block declares its AMESim ``code`` (the YAML ``type:``), its ``ports`` (each with a domain and
the variables it carries, each ``In`` or ``Out``), ``internals`` (extra outputs not on a port),
``params``, ``states`` and ``modes`` (discrete states changed only at events), which outputs
depend directly on which inputs (``feedthrough``), and pure static functions::

    outputs(t, *inputs, *states, *modes, *params)      -> tuple of every output, declared order
    derivatives(t, *inputs, *states, *modes, *params)  -> tuple of d(state)/dt, state order
    time_events(t_end, *params)                        -> times known in advance (optional)
    zero_crossings(t, *inputs, *states, *modes, *params) -> tuple, one per name in ``events``
    event_mask(*params)                                -> which events can fire (optional)
    at_event(t, kind, *inputs, *states, *modes, *params) -> tuple of new states then new modes
    initialize(t, *inputs, *states, *modes, *params)   -> start states [then modes] (optional)

``kind`` in ``at_event`` is the index of the zero-crossing function that fired, or ``-1 - k`` for
the block's k-th time event.  Argument names must equal the declared names (checked), so the
engine can call the functions positionally from generated code with no lookups by name.
Equation code is plain floats/numpy/math, so the schedule can be compiled as it is.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .domains import DOMAINS, NOMINAL_SCALE
from .errors import BlockDefinitionError
from .units import check_unit


@dataclass(frozen=True)
class In:
    """A variable the block receives at a port."""

    name: str
    description: str = ""
    unit: str | None = None  # None: the domain's unit for this role
    default: float = 0.0  # value used when an optional port is left free


@dataclass(frozen=True)
class Out:
    """A variable the block produces at a port."""

    name: str
    description: str = ""
    unit: str | None = None


@dataclass(frozen=True)
class Internal:
    """An output that is not on a port (valve opening, spring compression, ...)."""

    name: str
    unit: str
    description: str


@dataclass
class Port:
    """A port: AMESim number, name, domain, and one In/Out per domain role (by role name)."""

    number: int
    name: str
    domain: str
    description: str = ""
    optional: bool = False  # may be left unconnected (inputs then take their defaults)
    multi: bool = False  # accepts any number of connections; inputs are summed over them
    variables: dict[str, In | Out] = field(default_factory=dict)

    def __init__(
        self,
        number: int,
        name: str,
        domain: str,
        description: str = "",
        *,
        optional: bool = False,
        multi: bool = False,
        **variables: In | Out,
    ):
        self.number = number
        self.name = name
        self.domain = domain
        self.description = description
        self.optional = optional
        self.multi = multi
        self.variables = dict(variables)


@dataclass(frozen=True)
class Param:
    """A parameter: SI unit, default, one-line description, bounds; ``kind`` scalar by default.

    kinds: ``scalar`` (float), ``vector`` (tuple of floats in ``unit``), ``choice`` (one of
    ``choices``; the function receives its index as a float), ``expression`` (a safe arithmetic
    expression of ``u`` and ``t``; the function receives a callable ``f(t, u)``), ``table``
    (a CSV file of two SI columns; the function receives ``(x_array, y_array)``).
    """

    name: str
    unit: str
    default: Any
    description: str
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    kind: str = "scalar"
    choices: tuple[str, ...] = ()
    #: name of the diagram-wide fluid property this parameter defaults to (``density``, ...)
    fluid: str | None = None

    def bounds_text(self) -> str:
        parts = []
        for op, v in (("> ", self.gt), (">= ", self.ge), ("< ", self.lt), ("<= ", self.le)):
            if v is not None:
                parts.append(f"{op}{v:g}")
        return " and ".join(parts)

    def violates(self, value: float) -> bool:
        return (
            (self.gt is not None and not value > self.gt)
            or (self.ge is not None and not value >= self.ge)
            or (self.lt is not None and not value < self.lt)
            or (self.le is not None and not value <= self.le)
        )


@dataclass(frozen=True)
class State:
    """A continuous state.  ``start`` is a number (SI) or the name of a parameter.

    ``size`` > 1 or a callable ``size(params) -> int`` makes a vector state (the functions then
    receive and return a numpy array for it).  ``scale`` is the typical magnitude used for the
    default absolute tolerance (``rtol * scale``); it defaults from the unit.
    """

    name: str
    unit: str
    description: str
    start: float | str = 0.0
    scale: float | None = None
    size: int | Callable[[dict[str, Any]], int] = 1

    @property
    def nominal(self) -> float:
        return self.scale if self.scale is not None else NOMINAL_SCALE.get(self.unit, 1.0)


@dataclass(frozen=True)
class Mode:
    """A discrete state, constant between events (stage index, stuck/sliding, at a stop)."""

    name: str
    description: str
    start: float | str = 0.0


_ARG_FUNCS = ("outputs", "derivatives", "zero_crossings", "initialize")
_REQUIRED_DOC_SECTIONS = ("AMESim:", "Equations", "Sign convention")


class Block:
    """Base class of every block type.  Subclasses only declare; the engine does the rest."""

    code: ClassVar[str] = ""
    description: ClassVar[str] = ""
    library: ClassVar[str] = ""
    ports: ClassVar[tuple[Port, ...]] = ()
    internals: ClassVar[tuple[Internal, ...]] = ()
    params: ClassVar[tuple[Param, ...]] = ()
    states: ClassVar[tuple[State, ...]] = ()
    modes: ClassVar[tuple[Mode, ...]] = ()
    feedthrough: ClassVar[dict[str, tuple[str, ...]]] = {}
    #: inputs that derivatives / zero_crossings / at_event read (None: all of them); an ideal
    #: motion source ignores the force it receives, so nothing upstream of it is computed
    state_inputs: ClassVar[tuple[str, ...] | None] = None
    #: outputs that are copies of a scalar state, an input or a scalar parameter (``"-name"``
    #: for the negative): the compiled model reads them without calling ``outputs`` (masses,
    #: chambers, rigid links, constant sources)
    aliases: ClassVar[dict[str, str]] = {}
    events: ClassVar[tuple[str, ...]] = ()
    #: +1 fire only on rising, -1 only on falling, 0 both; one per event
    event_directions: ClassVar[tuple[int, ...]] = ()
    #: AMESim codes of the same element with other causality (BAO011 <-> BAO012)
    variants: ClassVar[tuple[str, ...]] = ()
    #: how the unit of each signal output (or unitless state) follows from the inputs' and
    #: parameters' units (``{"y": "k * u"}``, ``{"y": "same(u1, u2)"}``); for a signal input,
    #: the unit it expects (``{"u": "Pa / k"}``); see blockflow.signal_units
    unit_rules: ClassVar[dict[str, str]] = {}

    outputs: ClassVar[Callable[..., tuple]]

    # ---- derived declarations ------------------------------------------------------------
    @classmethod
    def input_vars(cls) -> list[tuple[Port, str, In]]:
        return [
            (port, role, var)
            for port in cls.ports
            for role, var in port.variables.items()
            if isinstance(var, In)
        ]

    @classmethod
    def output_vars(cls) -> list[tuple[Port | None, str, Out | Internal]]:
        outs: list[tuple[Port | None, str, Out | Internal]] = [
            (port, role, var)
            for port in cls.ports
            for role, var in port.variables.items()
            if isinstance(var, Out)
        ]
        outs += [(None, "", v) for v in cls.internals]
        return outs

    @classmethod
    def input_names(cls) -> list[str]:
        return [v.name for _, _, v in cls.input_vars()]

    @classmethod
    def output_names(cls) -> list[str]:
        return [v.name for _, _, v in cls.output_vars()]

    @classmethod
    def argument_names(cls) -> list[str]:
        return (
            ["t"]
            + cls.input_names()
            + [s.name for s in cls.states]
            + [m.name for m in cls.modes]
            + [p.name for p in cls.params]
        )

    @classmethod
    def variable_unit(cls, name: str) -> str:
        for port, role, var in cls.input_vars() + cls.output_vars():  # type: ignore[operator]
            if var.name == name:
                if isinstance(var, Internal):
                    return var.unit
                if var.unit is not None:
                    return var.unit
                assert port is not None
                return DOMAINS[port.domain].role(role).unit
        for s in cls.states:
            if s.name == name:
                return s.unit
        raise KeyError(name)

    @classmethod
    def port_of(cls, variable: str) -> Port:
        """The port that carries a variable (KeyError for an internal or a state)."""
        for port in cls.ports:
            if any(v.name == variable for v in port.variables.values()):
                return port
        raise KeyError(variable)

    @classmethod
    def rule_tree(cls, output: str) -> Any:
        """The parsed unit rule of a signal output (checked when the class was defined)."""
        from .units import parse_rule

        cache = cls.__dict__.get("_rule_trees")
        if cache is None:
            cache = {}
            cls._rule_trees = cache  # type: ignore[attr-defined]
        if output not in cache:
            cache[output] = parse_rule(cls.unit_rules[output], _rule_names(cls))
        return cache[output]

    @classmethod
    def port(cls, ref: str | int) -> Port | None:
        """A port by AMESim number (``2`` or ``'2'``) or by name."""
        for p in cls.ports:
            if p.name == str(ref) or str(p.number) == str(ref):
                return p
        return None

    @classmethod
    def param(cls, name: str) -> Param | None:
        for p in cls.params:
            if p.name == name:
                return p
        return None

    # ---- the contract --------------------------------------------------------------------
    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("abstract", False):
            return
        problems = list(_contract_problems(cls))
        if problems:
            raise BlockDefinitionError(
                f"block class {cls.__module__}.{cls.__qualname__} ({cls.code or 'no code'}) "
                "breaks the block contract:\n  " + "\n  ".join(problems)
            )


def _contract_problems(cls: type[Block]) -> Sequence[str]:
    out: list[str] = []
    if not cls.code or not cls.code.replace("_", "").isalnum():
        out.append("'code' must be the AMESim sub-model name, e.g. 'LAG1'")
    if not cls.description:
        out.append("'description' (one line) is missing")
    doc = inspect.getdoc(cls) or ""
    for section in _REQUIRED_DOC_SECTIONS:
        if section not in doc:
            out.append(f"docstring lacks the '{section}' section")
    names: list[str] = []
    numbers: set[int] = set()
    for port in cls.ports:
        if port.domain not in DOMAINS:
            out.append(f"port {port.name!r}: unknown domain {port.domain!r}")
            continue
        if port.number in numbers:
            out.append(f"port number {port.number} used twice")
        numbers.add(port.number)
        dom = DOMAINS[port.domain]
        for role in dom.roles:
            if role.name not in port.variables and not role.optional:
                out.append(f"port {port.name!r} lacks the {dom.name} variable {role.name!r}")
        for role_name, var in port.variables.items():
            if role_name not in dom.role_names:
                out.append(
                    f"port {port.name!r}: {role_name!r} is not a {dom.name} variable "
                    f"(expected one of {', '.join(dom.role_names)})"
                )
            if not isinstance(var, In | Out):
                out.append(f"port {port.name!r}: {role_name!r} must be In(...) or Out(...)")
                continue
            names.append(var.name)
            if var.unit is not None:
                _unit_problem(out, f"variable {var.name!r}", var.unit)
    for v in cls.internals:
        names.append(v.name)
        _unit_problem(out, f"internal {v.name!r}", v.unit)
        if not v.description:
            out.append(f"internal {v.name!r} lacks a description")
    for s in cls.states:
        names.append(s.name)
        _unit_problem(out, f"state {s.name!r}", s.unit)
        if not s.description:
            out.append(f"state {s.name!r} lacks a description")
    for m in cls.modes:
        names.append(m.name)
    param_names = [p.name for p in cls.params]
    for p in cls.params:
        names.append(p.name)
        _unit_problem(out, f"parameter {p.name!r}", p.unit)
        if not p.description:
            out.append(f"parameter {p.name!r} lacks a description")
        if p.kind not in ("scalar", "vector", "choice", "expression", "table"):
            out.append(f"parameter {p.name!r}: unknown kind {p.kind!r}")
        if p.kind == "choice" and p.default not in p.choices:
            out.append(f"parameter {p.name!r}: default {p.default!r} not among its choices")
        if p.kind == "scalar" and isinstance(p.default, int | float) and p.violates(p.default):
            out.append(f"parameter {p.name!r}: default {p.default} violates {p.bounds_text()}")
    for s in cls.states:
        if isinstance(s.start, str) and s.start not in param_names:
            out.append(f"state {s.name!r}: start {s.start!r} is not a parameter")
    for m in cls.modes:
        if isinstance(m.start, str) and m.start not in param_names:
            out.append(f"mode {m.name!r}: start {m.start!r} is not a parameter")
    dupes = {n for n in names if names.count(n) > 1}
    if dupes or "t" in names or "kind" in names:
        out.append(f"names must be unique and not 't'/'kind': {sorted(dupes | {'t'} & set(names))}")
    outs = set(cls.output_names())
    ins = set(cls.input_names())
    sources = (
        ins
        | {s.name for s in cls.states if s.size == 1}
        | {p.name for p in cls.params if p.kind == "scalar"}
    )
    for o, src in cls.aliases.items():
        if o not in outs or src.lstrip("-") not in sources:
            out.append(
                f"aliases: {o!r} -> {src!r} must map an output to a scalar state, an "
                "input or a scalar parameter"
            )
        elif src.lstrip("-") in ins and src.lstrip("-") not in cls.feedthrough.get(o, ()):
            out.append(f"aliases: {o!r} copies input {src!r}, so feedthrough must list it")
    ruled = {
        v.name
        for p, _, v in cls.output_vars() + cls.input_vars()  # type: ignore[operator]
        if p is not None and p.domain == "signal" and v.unit is None
    } | {s.name for s in cls.states if s.unit == ""}
    for o, rule in cls.unit_rules.items():
        if o not in ruled:
            out.append(
                f"unit_rules names {o!r}, which is no signal variable or unitless state "
                "without a declared unit"
            )
            continue
        try:
            from .units import parse_rule

            parse_rule(rule, _rule_names(cls))
        except Exception as exc:  # noqa: BLE001 - any fault of the rule text is reported
            out.append(f"unit_rules[{o!r}] = {rule!r}: {exc}")
    for i in cls.state_inputs or ():
        if i not in ins:
            out.append(f"state_inputs names {i!r}, which is not an input")
    for o, deps in cls.feedthrough.items():
        if o not in outs:
            out.append(f"feedthrough names {o!r}, which is not an output")
        for d in deps:
            if d not in ins:
                out.append(f"feedthrough of {o!r} names {d!r}, which is not an input")
    expected = cls.argument_names()
    for fname in _ARG_FUNCS:
        fn = cls.__dict__.get(fname) or getattr(cls, fname, None)
        if fn is None:
            if fname == "outputs" or (fname == "derivatives" and cls.states):
                out.append(f"{fname}() is missing")
            continue
        _signature_problem(out, cls, fname, expected)
    if cls.states and not hasattr(cls, "derivatives"):
        out.append("derivatives() is missing")
    if not cls.states and "derivatives" in cls.__dict__:
        out.append("derivatives() given but no states declared")
    if cls.events:
        if not hasattr(cls, "zero_crossings"):
            out.append("events declared but zero_crossings() is missing")
        if cls.event_directions and len(cls.event_directions) != len(cls.events):
            out.append("event_directions must have one entry per event")
    if (cls.events or hasattr(cls, "time_events")) and (cls.states or cls.modes):
        if hasattr(cls, "at_event"):
            _signature_problem(out, cls, "at_event", ["t", "kind"] + expected[1:])
        elif cls.modes or cls.events:
            out.append("events declared but at_event() is missing")
    if hasattr(cls, "time_events"):
        _signature_problem(out, cls, "time_events", ["t_end"] + param_names)
    if hasattr(cls, "event_mask"):
        _signature_problem(out, cls, "event_mask", param_names)
    return out


def _rule_names(cls: type[Block]) -> set[str]:
    return set(cls.input_names()) | {p.name for p in cls.params}


def _signature_problem(out: list[str], cls: type, fname: str, expected: list[str]) -> None:
    fn = getattr(cls, fname)
    if not isinstance(inspect.getattr_static(cls, fname), staticmethod):
        out.append(f"{fname}() must be a @staticmethod (a pure function)")
        return
    got = list(inspect.signature(fn).parameters)
    if got != expected:
        out.append(f"{fname}() arguments must be ({', '.join(expected)}); got ({', '.join(got)})")


def _unit_problem(out: list[str], what: str, unit: str) -> None:
    try:
        check_unit(unit)
    except Exception:
        out.append(f"{what}: unknown unit {unit!r}")
