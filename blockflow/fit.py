"""Calibration (``blockflow fit``): least squares of a sweep's metrics against a target table.

    blockflow fit D.yaml --sweep-file S.yaml --target T.csv --free c=2um..10um --free dL=60mm..120mm

The sweep gives the runs (its rows) and the metrics; the target file
(``blockflow.fit_targets.read_targets``) gives, per run label, the target of some metrics.  The
free parameters are globals of the diagram with bounds (``NAME=LOW..HIGH[@START]``, values
with units).
``scipy.optimize.least_squares`` ('trf', bounded) moves them in their range scaled to
``u = (p - LOW) / (HIGH - LOW)`` in [0, 1], with forward differences of ``diff_step`` in ``u``
(a step relative to the range).  Residuals: ``(model - target) / |target|`` (``relative``, the
default), ``model - target`` in the unit of the target's column (``absolute``) or
``ln(model / target)`` (``log``).  Every evaluation runs every row that has a target, in this
process; at the solution every row runs once more (the prediction).

Standard errors and correlations come from the Jacobian J at the solution:
``cov = s^2 (J^T J)^-1`` with the residual variance ``s^2 = 2 cost / (m - k)`` (m residuals, k
identifiable free parameters).  A parameter whose column of J is negligible (no metric depends
on it), or that only a combination with others determines, is reported as not identifiable.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

# the sweep's one reading of 'LOW .. HIGH'
from .designs import is_bare_number, pair_si, split_values
from .errors import BlockflowError, Location, Problem, suggest
from .fit_stats import Statistics, doubled_step_jacobian, statistics
from .loader import Node, load_file
from .sweep import RunSpec, check_sweep_values, sweep_file, sweep_specs
from .trace import MAX_TRACE_VALUES
from .unit_text import pretty

if TYPE_CHECKING:
    from .fit_targets import Targets

#: a Jacobian column (or a singular value of the column-normalised Jacobian) not above this
#: fraction of the largest marks a parameter as not identifiable: the columns are forward
#: differences of runs accurate to ~1e-7 relative (a parameter in the ODE but in no metric still
#: moves LSODA's steps: 5e-7 of the largest column on the test diagram), which is ~1e-4 of a
#: column at a step of 1e-3; as is a column that changes by its own size when the step is
RESIDUAL_MODES = ("relative", "absolute", "log")
DEFAULT_DIFF_STEP = 1e-3


class FitError(BlockflowError):
    """A fit could not be set up or could not continue (names the run and the values)."""


# ---- the free parameters ------------------------------------------------------------------
FREE_FORM = "NAME=LOW..HIGH or NAME=LOW..HIGH@START (c=2um..10um, dL=60..120 mm@80 mm)"


@dataclass(frozen=True)
class FreeParam:
    """A free global: bounds and start in SI, shown in ``unit`` (pint's compact form, as a
    value file is written; ``''`` a pure number), ``factor`` SI per ``unit``; overrides are
    written in ``si_unit``.  ``clipped``: the diagram's value when it lay outside the bounds."""

    name: str
    low: float
    high: float
    start: float
    unit: str
    factor: float
    si_unit: str
    text: str
    clipped: float | None = None

    @property
    def pretty(self) -> str:
        return pretty(self.unit)

    def show(self, x: float, digits: int = 6) -> str:
        """``x`` (SI) in this parameter's unit: ``4.93 µm``."""
        unit = self.pretty
        return f"{x / self.factor:.{digits}g}" + (f" {unit}" if unit != "1" else "")

    def value_text(self, x: float) -> str:
        """``x`` (SI) as a value file writes it (``4.931234567 µm``, ``1.2e+09 Pa``)."""
        return f"{x / self.factor:.10g}" + (f" {self.unit}" if self.unit else "")

    def override(self, x: float) -> str:
        """``x`` as the exact override text of a run (SI: ``4.93e-06 meter``)."""
        x = float(x)
        return f"{x!r} {self.si_unit}" if self.si_unit else repr(x)


def _bad_free(text: str, msg: str, expected: str, got: str, hint: str | None = None) -> FitError:
    return FitError(str(Problem("fit.bad-free", f"--free {text}", msg, None, expected, got, hint)))


