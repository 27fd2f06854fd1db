"""Human-readable documentation of a block type, generated from its declarations."""

from __future__ import annotations

import inspect

from .block import Block, In
from .domains import DOMAINS


def block_doc(cls: type[Block]) -> str:
    lines = [f"{cls.code} — {cls.description}  [{cls.library} library, class {cls.__name__}]", ""]
    lines.append("Ports:")
    for port in cls.ports:
        flags = [
            f for f, on in (("optional", port.optional), ("multi-connection", port.multi)) if on
        ]
        extra = f" ({', '.join(flags)})" if flags else ""
        lines.append(f"  {port.number} {port.name} [{port.domain}]{extra}: {port.description}")
        for role, var in port.variables.items():
            unit = var.unit if var.unit is not None else DOMAINS[port.domain].role(role).unit
            direction = "in " if isinstance(var, In) else "out"
            lines.append(
                f"      {direction} {var.name:<10} {role:<13} [{unit or '-'}] {var.description}"
            )
    if cls.internals:
        lines.append("Internal variables:")
        for v in cls.internals:
            lines.append(f"      out {v.name:<10} [{v.unit or '-'}] {v.description}")
    if cls.params:
        lines.append("Parameters (SI unless a unit is written in the YAML):")
        for p in cls.params:
            bounds = f", {p.bounds_text()}" if p.bounds_text() else ""
            choices = f", one of {'|'.join(p.choices)}" if p.choices else ""
            lines.append(
                f"  {p.name:<14} [{p.unit or '-'}] default {p.default!r}{bounds}{choices}: "
                f"{p.description}"
            )
    groups = [g for g in cls.param_layout if not isinstance(g, str)]
    for g in groups:
        members = ", ".join(p.name for p in g.params)
        lines.append(
            f"  group {g.name!r} (one argument of the functions: {members}): {g.description}"
        )
    lines.append(f"Functions' arguments: ({', '.join(cls.argument_names())})")
    if cls.states:
        lines.append("States:")
        for s in cls.states:
            lines.append(f"  {s.name:<14} [{s.unit or '-'}] start {s.start!r}: {s.description}")
    if cls.modes:
        lines.append("Modes (discrete states):")
        for m in cls.modes:
            lines.append(f"  {m.name:<14} start {m.start!r}: {m.description}")
    if cls.feedthrough:
        lines.append(
            "Direct feedthrough: "
            + "; ".join(f"{o} <- {', '.join(d)}" for o, d in cls.feedthrough.items())
        )
    if cls.events:
        lines.append("State events: " + ", ".join(cls.events))
    if cls.variants:
        lines.append("Variants: " + ", ".join(cls.variants))
    lines += ["", inspect.getdoc(cls) or ""]
    return "\n".join(lines)
