"""Units of signals, inferred from their sources through the signal blocks.

A signal carries a number; what it *means* follows from where it comes from: a parameter written
with a unit (``CONS00 k: 5 MPa``), a sensor's physical quantity (``XVSG0`` gives metres), a gain's
unit times its input's.  Each block states how with ``unit_rules``, one small expression per
signal output over its inputs, its parameters and units::

    unit_rules = {"y": "k * u"}                 # GA00
    unit_rules = {"y": "same(u1, u2, u3)"}      # JUN3M: inputs of one dimension, the output too

A signal input that means a physical quantity declares its unit (``FORC``'s input is in N).
Numbers without a unit are *free*: they adopt the unit of what they are combined with and fit
any typed input (a bare number is SI).  An instance may name the unit of its outputs where
inference cannot decide (``unit: m``, or ``unit: {y: m}``).  Adding or comparing signals of
different dimensions, or feeding a typed input with another dimension, is a located error.
"""

from __future__ import annotations

import ast
import functools
from collections.abc import Callable
from typing import Any

import pint

from .block import Block
from .diagram import Diagram, Instance
from .errors import Location, ProblemList
from .units import quantity, registry

#: a number written without a unit: dimensionless, and fits any typed input
FREE = "free"
Unit = Any  # a pint Unit, or FREE


def _ureg() -> pint.UnitRegistry:
    return registry()


# ---- rule expressions ------------------------------------------------------------------------
class Mismatch(Exception):
    """Arguments of ``same(...)`` with different dimensions."""

    def __init__(self, parts: list[tuple[str, Unit]]):
        super().__init__("different dimensions")
        self.parts = parts


class _Literal:
    """A unit written in a rule (INT0's ``s``): it scales a known quantity, while a plain
    number stays a plain number (the integral of a bare 2 is whatever the user means)."""

    def __init__(self, unit: Any):
        self.unit = unit


def _plain_unit(u: Unit) -> Unit:
    return u.unit if isinstance(u, _Literal) else u


def _mul(a: Unit, b: Unit, divide: bool = False, free_stays: bool = True) -> Unit:
    if a is FREE and b is FREE:
        return FREE
    lit = isinstance(a, _Literal) or isinstance(b, _Literal)
    if free_stays and lit and (a is FREE or b is FREE):
        return FREE
    a, b = _plain_unit(a), _plain_unit(b)
    a = _ureg().dimensionless if a is FREE else a
    b = _ureg().dimensionless if b is FREE else b
    return a / b if divide else a * b


def evaluate(tree: ast.expr, lookup: Callable[[str], Unit], free_stays: bool = True) -> Unit:
    """A rule's unit; ``lookup`` gives the unit of an input or parameter (FREE for a plain
    number), None for a name that is a unit written in the rule.  ``free_stays``: a plain
    number times a unit of the rule stays a plain number (an output: the integral of a bare 2);
    off for what an input expects (PS001's ``Pa / k`` with a bare k is Pa)."""

    def name(text: str) -> Unit:
        found = lookup(text)
        return _Literal(_ureg().Unit(text)) if found is None else found

    def ev(node: ast.AST) -> Unit:
        return _plain_unit(ev_any(node))

    def ev_any(node: ast.AST) -> Unit:
        if isinstance(node, ast.Name):
            return name(node.id)
        if isinstance(node, ast.Constant):
            return FREE
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            base = ev_any(node.left)
            power = node.right.value  # type: ignore[attr-defined]
            if isinstance(base, _Literal):
                return _Literal(base.unit**power)
            return base if base is FREE else base**power
        if isinstance(node, ast.BinOp):
            div = isinstance(node.op, ast.Div)
            return _mul(ev_any(node.left), ev_any(node.right), div, free_stays)
        assert isinstance(node, ast.Call)
        parts = [(ast.unparse(a), ev(a)) for a in node.args]
        known = [(text, u) for text, u in parts if u is not FREE]
        if any(u.dimensionality != known[0][1].dimensionality for _, u in known[1:]):
            raise Mismatch(parts)
        return known[0][1] if known else FREE

    return ev(tree)


# ---- spelling ------------------------------------------------------------------------------------
@functools.cache
def _preferred() -> dict[Any, str]:
    """The unit blocks declare for each dimension (N rather than kg*m/s**2)."""
    from .domains import DOMAINS
    from .registry import registry as blocks

    ureg = _ureg()
    spellings = [r.unit for d in DOMAINS.values() for r in d.roles]
    for cls in blocks().values():
        spellings += [p.unit for p in cls.params] + [s.unit for s in cls.states]
        spellings += [cls.variable_unit(n) for n in cls.output_names()]
    out: dict[Any, str] = {}
    for text in spellings:
        if text in ("", "1", "-"):
            continue
        unit = ureg.Unit(text)
        key = (unit.dimensionality, _has_radian(unit))
        if key[0] and key not in out:
            out[key] = text
    return out


