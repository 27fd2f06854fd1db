"""The Python source of a Model's functions (``rhs``, ``evaluate``, ``record``, ``zero_crossings``)
from a Diagram's schedule, and the names of its locals.

Scalar parameters are written as literals (``repr`` round-trips floats exactly) and every
intermediate variable is a local, so one derivative evaluation is a straight line of block calls.
The locals are named after their block and variable (``LEGEND``):

* ``<block>_<variable>``: a block output or a scalar state (``piston_x``, ``cap_p``, ``pa_q``),
  ``<block>_<state>_dot`` a derivative; a vector state is passed as its slice ``y[a:b]``;
* where that spelling is not unique (``a_b`` + ``c`` and ``a`` + ``b_c``) or is a Python keyword,
  a builtin or a name the code itself uses (below), every variable of that spelling is written
  ``<block>__<variable>`` (two underscores at the block/variable boundary), with ``_2``, ``_3``
  ... appended while that is taken.  Names are chosen in a fixed order (states, derivatives,
  outputs, parameters), so the same diagram always gives the same code.

The code's own names: ``t``, ``y``, ``out``, ``chk``, ``M`` (the modes); the block functions
``outputs_<block>``, ``derivatives_<block>``, ``zero_crossings_<block>``, their zero-crossing
values ``g_<block>``; ``P_<block>_<param>`` a parameter that is not a float literal (disambiguated
like the locals); ``G_<module>_<name>`` a module constant of an inlined function (``inline.py``);
``float``, ``sum``, ``concat``, ``atleast_1d``, ``isfinite``, ``asarray``, ``_nonfinite``.
"""

from __future__ import annotations

import builtins
import keyword
import math
import re
from collections import Counter
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .inline import expand, template
from .inline_body import Arg, BodyInliner, calls_helpers, source_lines

if TYPE_CHECKING:
    from .flat import Call, FlatModel, StateSlot
    from .model import Model

VarRef = tuple[str, str]

#: how the names are formed, in one line (the header of ``check --emit``)
LEGEND = (
    "<block>_<variable> = an output or a state, <block>_<state>_dot = its derivative; "
    "<block>__<variable> (then _2, _3, ...) where that spelling would collide"
)

#: names the generated functions and the emitted module use themselves (``info.emit_module``
#: adds ``import_module``, ``array``, ``_attr``)
OWN_NAMES = frozenset(
    (
        "t y out chk _ M rhs evaluate record zero_crossings _nonfinite float sum concat "
        "atleast_1d isfinite asarray import_module array _attr np math"
    ).split()
)


@dataclass(frozen=True)
class Names:
    """The identifiers of the generated code, by what they hold."""

    state: dict[VarRef, str]  # scalar states
    derivative: dict[VarRef, str]  # every state
    output: dict[VarRef, str]  # block outputs (and internals)
    param: dict[VarRef, str]  # globals of parameters that are not float literals

    def locals(self) -> set[str]:
        return {*self.state.values(), *self.derivative.values(), *self.output.values()}


def reserved_names(f: FlatModel, inline: bool = True) -> set[str]:
    """Names no local or parameter may take: Python's keywords and builtins, the code's own
    names and the globals written per block (functions, zero crossings, inlined constants)."""
    out = set(keyword.kwlist) | set(keyword.softkwlist) | set(dir(builtins)) | OWN_NAMES
    for bid, cls in f.classes.items():
        out |= {f"{kind}_{bid}" for kind in ("outputs", "derivatives", "zero_crossings", "g")}
        if not inline:
            continue
        for kind in ("outputs", "derivatives"):
            t = template(getattr(cls, kind)) if hasattr(cls, kind) else None
            module = cls.__module__.replace(".", "_")
            out |= {f"G_{module}_{name}" for name, _ in (t.free if t else ())}
    return out


def choose_names(wanted: list[tuple[Any, str, str]], reserved: set[str]) -> dict[Any, str]:
    """``wanted``: ``(key, plain, escaped)`` in a fixed order.  A plain name that only one key
    wants and that is not reserved is taken as it is; every other key gets its escaped name,
    suffixed ``_2``, ``_3``, ... while that is reserved or already given.  The result is one
    distinct, unreserved name per key, the same for the same input."""
    count = Counter(plain for _, plain, _ in wanted)
    names: dict[Any, str] = {}
    for key, plain, _ in wanted:
        if count[plain] == 1 and plain not in reserved:
            names[key] = plain
    taken = set(names.values())
    for key, _, escaped in wanted:
        if key in names:
            continue
        name, n = escaped, 1
        while name in taken or name in reserved:
            n += 1
            name = f"{escaped}_{n}"
        names[key] = name
        taken.add(name)
    return names


