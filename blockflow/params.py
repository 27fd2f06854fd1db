"""Globals and block parameter values: units, expressions over globals, bounds, kinds."""

from __future__ import annotations

import csv
import gzip
import io
import math
import re
import tokenize
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pint

from .block import Block, Param
from .errors import Location, ProblemList, suggest
from .expressions import ExpressionError, compile_expression
from .loader import Node, read_bounded
from .units import (
    DIMENSIONLESS,
    FUNCTION_NAMES,
    MAX_EXPRESSION_CHARS,
    TEMP_PREFIX,
    UnitProblem,
    is_unit,
    parse_si,
    quantity,
    referenced_globals,
    registry,
)

_WORD = re.compile(r"^[A-Za-z_]\w*$")
_ASCII_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")

FLUID_PROPERTIES = {
    "bulk_modulus": "Pa",
    "density": "kg/m**3",
    "viscosity": "m**2/s",
}


def _names_in(text: str) -> set[str]:
    try:
        toks = tokenize.generate_tokens(io.StringIO(text).readline)
        return {t.string for t in toks if t.type == tokenize.NAME}
    except (tokenize.TokenError, SyntaxError, IndentationError):
        return set()


def resolve_globals(
    node: Node | None,
    overrides: dict[str, str],
    problems: ProblemList,
    origins: dict[str, Location] | None = None,
) -> dict[str, pint.Quantity]:
    """Evaluate the ``parameters:`` section in dependency order (expressions may use globals)."""
    raw: dict[str, tuple[Any, Any]] = {}
    own: dict[str, Any] = {}  # the diagram's values of the overridden globals
    if node is not None:
        if not node.is_map:
            problems.add(
                "globals.not-mapping",
                "parameters",
                "must be a mapping of name: value",
                location=node.loc,
                expected="name: value pairs",
                got=type(node.value).__name__,
            )
        else:
            for name, vnode in node.value.items():
                if not _ASCII_NAME.fullmatch(name) or name.startswith(TEMP_PREFIX):
                    problems.add(
                        "globals.bad-name",
                        f"global {name!r}",
                        "names of globals are ASCII identifiers",
                        location=node.key_locs[name],
                        expected="ASCII letters, digits and '_' (not starting with a digit)",
                        got=repr(name),
                    )
                    continue
                raw[name] = (vnode.value, vnode.loc)
    for name, text in overrides.items():
        if name not in raw:
            problems.add(
                "globals.unknown-override",
                f"--set {name}" if (origins or {}).get(name) is None else f"override {name!r}",
                "no such global parameter",
                location=(origins or {}).get(name),
                hint=suggest(name, raw) or f"globals are: {', '.join(raw) or 'none'}",
            )
            continue
        own[name] = raw[name][0]
        raw[name] = (text, raw[name][1])
    overridden = set(overrides) & set(raw)
    names = set(raw)
    deps_of = {
        name: referenced_globals(text, names) - {name} if isinstance(text, str) else set()
        for name, (text, _) in raw.items()
    }
    values: dict[str, pint.Quantity] = {}
    pending = dict(raw)
    while pending:
        progressed = False
        for name, (text, loc) in list(pending.items()):
            deps = deps_of[name]
            subject, where = f"global {name!r}", loc
            if name in overridden:  # reported where the override was written
                where = (origins or {}).get(name)
                subject = subject if where is not None else f"--set {name}"
            failed = sorted(deps & problems.failed_globals)
            if failed:
                del pending[name]
                problems.failed_globals.add(name)
                progressed = True
                problems.add(
                    "globals.failed-dependency",
                    subject,
                    f"depends on global {failed[0]!r}, which failed",
                    location=where,
                )
                continue
            if deps - set(values):
                continue
            del pending[name]
            progressed = True
            if _is_word(text, raw):
                # a bare word (form: staircase) is text for choice parameters, never a unit
                # (pint would read 'ramp' as a ronto-ampere)
                values[name] = text.strip()  # type: ignore[assignment]
                if name in overridden and not _override_fits(
                    name, text, values[name], own[name], raw, values, subject, where, problems
                ):
                    del values[name]
                    problems.failed_globals.add(name)
                continue
            try:
                values[name] = quantity(text, {k: values[k] for k in deps})
                if name in overridden and not _override_fits(
                    name, text, values[name], own[name], raw, values, subject, where, problems
                ):
                    del values[name]
                    problems.failed_globals.add(name)
            except UnitProblem as exc:
                problems.failed_globals.add(name)
                problems.add(
                    "globals.bad-value",
                    subject,
                    str(exc),
                    location=where,
                    expected=exc.expected or "a number, a quantity ('5 ms') or an expression",
                    got=exc.got or repr(text),
                    hint=exc.hint or _undefined_hint(str(text), raw),
                )
        if not progressed:
            names_text = ", ".join(sorted(pending))
            first_loc = next(iter(pending.values()))[1]
            problems.add(
                "globals.cycle",
                f"globals {names_text}",
                "are defined in terms of each other",
                location=first_loc,
                hint="break the cycle by giving one of them a value",
            )
            break
    return values