def _unit_text(q: Any) -> tuple[str, float]:
    """A quantity's unit in pint's compact form and SI per that unit (``''`` and 1 for a pure
    number); SI where the unit is not one a value can be written in (``pi * mm ** 2``)."""
    from .units import UnitProblem, quantity, registry

    if q.dimensionless and "radian" not in str(q.to_base_units().units):
        return "", 1.0
    text = f"{q.units:~C}"
    try:
        words = text.replace("/", "*").split("*")
        if "pi" in words or "π" in words or quantity(f"1 {text}").units != q.units:
            raise UnitProblem("not a unit")
    except UnitProblem:
        return f"{q.to_base_units().units:~C}", 1.0
    return text, float(registry().Quantity(1.0, q.units).to_base_units().magnitude)


def parse_free(text: str, d: Any) -> FreeParam:
    """``NAME=LOW..HIGH[@START]`` for a global of diagram ``d``: values with units (a bare
    number beside one with a unit takes its unit; two bare numbers are SI), the global's
    dimension; without START the global's value in ``d`` (clipped into the bounds)."""
    from .units import UnitProblem, quantity

    name, sep, rest = (s.strip() for s in text.partition("="))
    if not sep or not name or not rest:
        raise _bad_free(text, "not a free parameter", FREE_FORM, repr(text))
    known = {k: v for k, v in d.global_quantities.items()}
    if name not in known:
        block = "." in name and name.split(".", 1)[0] in d.instances
        hint = (
            "a block parameter is freed through a global: parameters: {tau: 5 ms}, then "
            "tau: tau in the block"
            if block
            else suggest(name, known) or f"globals are: {', '.join(known) or 'none'}"
        )
        raise _bad_free(text, f"{name!r} is no global of {d.file}", "a global's name", name, hint)
    q = known[name]
    if isinstance(q, str):
        msg = f"{name!r} holds the word {q!r}: only a number can be fitted"
        raise _bad_free(text, msg, "a global with a numeric value", repr(q))
    bounds, at, start_text = rest.rpartition("@") if "@" in rest else (rest, "", "")
    try:
        parts = split_values("uniform", bounds)
        low, high, unit = pair_si(parts)
    except ValueError as exc:  # UnitProblem too: the bound it cannot read
        hint = getattr(exc, "hint", None) or "LOW..HIGH with units (2um..10um, 60..120 mm)"
        raise _bad_free(text, f"bounds: {exc}", FREE_FORM, repr(bounds), hint) from None
    shown = [quantity(x) for x in parts]
    written = [s for s, x in zip(shown, parts, strict=True) if not is_bare_number(s, x)]
    if written and written[-1].dimensionality != q.dimensionality:
        got = f"{bounds} ({written[-1].dimensionality})"
        msg = f"{name!r} is {q.magnitude:g} {q.units:~P} in the diagram ({q.dimensionality})"
        raise _bad_free(text, msg, "bounds of the global's dimension", got)
    unit, factor = _unit_text(written[-1] if written else q)
    if not low < high:
        raise _bad_free(text, "LOW must be below HIGH", "LOW < HIGH", bounds)
    si_unit = "" if _unit_text(q)[0] == "" else f"{q.to_base_units().units:C}"
    clipped = None
    if start_text:
        try:
            qs = quantity(start_text)
            bare = is_bare_number(qs, start_text)
            if not bare and qs.dimensionality != q.dimensionality:
                raise UnitProblem(f"START is not of the dimension of {name!r} ({q:~P})")
            si = float(qs.magnitude) * (factor if written else 1.0)  # bare: as the bounds
            start = si if bare else float(qs.to_base_units().magnitude)
        except UnitProblem as exc:
            raise _bad_free(text, f"START: {exc}", "a value (4 um)", start_text, exc.hint) from None
        if not low <= start <= high:
            raise _bad_free(text, "START outside the bounds", "LOW <= START <= HIGH", start_text)
    else:
        value = float(q.to_base_units().magnitude)
        start = min(max(value, low), high)
        clipped = value if start != value else None
    return FreeParam(name, low, high, start, unit, factor, si_unit, text, clipped)


