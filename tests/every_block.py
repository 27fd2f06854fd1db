"""Generated minimal diagrams: every registered block, each port closed automatically.

For a block under test (id ``ut``, default parameters) every port that must be connected gets a
*closer*: a registered block whose port carries the same variables with the opposite causality
(``In`` where the port has ``Out`` and back).  Closers are found from the declarations alone, so
a new block is covered without editing anything here:

* a candidate closer has one port that fits and no other port that needs something, except
  signal inputs (which get a signal source in turn);
* ``free`` closing takes the candidate that needs the least (no other input ports, then the
  fewest states, events and parameters): today a zero-force end (F000), a fixed end (V001,
  W000), a zero-torque end (RSENANG), a constant pressure (PS000), a pressure sensor that takes
  no flow (PT000), a CONS00;
* ``driven`` closing prefers a candidate with one signal input (today FORC, VELC02, TORQC,
  PS001; W000 and PT000 where the library has no driven one) and drives it, and every signal
  input, with a STEP0 at the scenario's step time.

Optional ports are left free.  ``python tests/every_block.py`` prints the outcome table (block x
solver for every scenario); the tests are in ``test_every_block.py``.
"""

from __future__ import annotations

import dataclasses
import re
import sys
from collections import Counter
from pathlib import Path

import yaml

from blockflow.block import Block, In, Port
from blockflow.diagram import load_diagram
from blockflow.domains import DOMAINS
from blockflow.errors import BlockflowError, SimulationError
from blockflow.experiment import SOLVERS
from blockflow.model import compile_diagram
from blockflow.registry import registry
from blockflow.solve import simulate


def library_codes() -> list[str]:
    """Every registered block but the test-only ones (``ZZT*``)."""
    return [c for c in registry() if not c.startswith("ZZT")]


# ---- causality ---------------------------------------------------------------------------------


def needs_something(port: Port) -> bool:
    return any(isinstance(v, In) for v in port.variables.values())


def fits(a: Port, b: Port) -> bool:
    """Can ``a`` and ``b`` be joined: same domain, every variable produced by exactly one side
    (an optional variable may be missing on one side when either port is multi-connection)."""
    if a.domain != b.domain:
        return False
    for role in DOMAINS[a.domain].roles:
        va, vb = a.variables.get(role.name), b.variables.get(role.name)
        if va is None and vb is None:
            continue
        if va is None or vb is None:
            if role.optional and (a.multi or b.multi):
                continue
            return False
        if type(va) is type(vb):
            return False
    return True


def _has_required_param(cls: type[Block]) -> bool:
    return any(p.default is None for p in cls.params)


def _other_needs(cls: type[Block], port: Port) -> list[Port] | None:
    """The other ports of a closer that must be connected: None when one of them needs more
    than a signal value."""
    out = []
    for p in cls.ports:
        if p is port or p.optional or not needs_something(p):
            continue
        if p.domain != "signal":
            return None
        out.append(p)
    return out


@dataclasses.dataclass(frozen=True)
class Closer:
    code: str
    port: str  # the closer's port that joins the block under test
    signal_inputs: tuple[str, ...]  # its other ports, each to be driven by a signal source


def closer_for(port: Port, driven: bool) -> Closer | None:
    """The closer for ``port`` (see the module docstring), or None when the library has none.
    A driven signal input takes the STEP0 directly."""
    if driven and port.domain == "signal":
        return Closer(signal_source(True), "out", ())
    ranked = []
    for code in library_codes():
        cls = registry()[code]
        if _has_required_param(cls):
            continue
        for cp in cls.ports:
            if not fits(port, cp):
                continue
            others = _other_needs(cls, cp)
            if others is None:
                continue
            n_sig = len(others)
            cost = (
                (0 if n_sig == 1 else 1, n_sig) if driven else (n_sig,),
                len(cls.states) + len(cls.modes),
                len(cls.events) + hasattr(cls, "time_events"),
                len(cls.params),
                code,
                cp.number,
            )
            ranked.append((cost, Closer(code, cp.name, tuple(p.name for p in others))))
    ranked.sort(key=lambda r: r[0])
    return ranked[0][1] if ranked else None


