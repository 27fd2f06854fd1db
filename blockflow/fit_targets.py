"""The target table of ``blockflow fit``: a CSV with a column ``row`` (the sweep's run labels)
and one column per metric, ``name [unit]``, read with every problem at its line and column.
Targets are SI per the column's unit; an empty cell is no target.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from .errors import BlockflowError, DiagramError, Location, Problem, suggest

# ---- the target file --------------------------------------------------------------------------
#: a target file larger than this is refused before it is read
MAX_TARGET_BYTES = 16 * 2**20
ROW_HEADERS = ("row", "run")
_HEADER = re.compile(r"^\s*([^\[\]]*?)\s*(?:\[([^\]]*)\])?\s*$")


@dataclass
class TargetError(DiagramError):
    """Problems of a target file, each at its line and column (all at once)."""

    def __init__(self, problems: Sequence[Problem], file: str):
        super().__init__(problems)
        n, shown = len(self.problems), "\n".join(f"  {p}" for p in self.problems[:100])
        self.args = (f"{n} problem{'s' if n != 1 else ''} in the target file {file}:\n{shown}",)


@dataclass
class Targets:
    """``rows``: label -> metric -> target (SI); ``columns``: metric -> (its unit as written,
    pint's plain syntax; SI per that unit)."""

    file: str
    columns: dict[str, tuple[str, float]]
    rows: dict[str, dict[str, float]]


def read_targets(
    path: str | Path,
    labels: Sequence[str],
    metric_units: Mapping[str, str | None],
    mode: str = "relative",
    sweep: str = "the sweep",
) -> Targets:
    """A CSV file: header ``row,metric [unit],...`` (summary.csv's ``name [unit]``; no unit:
    SI), then one line per run label of the sweep; an empty cell is no target.  Blank lines
    and lines starting with ``#`` are skipped.  Every problem at its line and column."""
    from .loader import decode_text, read_bounded
    from .unit_text import plain

    file = str(path)
    try:
        text = decode_text(read_bounded(Path(path), MAX_TARGET_BYTES), file)
    except OSError as exc:
        raise BlockflowError(
            f"--target {file}: cannot read the file: {exc.strerror or exc}"
        ) from None
    except ValueError as exc:
        raise BlockflowError(f"--target {file}: cannot read the file: {exc}") from None
    problems: list[Problem] = []

    def bad(line: int, col: int, subject: str, msg: str, expected: str, got: str, hint=None):
        where = Location(file, line, col)
        problems.append(Problem("fit.bad-target", subject, msg, where, expected, got, hint))

    lines = [
        (k + 1, line)
        for k, line in enumerate(text.splitlines())
        if line.strip() and not line.lstrip().startswith("#")
    ]
    if not lines:
        raise BlockflowError(f"--target {file}: no header; expected row,metric [unit],... (CSV)")
    columns: dict[str, tuple[str, float]] = {}
    names: list[str | None] = []
    head_no, head = lines[0]
    cells = _cells(head)
    if cells[0][1].strip() not in ROW_HEADERS:
        bad(head_no, 1, "header", "the first column holds the run labels", "row", cells[0][1])
    for col, cell in cells[1:]:
        m = _HEADER.match(cell)
        name, unit = (m.group(1), m.group(2) or "") if m else (cell.strip(), "")
        names.append(None)
        subject = f"column {cell.strip()!r}"
        if name not in metric_units:
            known = ", ".join(metric_units) or "none"
            hint = suggest(name, metric_units) or "metrics are the diagram's and the sweep file's"
            bad(head_no, col, subject, "no metric of that name", f"one of {known}", name, hint)
        elif name in columns:
            bad(head_no, col, subject, "a second column of this metric", "one column", name)
        else:
            factor = _column_factor(unit, metric_units[name])
            if isinstance(factor, tuple):
                expected = _unit_expected(metric_units[name])
                bad(head_no, col, subject, factor[0], expected, unit, factor[1])
            else:
                columns[name], names[-1] = (plain(unit), factor), name
    rows: dict[str, dict[str, float]] = {}
    for line_no, line in lines[1:]:
        cells = _cells(line)
        label = cells[0][1].strip()
        if len(cells) != len(names) + 1:
            msg = f"{len(cells)} cells"
            bad(line_no, 1, f"row {label!r}", "not one cell per column", f"{len(names) + 1}", msg)
            continue
        if label not in labels:
            shown = ", ".join(labels[:12]) + (", ..." if len(labels) > 12 else "")
            hint = suggest(label, labels)
            bad(line_no, 1, f"row {label!r}", f"not a run of {sweep}", shown, label, hint)
            continue
        if label in rows:
            bad(line_no, 1, f"row {label!r}", "a second line of this run", "one line", label)
            continue
        rows[label] = {}
        for (col, cell), name in zip(cells[1:], names, strict=True):
            if not cell.strip() or name is None:
                continue
            subject = f"row {label!r}, column {name!r}"
            try:
                v = float(cell)
            except ValueError:
                hint = "leave the cell empty for no target"
                bad(line_no, col, subject, "not a number", "a number", repr(cell.strip()), hint)
                continue
            msg = _unfit(v, mode)
            if msg:
                bad(line_no, col, subject, msg, "a finite number", cell.strip())
                continue
            rows[label][name] = v * columns[name][1]
        if not rows[label]:
            del rows[label]
    if not problems and not rows:
        bad(head_no, 1, "targets", "no target value", "at least one number", "empty cells only")
    if problems:
        raise TargetError(problems, file)
    return Targets(file, columns, rows)


def _unfit(v: float, mode: str) -> str | None:
    """Why a target cannot be one of ``mode``'s residuals (None: it can)."""
    if not math.isfinite(v):
        return "not finite"
    if v == 0 and mode == "relative":
        return "a relative residual needs a target != 0 (use --abs)"
    return "a log residual needs a target > 0" if v <= 0 and mode == "log" else None


def _cells(line: str) -> list[tuple[int, str]]:
    """The cells of a CSV line with the column (1-based character) each starts at."""
    import csv

    cells = next(csv.reader([line]))
    if '"' in line:
        return [(1, c) for c in cells]
    out, col = [], 1
    for c in cells:
        out.append((col, c))
        col += len(c) + 1
    return out


def _unit_expected(metric_unit: str | None) -> str:
    from .unit_text import pretty

    if metric_unit is None:
        return "any unit (the metric's is not known)"
    return f"a unit of the metric's dimension ({pretty(metric_unit)})"


def _column_factor(unit: str, metric_unit: str | None) -> float | tuple[str, str | None]:
    """SI (the metric's unit) per unit of a column; a problem and its hint when it does not
    fit."""
    import pint

    from .unit_text import plain
    from .units import UnitProblem, quantity, registry

    ureg = registry()
    text = plain(unit)
    try:
        q = quantity(f"1 {text}") if text else ureg.Quantity(1.0)
        if metric_unit is None:
            return float(q.to_base_units().magnitude)
        return float(q.to(ureg.Unit(metric_unit) if metric_unit else "").magnitude)
    except UnitProblem as exc:
        return f"unit: {exc}", exc.hint
    except pint.DimensionalityError:
        return "the unit does not fit the metric", "the metric's unit is in its summary.csv header"