def local_names(f: FlatModel, inline: bool = True) -> Names:
    states = f.states
    wanted: list[tuple[Any, str, str]] = []
    for s in states:
        if not s.vector:
            wanted.append((("s", s.block, s.name), f"{s.block}_{s.name}", f"{s.block}__{s.name}"))
    for s in states:
        wanted.append(
            (("d", s.block, s.name), f"{s.block}_{s.name}_dot", f"{s.block}__{s.name}_dot")
        )
    for bid, cls in f.classes.items():
        for o in cls.output_names():
            wanted.append((("v", bid, o), f"{bid}_{o}", f"{bid}__{o}"))
    for bid, cls in f.classes.items():
        for p in cls.params:
            wanted.append((("p", bid, p.name), f"P_{bid}_{p.name}", f"P_{bid}__{p.name}"))
        for g in cls.param_layout:  # a group's named tuple type
            if not isinstance(g, str):
                wanted.append((("p", bid, g.name), f"P_{bid}_{g.name}", f"P_{bid}__{g.name}"))
    chosen = choose_names(wanted, reserved_names(f, inline))
    by_kind: dict[str, dict[VarRef, str]] = {"s": {}, "d": {}, "v": {}, "p": {}}
    for (kind, bid, var), name in chosen.items():
        by_kind[kind][(bid, var)] = name
    return Names(by_kind["s"], by_kind["d"], by_kind["v"], by_kind["p"])


# ---- the emitted module's header and legend (``check --emit``) -------------------------------


def header(model: Model) -> list[str]:
    """The comment lines the emitted module starts with: the diagram, the blockflow version and
    how the names are formed."""
    from . import __version__

    f = model.flat
    return [
        f"# Generated by blockflow {__version__} from diagram {f.name!r} ({f.file}).",
        f"# Names: {LEGEND}.",
    ]


def legend(model: Model) -> list[str]:
    """Comments naming every local: a state (its local, or its slice of ``y`` when it is a
    vector, and its derivative), a block output (its index in ``evaluate``'s ``out``), each
    with the variable and its unit."""
    names: Names = model.names
    states = []
    for s in model.states:
        where = f"y[{s.start}]" if not s.vector else f"y[{s.start}:{s.start + s.size}]"
        states.append(
            (
                names.state.get((s.block, s.name), where),
                where,
                names.derivative[(s.block, s.name)],
                f"{s.block}.{s.name} [{s.unit or '-'}]",
            )
        )
    outputs = [
        (names.output[(bid, var)], f"out[{k}]", f"{bid}.{var} [{unit or '-'}]")
        for k, ((bid, var), unit) in enumerate(zip(model.variables, model.units, strict=True))
    ]
    return [
        "# states",
        *_table(("local", "in y", "derivative", "variable [unit]"), states),
        "# block outputs",
        *_table(("local", "evaluate", "variable [unit]"), outputs),
        "",
        "",
    ]


def _table(head: tuple[str, ...], rows: list[tuple[str, ...]]) -> list[str]:
    """Comment lines of aligned columns (the last one not padded)."""
    widths = [max(len(r[j]) for r in (head, *rows)) for j in range(len(head) - 1)]
    return [
        "#   " + "  ".join(f"{c:<{w}}" for c, w in zip(r, widths, strict=False)) + "  " + r[-1]
        for r in (head, *rows)
    ]


# ---- which block a line computes (errors raised in the generated code) ------------------------

_ASSIGNED = re.compile(r"^    ([\w, ]+?) [-+*/%]?= ")
_REGION = re.compile(r"^    # (\w+): \w+\.\w+$")
_BRANCH = re.compile(r"^    (if |elif |else:)")
_WORD = re.compile(r"\b[A-Za-z_]\w*\b")