def signal_source(driven: bool) -> str:
    """The signal source type: a CONS00 when free, a STEP0 when driven (by declaration: the
    first single-output signal source with a time event and a ``t0`` parameter)."""
    return "STEP0" if driven else "CONS00"


# ---- scenarios ---------------------------------------------------------------------------------

T_END = 0.01


@dataclasses.dataclass(frozen=True)
class Scenario:
    name: str
    driven: bool
    t_step: float | None  # STEP0 time (None: no step)
    print_interval: float
    what: str
    t_start: float = 0.0


SCENARIOS = (
    Scenario("free", False, None, 1e-3, "free/fixed ends and constants, 1 ms samples"),
    Scenario("step_at_0", True, 0.0, 1e-3, "driven by STEP0s at t = 0"),
    Scenario("step_between", True, 4.5e-3, 1e-3, "STEP0 at 4.5 ms, between two samples"),
    Scenario("step_at_end", True, T_END, 1e-3, "STEP0 exactly at t_end"),
    Scenario("long_print", True, 2.5e-3, 1.0, "print interval 1 s > the 10 ms run"),
    Scenario("late_start", True, 1e-3, 1e-3, "t_start 2.5 ms, the STEP0 before it", 2.5e-3),
)


def _required_value(p, base: Path):
    if p.kind == "table":
        (base / f"{p.name}.csv").write_text("x,y\n0,0\n1,1\n", encoding="utf-8")
        return f"{p.name}.csv"
    if p.kind == "expression":
        return "u"
    if p.kind == "vector":
        return [1.0]
    if p.kind == "choice":
        return p.choices[0]
    lo = p.gt if p.gt is not None else p.ge
    hi = p.lt if p.lt is not None else p.le
    if lo is not None and hi is not None:
        return 0.5 * (lo + hi)
    return lo + 1.0 if lo is not None else (hi - 1.0 if hi is not None else 1.0)


def diagram_text(code: str, scenario: Scenario, solver: str, base: Path) -> str:
    """The minimal diagram of ``code`` in ``scenario`` (table files are written to ``base``)."""
    cls = registry()[code]
    blocks: dict = {"ut": {"type": code}}
    req = {p.name: _required_value(p, base) for p in cls.params if p.default is None}
    if req:
        blocks["ut"]["params"] = req
    connections: list[str] = []
    src_type = signal_source(scenario.driven)

    def source(bid: str) -> dict:
        if src_type == "STEP0":
            return {"type": "STEP0", "params": {"t0": scenario.t_step}}
        return {"type": src_type}

    for port in cls.ports:
        if port.optional or not needs_something(port):
            continue
        closer = closer_for(port, scenario.driven)
        if closer is None:
            raise LookupError(f"{code}.{port.name}: no library block closes this port")
        cid = f"c_{port.name}"
        if closer.code == src_type and scenario.driven:
            blocks[cid] = source(cid)
        else:
            blocks[cid] = {"type": closer.code}
        connections.append(f"{cid}.{closer.port} -> ut.{port.name}")
        for sp in closer.signal_inputs:
            sid = f"s_{port.name}_{sp}"
            blocks[sid] = source(sid)
            connections.append(f"{sid}.out -> {cid}.{sp}")
    if scenario.t_step is not None and not any(
        b["type"] == "STEP0" for bid, b in blocks.items() if bid != "ut"
    ):
        blocks["clock"] = source("clock")  # a time event even when nothing takes a signal
    doc = {
        "blockflow": 1,
        "name": f"every_{code}_{scenario.name}",
        "blocks": blocks,
        "connections": connections,
        "experiment": {
            "t_start": scenario.t_start,
            "t_end": T_END,
            "print_interval": scenario.print_interval,
            "solver": solver,
            "rtol": 1e-6,
        },
    }
    return yaml.safe_dump(doc, sort_keys=False)