def _is_word(text: Any, raw: dict[str, Any]) -> bool:
    return isinstance(text, str) and bool(_WORD.match(text.strip())) and text.strip() not in raw


def _override_fits(
    name: str,
    text: Any,
    value: Any,
    own_text: Any,
    raw: dict[str, Any],
    values: dict[str, Any],
    subject: str,
    where: Location | None,
    problems: ProblemList,
) -> bool:
    """The override of global ``name`` against the diagram's own value (``override_units``),
    evaluated with the globals known so far; one it cannot evaluate yet is not compared."""
    from .override_units import check_override

    if _is_word(own_text, raw):
        return True
    deps = referenced_globals(own_text, set(raw)) - {name} if isinstance(own_text, str) else set()
    if deps - set(values):
        return True
    try:
        own = quantity(own_text, {k: values[k] for k in deps})
    except UnitProblem:
        return True
    return check_override(name, text, value, own_text, own, subject, where, problems)


def follows_failed(
    value: Any, problems: ProblemList, subject: str | None = None, loc: Location | None = None
) -> bool:
    """True when ``value`` (or an item of a list) uses a global whose own problem is already
    reported; with a ``subject``, this value's problem is reported as depending on it."""
    if not problems.failed_globals:
        return False
    failed = sorted(_failed_names(value, problems.failed_globals))
    if failed and subject is not None:
        problems.add(
            "globals.failed-dependency",
            subject,
            f"depends on global {failed[0]!r}, which failed",
            location=loc,
        )
    return bool(failed)


def _failed_names(value: Any, failed: set[str]) -> set[str]:
    if isinstance(value, Node):
        value = value.value
    if isinstance(value, list):
        return set().union(*(_failed_names(v, failed) for v in value))
    if isinstance(value, str):
        return referenced_globals(value, failed) & failed
    return set()


def _undefined_hint(text: str, known: dict[str, Any]) -> str | None:
    if len(text) > MAX_EXPRESSION_CHARS:
        return None
    for name in sorted(_names_in(text) - FUNCTION_NAMES):
        if isinstance(known.get(name), str):
            return (
                f"global {name!r} holds the word {known[name]!r}; words only fit choice parameters"
            )
        if name in known or is_unit(name):
            continue
        return suggest(name, known) or f"define {name!r} under 'parameters:'"
    return None


MAX_TABLE_BYTES = 16 * 1024 * 1024  # a table file, after decompression


def _read_table_text(path: Path) -> str:
    """The text of a table file: a regular file (never a FIFO or a device) of bounded size,
    ``.gz`` decompressed with the same bound, UTF-8."""
    try:
        data = read_bounded(path, MAX_TABLE_BYTES)
        if path.suffix == ".gz":
            with gzip.GzipFile(fileobj=io.BytesIO(data)) as fh:
                data = fh.read(MAX_TABLE_BYTES + 1)
            if len(data) > MAX_TABLE_BYTES:
                raise ValueError(f"decompresses to more than {MAX_TABLE_BYTES} bytes")
    except OSError as exc:
        raise UnitProblem(f"cannot read table file {path}: {exc.strerror or exc}") from None
    except (ValueError, EOFError, zlib.error, gzip.BadGzipFile) as exc:
        raise UnitProblem(f"cannot read table file {path}: {exc}") from None
    if b"\x00" in data:
        at = data.index(b"\x00")
        raise UnitProblem(f"table file {path} is not a text file (NUL byte at byte offset {at})")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise UnitProblem(
            f"table file {path} is not UTF-8 text (byte {data[exc.start]:#04x} at byte offset "
            f"{exc.start})"
        ) from None