@dataclass(frozen=True)
class Residual:
    """One (row, metric) target: values SI; ``unit``/``factor``: the target column's unit."""

    row: str
    metric: str
    unit: str
    factor: float
    target: float
    model: float
    residual: float


@dataclass
class FitResult:
    """What a fit gives: the free parameters' values (SI) and statistics at the solution,
    costs (1/2 the sum of squared residuals), counts, the residuals and every row predicted."""

    diagram: str
    sweep_file: str
    target_file: str
    mode: str
    free: list[FreeParam]
    x: list[float]
    stats: Statistics
    cost: float
    cost_start: float
    evaluations: int  # of the model: each runs every row with a target
    runs: int
    #: least_squares' nfev (steps), njev (Jacobians), status and message
    solver: dict[str, Any]
    backends: list[str]
    residuals: list[Residual]
    #: every row of the sweep at the solution: label -> metric -> SI value
    predicted: dict[str, dict[str, float]]
    #: metric -> the unit it is shown in (its target column's, else one of a column of its
    #: unit, else its SI unit; pint's plain syntax) and SI per that unit
    units: dict[str, tuple[str, float]]
    wall_time: float


# ---- running the rows ---------------------------------------------------------------------
class Evaluator:
    """Runs sweep rows in this process with the free parameters set: each run is the diagram
    with ``sets``, the row's overrides and the free values (SI text), loaded, compiled and
    simulated; its metrics (the diagram's and the sweep file's) computed on the trace."""

    def __init__(
        self,
        diagram: str,
        root: Node,
        sets: Mapping[str, str],
        origins: Mapping[str, Location],
        extra: Node | None,
        free: Sequence[FreeParam],
        backend: str | None,
        max_values: float | None,
    ):
        self.diagram, self.root, self.extra = diagram, root, extra
        self.sets, self.origins = dict(sets), dict(origins)
        self.free, self.backend, self.max_values = list(free), backend, max_values
        self.runs = 0
        self.backends: set[str] = set()

    def prepare(self, spec: RunSpec, x: Sequence[float]) -> tuple[Any, list[Any]]:
        """The compiled model of one row at ``x`` and its metrics (located errors)."""
        from .cli import expected_names
        from .diagram import diagram_from_node
        from .metrics import diagram_metrics
        from .model import compile_diagram
        from .trace import check_trace_size

        overrides = {**self.sets, **spec.overrides}
        overrides.update({p.name: p.override(v) for p, v in zip(self.free, x, strict=True)})
        origins = {**self.origins, **spec.where}
        d = diagram_from_node(self.root, self.diagram, overrides, origins)
        model = compile_diagram(d)
        check_trace_size(model, self.max_values)
        metrics = diagram_metrics(model, expected_names(model), self.extra, f"run {spec.label!r}")
        return model, metrics

    def run(self, spec: RunSpec, x: Sequence[float], prepared=None) -> dict[str, float]:
        """The metrics of one row at ``x`` (SI); a failed run is a FitError naming the row and
        the values."""
        from .metrics import metric_values
        from .solve import simulate

        model, metrics = prepared or self.prepare(spec, x)
        try:
            trace = simulate(model, backend=self.backend)
        except BlockflowError as exc:
            raise FitError(
                f"fit: run {spec.label!r} failed at {self.describe(x)}: {exc}\n"
                "    hint: narrow the bounds of --free to where the model runs"
            ) from exc
        self.runs += 1
        self.backends.add(str(trace.stats.get("backend", "python")))
        return metric_values(metrics, trace)

    def describe(self, x: Sequence[float]) -> str:
        return ", ".join(f"{p.name} = {p.show(v)}" for p, v in zip(self.free, x, strict=True))


