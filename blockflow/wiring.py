"""Connections and causality: every port variable on a connection has exactly one producer.

The result is ``diagram.drivers``: for every block input, the list of outputs that drive it
(several for a multi-connection port, whose inputs are summed; none for a free optional port).
"""

from __future__ import annotations

from collections import defaultdict

from .block import Block, In, Out, Port
from .diagram import Connection, Diagram
from .domains import DOMAINS
from .errors import MAX_SUGGESTIONS, ProblemList, suggest
from .registry import registry

VarRef = tuple[str, str]  # (block id, variable name)


def _resolve_port(
    d: Diagram, ref: tuple[str, str], c: Connection, problems: ProblemList
) -> Port | None:
    bid, pref = ref
    inst = d.instances.get(bid)
    if inst is None:
        problems.add(
            "connection.unknown-block",
            f"connection {c.text!r}",
            f"no block {bid!r}",
            location=c.loc,
            hint=(suggest(bid, d.instances) if len(problems.items) < MAX_SUGGESTIONS else None)
            or f"blocks are: {', '.join(d.instances)}",
        )
        return None
    port = inst.cls.port(pref)
    if port is None:
        names = [f"{p.number} ({p.name})" for p in inst.cls.ports]
        problems.add(
            "connection.unknown-port",
            f"connection {c.text!r}",
            f"block {bid!r} ({inst.cls.code}) has no port {pref!r}",
            location=c.loc,
            expected="one of " + ", ".join(names),
            got=repr(pref),
            hint=suggest(pref, [p.name for p in inst.cls.ports]),
        )
    return port


def _variant_hint(cls: type[Block], port: Port, role: str) -> str | None:
    """A variant of ``cls`` whose port ``port`` has the opposite direction for ``role``."""
    reg = registry()
    for code in cls.variants:
        other = reg.get(code)
        if other is None:
            continue
        op = other.port(port.number)
        if (
            op is not None
            and role in op.variables
            and type(op.variables[role]) is not type(port.variables[role])
        ):
            return (
                f"use {code} instead of {cls.code} (the same element with the other "
                f"causality at port {port.number})"
            )
    return None


