"""The library contract, over EVERY registered block (blocks added later are covered too).

* docstring sections (AMESim:, Equations, Sign convention, Assumptions, a YAML example whose
  ``type:`` is the block's code and whose parameters exist);
* every port, port variable, internal, parameter, state and mode has a description, and every
  unit is one pint knows;
* ``outputs`` returns exactly one finite scalar per declared output at the default parameters
  and a neutral input point (the inputs' defaults, the states' starts); ``derivatives`` one
  finite value per state; ``zero_crossings`` one per event;
* the declared feedthrough matches a numerical probe: each input is perturbed at the neutral
  point and at random points; an output that moves without being declared is an error (a loop
  the engine would not see), and a declared dependence that never shows is flagged too (it
  creates false algebraic loops).
"""

from __future__ import annotations

import inspect
import math
import re
import zlib

import numpy as np
import pytest
import yaml

from blockflow.block import Block, In, Out, Param, Port, State
from blockflow.docs import block_doc
from blockflow.domains import DOMAINS, NOMINAL_SCALE
from blockflow.errors import ProblemList
from blockflow.expressions import compile_expression
from blockflow.params import block_params
from blockflow.registry import registry
from blockflow.units import check_unit

CODES = list(registry())
N_RANDOM_POINTS = 16


# ---- how a block is called at its defaults -----------------------------------------------------


