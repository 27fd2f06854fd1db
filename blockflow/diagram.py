"""A diagram file becomes a validated ``Diagram``: globals, block instances, connections,
experiment, kept outputs.  Every problem is collected before one ``DiagramError`` is raised."""

from __future__ import annotations

import math
import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pint

from .block import Block
from .errors import BlockflowError, Location, ProblemList, suggest
from .loader import Node, load_file, load_yaml
from .params import block_params, follows_failed, resolve_fluid, resolve_globals
from .registry import registry
from .units import UnitProblem, parse_si

FORMAT_VERSIONS = (1,)
TOP_KEYS = (
    "blockflow",
    "name",
    "description",
    "parameters",
    "fluid",
    "blocks",
    "connections",
    "experiment",
    "outputs",
    "views",
    "sweep",
)
SOLVERS = ("lsoda", "bdf", "radau", "rk45", "dop853", "euler", "rk4")
EXPERIMENT_KEYS = (
    "t_start",
    "t_end",
    "print_interval",
    "solver",
    "rtol",
    "atol",
    "max_step",
    "step",
    "cautious",
)
_CONNECTION = re.compile(
    r"^\s*([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z0-9_]+)\s*->\s*([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z0-9_]+)\s*$"
)
_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
MAX_BLOCKS = 10_000
MAX_SAMPLES = 10**8  # (t_end - t_start) / print_interval
MAX_STEPS = 10**10  # (t_end - t_start) / step or max_step
MAX_NAME_CHARS = 200
TRUE_WORDS = ("true", "yes", "on")
FALSE_WORDS = ("false", "no", "off")


@dataclass
class Instance:
    id: str
    cls: type[Block]
    params: dict[str, Any]
    loc: Location
    #: where each parameter given in the file was written
    param_locs: dict[str, Location] = field(default_factory=dict)


@dataclass
class Connection:
    a: tuple[str, str]  # (block id, port reference as written)
    b: tuple[str, str]
    loc: Location
    text: str


@dataclass
class Experiment:
    t_end: float
    print_interval: float
    t_start: float = 0.0
    solver: str = "lsoda"
    rtol: float = 1e-6
    atol: float | dict[str, float] | None = None
    max_step: float = math.inf
    step: float | None = None  # fixed-step solvers


@dataclass
class Diagram:
    name: str
    description: str
    file: str
    globals: dict[str, float | str]  # SI values; words for choice parameters
    instances: dict[str, Instance]
    connections: list[Connection]
    experiment: Experiment
    outputs: list[tuple[str, Location]] | None
    views: Node | None = None
    sweep: Node | None = None
    source: dict[str, Any] = field(default_factory=dict)
    global_quantities: dict[str, pint.Quantity] = field(default_factory=dict)
    #: block input -> the outputs driving it (filled by wiring.check_wiring)
    drivers: dict[tuple[str, str], list[tuple[str, str]]] = field(default_factory=dict)


def load_diagram(path: str | Path, overrides: dict[str, str] | None = None) -> Diagram:
    """Read and validate a diagram file.  ``overrides`` maps globals, ``block.param`` or
    ``experiment.key`` to replacement values (the CLI's ``--set``)."""
    return diagram_from_node(load_file(path), str(path), overrides or {})


def diagram_from_text(
    text: str, file: str = "<string>", overrides: dict[str, str] | None = None
) -> Diagram:
    return diagram_from_node(load_yaml(text, file), file, overrides or {})