def line_owners(source: str, gen: Generator) -> dict[int, str]:
    """Which block each line of the generated source computes (its outputs, derivatives, zero
    crossings ``g_<block>``); a line without one (a continuation, a check) belongs to the last
    block assigned above it in the same function.  The state unpacking belongs to none."""
    names = {local: bid for (bid, _), local in gen.names.output.items()}
    names.update({local: bid for (bid, _), local in gen.names.derivative.items()})
    names.update({f"g_{bid}": bid for bid in gen.f.classes})
    if gen.bodies is not None:
        names.update(gen.bodies.owner)  # the temporaries of inlined bodies
    owners: dict[int, str] = {}
    current = None
    for lineno, line in enumerate(source.splitlines(), start=1):
        if line.startswith("def "):
            current = None
            continue
        m = _ASSIGNED.match(line)
        region = _REGION.match(line)
        if region:  # "    # <block>: CODE.outputs" opens an inlined body
            current = region.group(1) if region.group(1) in gen.f.classes else None
        elif _BRANCH.match(line) and current is not None:
            pass  # an inlined body's if/elif/else belongs to its block
        elif m:
            found = [names[n] for n in _WORD.findall(m.group(1)) if n in names]
            current = found[0] if found else None
        elif line[4:5].strip():  # another statement (a check, out[k] = ..., return)
            current = None
        if current is not None:
            owners[lineno] = current
    return owners


# ---- the generator ----------------------------------------------------------------------------


