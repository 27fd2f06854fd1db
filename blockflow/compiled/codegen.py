"""The model's functions as a numba module: the same schedule and block calls as the Python
backend's code (``blockflow.codegen``), in the form the compiled integrator calls.

Four functions with fixed signatures (``rosenbrock.RHS_T`` ...), all of them taking the model's
*data vector* ``M``:

* ``rhs(t, y, M, dydt)`` fills the derivatives;
* ``rec(t, y, M, row)`` fills one row of the recorded outputs;
* ``zc(t, y, M, g)`` fills the zero-crossing values;
* ``evt(t, kind, index, y, M)`` applies an event in place: ``kind 0`` the time event of row
  ``index`` of the event table, ``kind 1`` the state event of zero-crossing function ``index``.

``M`` holds, in this order, the modes (the events change them), every scalar parameter, and the
time-event table.  Parameters are data, not literals, so one compiled module serves every
parameter set of a diagram's structure: a sweep compiles once.  Time events belong to sources
(blocks without inputs or states), so their effect is known before the run: each table row is
the block's number followed by the modes the event sets (``event_table``).  A block whose time
events would need the state at the event is refused here, with its name.

Non-scalar parameters (tables, programs) stay literals of the module, as in ``check --emit``.

A model with a chain (``blockflow.chain``: summed inputs taken as variables for its Jacobian)
gets slots in ``M`` right after the modes, registered as parameters of the block ``""``: a flag,
one per input ``u_k``, one per driver ``v_d`` (``chain_slots``).  ``rhs`` reads each such input
as ``M[u_k]`` when the flag is ``chain_jac.HOLD`` (else it sums as always) and writes every
driver's value into ``M`` when the flag is not 0; the integrator's Jacobian sets the flag
(``blockflow.compiled.chain_jac``).  The other functions never read the slots.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from ..codegen import Generator
from ..errors import BlockflowError

if TYPE_CHECKING:  # a model module imports this one: it must not load the diagram's modules
    from ..graph import Call

VarRef = tuple[str, str]

#: numba signatures of the four functions (as strings: this module imports no numba)
SIGNATURES = {
    "rhs": "void(float64, float64[::1], float64[::1], float64[::1])",
    "rec": "void(float64, float64[::1], float64[::1], float64[::1])",
    "zc": "void(float64, float64[::1], float64[::1], float64[::1])",
    "evt": "void(float64, int64, int64, float64[::1], float64[::1])",
}


class NotCompilable(BlockflowError):
    """The model cannot run on the compiled backend; the message names the block and why."""


class NumbaGenerator(Generator):
    """``Generator`` writing numba-compilable functions over the data vector ``M``."""

    #: block functions are called (numba inlines them); parameters are data, never folded
    inline_bodies = False

    def __init__(self, flat: Any, inline: bool = True, chain: Any = None):
        super().__init__(flat, inline)
        self.n_modes = len(flat.modes)
        #: (block, parameter) -> its slot in M
        self.param_slot: dict[VarRef, int] = {}
        self.param_keys: list[VarRef] = []
        self.chain = chain
        self.split = {u: k for k, u in enumerate(chain.inputs)} if chain is not None else {}
        #: (flag, first u, first v) slots in M, once rhs is written with a chain
        self.chain_slots: tuple[int, int, int] | None = None
        self._holding = False  # writing rhs: the chain's inputs may be held

    # ---- values --------------------------------------------------------------------------

    def _param(self, bid: str, pname: str) -> str:
        value = self.f.params[bid][pname]
        if isinstance(value, float):
            key = (bid, pname)
            if key not in self.param_slot:
                self.param_slot[key] = self.n_modes + len(self.param_keys)
                self.param_keys.append(key)
            return f"M[{self.param_slot[key]}]"
        return super()._param(bid, pname)

    def _chain_slot(self, name: str) -> int:
        key = ("", name)  # no block has an empty id
        self.param_slot[key] = self.n_modes + len(self.param_keys)
        self.param_keys.append(key)
        return self.param_slot[key]

    def _input(self, inp, computed: set[VarRef]) -> str:
        plain = super()._input(inp, computed)
        k = self.split.get((inp.block, inp.name))
        if not self._holding or k is None or not all(d in computed for d in inp.drivers):
            return plain
        flag, u0, _ = self.chain_slots
        return f"(M[{u0 + k}] if M[{flag}] == 1.0 else ({plain}))"

    @property
    def table_offset(self) -> int:
        """Where the time-event table starts in ``M`` (after the modes and parameters)."""
        return self.n_modes + len(self.param_keys)

    def _unpack_states(self) -> list[str]:
        return [f"    {self._state(s)} = y[{s.start}]" for s in self.states if not s.vector]

    # ---- the four functions --------------------------------------------------------------

    def rhs(self, calls: list[Call]) -> str:
        if self.chain is not None and self.chain_slots is None:
            flag = self._chain_slot("chain flag")
            us = [self._chain_slot(f"chain u{k}") for k in range(len(self.chain.inputs))]
            vs = [self._chain_slot(f"chain v{d}") for d in range(len(self.chain.drivers))]
            self.chain_slots = (flag, us[0], vs[0])
        lines = ["def rhs(t, y, M, dydt):"] + self._unpack_states()
        self._holding = self.chain is not None
        try:
            body, computed = self._calls(calls)
            lines += body
            calls_lines, ders = self._derivative_calls(computed)
        finally:
            self._holding = False
        lines += calls_lines
        if self.chain_slots is not None:
            flag, _, v0 = self.chain_slots
            lines.append(f"    if M[{flag}] != 0.0:")
            lines += [
                f"        M[{v0 + d}] = {self.local[p]}" for d, p in enumerate(self.chain.drivers)
            ]
        for s, name in ders:
            target = f"dydt[{s.start}]" if not s.vector else f"dydt[{s.start}:{s.start + s.size}]"
            lines.append(f"    {target} = {name}")
        if len(lines) == 1:
            lines.append("    return")
        return "\n".join(lines)

    def record(self, calls: list[Call], variables: list[VarRef]) -> str:
        lines = ["def rec(t, y, M, row):"] + self._unpack_states()
        body, _ = self._calls(calls)
        lines += body
        lines += [f"    row[{k}] = {self.local[v]}" for k, v in enumerate(variables)]
        if len(lines) == 1:
            lines.append("    return")
        return "\n".join(lines)

    def zero_crossings(self, calls: list[Call], active: dict[str, list[int]]) -> str:
        lines = ["def zc(t, y, M, g):"] + self._unpack_states()
        body, computed = self._calls(calls)
        j = 0
        tail: list[str] = []
        for bid in self.f.classes:
            if active.get(bid):
                gname = f"g_{bid}"
                tail.append(
                    f"    {gname} = {self._fn(bid, 'zero_crossings')}({self._args(bid, computed)})"
                )
                for k in active[bid]:
                    tail.append(f"    g[{j}] = {gname}[{k}]")
                    j += 1
        if not j:
            return "def zc(t, y, M, g):\n    return"
        return "\n".join(lines + body + tail)

    def events(
        self,
        calls: list[Call],
        owners: list[tuple[str, int, int]],
        table_blocks: list[str],
        table_width: int,
    ) -> str:
        """``evt``: time events copy their table row into the block's modes; state events
        call the block's ``at_event`` with its inputs, states, modes and parameters (every
        output computed first, as the Python backend's ``apply_event`` does) and write back
        the states and modes it returns."""
        lines = ["def evt(t, kind, index, y, M):"]
        lines.append("    if kind == 0:")
        if table_blocks:
            off = self.table_offset
            lines.append(f"        base = {off} + index * {table_width + 1}")
            lines.append("        b = int(M[base])")
            for n, bid in enumerate(table_blocks):
                slots = [self.mode_index[(bid, m.name)] for m in self.f.classes[bid].modes]
                lines.append(f"        {'if' if n == 0 else 'elif'} b == {n}:")
                lines += [f"            M[{s}] = M[base + {k + 1}]" for k, s in enumerate(slots)]
        lines.append("        return")
        if not owners:
            return "\n".join(lines)
        lines += self._unpack_states()
        body, computed = self._calls(calls)
        lines += body
        for j, (bid, local, _) in enumerate(owners):
            cls = self.f.classes[bid]
            lines.append(f"    if index == {j}:")
            fn = self._fn(bid, "at_event")
            args = self._arg_list(bid, computed)
            lines.append(f"        new = {fn}({args[0]}, {local}, {', '.join(args[1:])})")
            k = 0
            for s in self.states:
                if s.block != bid:
                    continue
                target = f"y[{s.start}]" if not s.vector else f"y[{s.start}:{s.start + s.size}]"
                lines.append(f"        {target} = new[{k}]")
                k += 1
            for m in cls.modes:
                lines.append(f"        M[{self.mode_index[(bid, m.name)]}] = new[{k}]")
                k += 1
            lines.append("        return")
        return "\n".join(lines)


__all__ = ["SIGNATURES", "NotCompilable", "NumbaGenerator"]