def diagram_from_node(root: Node, file: str, overrides: dict[str, str]) -> Diagram:
    from .wiring import check_wiring

    problems = ProblemList()
    if not root.is_map:
        problems.add(
            "diagram.not-mapping",
            file,
            "a diagram is a YAML mapping",
            location=root.loc,
            expected="keys blockflow, name, blocks, connections, experiment",
            got=type(root.value).__name__,
        )
        problems.raise_if_any()
    top = root.value
    for key in top:
        if key not in TOP_KEYS:
            problems.add(
                "diagram.unknown-key",
                f"key {key!r}",
                "not a diagram section",
                location=root.key_locs[key],
                expected=", ".join(TOP_KEYS),
                got=key,
                hint=suggest(key, TOP_KEYS),
            )
    version = top.get("blockflow")
    if version is None:
        problems.add(
            "diagram.no-version",
            file,
            "format version missing",
            location=root.loc,
            expected="'blockflow: 1' as the first line",
            got="nothing",
        )
    elif isinstance(version.value, bool) or version.value not in FORMAT_VERSIONS:
        problems.add(
            "diagram.bad-version",
            "blockflow",
            "unknown format version",
            location=version.loc,
            expected=" or ".join(map(str, FORMAT_VERSIONS)),
            got=repr(version.value),
        )
        problems.raise_if_any()

    global_overrides = {k: v for k, v in overrides.items() if "." not in k}
    block_overrides = {k: v for k, v in overrides.items() if "." in k}
    gq = resolve_globals(top.get("parameters"), global_overrides, problems)
    fluid = resolve_fluid(top.get("fluid"), gq, problems)
    instances = _instances(
        top.get("blocks"), gq, fluid, block_overrides, problems, root.loc, Path(file).parent
    )
    connections = _connections(top.get("connections"), problems)
    experiment = _experiment(top.get("experiment"), gq, block_overrides, problems, root.loc)
    outputs = _outputs(top.get("outputs"), problems)
    diagram = Diagram(
        name=_text(top.get("name"), "name", problems) or Path(file).stem,
        description=_text(top.get("description"), "description", problems) or "",
        file=file,
        globals={
            k: q if isinstance(q, str) else float(q.to_base_units().magnitude)
            for k, q in gq.items()
        },
        instances=instances,
        connections=connections,
        experiment=experiment,
        outputs=outputs,
        views=top.get("views"),
        sweep=top.get("sweep"),
        source=root.plain(),
        global_quantities=gq,
    )
    for key in block_overrides:
        head = key.split(".", 1)[0]
        if head != "experiment" and head not in instances:
            problems.add(
                "override.unknown-block",
                f"--set {key}",
                "no such block",
                hint=suggest(head, instances),
            )
    if not problems:
        _check_blocks(diagram, problems)
    if not problems:
        check_wiring(diagram, problems)
    if not problems:
        _check_atol(diagram, top.get("experiment"), problems)
    problems.raise_if_any()
    return diagram


def _text(node: Node | None, key: str, problems: ProblemList) -> str | None:
    """``name``/``description``: a line of text (a number is taken as its text)."""
    if node is None:
        return None
    v = node.value
    if key == "name" and isinstance(v, str) and v.strip():
        if "\x00" in v or "\n" in v.strip() or len(v) > MAX_NAME_CHARS:
            problems.add(
                "diagram.bad-name",
                key,
                "must be one line without NUL characters"
                + (f", at most {MAX_NAME_CHARS} characters" if len(v) > MAX_NAME_CHARS else ""),
                location=node.loc,
                expected="a short name",
                got=repr(v[:40]),
            )
            return None
        return v
    if isinstance(v, str) and (v.strip() or key == "description"):
        return v
    if isinstance(v, int | float) and not isinstance(v, bool):
        return str(v)
    problems.add(
        f"diagram.bad-{key}",
        key,
        "must be text",
        location=node.loc,
        expected="a line of text",
        got="nothing"
        if v is None or v == ""
        else ("a list" if isinstance(v, list) else "a mapping" if isinstance(v, dict) else repr(v)),
    )
    return None


def _check_atol(d: Diagram, node: Node | None, problems: ProblemList) -> None:
    """Every per-state ``atol`` names a state of the diagram."""
    if not isinstance(d.experiment.atol, dict) or node is None or not node.is_map:
        return
    anode = node.get("atol")
    states = {f"{i.id}.{s.name}" for i in d.instances.values() for s in i.cls.states}
    for name in d.experiment.atol:
        if name not in states:
            problems.add(
                "experiment.atol-unknown",
                f"experiment.atol.{name}",
                "not a state of the diagram",
                location=anode.key_locs.get(name, anode.loc) if anode is not None else node.loc,
                expected="block.state",
                got=repr(name),
                hint=suggest(name, states)
                or (f"states are: {', '.join(sorted(states))}" if states else "no states"),
            )