def load_table(node: Node, base_dir: Path) -> tuple[np.ndarray, np.ndarray]:
    """A ``table`` parameter: ``path.csv`` (first two columns) or ``{file:, x:, y:}`` (columns by
    header name).  Paths are relative to the diagram file; ``.gz`` is read transparently; the
    columns must already be SI."""
    spec = node.plain()
    if isinstance(spec, str):
        spec = {"file": spec}
    if not isinstance(spec, dict) or not isinstance(spec.get("file"), str) or not spec["file"]:
        raise UnitProblem(
            "not a table", "'file.csv' or {file: ..., x: column, y: column}", repr(spec)[:80]
        )
    unknown = set(spec) - {"file", "x", "y"}
    if unknown:
        raise UnitProblem(
            f"unknown table key {sorted(unknown)[0]!r}", "file, x, y", repr(sorted(unknown)[0])
        )
    path = (base_dir / spec["file"]).resolve()
    text = _read_table_text(path)
    try:
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    except csv.Error as exc:
        raise UnitProblem(f"table file {path} is not CSV: {exc}") from None
    if not rows:
        raise UnitProblem(f"table file {path} is empty", "a header line and >= 2 rows", "nothing")
    header = [h.strip() for h in rows[0]]
    cols = []
    for key, default in (("x", 0), ("y", 1)):
        name = spec.get(key)
        if name is None:
            cols.append(default)
        elif str(name) in header:
            cols.append(header.index(str(name)))
        else:
            raise UnitProblem(
                f"table file {path} has no column {name!r}",
                suggest(str(name), header) or "one of its header names",
                repr(name),
            )
    if len(header) <= max(cols):
        raise UnitProblem(
            f"table file {path} has {len(header)} column{'s' if len(header) != 1 else ''}",
            f"at least {max(cols) + 1} columns (x and y)",
            repr(rows[0])[:80],
        )
    if len(rows) < 3:
        raise UnitProblem(
            f"table file {path} has {len(rows) - 1} data row{'s' if len(rows) != 2 else ''}",
            "a header line and at least 2 rows",
            f"{len(rows) - 1}",
        )
    for n, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise UnitProblem(
                f"table file {path} line {n} has {len(row)} fields, the header {len(header)}",
                f"{len(header)} fields",
                repr(row)[:80],
            )
    try:
        data = np.array([[row[cols[0]], row[cols[1]]] for row in rows[1:]], dtype=float)
    except ValueError:
        for n, row in enumerate(rows[1:], start=2):
            for c in cols:
                try:
                    float(row[c])
                except ValueError:
                    raise UnitProblem(
                        f"table file {path} line {n} column {c + 1}: not a number",
                        "numbers in SI",
                        repr(row[c][:40]),
                    ) from None
        raise UnitProblem(f"table file {path} has non-numeric rows") from None
    if not np.all(np.isfinite(data)):
        n = int(np.argmax(~np.all(np.isfinite(data), axis=1))) + 2
        raise UnitProblem(f"table file {path} line {n}: value is not finite")
    x, y = data[:, 0].copy(), data[:, 1].copy()
    if np.any(np.diff(x) < 0):
        raise UnitProblem(f"table {path}: x column must be non-decreasing")
    return x, y


def param_value(
    param: Param,
    node: Node,
    globals_: dict[str, pint.Quantity],
    subject: str,
    problems: ProblemList,
    base_dir: Path = Path("."),
) -> Any:
    """The SI value of one block parameter given in YAML, or None after recording a problem."""
    value = node.value
    try:
        if param.kind == "table":
            return load_table(node, base_dir)
        if param.kind == "choice":
            if isinstance(value, str) and isinstance(globals_.get(value), str):
                value = globals_[value]
            if not isinstance(value, str) or value not in param.choices:
                problems.add(
                    "param.bad-choice",
                    subject,
                    "not one of the allowed values",
                    location=node.loc,
                    expected=" | ".join(param.choices),
                    got=repr(value),
                    hint=suggest(str(value), param.choices),
                )
                return None
            return float(param.choices.index(value))
        if param.kind == "expression":
            if not isinstance(value, str | int | float):
                raise UnitProblem("not an expression", "an expression of u and t", repr(value))
            if isinstance(value, bool):
                raise UnitProblem("not an expression", "an expression of u and t", repr(value))
            try:
                return compile_expression(str(value), subject)
            except ExpressionError as exc:
                problems.add(
                    "param.bad-expression",
                    subject,
                    str(exc),
                    location=node.loc,
                    expected="an expression of u and t",
                    got=repr(value),
                )
                return None
        if param.kind == "vector":
            items = value if isinstance(value, list) else None
            if items is None:
                raise UnitProblem("not a list", f"a list of values in {param.unit}", repr(value))
            out = []
            for item in items:
                inner = item.value if isinstance(item, Node) else item
                if isinstance(inner, list):
                    out.append(tuple(_scalar(param, n.value, globals_) for n in inner))
                else:
                    out.append(_scalar(param, inner, globals_))
            return tuple(out)
        x = _scalar(param, value, globals_)
    except UnitProblem as exc:
        if follows_failed(value, problems, subject, node.loc):
            return None
        hint = exc.hint or (
            _undefined_hint(str(value), globals_)
            if isinstance(value, str) and param.kind != "table"
            else None
        )
        problems.add(
            "param.bad-value",
            subject,
            str(exc),
            location=node.loc,
            expected=exc.expected or f"a value in {param.unit or 'signal units'}",
            got=exc.got or repr(node.plain()),
            hint=hint,
        )
        return None
    if param.violates(x):
        problems.add(
            "param.out-of-bounds",
            subject,
            "value out of bounds",
            location=node.loc,
            expected=param.bounds_text()
            + (f" {param.unit}" if param.unit not in ("", DIMENSIONLESS) else ""),
            got=f"{x:g}",
        )
        return None
    return x