class Generator:
    """Writes the Python source of the model functions."""

    #: write whole block functions into the code (``inline_body.py``); the compiled backend's
    #: generator keeps calling them (numba compiles and inlines them itself)
    inline_bodies: bool = True

    def __init__(self, flat: FlatModel, inline: bool = True):
        self.f = flat
        self.states = flat.states
        self.mode_index = flat.mode_index()
        # no builtins in the generated code, but __import__: numpy's C methods (ndarray.sum)
        # import their Python helpers lazily at the first call, through the caller's builtins
        self.namespace: dict[str, Any] = {
            "__builtins__": {"__import__": builtins.__import__, "sum": builtins.sum}
        }
        self.names = local_names(flat, inline)
        self.local = self.names.output
        self.scalar_states = all(not s.vector for s in flat.states)
        self.inline = inline
        self.bodies: BodyInliner | None = None
        if inline and self.inline_bodies:
            taken = reserved_names(flat, inline) | self.names.locals()
            self.bodies = BodyInliner(self.namespace, taken | set(self.names.param.values()))

    def check_names(self) -> None:
        """No local may shadow a global of the generated code (that would read the wrong
        value, or fail as unbound): ``reserved_names`` covers every global the generator
        writes; a new kind of global that it misses fails here, not in a run."""
        clash = self.names.locals() & set(self.namespace)
        if clash:
            raise RuntimeError(f"generated locals shadow globals: {sorted(clash)}")

    def _fn(self, bid: str, kind: str) -> str:
        name = f"{kind}_{bid}"
        self.namespace[name] = getattr(self.f.classes[bid], kind)
        return name

    def _param(self, bid: str, pname: str) -> str:
        value = self.f.params[bid][pname]
        if isinstance(value, float):
            return repr(value) if math.isfinite(value) else f"float({repr(str(value))})"
        name = self.names.param[(bid, pname)]
        self.namespace[name] = value
        self.namespace["float"] = float
        return name

    def _state(self, s: StateSlot) -> str:
        """The expression of a state in a block call: its local, or a vector's slice of y."""
        return (
            self.names.state[(s.block, s.name)]
            if not s.vector
            else f"y[{s.start}:{s.start + s.size}]"
        )

    def _state_args(self, bid: str) -> list[str]:
        return [self._state(s) for s in self.states if s.block == bid]

    def _args(self, bid: str, computed: set[VarRef]) -> str:
        return ", ".join(self._arg_list(bid, computed))

    def _inlined(
        self, bid: str, kind: str, targets: list[tuple[int, str]], computed: set[VarRef]
    ) -> list[str] | None:
        """Lines assigning the chosen returned values of a block function, inlined (see
        ``inline.py``), or None when the function has to be called."""
        cls = self.f.classes[bid]
        fn = getattr(cls, kind)
        t = template(fn) if self.inline else None
        if t is None or (self.bodies is not None and calls_helpers(t)):
            # several statements (or helpers to write out): the whole body, with the run's
            # constant tests folded
            if self.bodies is None:
                return None
            stmts = self.bodies.block_call(fn, self._arg_values(bid, computed), targets, bid)
            if stmts is None:
                return None
            return [f"    # {bid}: {cls.code}.{kind}", *source_lines(stmts)]
        args = self._arg_list(bid, computed)
        return [
            f"    {name} = {expand(t, k, args, self.namespace, cls.__module__)}"
            for k, name in targets
        ]

    def _arg_list(self, bid: str, computed: set[VarRef]) -> list[str]:
        cls = self.f.classes[bid]
        args = ["t"] + [self._input(inp, computed) for inp in self.f.block_inputs(bid)]
        args += self._state_args(bid)
        args += [f"M[{self.mode_index[(bid, m.name)]}]" for m in cls.modes]
        for x in cls.param_layout:
            if isinstance(x, str):
                args.append(self._param(bid, x))
                continue
            # a group: its named tuple built from the members (literals, or M slots compiled)
            name = self.names.param[(bid, x.name)]
            self.namespace[name] = cls.group_type(x.name)
            args.append(f"{name}({', '.join(self._param(bid, p.name) for p in x.params)})")
        return args

    def _arg_values(self, bid: str, computed: set[VarRef]) -> list[Arg]:
        """``_arg_list`` with the value of every parameter, which the inliner folds."""
        texts = self._arg_list(bid, computed)
        values = self.f.param_values(bid)
        n = len(texts) - len(values)
        return [Arg(x) for x in texts[:n]] + [
            Arg(x, v) for x, v in zip(texts[n:], values, strict=True)
        ]

    def _input(self, inp, computed: set[VarRef]) -> str:
        """An input's expression: the sum of its drivers computed so far, else its default."""
        drv = [p for p in inp.drivers if p in computed]
        return _sum_expr([self.local[p] for p in drv]) if drv else repr(inp.default)

    def _alias(self, call: Call, computed: set[VarRef]) -> str:
        (out,) = call.outputs
        cls = self.f.classes[call.block]
        src = cls.aliases[out]
        name = src.lstrip("-")
        sign = "-" if src.startswith("-") else ""
        slot = next((s for s in self.states if s.block == call.block and s.name == name), None)
        if slot is not None:
            expr = self._state(slot)
        elif cls.param(name) is not None:
            expr = self._param(call.block, name)
        else:
            expr = self._input(self.f.inputs[(call.block, name)], computed)
        return (
            f"    {self.local[(call.block, out)]} = {sign}({expr})"
            if sign
            else (f"    {self.local[(call.block, out)]} = {expr}")
        )

    def _calls(self, calls: list[Call]) -> tuple[list[str], set[VarRef]]:
        lines: list[str] = []
        computed: set[VarRef] = set()
        for call in calls:
            if call.alias:
                lines.append(self._alias(call, computed))
                computed.add((call.block, call.outputs[0]))
                continue
            cls = self.f.classes[call.block]
            names = cls.output_names()
            inlined = self._inlined(
                call.block,
                "outputs",
                [(names.index(o), self.local[(call.block, o)]) for o in call.outputs],
                computed,
            )
            if inlined is not None:
                lines += inlined
                computed |= {(call.block, o) for o in call.outputs}
                continue
            targets = [
                self.local[(call.block, o)] if o in call.outputs else "_"
                for o in cls.output_names()
            ]
            lhs = ", ".join(targets) + ("," if len(targets) == 1 else "")
            lines.append(
                f"    {lhs} = {self._fn(call.block, 'outputs')}({self._args(call.block, computed)})"
            )
            computed |= {(call.block, o) for o in call.outputs}
        return lines, computed

    def _scalar_locals(self) -> str:
        """``a, b, c`` (``a,`` for one): the scalar states' locals in state order."""
        names = [self.names.state[(s.block, s.name)] for s in self.states]
        return ", ".join(names) + ("," if len(names) == 1 else "")

    def _unpack_states(self) -> list[str]:
        if not self.states:
            return []
        if self.scalar_states:
            return [f"    {self._scalar_locals()} = y.tolist()"]
        return [f"    {self._state(s)} = float(y[{s.start}])" for s in self.states if not s.vector]

    def _derivatives(self, bid: str) -> list[tuple[StateSlot, str]]:
        return [
            (s, self.names.derivative[(s.block, s.name)]) for s in self.states if s.block == bid
        ]

    def _derivative_calls(
        self, computed: set[VarRef]
    ) -> tuple[list[str], list[tuple[StateSlot, str]]]:
        """The lines computing every block's derivatives (inlined or called), and each state
        with the local holding its derivative, in state order."""
        lines: list[str] = []
        ders: list[tuple[StateSlot, str]] = []
        for bid, cls in self.f.classes.items():
            if not cls.states:
                continue
            mine = self._derivatives(bid)
            outs = [name for _, name in mine]
            inlined = self._inlined(bid, "derivatives", list(enumerate(outs)), computed)
            if inlined is not None:
                lines += inlined
            else:
                lines.append(
                    f"    {', '.join(outs)}{',' if len(outs) == 1 else ''} = "
                    f"{self._fn(bid, 'derivatives')}({self._args(bid, computed)})"
                )
            ders += mine
        return lines, ders

    def rhs(self, calls: list[Call]) -> str:
        self.namespace["float"] = float
        lines = ["def rhs(t, y):"] + self._unpack_states()
        body, computed = self._calls(calls)
        lines += body
        calls_lines, ders = self._derivative_calls(computed)
        lines += calls_lines
        if not ders:
            lines.append("    return []")
            return "\n".join(lines)
        if self.scalar_states:
            lines.append(f"    chk = {_sum_expr([name for _, name in ders])}")
            lines.append("    if chk - chk != 0.0:")
            lines.append("        _nonfinite(t, y)")
            lines.append(f"    return [{', '.join(name for _, name in ders)}]")
        else:
            self.namespace["concat"] = np.concatenate
            self.namespace["atleast_1d"] = np.atleast_1d
            self.namespace["isfinite"] = np.isfinite
            parts = ", ".join(f"atleast_1d({name})" for _, name in ders)
            lines.append(f"    out = concat(({parts},))")
            lines.append("    if not isfinite(out).all():")
            lines.append("        _nonfinite(t, y)")
            lines.append("    return out")
        return "\n".join(lines)

    def evaluate(self, calls: list[Call], variables: list[VarRef], name: str = "evaluate") -> str:
        lines = [f"def {name}(t, y, out):"] + self._unpack_states()
        body, _ = self._calls(calls)
        lines += body
        for k, v in enumerate(variables):
            lines.append(f"    out[{k}] = {self.local[v]}")
        return "\n".join(lines)

    def record(self, calls: list[Call], variables: list[VarRef]) -> str:
        """``record(t, row) -> tuple``: the kept outputs at one sample; ``row`` is the state
        as a list of floats (the recorder converts a whole segment at once)."""
        if self.scalar_states and self.states:
            lines = ["def record(t, y):", f"    {self._scalar_locals()} = y"]
        else:
            lines = ["def record(t, y):"] + [
                f"    {self._state(s)} = y[{s.start}]" for s in self.states if not s.vector
            ]
            self.namespace["asarray"] = np.asarray
            lines.insert(1, "    y = asarray(y)")
        body, _ = self._calls(calls)
        lines += body
        values = ", ".join(self.local[v] for v in variables)
        lines.append(f"    return ({values}{',' if len(variables) == 1 else ''})")
        return "\n".join(lines)

    def zero_crossings(self, calls: list[Call], active: dict[str, list[int]]) -> str:
        lines = ["def zero_crossings(t, y):"] + self._unpack_states()
        body, computed = self._calls(calls)
        lines += body
        parts = []
        for bid in self.f.classes:
            if active.get(bid):
                g = f"g_{bid}"
                lines.append(
                    f"    {g} = {self._fn(bid, 'zero_crossings')}({self._args(bid, computed)})"
                )
                parts += [f"{g}[{k}]" for k in active[bid]]
        lines.append(f"    return ({', '.join(parts)},)")
        return "\n".join(lines)


#: longest ``a + b + ...`` written out: the compiler recurses once per ``+``, and a sum over
#: thousands of states or drivers would exceed its recursion limit
MAX_PLAIN_SUM = 100


def _sum_expr(terms: list[str]) -> str:
    """Python source for the sum of ``terms``: written out when short (the hot path of small
    models, exactly left to right), a ``sum`` over a flat tuple when long."""
    if len(terms) <= MAX_PLAIN_SUM:
        return " + ".join(terms)
    return f"sum(({', '.join(terms)},))"