def _instances(
    node: Node | None,
    gq: dict,
    fluid: dict,
    overrides: dict[str, str],
    problems: ProblemList,
    root_loc: Location,
    base_dir: Path,
) -> dict[str, Instance]:
    out: dict[str, Instance] = {}
    if node is None or not node.is_map or not node.value:
        problems.add(
            "blocks.missing",
            "blocks",
            "a diagram needs at least one block",
            location=node.loc if node else root_loc,
            expected="blocks: {id: {type: ..., params: ...}}",
            got=repr(node.value) if node else "nothing",
        )
        return out
    reg = registry()
    if len(node.value) > MAX_BLOCKS:
        problems.add(
            "blocks.too-many",
            "blocks",
            f"{len(node.value)} blocks",
            location=node.loc,
            expected=f"at most {MAX_BLOCKS} blocks",
            got=f"{len(node.value)}",
        )
        return out
    for bid, bnode in node.value.items():
        loc = node.key_locs[bid]
        if not _ID.fullmatch(bid):
            hint = None
            folded = unicodedata.normalize("NFKC", bid)
            if folded != bid and _ID.fullmatch(folded):
                hint = (
                    f"{bid!r} reads as {folded!r} once Unicode-normalised; "
                    f"write {folded!r} (and mind a block of that name)"
                )
            problems.add(
                "blocks.bad-id",
                f"block {bid!r}",
                "ids are ASCII identifiers",
                location=loc,
                expected="ASCII letters, digits and '_' (not starting with a digit)",
                got=repr(bid),
                hint=hint,
            )
            continue
        if not bnode.is_map or "type" not in bnode.value:
            problems.add(
                "blocks.no-type",
                f"block {bid!r}",
                "needs a 'type'",
                location=bnode.loc,
                expected="{type: CODE, params: {...}}",
                got=repr(bnode.plain()),
            )
            continue
        for key in bnode.value:
            if key not in ("type", "params"):
                problems.add(
                    "blocks.unknown-key",
                    f"block {bid!r}",
                    f"unknown key {key!r}",
                    location=bnode.key_locs[key],
                    expected="type, params",
                    got=key,
                )
        code = bnode.value["type"].value
        cls = reg.get(code) if isinstance(code, str) else None
        if cls is None:
            problems.add(
                "blocks.unknown-type",
                f"block {bid!r}",
                f"unknown block type {code!r}"[:200],
                location=bnode.value["type"].loc,
                hint=(suggest(code, reg) if isinstance(code, str) else None)
                or "run 'blockflow blocks' to list the library",
            )
            continue
        pnode = bnode.value.get("params")
        mine = {k.split(".", 1)[1]: v for k, v in overrides.items() if k.split(".", 1)[0] == bid}
        if mine:
            pnode = _with_overrides(pnode, mine, bnode.loc)
        params = block_params(cls, pnode, gq, fluid, bid, problems, base_dir, loc)
        plocs = dict(pnode.key_locs) if pnode is not None and pnode.is_map else {}
        for k, v in pnode.value.items() if pnode is not None and pnode.is_map else ():
            plocs[k] = v.loc
        out[bid] = Instance(bid, cls, params, loc, plocs)
    return out


def _check_blocks(d: Diagram, problems: ProblemList) -> None:
    """Run what a block computes from its parameters alone when it is compiled (state sizes,
    time-event programs: STEPPER moves, UD00 stages, TF0 coefficients), so that their errors are
    diagram problems located at the block's parameter, not failures of the compiler."""
    for inst in d.instances.values():
        if any(v is None for v in inst.params.values()):
            continue  # already reported
        cls = inst.cls
        try:
            for s in cls.states:
                if callable(s.size):
                    s.size(inst.params)
            if hasattr(cls, "time_events"):
                pv = [inst.params[p.name] for p in cls.params]
                cls.time_events(d.experiment.t_end, *pv)
        except (BlockflowError, ValueError, ArithmeticError, TypeError, IndexError) as exc:
            message = str(exc)
            if message.startswith(f"{cls.code}: "):
                message = message[len(cls.code) + 2 :]
            named = [p.name for p in cls.params if re.search(rf"\b{p.name}\b", message)]
            named.sort(key=lambda n: n not in inst.param_locs)  # one written in the file first
            vectors = [p.name for p in cls.params if p.kind == "vector"]
            if not named and len(vectors) == 1:
                named = vectors  # 'every stage must be ...': the block's one program
            loc = inst.param_locs.get(named[0], inst.loc) if named else inst.loc
            problems.add(
                "blocks.bad-params",
                f"block {inst.id!r} ({cls.code})" + (f" parameter {named[0]!r}" if named else ""),
                message if isinstance(exc, BlockflowError) else f"{type(exc).__name__}: {message}",
                location=loc,
            )


def _with_overrides(pnode: Node | None, mine: dict[str, str], loc: Location) -> Node:
    values = dict(pnode.value) if pnode is not None and pnode.is_map else {}
    key_locs = dict(pnode.key_locs) if pnode is not None and pnode.is_map else {}
    cli = Location("--set")
    for k, v in mine.items():
        values[k] = Node(v, cli)
        key_locs[k] = cli
    return Node(values, pnode.loc if pnode else loc, key_locs)