# ---- the fit ---------------------------------------------------------------------------------
def fit(
    diagram: str | Path,
    free: Sequence[str],
    target: str | Path,
    sweep: str | Path | None = None,
    sets: Mapping[str, str] | None = None,
    origins: Mapping[str, Location] | None = None,
    mode: str = "relative",
    backend: str | None = None,
    diff_step: float = DEFAULT_DIFF_STEP,
    max_evaluations: int | None = None,
    max_values: float | None = MAX_TRACE_VALUES,
    progress: Callable[[int, float, str], None] | None = None,
) -> FitResult:
    """Fit the globals ``free`` (``NAME=LOW..HIGH[@START]``) of ``diagram`` so that the metrics
    of the sweep's rows (``sweep``: a sweep file; None: the diagram's ``sweep:``) match
    ``target`` (a CSV file).  ``sets``/``origins``: overrides of every run and where they were
    written (``--set-file``); a free name among them sets its start.  ``progress(evaluation,
    cost, values)`` is called after each model evaluation."""
    from scipy.optimize import least_squares

    from .diagram import diagram_from_node
    from .fit_targets import read_targets

    wall = time.perf_counter()
    if mode not in RESIDUAL_MODES:
        raise FitError(f"fit: residual mode {mode!r}; expected one of {', '.join(RESIDUAL_MODES)}")
    if not (math.isfinite(diff_step) and 0 < diff_step < 0.5):
        raise FitError(f"--diff-step {diff_step:g}: expected a step 0 < h < 0.5 of the range")
    diagram = str(diagram)
    root = load_file(diagram)
    source = str(sweep) if sweep is not None else diagram
    node, extra = sweep_file(source) if sweep is not None else (root.get("sweep"), None)
    specs = sweep_specs(node, source)
    sets, origins = dict(sets or {}), dict(origins or {})
    d0 = diagram_from_node(root, diagram, sets, origins)
    params = _free_params(free, d0, specs)
    check_sweep_values(diagram, specs, sets)  # each bad value of a row at its line
    evaluator = Evaluator(diagram, root, sets, origins, extra, params, backend, max_values)
    lows, spans = np.array([p.low for p in params]), np.array([p.high - p.low for p in params])
    u0 = (np.array([p.start for p in params]) - lows) / spans
    x0 = list(lows + u0 * spans)  # the start as every evaluation computes it
    _check_bounds(evaluator, specs[0], params)
    prepared = {s.label: evaluator.prepare(s, x0) for s in specs}  # every row, before any run
    metrics = prepared[specs[0].label][1]
    metric_units = {m.name: m.unit for m in metrics}
    targets = read_targets(target, [s.label for s in specs], metric_units, mode, source)
    rows = [s for s in specs if s.label in targets.rows]
    pairs = [(s.label, m) for s in rows for m in targets.rows[s.label]]

    cache: dict[bytes, tuple[np.ndarray, dict[str, dict[str, float]]]] = {}
    count = [0]

    def evaluate(u: np.ndarray) -> tuple[np.ndarray, dict[str, dict[str, float]]]:
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        key = u.tobytes()
        if key not in cache:
            x = list(lows + u * spans)
            first = not cache
            values = {
                s.label: evaluator.run(s, x, prepared[s.label] if first else None) for s in rows
            }
            r = np.array([_residual(targets, row, m, values[row][m], mode) for row, m in pairs])
            bad = [pairs[k] for k in np.flatnonzero(~np.isfinite(r))]
            if bad:
                raise FitError(_not_finite(bad, values, evaluator.describe(x), mode))
            cache[key] = (r, values)
            count[0] += 1
            if progress is not None:
                progress(count[0], 0.5 * float(r @ r), evaluator.describe(x))
        return cache[key]

    r0, _ = evaluate(u0)
    # the solver sees the residuals divided by their rms at the start: its gtol is then
    # relative to the start's misfit in every mode (in --abs um a 1e-8 gradient is noise)
    scale = float(np.sqrt(np.mean(r0**2))) or 1.0
    res = least_squares(
        lambda u: evaluate(u)[0] / scale,
        u0,
        jac="2-point",
        bounds=(0.0, 1.0),
        method="trf",
        x_scale=1.0,
        diff_step=diff_step,
        max_nfev=max_evaluations,
    )
    u = np.clip(res.x, 0.0, 1.0)
    r, values = evaluate(u)
    x = lows + u * spans
    jac = np.asarray(res.jac, dtype=float) * scale
    noise = np.linalg.norm(jac - doubled_step_jacobian(evaluate, u, r, 2 * diff_step), axis=0)
    stats = statistics(jac, r, spans, [p.name for p in params], noise)
    predicted = {}
    for s in specs:  # the targeted rows ran at the solution; the others run now
        predicted[s.label] = values[s.label] if s.label in values else evaluator.run(s, list(x))
    columns = targets.columns
    residuals = [
        Residual(row, m, *columns[m], targets.rows[row][m], values[row][m], float(r[k]))
        for k, (row, m) in enumerate(pairs)
    ]
    solver = {"nfev": int(res.nfev), "njev": int(res.njev or 0), "status": int(res.status)}
    return FitResult(
        diagram,
        source,
        str(target),
        mode,
        params,
        [float(v) for v in x],
        stats,
        0.5 * float(r @ r),
        0.5 * float(r0 @ r0),
        count[0],
        evaluator.runs,
        solver | {"message": str(res.message)},
        sorted(evaluator.backends),
        residuals,
        predicted,
        _display_units(metric_units, columns),
        time.perf_counter() - wall,
    )


