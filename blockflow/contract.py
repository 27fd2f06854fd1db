"""The block contract, checked when a block class is defined (``Block.__init_subclass__``).

Declarations first (units, descriptions, names, ports against their domains, aliases,
feedthrough, unit rules), then the functions: each must be a ``@staticmethod`` whose arguments
are the declared names in order, inherited functions included, so a subclass that adds a port
to a base class's block without redefining the functions is refused by name.  ``declare_groups``
turns ``params`` with ``Group`` entries into the flat parameter list and the functions' layout.
"""

from __future__ import annotations

import collections
import inspect
from collections.abc import Sequence
from typing import TYPE_CHECKING

from .block import Group, In, Out, Param
from .domains import DOMAINS
from .units import check_unit

if TYPE_CHECKING:
    from .block import Block

_ARG_FUNCS = ("outputs", "derivatives", "zero_crossings", "initialize")
_REQUIRED_DOC_SECTIONS = ("AMESim:", "Equations", "Sign convention")


def declare_groups(cls: type[Block]) -> list[str]:
    """Flattens ``params`` (groups to their members) and sets ``param_layout`` and each group's
    named tuple type; returns what is wrong with the groups."""
    out: list[str] = []
    flat: list[Param] = []
    layout: list[str | Group] = []
    for item in cls.__dict__["params"]:
        if isinstance(item, Group):
            layout.append(item)
            flat += item.params
            for p in item.params:
                if p.kind not in ("scalar", "choice"):
                    out.append(
                        f"group {item.name!r}: parameter {p.name!r} is a {p.kind}; a group holds "
                        f"scalar and choice parameters only (it is passed as floats); hint: "
                        f"declare {p.name!r} in params beside the group"
                    )
            if not item.params:
                out.append(f"group {item.name!r} has no parameters")
            if not item.description:
                out.append(f"group {item.name!r} lacks a description")
            try:
                names = [p.name for p in item.params]
                group_type = collections.namedtuple(item.name, names, module=cls.__module__)  # type: ignore[misc]
            except (ValueError, TypeError) as exc:
                out.append(f"group {item.name!r}: {exc}")
                continue
            group_type.__qualname__ = f"{cls.__qualname__}._{item.name}_group"
            setattr(cls, f"_{item.name}_group", group_type)
        elif isinstance(item, Param):
            layout.append(item.name)
            flat.append(item)
        else:
            out.append(f"params: {item!r} is neither a Param nor a Group")
    cls.params = tuple(flat)
    cls.param_layout = tuple(layout)
    return out


def contract_problems(cls: type[Block]) -> Sequence[str]:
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
    names += [g.name for g in cls.param_layout if isinstance(g, Group)]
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

            parse_rule(rule, rule_names(cls))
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
        _signature_problem(out, cls, "time_events", ["t_end"] + cls.param_argument_names())
    if hasattr(cls, "event_mask"):
        _signature_problem(out, cls, "event_mask", cls.param_argument_names())
    return out


def rule_names(cls: type[Block]) -> set[str]:
    return set(cls.input_names()) | {p.name for p in cls.params}


def _signature_problem(out: list[str], cls: type, fname: str, expected: list[str]) -> None:
    fn = getattr(cls, fname)
    owner = next(k for k in cls.__mro__ if fname in k.__dict__)
    where = f"{fname}() (inherited from {owner.__qualname__})" if owner is not cls else f"{fname}()"
    if not isinstance(inspect.getattr_static(cls, fname), staticmethod):
        out.append(f"{where} must be a @staticmethod (a pure function)")
        return
    got = list(inspect.signature(fn).parameters)
    if got != expected:
        out.append(
            f"{where} arguments must be ({', '.join(expected)}); got ({', '.join(got)})"
            + _lost_group_hint(cls, got, expected)
        )


def _lost_group_hint(cls: type, got: list[str], expected: list[str]) -> str:
    """A hint when the functions take a base's group that this class's ``params`` flattened
    (``Base.params + (...)`` lists the group's members one by one)."""
    for base in cls.__mro__[1:]:
        for g in getattr(base, "param_layout", ()):
            if isinstance(g, Group) and g.name in got and g.name not in expected:
                return (
                    f"; hint: {g.name!r} is {base.__qualname__}'s parameter group, and "
                    f"{base.__qualname__}.params lists its members one by one: extend "
                    f"{base.__qualname__}.declared_params() to keep it one argument"
                )
    return ""


def _unit_problem(out: list[str], what: str, unit: str) -> None:
    try:
        check_unit(unit)
    except Exception:
        out.append(f"{what}: unknown unit {unit!r}")