def _connections(node: Node | None, problems: ProblemList) -> list[Connection]:
    out: list[Connection] = []
    if node is None:
        return out
    if not node.is_list:
        problems.add(
            "connections.not-list",
            "connections",
            "must be a list",
            location=node.loc,
            expected="a list of 'a.port -> b.port'",
            got=repr(node.plain()),
        )
        return out
    for item in node.value:
        m = _CONNECTION.match(str(item.value)) if isinstance(item.value, str) else None
        if not m:
            problems.add(
                "connections.syntax",
                "connection",
                "cannot read the connection",
                location=item.loc,
                expected="'block.port -> block.port'",
                got=repr(item.plain()),
            )
            continue
        out.append(Connection((m[1], m[2]), (m[3], m[4]), item.loc, str(item.value).strip()))
    return out


def _experiment(
    node: Node | None,
    gq: dict,
    overrides: dict[str, str],
    problems: ProblemList,
    root_loc: Location,
) -> Experiment:
    given: dict[str, tuple[Any, Location]] = {}
    if node is not None and node.is_map:
        for k, v in node.value.items():
            given[k] = (v.value if not v.is_map else v, v.loc)
            if k not in EXPERIMENT_KEYS:
                problems.add(
                    "experiment.unknown-key",
                    f"experiment key {k!r}",
                    "unknown setting",
                    location=node.key_locs[k],
                    expected=", ".join(EXPERIMENT_KEYS),
                    got=k,
                    hint=suggest(k, EXPERIMENT_KEYS),
                )
    elif node is not None:
        problems.add(
            "experiment.not-mapping",
            "experiment",
            "must be a mapping",
            location=node.loc,
            expected="t_end, print_interval, solver, ...",
            got=repr(node.plain()),
        )
    for k, v in overrides.items():
        if k.startswith("experiment."):
            key = k.split(".", 1)[1]
            if key not in EXPERIMENT_KEYS:
                problems.add(
                    "experiment.unknown-key",
                    f"--set {k}",
                    "unknown experiment setting",
                    location=Location("--set"),
                    expected=", ".join(EXPERIMENT_KEYS),
                    got=key,
                    hint=suggest(key, EXPERIMENT_KEYS),
                )
                continue
            given[key] = (v, Location("--set"))
    loc = node.loc if node is not None else root_loc

    def time(key: str, default: float | None) -> float | None:
        if key not in given:
            if default is None:
                problems.add(
                    "experiment.missing",
                    f"experiment.{key}",
                    "required setting missing",
                    location=loc,
                    expected=f"{key}: <time> (e.g. 2 s)",
                    got="nothing",
                )
            return default
        value, vloc = given[key]
        try:
            x = parse_si(value, "s", gq)
        except UnitProblem as exc:
            if follows_failed(value, problems):
                return default
            problems.add(
                "experiment.bad-value",
                f"experiment.{key}",
                str(exc),
                location=vloc,
                expected=exc.expected or "a time",
                got=exc.got or repr(value),
            )
            return default
        return x

    exp = Experiment(t_end=1.0, print_interval=1e-3)
    t_end = time("t_end", None)
    t_start = time("t_start", 0.0) or 0.0
    dt = time("print_interval", None)
    for key, val in (("t_end", t_end), ("print_interval", dt)):
        if val is not None and not val > (t_start if key == "t_end" else 0.0):
            problems.add(
                "experiment.not-positive",
                f"experiment.{key}",
                "must be positive" if key == "print_interval" else "must be after t_start",
                location=given[key][1],
                expected=f"> {t_start if key == 't_end' else 0:g} s",
                got=f"{val:g} s",
            )
    exp.t_start = t_start
    exp.t_end = t_end if t_end is not None else 1.0
    exp.print_interval = dt if dt is not None else 1e-3
    if "solver" in given:
        s = (
            given["solver"][0].lower()
            if isinstance(given["solver"][0], str)
            else repr(given["solver"][0])
        )
        if s not in SOLVERS:
            problems.add(
                "experiment.bad-solver",
                "experiment.solver",
                "unknown solver",
                location=given["solver"][1],
                expected=" | ".join(SOLVERS),
                got=repr(given["solver"][0]),
                hint=suggest(s, SOLVERS),
            )
        else:
            exp.solver = s

    def positive(value: Any, what: str, vloc: Location, key: str) -> float | None:
        """A finite positive plain number (YAML number or numeric text), or None + problem."""
        x: float | None = None
        if not isinstance(value, bool) and isinstance(value, int | float | str):
            try:
                x = float(value)
            except (ValueError, OverflowError):
                x = None
        if x is None or not math.isfinite(x) or not x > 0:
            problems.add(
                "experiment.bad-value",
                f"experiment.{key}",
                f"must be a finite positive number{what}",
                location=vloc,
                expected="e.g. 1e-6",
                got=repr(value)[:60] if not isinstance(value, Node) else "a mapping",
            )
            return None
        return x

    if "rtol" in given:
        r = positive(given["rtol"][0], " below 1", given["rtol"][1], "rtol")
        if r is not None and r >= 1:
            problems.add(
                "experiment.bad-value",
                "experiment.rtol",
                "must be a finite positive number below 1",
                location=given["rtol"][1],
                expected="e.g. 1e-6",
                got=repr(given["rtol"][0]),
            )
        elif r is not None:
            exp.rtol = r
    if "atol" in given:
        raw, aloc = given["atol"]
        if isinstance(raw, Node):
            exp.atol = {}
            for var, vnode in raw.value.items():
                a = positive(vnode.value, " (the state's SI unit)", vnode.loc, f"atol.{var}")
                if a is not None:
                    exp.atol[var] = a
        elif isinstance(raw, list):
            problems.add(
                "experiment.bad-value",
                "experiment.atol",
                "must be a number or a mapping",
                location=aloc,
                expected="a number, or {block.state: number}",
                got="a list",
            )
        else:
            a = positive(raw, "", aloc, "atol")
            if a is not None:
                exp.atol = a
    ms = time("max_step", math.inf)
    if "max_step" in given and ms is not None and not ms > 0:
        problems.add(
            "experiment.not-positive",
            "experiment.max_step",
            "must be positive",
            location=given["max_step"][1],
            expected="> 0 s",
            got=f"{ms:g} s",
        )
        ms = math.inf
    exp.max_step = ms if ms is not None else math.inf
    if "cautious" in given:
        raw, cloc = given["cautious"]
        word = raw.strip().lower() if isinstance(raw, str) else None
        if isinstance(raw, bool) or word in TRUE_WORDS + FALSE_WORDS:
            if raw is True or word in TRUE_WORDS:
                exp.max_step = min(exp.max_step, exp.print_interval)
        else:
            problems.add(
                "experiment.bad-value",
                "experiment.cautious",
                "must be true or false",
                location=cloc,
                expected="true | false",
                got=repr(raw)[:60] if not isinstance(raw, Node) else "a mapping",
            )
    if t_end is not None and dt is not None and dt > 0 and t_end > t_start:
        samples = (t_end - t_start) / dt
        if not samples <= MAX_SAMPLES:
            problems.add(
                "experiment.too-many-samples",
                "experiment.print_interval",
                f"the run would record {samples:.3g} samples",
                location=given["print_interval"][1],
                expected=f"at most {MAX_SAMPLES:.0e} samples ((t_end - t_start) / print_interval)",
                got=f"{samples:.3g}",
                hint="a longer print_interval or a shorter run",
            )
    exp.step = time("step", None) if "step" in given else None
    if exp.solver in ("euler", "rk4") and exp.step is None:
        exp.step = exp.print_interval / 10
    if exp.step is not None and not exp.step > 0 and "step" in given:
        problems.add(
            "experiment.not-positive",
            "experiment.step",
            "must be positive",
            location=given["step"][1],
            expected="> 0 s",
            got=f"{exp.step:g} s",
        )
    span = exp.t_end - exp.t_start
    for key, h in (("step", exp.step), ("max_step", exp.max_step)):
        if key in given and h is not None and h > 0 and span > 0 and not span / h <= MAX_STEPS:
            problems.add(
                "experiment.too-many-steps",
                f"experiment.{key}",
                f"the run would take at least {span / h:.3g} steps",
                location=given[key][1],
                expected=f"at most {MAX_STEPS:.0e} steps ((t_end - t_start) / {key})",
                got=f"{h:g} s",
            )
    return exp


def _outputs(node: Node | None, problems: ProblemList) -> list[tuple[str, Location]] | None:
    if node is None:
        return None
    if not node.is_list:
        problems.add(
            "outputs.not-list",
            "outputs",
            "must be a list of block.variable names",
            location=node.loc,
            expected="[block.variable, ...]",
            got=repr(node.plain()),
        )
        return None
    out = []
    for item in node.value:
        if not isinstance(item.value, str):
            problems.add(
                "outputs.unknown",
                "output",
                "not a variable name",
                location=item.loc,
                expected="block.variable",
                got="a list or mapping" if item.is_list or item.is_map else repr(item.value),
            )
            continue
        out.append((item.value, item.loc))
    return out