def _display_units(
    metric_units: Mapping[str, str | None], columns: Mapping[str, tuple[str, float]]
) -> dict[str, tuple[str, float]]:
    by_unit = {metric_units[m]: c for m, c in columns.items()}
    return {m: columns.get(m) or by_unit.get(u) or (u or "", 1.0) for m, u in metric_units.items()}


def _free_params(free: Sequence[str], d: Any, specs: Sequence[RunSpec]) -> list[FreeParam]:
    if not free:
        raise FitError("fit: no free parameter; give --free NAME=LOW..HIGH (e.g. c=2um..10um)")
    params: list[FreeParam] = []
    for text in free:
        p = parse_free(text, d)
        if any(q.name == p.name for q in params):
            raise FitError(f"--free {text}: {p.name!r} is free twice; give it once")
        varied = next((s for s in specs if p.name in s.overrides), None)
        if varied is not None:
            where = varied.where.get(p.name)
            raise FitError(
                f"--free {text}: the sweep sets {p.name!r} in its rows"
                + (f" ({where}, row {varied.label!r})" if where else f" (row {varied.label!r})")
                + "; a free parameter is one value for every row: remove it from the sweep"
            )
        params.append(p)
    return params


def _check_bounds(evaluator: Evaluator, spec: RunSpec, params: Sequence[FreeParam]) -> None:
    """The diagram loads with each free parameter at its LOW and at its HIGH (the others at
    their start), so that no bound is found invalid in the middle of the fit."""
    from .errors import DiagramError

    x0 = [p.start for p in params]
    for k, p in enumerate(params):
        for word, v in (("LOW", p.low), ("HIGH", p.high)):
            try:
                evaluator.prepare(spec, [*x0[:k], v, *x0[k + 1 :]])
            except DiagramError as exc:
                raise FitError(
                    f"--free {p.text}: the diagram does not load with {p.name} at its {word} "
                    f"({p.show(v)}):\n{exc}\n    hint: bounds within the values the model takes"
                ) from exc


def _residual(targets: Targets, row: str, metric: str, value: float, mode: str) -> float:
    t = targets.rows[row][metric]
    if mode == "log":
        return math.log(value / t) if value > 0 else math.nan
    if mode == "absolute":
        return (value - t) / targets.columns[metric][1]
    return (value - t) / abs(t)


def _not_finite(bad: list[tuple[str, str]], values: Any, at: str, mode: str) -> str:
    shown = ", ".join(f"{m} of row {row!r} = {values[row][m]:g}" for row, m in bad[:5])
    why = "log residuals need model values > 0" if mode == "log" else "the metric has no value"
    hint = (
        "drop --log, or bounds where the metric stays positive"
        if mode == "log"
        else "a window beyond the run or a settle_time that never settles: check the metric"
    )
    return f"fit: {shown} at {at}: {why}\n    hint: {hint}"