def _scalar(param: Param, value: Any, globals_: dict[str, pint.Quantity]) -> float:
    if isinstance(value, bool) and param.unit == "":
        return 1.0 if value else 0.0  # a flag (UD00 cyclic: true)
    if isinstance(value, bool):
        raise UnitProblem(
            "a boolean is not a number",
            f"a value in {param.unit or 'signal units'}",
            str(value).lower(),
        )
    if isinstance(value, dict | list | Node):
        raise UnitProblem(
            "not a number or quantity",
            f"a value in {param.unit or 'signal units'}",
            "a list" if isinstance(value, list) else "a mapping",
        )
    if value is None:
        raise UnitProblem("empty value", f"a value in {param.unit}", "nothing")
    return parse_si(value, param.unit, globals_)


def block_params(
    cls: type[Block],
    node: Node | None,
    globals_: dict[str, pint.Quantity],
    fluid: dict[str, float],
    block_id: str,
    problems: ProblemList,
    base_dir: Path = Path("."),
    loc: Location | None = None,
) -> dict[str, Any]:
    """All parameter values of one block: YAML value, else diagram fluid property, else default.

    A parameter declared with ``default=None`` is required: leaving it out is a problem."""
    given: dict[str, Node] = {}
    if node is not None:
        if not node.is_map:
            problems.add(
                "param.not-mapping",
                f"block {block_id!r}",
                "'params' must be a mapping",
                location=node.loc,
                expected="name: value pairs",
                got=repr(node.value),
            )
        else:
            given = node.value
    known = {p.name for p in cls.params}
    for name in given:
        if name not in known:
            problems.add(
                "param.unknown",
                f"block {block_id!r} ({cls.code})",
                f"unknown parameter {name!r}",
                location=node.key_locs[name] if node else None,
                hint=suggest(name, known)
                or f"{cls.code} parameters: {', '.join(sorted(known)) or 'none'}",
            )
    out: dict[str, Any] = {}
    for p in cls.params:
        if p.name in given:
            out[p.name] = param_value(
                p,
                given[p.name],
                globals_,
                f"block {block_id!r} parameter {p.name!r}",
                problems,
                base_dir,
            )
        elif p.fluid is not None and p.fluid in fluid:
            out[p.name] = fluid[p.fluid]
        elif p.default is None:
            problems.add(
                "param.missing",
                f"block {block_id!r} ({cls.code})",
                f"required parameter {p.name!r} is missing (it has no default)",
                location=loc or (node.loc if node is not None else None),
                expected=f"{p.name}: <{'table file' if p.kind == 'table' else p.unit or 'value'}>",
                got="nothing",
            )
            out[p.name] = None
        elif p.kind == "choice":
            out[p.name] = float(p.choices.index(p.default))
        elif p.kind == "expression":
            out[p.name] = compile_expression(str(p.default))
        elif p.kind == "vector":
            out[p.name] = tuple(p.default)
        elif p.kind == "table":
            out[p.name] = p.default
        else:
            out[p.name] = float(p.default)
    return out


def resolve_fluid(
    node: Node | None,
    globals_: dict[str, pint.Quantity],
    problems: ProblemList,
    overrides: dict[str, str] | None = None,
    origins: dict[str, Location] | None = None,
) -> dict[str, float]:
    """The ``fluid:`` section (``--set fluid.density=...`` replaces or adds a property)."""
    out: dict[str, float] = {}
    for name, text in (overrides or {}).items():
        where = (origins or {}).get(f"fluid.{name}")
        unit = FLUID_PROPERTIES.get(name)
        if unit is None:
            problems.unknown_key(
                "fluid.unknown",
                f"--set fluid.{name}",
                "no such fluid property",
                name,
                tuple(FLUID_PROPERTIES),
                where,  # type: ignore[arg-type]
            )
            continue
        try:
            out[name] = parse_si(text, unit, globals_)
            if not out[name] > 0:
                del out[name]
                raise UnitProblem("must be positive", f"> 0 {unit}", repr(text))
        except UnitProblem as exc:
            if follows_failed(text, problems, f"--set fluid.{name}", where):
                continue
            problems.add(
                "fluid.bad-value",
                f"--set fluid.{name}",
                str(exc),
                location=where,
                expected=exc.expected or f"a value in {unit}",
                got=exc.got or repr(text),
                hint=exc.hint,
            )
            out[name] = math.nan  # reported: the file's value must not stand in for it
    given = _fluid_section(node, globals_, problems, set(out))
    out = {**given, **out}
    return {k: v for k, v in out.items() if not math.isnan(v)}