def _has_radian(unit: Any) -> bool:
    """Radians are dimensionless to pint; they still tell rad/s from Hz."""
    return unit._units.get("radian", 0) > 0


def spelling(unit: Unit) -> str:
    """A unit in pint's plain syntax, in the spelling the library uses for its dimension
    (``'N'``, ``'m**3/s'``); ``'rad'`` for an angle, ``'1'`` for a pure number."""
    ureg = _ureg()
    if unit is FREE:
        return "1"
    dim, rad = unit.dimensionality, _has_radian(unit)
    if not dim:
        return "rad" if rad else "1"
    preferred = _preferred().get((dim, rad)) or _preferred().get((dim, not rad))
    if preferred is not None:
        return preferred
    second = _ureg().Unit("s").dimensionality
    for suffix, factor in (("/s", dim * second), ("*s", dim / second)):
        preferred = _preferred().get((factor, rad))  # a rate (Pa/s) or an integral (N*s)
        if preferred is not None:
            return (
                f"{preferred}{suffix}"
                if "/" not in preferred or suffix == "*s"
                else (f"({preferred}){suffix}")
            )
    base = ureg.Quantity(1.0, unit).to_base_units().units
    return f"{base:~C}".replace(" ", "")


# ---- the diagram pass ----------------------------------------------------------------------
def written_unit(text: Any, globals_: dict[str, pint.Quantity]) -> Unit:
    """The unit a signal parameter was written with (FREE for a plain number)."""
    try:
        q = quantity(text, globals_)
    except Exception:  # noqa: BLE001 - its problem is reported where the value is read
        return FREE
    if q.unitless:
        return FREE
    return q.to_base_units().units if q.dimensionless else q.units


def _signal_vars(cls: type[Block]) -> tuple[list[str], list[str]]:
    ins = [v.name for p, _, v in cls.input_vars() if p.domain == "signal"]
    outs = [v.name for p, _, v in cls.output_vars() if p is not None and p.domain == "signal"]
    return ins, outs


def _declared(cls: type[Block], name: str) -> Unit | None:
    """A signal variable's fixed unit (``FORC``'s input in N, ``STEPPER``'s angle), if any."""
    unit = cls.variable_unit(name)
    return None if unit in ("", "1", "-") else _ureg().Unit(unit)


def _show(u: Unit) -> str:
    from .unit_text import pretty

    return "a plain number" if u is FREE else pretty(spelling(u))


def infer_signal_units(d: Diagram, problems: ProblemList) -> None:
    """Fill ``d.signal_units`` for every signal variable; report dimension conflicts."""
    units: dict[tuple[str, str], Unit] = {}
    rules: dict[tuple[str, str], Any] = {}
    expects: dict[tuple[str, str], Any] = {}  # signal inputs whose unit follows a rule
    for inst in d.instances.values():
        ins, outs = _signal_vars(inst.cls)
        for name in ins:
            if name in inst.cls.unit_rules:
                expects[(inst.id, name)] = inst.cls.rule_tree(name)
        outs += [s.name for s in inst.cls.states if s.name in inst.cls.unit_rules]
        for name in outs:
            given = inst.output_units.get(name)
            fixed = _declared(inst.cls, name)
            if given is not None:
                units[(inst.id, name)] = given
            elif fixed is not None:
                units[(inst.id, name)] = fixed
            elif name in inst.cls.unit_rules:
                rules[(inst.id, name)] = inst.cls.rule_tree(name)
            units.setdefault((inst.id, name), FREE)

    def input_unit(bid: str, name: str) -> Unit:
        drivers = d.drivers.get((bid, name), [])
        known = [units.get(src, FREE) for src in drivers]
        known = [u for u in known if u is not FREE]
        return known[0] if known else FREE

    def lookup_for(inst: Instance) -> Callable[[str], Unit]:
        def lookup(name: str) -> Unit:
            if name in inst.param_units:
                return inst.param_units[name]
            if inst.cls.param(name) is not None:
                p = inst.cls.param(name)
                return FREE if p.unit in ("", "1", "-") else _ureg().Unit(p.unit)
            if name in inst.cls.input_names():
                if inst.cls.port_of(name).domain == "signal":
                    return input_unit(inst.id, name)
                return _ureg().Unit(inst.cls.variable_unit(name))
            return None

        return lookup

    mismatched: dict[tuple[str, str], Mismatch] = {}
    for _ in range(len(rules) + 2):  # a fixed point: each pass settles at least one more rule
        changed = False
        for key, tree in rules.items():
            inst = d.instances[key[0]]
            try:
                new = evaluate(tree, lookup_for(inst))
            except Mismatch as exc:
                mismatched[key] = exc
                continue
            mismatched.pop(key, None)
            old = units[key]
            if (old is FREE) != (new is FREE) or (new is not FREE and new != old):
                units[key] = new
                changed = True
        if not changed:
            break
    for (bid, _output), exc in mismatched.items():
        inst = d.instances[bid]
        parts = ", ".join(f"{text} in {_show(u)}" for text, u in exc.parts)
        problems.add(
            "signal.dimension-mismatch",
            f"block {bid!r} ({inst.cls.code})",
            f"combines signals of different dimensions: {parts}",
            location=inst.loc,
            expected="one dimension for every input and parameter it adds or compares",
            got=parts,
            hint=_sources_hint(d, inst, exc),
        )
    wanted: dict[tuple[str, str], Any] = {}
    for key, tree in expects.items():
        try:
            want = evaluate(tree, lookup_for(d.instances[key[0]]), free_stays=False)
        except Mismatch:
            continue
        if want is not FREE:
            wanted[key] = want
    _check_inputs(d, units, wanted, problems)
    _adopt_typed_inputs(d, units)
    d.signal_units = {key: spelling(u) for key, u in units.items()}
    for inst in d.instances.values():
        ins, _ = _signal_vars(inst.cls)
        for name in ins:
            if _declared(inst.cls, name) is None:
                d.signal_units[(inst.id, name)] = spelling(input_unit(inst.id, name))