# ---- running -----------------------------------------------------------------------------------


@dataclasses.dataclass
class Outcome:
    code: str
    scenario: str
    solver: str
    status: str  # "ran" | "refused"
    reason: str = ""
    message: str = ""
    error: BaseException | None = None
    trace: object = None
    path: Path | None = None


def reason_of(message: str) -> str:
    """A refusal message without its numbers and names: groups alike refusals."""
    first = message.splitlines()[0]
    first = re.sub(r"^.*?\.yaml:\s*", "", first)
    first = re.sub(r"'[^']*'", "'_'", first)
    first = re.sub(r"-?\d+(\.\d+)?(e[-+]?\d+)?", "#", first)
    first = re.sub(r"\[[^\]]*\]", "[...]", first)
    return first[:120]


def run_case(
    code: str, scenario: Scenario, solver: str, base: Path, backend: str | None = None
) -> Outcome:
    """Build, compile and run one case (on ``backend``, else the run's default).  A
    ``BlockflowError`` is a refusal; anything else propagates (the test fails on it with its
    traceback)."""
    base.mkdir(parents=True, exist_ok=True)
    path = base / f"{code}_{scenario.name}_{solver}.yaml"
    path.write_text(diagram_text(code, scenario, solver, base), encoding="utf-8")
    try:
        trace = simulate(compile_diagram(load_diagram(path)), backend=backend)
    except BlockflowError as exc:
        msg = str(exc)
        return Outcome(code, scenario.name, solver, "refused", reason_of(msg), msg, exc, path=path)
    return Outcome(code, scenario.name, solver, "ran", trace=trace, path=path)


def located_problems(outcome: Outcome, path_name: str, block_ids: list[str]) -> list[str]:
    """What a refusal's message lacks: the diagram file, a block of the diagram, and (for a
    run that failed) the time."""
    msg = outcome.message
    out = []
    if path_name not in msg:
        out.append("does not name the diagram file")
    if not any(re.search(rf"\b{re.escape(b)}\b", msg) for b in block_ids):
        out.append("names no block of the diagram")
    if isinstance(outcome.error, SimulationError) and "t = " not in msg:
        out.append("does not give the time")
    return out


def table(outcomes: list[Outcome]) -> str:
    lines = []
    for sc in SCENARIOS:
        rows = [o for o in outcomes if o.scenario == sc.name]
        if not rows:
            continue
        lines.append(f"\n## {sc.name}: {sc.what}\n")
        lines.append("| block | " + " | ".join(SOLVERS) + " |")
        lines.append("|---|" + "---|" * len(SOLVERS))
        for code in dict.fromkeys(o.code for o in rows):
            cells = {
                o.solver: ("ran" if o.status == "ran" else "REFUSED")
                for o in rows
                if o.code == code
            }
            lines.append(f"| {code} | " + " | ".join(cells.get(s, "") for s in SOLVERS) + " |")
    counts = Counter((o.scenario, o.status) for o in outcomes)
    lines.append("\n## counts\n")
    for sc in SCENARIOS:
        lines.append(
            f"- {sc.name}: ran {counts[(sc.name, 'ran')]}, refused {counts[(sc.name, 'refused')]}"
        )
    reasons = Counter(o.reason for o in outcomes if o.status == "refused")
    if reasons:
        lines.append("\n## refusals by reason\n")
        for r, n in reasons.most_common():
            lines.append(f"- {n} x {r}")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    import tempfile
    import time

    codes = argv or library_codes()
    outcomes = []
    wall = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        for code in codes:
            for sc in SCENARIOS:
                for solver in SOLVERS:
                    outcomes.append(run_case(code, sc, solver, Path(tmp) / code))
    print(table(outcomes))
    print(f"\n{len(outcomes)} runs in {time.perf_counter() - wall:.1f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