def _fluid_section(
    node: Node | None, globals_: dict[str, pint.Quantity], problems: ProblemList, skip: set[str]
) -> dict[str, float]:
    if node is None:
        return {}
    if not node.is_map:
        problems.add(
            "fluid.not-mapping",
            "fluid",
            "must be a mapping",
            location=node.loc,
            expected=", ".join(FLUID_PROPERTIES),
            got=repr(node.value),
        )
        return {}
    out: dict[str, float] = {}
    for name, vnode in node.value.items():
        unit = FLUID_PROPERTIES.get(name)
        if name in skip:
            continue  # replaced by --set
        if unit is None:
            problems.add(
                "fluid.unknown",
                f"fluid property {name!r}",
                "unknown property",
                location=node.key_locs[name],
                expected=" | ".join(FLUID_PROPERTIES),
                got=name,
                hint=suggest(name, FLUID_PROPERTIES),
            )
            continue
        try:
            out[name] = parse_si(vnode.value, unit, globals_)
            if not out[name] > 0:
                del out[name]
                raise UnitProblem("must be positive", f"> 0 {unit}", f"{vnode.value!r}")
        except UnitProblem as exc:
            if follows_failed(vnode.value, problems, f"fluid property {name!r}", vnode.loc):
                continue
            problems.add(
                "fluid.bad-value",
                f"fluid property {name!r}",
                str(exc),
                location=vnode.loc,
                expected=exc.expected or f"a value in {unit}",
                got=exc.got or repr(vnode.value),
            )
    return out


def written_units(
    cls: type[Block], node: Node, globals_: dict[str, pint.Quantity]
) -> dict[str, Any]:
    """The unit each signal parameter was written with (``k: 5 MPa`` -> pascal; none for a
    plain number): what signal units are inferred from."""
    out: dict[str, Any] = {}
    for name, vnode in node.value.items():
        p = cls.param(name)
        if p is None or p.unit != "" or p.kind != "scalar" or isinstance(vnode.value, bool):
            continue
        try:
            q = quantity(vnode.value, globals_)
        except UnitProblem:
            continue  # reported where the value is read
        if not q.unitless:
            out[name] = q.to_base_units().units if q.dimensionless else q.units
    return out


def output_units(
    cls: type[Block], block_id: str, node: Node, problems: ProblemList
) -> dict[str, Any]:
    """A block's ``unit:``: one unit for its only signal output, or ``{output: unit}``."""
    outs = [v.name for p, _, v in cls.output_vars() if p is not None and p.domain == "signal"]
    subject = f"block {block_id!r} ({cls.code}) unit"
    if node.is_map:
        given = {k: (v.value, v.loc) for k, v in node.value.items()}
    elif len(outs) == 1:
        given = {outs[0]: (node.value, node.loc)}
    else:
        problems.add(
            "blocks.bad-unit",
            subject,
            "a block without exactly one signal output names the output of each unit"
            if outs
            else f"{cls.code} has no signal output",
            location=node.loc,
            expected="{output: unit}, outputs: " + ", ".join(outs) if outs else "no 'unit:'",
            got=repr(node.plain()),
        )
        return {}
    out: dict[str, Any] = {}
    for name, (text, loc) in given.items():
        if name not in outs:
            problems.unknown_key(
                "blocks.bad-unit", f"{subject} {name!r}", "not a signal output", name, outs, loc
            )
            continue
        try:
            if not isinstance(text, str | int) or isinstance(text, bool):
                raise ValueError(f"not a unit: {text!r}")
            out[name] = registry().Unit(str(text).replace("^", "**"))
        except Exception as exc:  # noqa: BLE001 - pint raises several kinds
            problems.add(
                "blocks.bad-unit",
                subject,
                f"unknown unit {text!r}",
                location=loc,
                expected="a unit such as m, Pa, N, m**3/s, rad/s, 1",
                got=repr(text),
                hint=str(exc)[:120] if not isinstance(exc, ValueError) else None,
            )
    return out