def check_wiring(d: Diagram, problems: ProblemList) -> None:
    drivers: dict[VarRef, list[VarRef]] = defaultdict(list)
    uses: dict[tuple[str, int], list[Connection]] = defaultdict(list)
    for c in d.connections:
        pa = _resolve_port(d, c.a, c, problems)
        pb = _resolve_port(d, c.b, c, problems)
        if pa is None or pb is None:
            continue
        ia, ib = d.instances[c.a[0]], d.instances[c.b[0]]
        if c.a[0] == c.b[0] and pa.number == pb.number:
            problems.add(
                "connection.self",
                f"connection {c.text!r}",
                "joins a port to itself",
                location=c.loc,
            )
            continue
        uses[(ia.id, pa.number)].append(c)
        uses[(ib.id, pb.number)].append(c)
        name_a, name_b = f"{ia.id}.{pa.name}", f"{ib.id}.{pb.name}"
        if pa.domain != pb.domain:
            problems.add(
                "connection.domain-mismatch",
                f"connection {c.text!r}",
                f"{name_a} is {pa.domain} but {name_b} is {pb.domain}",
                location=c.loc,
                expected=f"two {pa.domain} ports",
                got=f"{pa.domain} -> {pb.domain}",
                hint="use a sensor or converter block (a displacement sensor, XVLC01) between them",
            )
            continue
        dom = DOMAINS[pa.domain]
        for role in dom.roles:
            va, vb = pa.variables.get(role.name), pb.variables.get(role.name)
            if va is None and vb is None:
                continue
            if va is None or vb is None:
                if role.optional and (pa.multi or pb.multi):
                    # a summing port takes no contribution from an element without this variable
                    continue
                have, miss = (name_a, name_b) if va is not None else (name_b, name_a)
                problems.add(
                    "connection.missing-variable",
                    f"connection {c.text!r}",
                    f"{have} carries {role.name} but {miss} does not",
                    location=c.loc,
                    hint="connect it to a multi-connection port (a chamber) instead",
                )
                continue
            if isinstance(va, Out) and isinstance(vb, In):
                drivers[(ib.id, vb.name)].append((ia.id, va.name))
            elif isinstance(vb, Out) and isinstance(va, In):
                drivers[(ia.id, va.name)].append((ib.id, vb.name))
            else:
                both = "produce" if isinstance(va, Out) else "receive"
                hint = _variant_hint(ia.cls, pa, role.name) or _variant_hint(ib.cls, pb, role.name)
                if hint is None:
                    hint = (
                        dom.both_produce_hint[role.name]
                        if both == "produce"
                        else (f"nothing produces {role.name}: connect an element that outputs it")
                    )
                problems.add(
                    "connection.causality",
                    f"connection {c.text!r}",
                    f"both {name_a} ({ia.cls.code}) and {name_b} ({ib.cls.code}) "
                    f"{both} {role.name}",
                    location=c.loc,
                    expected=f"exactly one producer of {role.name}",
                    got=f"{'two' if both == 'produce' else 'no'} producers",
                    hint=hint,
                )
    for inst in d.instances.values():
        for port in inst.cls.ports:
            conns = uses.get((inst.id, port.number), [])
            has_inputs = any(isinstance(v, In) for v in port.variables.values())
            if len(conns) > 1 and not port.multi and has_inputs:
                lines = ", ".join(f"line {c.loc.line}" for c in conns)
                problems.add(
                    "connection.driven-twice",
                    f"{inst.id}.{port.name}",
                    f"input port connected {len(conns)} times ({lines})",
                    location=conns[1].loc,
                    expected="one connection",
                    got=f"{len(conns)} connections",
                    hint="join several elements at a chamber (BHC11) or a junction (JUN3M)",
                )
            if not conns and not port.optional and has_inputs:
                free = [p.name for p in inst.cls.ports if p.optional]
                problems.add(
                    "connection.unconnected",
                    f"{inst.id}.{port.name}",
                    f"port {port.number} ({port.name}) of {inst.cls.code} is not connected",
                    location=inst.loc,
                    expected="a connection",
                    got="none",
                    hint=("ports that may be left free: " + ", ".join(free))
                    if free
                    else f"{inst.cls.code} has no port that may be left free",
                )
    d.drivers = dict(drivers)
    _check_outputs(d, problems)


def variable_names(d: Diagram) -> dict[str, tuple[str, str]]:
    """Every addressable variable, ``block.var`` -> (block id, variable name)."""
    names: dict[str, tuple[str, str]] = {}
    for inst in d.instances.values():
        for v in (
            inst.cls.output_names() + [s.name for s in inst.cls.states] + inst.cls.input_names()
        ):
            names[f"{inst.id}.{v}"] = (inst.id, v)
    return names


def _check_outputs(d: Diagram, problems: ProblemList) -> None:
    if d.outputs is None:
        return
    names = variable_names(d)
    expanded: list[tuple[str, object]] = []
    for text, loc in d.outputs:
        if text in names:
            expanded.append((text, loc))
            continue
        bid, _, pref = text.partition(".")
        inst = d.instances.get(bid)
        port = inst.cls.port(pref) if inst else None
        if port is not None:
            expanded += [(f"{bid}.{v.name}", loc) for v in port.variables.values()]
            continue
        problems.add(
            "outputs.unknown",
            f"output {text!r}",
            "no such variable or port",
            location=loc,
            hint=(suggest(text, names) if len(problems.items) < MAX_SUGGESTIONS else None)
            or "write block.variable; 'blockflow doc TYPE' lists them",
        )
    d.outputs = expanded  # type: ignore[assignment]
