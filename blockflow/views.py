"""Views of a trace: the time-series panels a recording's blueprint (``blockflow.rerun_export``)
and ``blockflow plot`` draw.  A diagram declares them (``views: [{title: ..., unit: mm,
variables: [block.var, ...]}]``, checked here with located errors), else the variables are
grouped by quantity (displacements, pressures, flows, ...) from their SI units.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .errors import DiagramError, Location, Problem, suggest
from .unit_text import DIMENSIONLESS_TEXT, pretty

if TYPE_CHECKING:
    from .diagram import Diagram

#: view title -> SI units it gathers (pretty form, in this order); anything else goes to "other"
QUANTITY_VIEWS: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("displacements", ("m",)),
    ("velocities", ("m/s",)),
    ("pressures", ("Pa",)),
    ("flows", ("m³/s",)),
    ("forces", ("N",)),
    ("signals", (DIMENSIONLESS_TEXT,)),
)
#: the keys of one view
VIEW_KEYS = ("title", "unit", "variables")
OTHER = "other"


@dataclass(frozen=True)
class View:
    """One time-series view of the blueprint: a title, the trace variables it plots and the
    display unit it names (None: chosen from the data, ``blockflow.display.display_unit``)."""

    title: str
    variables: tuple[str, ...]
    unit: str | None = None


def quantity_of(unit: str) -> str:
    """The default view a variable with this SI unit (pretty or plain spelling) goes to."""
    unit = pretty(unit)
    for title, units in QUANTITY_VIEWS:
        if unit in units:
            return title
    return OTHER


# ---- views -----------------------------------------------------------------------------------
def default_views(names: Sequence[str], units: dict[str, str]) -> list[View]:
    """Views grouped by quantity, in the order of QUANTITY_VIEWS, empty groups left out."""
    groups: dict[str, list[str]] = {t: [] for t, _ in QUANTITY_VIEWS}
    groups[OTHER] = []
    for n in names:
        groups[quantity_of(units.get(n, ""))].append(n)
    return [View(t, tuple(v)) for t, v in groups.items() if v]


def parse_views(
    spec: Any,
    names: Sequence[str],
    where: str = "views",
    units: dict[str, str] | None = None,
) -> list[View]:
    """Check a ``views:`` section (a loader Node or plain lists/dicts) against the trace names.

    Every problem is collected into one DiagramError; an unknown variable names its view and
    gets a close-match hint.  ``block.x`` also selects a vector state's ``block.x[0]``, ...
    A view's ``unit`` must be a unit pint knows and, where ``units`` gives the variables' SI
    units, of their dimension (located at the ``unit:`` value, naming the view and both units).
    """
    problems: list[Problem] = []
    known = list(names)
    items = _plain_items(spec)
    if items is None:
        raise DiagramError(
            [
                Problem(
                    "views.not-list",
                    where,
                    "must be a list of views",
                    _loc(spec),
                    expected="[{title: ..., variables: [block.var, ...]}, ...]",
                    got=repr(_plain(spec)),
                )
            ]
        )
    views: list[View] = []
    for k, (item, loc) in enumerate(items):
        subject = f"{where}[{k}]"
        if not isinstance(item, dict):
            problems.append(
                Problem(
                    "views.not-mapping",
                    subject,
                    "a view is a mapping",
                    loc,
                    expected="{title: ..., variables: [block.var, ...]}",
                    got=repr(_plain(item)),
                )
            )
            continue
        for key in item:
            if key not in VIEW_KEYS:
                problems.append(
                    Problem(
                        "views.unknown-key",
                        subject,
                        f"unknown key {key!r}",
                        _loc(item[key], loc),
                        expected=", ".join(VIEW_KEYS),
                        got=key,
                        hint=suggest(key, VIEW_KEYS),
                    )
                )
        title = _plain(item.get("title"))
        if not isinstance(title, str) or not title.strip():
            problems.append(
                Problem(
                    "views.no-title",
                    subject,
                    "needs a title",
                    _loc(item.get("title"), loc),
                    expected="title: <text>",
                    got=repr(title),
                )
            )
            title = f"view {k + 1}"
        else:
            subject = f"view {title!r}"
        wanted = _plain(item.get("variables"))
        if not isinstance(wanted, list) or not wanted:
            problems.append(
                Problem(
                    "views.no-variables",
                    subject,
                    "needs a non-empty list of variables",
                    _loc(item.get("variables"), loc),
                    expected="variables: [block.var, ...]",
                    got=repr(wanted),
                )
            )
            continue
        chosen: list[str] = []
        var_locs = [vloc or loc for _, vloc in _plain_items(item.get("variables")) or []]
        for var, vloc in zip(map(str, wanted), var_locs, strict=True):
            if var in known:
                chosen.append(var)
            elif f"{var}[0]" in known:
                chosen += [n for n in known if n.startswith(var + "[")]
            else:
                problems.append(
                    Problem(
                        "views.unknown-variable",
                        subject,
                        f"unknown variable {var!r}",
                        vloc,
                        expected="a variable of the trace (block.variable)",
                        got=repr(var),
                        hint=suggest(var, known) or _kept_hint(known),
                    )
                )
        chosen = list(dict.fromkeys(chosen))
        unit = _view_unit(item, subject, loc, chosen, units, problems)
        views.append(View(title, tuple(chosen), unit))
    if problems:
        raise DiagramError(problems)
    return views


def expected_units(diagram: Diagram, names: Sequence[str]) -> dict[str, str]:
    """The SI units of the names a run of ``diagram`` will record (``block.var``, a vector
    state's ``block.x[0]``), before the run: views' units are checked against them."""
    units: dict[str, str] = {}
    for n in names:
        block, _, var = n.partition(".")
        try:
            units[n] = pretty(diagram.unit_of(block, var.split("[", 1)[0]))
        except (KeyError, AttributeError, ValueError):  # not a block variable: not checked
            pass
    return units


def _view_unit(
    item: dict[str, Any],
    subject: str,
    loc: Location | None,
    variables: Sequence[str],
    units: dict[str, str] | None,
    problems: list[Problem],
) -> str | None:
    """A view's ``unit:`` (None when absent), checked: text, a unit pint knows, and of the
    dimension of every variable whose SI unit ``units`` gives (one problem per SI unit)."""
    from .display import UnitMismatch, check_display_unit, unit_factor

    if "unit" not in item:
        return None
    unit, where = _plain(item["unit"]), _loc(item["unit"], loc)
    if unit == 1 and not isinstance(unit, bool):
        unit = DIMENSIONLESS_TEXT  # 'unit: 1' (a pure number) is a number to YAML
    try:
        if not isinstance(unit, str) or not unit.strip():
            raise UnitMismatch("unit must name a unit", "unit: mm (bar, L/min, ...)", repr(unit))
        unit = unit.strip()
        check_display_unit(unit)
    except UnitMismatch as exc:
        problems.append(Problem("views.bad-unit", subject, str(exc), where, exc.expected, exc.got))
        return None
    by_unit: dict[str, list[str]] = {}
    for v in variables:
        if units is not None and v in units:
            by_unit.setdefault(pretty(units[v]), []).append(v)
    for si, names in by_unit.items():
        try:
            unit_factor(si, unit)
        except UnitMismatch as exc:
            shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
            problems.append(
                Problem(
                    "views.unit-dimension",
                    subject,
                    f"unit {unit!r} does not fit {shown} "
                    f"({'a pure number, unit 1' if si == DIMENSIONLESS_TEXT else f'in {si}'})",
                    where,
                    expected=exc.expected,
                    got=exc.got,
                    hint="name a unit of the variables' dimension, or leave 'unit:' out "
                    "for one chosen from the data (a view shows one unit: "
                    "put variables of other dimensions in views of their own)",
                )
            )
    return unit


def _kept_hint(known: Sequence[str]) -> str:
    shown = ", ".join(known[:8]) + (", ..." if len(known) > 8 else "")
    return f"the trace keeps {shown}"


def _plain(x: Any) -> Any:
    from .loader import Node

    return x.plain() if isinstance(x, Node) else x


def _loc(x: Any, default: Location | None = None) -> Location | None:
    from .loader import Node

    return x.loc if isinstance(x, Node) else default


def _plain_items(spec: Any) -> list[tuple[Any, Location | None]] | None:
    """A list's items with their locations; mappings keep their Node values (for locations)."""
    from .loader import Node

    if isinstance(spec, Node):
        if not spec.is_list:
            return None
        return [(n.value if n.is_map else n.plain(), n.loc) for n in spec.value]
    if isinstance(spec, list | tuple):
        return [(x, None) for x in spec]
    return None
