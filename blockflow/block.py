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

``params`` may hold a ``Group``: its parameters stay separate in the YAML, the docs and the
schema, but the functions take the whole group as one argument in its place (``land``, with
``land.d``, ``land.Cq`` ...), so blocks sharing a parameter set share one short signature.
Code is shared between blocks by inheritance: a base class marked ``abstract = True`` declares
what its blocks have in common (ports, parameters, functions); every concrete subclass is
checked against the contract when it is defined, inherited parts included.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, ClassVar

from .domains import DOMAINS, NOMINAL_SCALE
from .errors import BlockDefinitionError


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
class Group:
    """Parameters the block's functions take as one argument named ``name``.

    Each member is still a parameter of its own in a diagram (``d: 18 mm``); the function
    receives a named tuple of their values (``land.d``).  Members are scalars or choices (a
    choice arrives as its index, a float), so both backends pass the group as plain floats.
    """

    name: str
    description: str
    params: tuple[Param, ...]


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

    #: the functions' parameter arguments in order: a parameter's name, or a Group (set from
    #: ``params`` when the class is defined; ``params`` itself then lists every Param)
    param_layout: ClassVar[tuple[str | Group, ...]] = ()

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
            + cls.param_argument_names()
        )

    @classmethod
    def param_argument_names(cls) -> list[str]:
        """The functions' parameter arguments: parameter names, a group's name in its place."""
        return [x if isinstance(x, str) else x.name for x in cls.param_layout]

    @classmethod
    def param_args(cls, values: Mapping[str, Any]) -> list[Any]:
        """The functions' parameter arguments from the parameter values by name (a group as
        its named tuple)."""
        out: list[Any] = []
        for x in cls.param_layout:
            if isinstance(x, str):
                out.append(values[x])
            else:
                out.append(cls.group_type(x.name)(*[values[p.name] for p in x.params]))
        return out

    @classmethod
    def declared_params(cls) -> tuple[Param | Group, ...]:
        """``params`` as declared, each group whole: what a subclass extends to keep the groups
        (``params = Base.declared_params() + (Param(...),)``; ``Base.params`` lists the members
        one by one, and they would become separate arguments)."""
        return tuple(x if isinstance(x, Group) else cls.param(x) for x in cls.param_layout)  # type: ignore[misc]

    @classmethod
    def group_type(cls, name: str) -> type:
        """The named tuple a group arrives as (an attribute of the class that declared it, so
        generated modules import it by name)."""
        return getattr(cls, f"_{name}_group")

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
        from .contract import rule_names
        from .units import parse_rule

        cache = cls.__dict__.get("_rule_trees")
        if cache is None:
            cache = {}
            cls._rule_trees = cache  # type: ignore[attr-defined]
        if output not in cache:
            cache[output] = parse_rule(cls.unit_rules[output], rule_names(cls))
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
        from .contract import contract_problems, declare_groups

        group_problems = declare_groups(cls) if "params" in cls.__dict__ else []
        if cls.__dict__.get("abstract", False) and not group_problems:
            return
        problems = group_problems + list(contract_problems(cls))
        if problems:
            raise BlockDefinitionError(
                f"block class {cls.__module__}.{cls.__qualname__} ({cls.code or 'no code'}) "
                "breaks the block contract:\n  " + "\n  ".join(problems)
            )