def _sources_hint(d: Diagram, inst: Instance, exc: Mismatch) -> str | None:
    froms = []
    for text, _ in exc.parts:
        for src in d.drivers.get((inst.id, text), []):
            froms.append(f"{text} comes from {src[0]}.{src[1]}")
    hint = "; ".join(froms)
    return (hint + "; give a unit to a plain number, or 'unit:' to a block") if hint else None


def _connection_loc(d: Diagram, dst: tuple[str, str], src: tuple[str, str]) -> Location:
    for c in d.connections:
        for a, b in ((c.a, c.b), (c.b, c.a)):
            if a[0] == src[0] and b[0] == dst[0]:
                pa = d.instances[a[0]].cls.port(a[1])
                pb = d.instances[b[0]].cls.port(b[1])
                if pa is None or pb is None:
                    continue
                if any(v.name == src[1] for v in pa.variables.values()) and any(
                    v.name == dst[1] for v in pb.variables.values()
                ):
                    return c.loc
    return d.instances[dst[0]].loc


def _check_inputs(d: Diagram, units: dict, wanted: dict, problems: ProblemList) -> None:
    """A typed input (or the sum of several drivers) sees one dimension."""
    for inst in d.instances.values():
        ins, _ = _signal_vars(inst.cls)
        for name in ins:
            want = wanted.get((inst.id, name)) or _declared(inst.cls, name)
            drivers = d.drivers.get((inst.id, name), [])
            seen = [(src, units.get(src, FREE)) for src in drivers]
            seen = [(src, u) for src, u in seen if u is not FREE]
            ref = want if want is not None else (seen[0][1] if seen else None)
            for src, u in seen:
                if ref is not None and u.dimensionality != ref.dimensionality:
                    what = (
                        f"input {name!r} of block {inst.id!r} ({inst.cls.code}) is in {_show(want)}"
                        if want is not None
                        else f"the signals summed at input {name!r} of block {inst.id!r}"
                    )
                    problems.add(
                        "signal.dimension-mismatch",
                        f"connection {src[0]}.{src[1]} -> {inst.id}",
                        f"{what}, but {src[0]}.{src[1]} is in {_show(u)}",
                        location=_connection_loc(d, (inst.id, name), src),
                        expected=f"a signal in {_show(ref)}",
                        got=f"{src[0]}.{src[1]} in {_show(u)}",
                        hint="check the unit of the source's parameters, or scale it with "
                        "a GA00 gain whose k has the converting unit",
                    )


def _adopt_typed_inputs(d: Diagram, units: dict) -> None:
    """A plain-number output that feeds only inputs of one declared unit takes that unit
    (``CONS00 k: 5000`` into a force source is 5000 N)."""
    consumers: dict[tuple[str, str], list[Unit | None]] = {}
    for (bid, name), drivers in d.drivers.items():
        inst = d.instances[bid]
        if inst.cls.port_of(name).domain != "signal":
            continue
        for src in drivers:
            consumers.setdefault(src, []).append(_declared(inst.cls, name))
    for src, wants in consumers.items():
        if units.get(src) is FREE and wants and all(w is not None for w in wants):
            dims = {w.dimensionality for w in wants}
            if len(dims) == 1:
                units[src] = wants[0]
