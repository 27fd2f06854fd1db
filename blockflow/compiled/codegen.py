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

    def __init__(self, flat: Any, inline: bool = True):
        super().__init__(flat, inline)
        self.n_modes = len(flat.modes)
        #: (block, parameter) -> its slot in M
        self.param_slot: dict[VarRef, int] = {}
        self.param_keys: list[VarRef] = []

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

    @property
    def table_offset(self) -> int:
        """Where the time-event table starts in ``M`` (after the modes and parameters)."""
        return self.n_modes + len(self.param_keys)

    def _unpack_states(self) -> list[str]:
        return [f"    {self._state(s)} = y[{s.start}]" for s in self.states if not s.vector]

    # ---- the four functions --------------------------------------------------------------

    def rhs(self, calls: list[Call]) -> str:
        lines = ["def rhs(t, y, M, dydt):"] + self._unpack_states()
        body, computed = self._calls(calls)
        lines += body
        calls_lines, ders = self._derivative_calls(computed)
        lines += calls_lines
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