def _required_value(p: Param):
    """A value for a parameter without default, inside its bounds."""
    if p.kind == "table":
        return (np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    if p.kind == "expression":
        return compile_expression("u")
    if p.kind == "vector":
        return (1.0,)
    lo = p.gt if p.gt is not None else p.ge
    hi = p.lt if p.lt is not None else p.le
    if lo is not None and hi is not None:
        return 0.5 * (lo + hi)
    if lo is not None:
        return lo + 1.0
    if hi is not None:
        return hi - 1.0
    return 1.0


def default_params(cls: type[Block]) -> dict:
    params = block_params(cls, None, {}, {}, "probe", ProblemList())
    for p in cls.params:
        if params[p.name] is None:
            params[p.name] = _required_value(p)
    return params


def state_size(s: State, params: dict) -> int:
    return s.size(params) if callable(s.size) else s.size


def start_states(cls: type[Block], params: dict) -> list:
    """Start values as the engine passes them: an array for a vector state (declared with a
    callable size or size > 1, even when it evaluates to 1), else a float."""
    out = []
    for s in cls.states:
        start = params[s.start] if isinstance(s.start, str) else s.start
        n = state_size(s, params)
        vector = callable(s.size) or n > 1
        out.append(
            np.broadcast_to(np.asarray(start, float), (n,)).copy() if vector else float(start)
        )
    return out


def start_modes(cls: type[Block], params: dict) -> list[float]:
    return [
        float(params[m.start]) if isinstance(m.start, str) else float(m.start) for m in cls.modes
    ]


def neutral_inputs(cls: type[Block]) -> list[float]:
    return [float(v.default) for _, _, v in cls.input_vars()]


def call(fn, cls, t, inputs, states, modes, params):
    return fn(t, *inputs, *states, *modes, *cls.param_args(params))


def _finite_scalar(x) -> bool:
    return np.ndim(x) == 0 and not isinstance(x, bool) and math.isfinite(float(x))


# ---- declarations and docs ----------------------------------------------------------------------


@pytest.mark.parametrize("code", CODES)
def test_docstring_sections(code):
    cls = registry()[code]
    doc = inspect.getdoc(cls) or ""
    for section in ("AMESim:", "Equations", "Sign convention", "Example"):
        assert section in doc, f"{code}: docstring lacks {section!r}"
    assert f"type: {code}" in doc, f"{code}: the YAML example does not use 'type: {code}'"
    # inline YAML examples (``id: {type: CODE, params: {...}}``) must parse and name real params
    known = {p.name for p in cls.params}
    for snippet in re.findall(r"``([^`]*type:\s*" + re.escape(code) + r"\b[^`]*)``", doc):
        (spec,) = yaml.safe_load(snippet).values()
        assert spec["type"] == code
        unknown = set(spec.get("params") or {}) - known
        assert not unknown, f"{code}: example names unknown parameters {sorted(unknown)}"


@pytest.mark.parametrize("code", CODES)
def test_docstring_states_assumptions(code):
    doc = inspect.getdoc(registry()[code]) or ""
    assert re.search(r"^Assumptions\b", doc, re.M), f"{code}: docstring lacks 'Assumptions'"


@pytest.mark.parametrize("code", CODES)
def test_every_declaration_has_a_unit_and_description(code):
    cls = registry()[code]
    assert cls.description and "\n" not in cls.description
    missing = []
    for port in cls.ports:
        if not port.description:
            missing.append(f"port {port.name}")
        for role, var in port.variables.items():
            unit = var.unit if var.unit is not None else DOMAINS[port.domain].role(role).unit
            check_unit(unit)
            if not var.description:
                missing.append(f"variable {var.name}")
    for v in cls.internals:
        check_unit(v.unit)
        missing += [] if v.description else [f"internal {v.name}"]
    for p in cls.params:
        check_unit(p.unit)
        missing += [] if p.description else [f"parameter {p.name}"]
    for s in cls.states:
        check_unit(s.unit)
        missing += [] if s.description else [f"state {s.name}"]
    for m in cls.modes:
        missing += [] if m.description else [f"mode {m.name}"]
    assert not missing, f"{code}: no description for {', '.join(missing)}"
    # every declared unit resolves through the block API as well
    for name in cls.input_names() + cls.output_names() + [s.name for s in cls.states]:
        check_unit(cls.variable_unit(name))


@pytest.mark.parametrize("code", CODES)
def test_generated_doc_lists_every_declaration(code):
    cls = registry()[code]
    text = block_doc(cls)
    names = cls.input_names() + cls.output_names() + [p.name for p in cls.params]
    names += [s.name for s in cls.states] + [m.name for m in cls.modes]
    names += [g.name for g in cls.param_layout if not isinstance(g, str)]  # groups too
    for name in names:
        assert re.search(rf"\b{re.escape(name)}\b", text), f"{code}: doc does not list {name}"


# ---- the functions at the defaults -----------------------------------------------------------


@pytest.mark.parametrize("code", CODES)
def test_outputs_and_derivatives_at_defaults(code):
    cls = registry()[code]
    params = default_params(cls)
    inputs, states, modes = neutral_inputs(cls), start_states(cls, params), start_modes(cls, params)
    out = call(cls.outputs, cls, 0.0, inputs, states, modes, params)
    assert isinstance(out, tuple), f"{code}: outputs() must return a tuple"
    assert len(out) == len(cls.output_names()), (
        f"{code}: {len(out)} values for {cls.output_names()}"
    )
    bad = [n for n, x in zip(cls.output_names(), out, strict=True) if not _finite_scalar(x)]
    assert not bad, f"{code}: outputs {bad} not finite scalars at the defaults: {out}"
    if cls.states:
        ders = call(cls.derivatives, cls, 0.0, inputs, states, modes, params)
        assert len(ders) == len(cls.states), f"{code}: {len(ders)} derivatives"
        for s, dv in zip(cls.states, ders, strict=True):
            assert np.size(dv) == state_size(s, params), f"{code}: d{s.name}/dt has wrong size"
            assert np.all(np.isfinite(dv)), f"{code}: d{s.name}/dt = {dv} at the defaults"
    if cls.events:
        zc = call(cls.zero_crossings, cls, 0.0, inputs, states, modes, params)
        assert len(zc) == len(cls.events) and all(_finite_scalar(g) for g in zc), f"{code}: {zc}"
    if hasattr(cls, "time_events"):
        times = cls.time_events(1.0, *cls.param_args(params))
        assert all(math.isfinite(te) for te in times)


# ---- feedthrough probe -------------------------------------------------------------------------


def _random_params(cls: type[Block], defaults: dict, rng) -> dict:
    """Scalar parameters scaled by 0.3..3 (a zero default becomes its unit's typical size),
    choices drawn at random; a value that breaks a bound keeps the default.  Dependences that
    exist only for some parameter values (a damper rate that defaults to 0) then show up."""
    out = dict(defaults)
    for p in cls.params:
        if p.kind == "choice":
            out[p.name] = float(rng.integers(len(p.choices)))
        elif p.kind == "scalar" and isinstance(defaults[p.name], float):
            base = defaults[p.name] or NOMINAL_SCALE.get(p.unit, 1.0)
            value = base * float(rng.uniform(0.3, 3.0))
            out[p.name] = defaults[p.name] if p.violates(value) else value
    return out


def _random_value(base, scale: float, rng):
    """Around ``base`` by up to 2 x ``scale`` times a magnitude spread over three decades."""
    spread = scale * 10.0 ** float(rng.uniform(-1, 2))
    if np.ndim(base):
        return base + spread * rng.uniform(-2, 2, np.shape(base))
    return base + spread * float(rng.uniform(-2, 2))


def probe_feedthrough(cls: type[Block], n_random: int = N_RANDOM_POINTS):
    """(undeclared, dormant, usable points): ``undeclared`` holds (output, input) pairs where the
    output moved when only the input was perturbed; ``dormant`` declared pairs that never moved.

    Points: the neutral one at the defaults, then random inputs and states at the default
    parameters, then random inputs, states, modes (0..4: phases, stages) and parameters."""
    defaults = default_params(cls)
    in_names, out_names = cls.input_names(), cls.output_names()
    in_scale = [NOMINAL_SCALE.get(cls.variable_unit(n), 1.0) for n in in_names]
    base_in, base_st = neutral_inputs(cls), start_states(cls, defaults)
    base_modes = start_modes(cls, defaults)
    rng = np.random.default_rng(zlib.crc32(cls.code.encode()))
    points = [(0.0, base_in, base_st, base_modes, defaults)]
    for j in range(2 * n_random):
        params = defaults if j < n_random else _random_params(cls, defaults, rng)
        states = start_states(cls, params)
        u = [_random_value(b, s, rng) for b, s in zip(base_in, in_scale, strict=True)]
        x = [_random_value(b, st.nominal, rng) for b, st in zip(states, cls.states, strict=True)]
        modes = base_modes if j < n_random else [float(rng.integers(5)) for _ in base_modes]
        points.append((float(rng.uniform(0, 1)), u, x, modes, params))
    moved: set[tuple[str, str]] = set()
    usable = 0
    for t, u, x, modes, params in points:
        try:
            y0 = call(cls.outputs, cls, t, u, x, modes, params)
        except (ArithmeticError, ValueError, IndexError):
            continue  # outside the block's domain (a random point may be unphysical)
        if not all(_finite_scalar(v) for v in y0):
            continue
        usable += 1
        for i, name in enumerate(in_names):
            for delta in (1e-3, -1e-3, 0.1):
                du = list(u)
                du[i] = u[i] + delta * max(abs(u[i]), in_scale[i])
                try:
                    y1 = call(cls.outputs, cls, t, du, x, modes, params)
                except (ArithmeticError, ValueError, IndexError):
                    continue
                for o, a, b in zip(out_names, y0, y1, strict=True):
                    if a != b:
                        moved.add((o, name))
    declared = {(o, i) for o, deps in cls.feedthrough.items() for i in deps}
    return moved - declared, declared - moved, usable


#: declared dependences that exist only for parameter values the probe cannot draw (vectors of
#: another length), each documented in the block's docstring; an entry that the probe no longer
#: needs fails the test, so the list cannot go stale
CONSERVATIVE = {
    "TF0": {("y", "u")},  # feeds through only when len(num) == len(den) (b0 != 0)
}


@pytest.mark.parametrize("code", CODES)
def test_declared_feedthrough_matches_a_numerical_probe(code):
    cls = registry()[code]
    undeclared, dormant, usable = probe_feedthrough(cls)
    allowed = CONSERVATIVE.get(code, set())
    assert allowed <= dormant, f"{code}: CONSERVATIVE entry {sorted(allowed - dormant)} is stale"
    dormant -= allowed
    assert usable >= 4, f"{code}: outputs() failed at almost every probe point"
    assert not undeclared, (
        f"{code}: outputs move with inputs without declared feedthrough (algebraic loops through "
        f"them would go unnoticed): {sorted(undeclared)}"
    )
    assert not dormant, (
        f"{code}: declared feedthrough never observed at {usable} probe points: {sorted(dormant)}"
    )


# ---- the probe itself can fail -------------------------------------------------------------------


class _HiddenFeedthrough(Block):
    """Gain that forgets to declare its feedthrough (probe self-test, not registered).

    AMESim: none.

    Equations
    ---------
    y = 2 u

    Sign convention
    ---------------
    None.
    """

    code = "ZZTHIDDEN"
    description = "probe self-test: undeclared feedthrough"
    ports = (
        Port(1, "in", "signal", "input", value=In("u", "input")),
        Port(2, "out", "signal", "output", value=Out("y", "2 u")),
    )

    @staticmethod
    def outputs(t, u):
        return (2.0 * u,)


class _DormantFeedthrough(Block):
    """Integrator that declares a feedthrough it does not have (probe self-test, not registered).

    AMESim: none.

    Equations
    ---------
    dx/dt = u, y = x

    Sign convention
    ---------------
    None.
    """

    code = "ZZTDORMANT"
    description = "probe self-test: spurious feedthrough"
    ports = (
        Port(1, "in", "signal", "input", value=In("u", "input")),
        Port(2, "out", "signal", "output", value=Out("y", "the state")),
    )
    states = (State("x", "", "integral of u"),)
    feedthrough = {"y": ("u",)}

    @staticmethod
    def outputs(t, u, x):
        return (x,)

    @staticmethod
    def derivatives(t, u, x):
        return (u,)


def test_probe_catches_an_undeclared_feedthrough():
    undeclared, dormant, _ = probe_feedthrough(_HiddenFeedthrough)
    assert undeclared == {("y", "u")} and not dormant
    assert _HiddenFeedthrough.code not in registry()


def test_probe_flags_a_spurious_feedthrough():
    undeclared, dormant, _ = probe_feedthrough(_DormantFeedthrough)
    assert dormant == {("y", "u")} and not undeclared


def test_registry_covers_the_library_folders():
    # every library module named after a code defines that block (one block per file)
    from pathlib import Path

    import blockflow.libraries as libs

    for folder in libs.__path__:
        for f in Path(folder).glob("*/*.py"):
            if f.stem.startswith("_"):
                continue
            assert f.stem in registry(), f"{f} defines no block named {f.stem}"
            assert registry()[f.stem].library == f.parent.name


# ---- aliases and state_inputs: declarations the compiled model relies on ---------------------


def _probe_points(cls: type[Block], n: int = N_RANDOM_POINTS):
    """Random inputs, states, modes and parameters around the defaults (as the probe above)."""
    defaults = default_params(cls)
    in_scale = [NOMINAL_SCALE.get(cls.variable_unit(n), 1.0) for n in cls.input_names()]
    rng = np.random.default_rng(zlib.crc32(b"alias" + cls.code.encode()))
    base_in, base_modes = neutral_inputs(cls), start_modes(cls, defaults)
    for j in range(2 * n):
        params = defaults if j < n else _random_params(cls, defaults, rng)
        states = start_states(cls, params)
        u = [_random_value(b, s, rng) for b, s in zip(base_in, in_scale, strict=True)]
        x = [_random_value(b, st.nominal, rng) for b, st in zip(states, cls.states, strict=True)]
        modes = base_modes if j < n else [float(rng.integers(5)) for _ in base_modes]
        yield float(rng.uniform(0, 1)), u, x, modes, params


@pytest.mark.parametrize("code", [c for c in CODES if registry()[c].aliases])
def test_aliases_equal_what_outputs_returns(code):
    """The compiled model reads an aliased output straight from its state, input or parameter;
    the block's own outputs() must give exactly that value at every probe point."""
    cls = registry()[code]
    names = cls.output_names()
    ins = cls.input_names()
    states = [s.name for s in cls.states]
    checked = 0
    for t, u, x, modes, params in _probe_points(cls):
        try:
            y = call(cls.outputs, cls, t, u, x, modes, params)
        except (ArithmeticError, ValueError, IndexError):
            continue
        checked += 1
        for out, src in cls.aliases.items():
            name, sign = src.lstrip("-"), (-1.0 if src.startswith("-") else 1.0)
            if name in ins:
                expected = u[ins.index(name)]
            elif name in states:
                expected = x[states.index(name)]
            else:
                expected = params[name]
            assert y[names.index(out)] == sign * expected, f"{code}.{out} is not {src}"
    assert checked > 0


@pytest.mark.parametrize("code", [c for c in CODES if registry()[c].state_inputs is not None])
def test_state_inputs_cover_what_derivatives_read(code):
    """Inputs left out of ``state_inputs`` are not computed for the derivatives: perturbing them
    must not change derivatives() (nor zero_crossings())."""
    cls = registry()[code]
    ins = cls.input_names()
    unused = [k for k, n in enumerate(ins) if n not in cls.state_inputs]
    funcs = [f for f in ("derivatives", "zero_crossings") if hasattr(cls, f)]
    checked = 0
    for t, u, x, modes, params in _probe_points(cls):
        for fname in funcs:
            fn = getattr(cls, fname)
            try:
                base = call(fn, cls, t, u, x, modes, params)
            except (ArithmeticError, ValueError, IndexError):
                continue
            for k in unused:
                du = list(u)
                du[k] = u[k] + 0.5 * max(abs(u[k]), 1.0)
                assert call(fn, cls, t, du, x, modes, params) == base, (
                    f"{code}.{fname} depends on {ins[k]!r}, which state_inputs leaves out"
                )
            checked += 1
    assert checked > 0
