"""A diagram file becomes a validated ``Diagram``: globals, block instances, connections,
experiment, kept outputs.  Every problem is collected before one ``DiagramError`` is raised."""

from __future__ import annotations

import re
import unicodedata
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pint

from .block import Block
from .errors import BlockflowError, Location, ProblemList, suggest
from .experiment import Experiment, parse_experiment
from .loader import Node, load_file, load_yaml
from .params import block_params, output_units, resolve_fluid, resolve_globals, written_units
from .registry import registry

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
    "metrics",
)
_CONNECTION = re.compile(
    r"^\s*([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z0-9_]+)\s*->\s*([A-Za-z_][A-Za-z0-9_]*)\.([A-Za-z0-9_]+)\s*$"
)
_ID = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
MAX_BLOCKS = 10_000
MAX_NAME_CHARS = 200


@dataclass
class Instance:
    id: str
    cls: type[Block]
    params: dict[str, Any]
    loc: Location
    #: where each parameter given in the file was written
    param_locs: dict[str, Location] = field(default_factory=dict)
    #: the unit a signal parameter was written with (pint Unit; absent or FREE: a number)
    param_units: dict[str, Any] = field(default_factory=dict)
    #: units the diagram gives to signal outputs (``unit:``), pint Units
    output_units: dict[str, Any] = field(default_factory=dict)


@dataclass
class Connection:
    a: tuple[str, str]  # (block id, port reference as written)
    b: tuple[str, str]
    loc: Location
    text: str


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
    #: the ``metrics:`` section (figures computed from a run's trace, see blockflow.metrics)
    metrics: Node | None = None
    source: dict[str, Any] = field(default_factory=dict)
    global_quantities: dict[str, pint.Quantity] = field(default_factory=dict)
    #: block input -> the outputs driving it (filled by wiring.check_wiring)
    drivers: dict[tuple[str, str], list[tuple[str, str]]] = field(default_factory=dict)
    #: (block id, variable) -> unit of a signal variable inferred through the signal blocks
    signal_units: dict[tuple[str, str], str] = field(default_factory=dict)

    def unit_of(self, block: str, variable: str) -> str:
        """The unit of a block's input, output, internal or state, in pint's plain syntax
        (``m**3/s``); a signal's is the one inferred from its sources (``''`` when unknown)."""
        inferred = self.signal_units.get((block, variable))
        if inferred is not None:
            return inferred
        return self.instances[block].cls.variable_unit(variable)


def load_diagram(
    path: str | Path,
    overrides: dict[str, str] | None = None,
    origins: dict[str, Location] | None = None,
) -> Diagram:
    """Read and validate a diagram file.  ``overrides`` maps globals, ``block.param``,
    ``fluid.property`` or ``experiment.key`` to replacement values (the CLI's ``--set``);
    ``origins`` says where an override was written (a sweep file's line), for its errors."""
    return diagram_from_node(load_file(path), str(path), overrides or {}, origins)


def diagram_from_text(
    text: str, file: str = "<string>", overrides: dict[str, str] | None = None
) -> Diagram:
    return diagram_from_node(load_yaml(text, file), file, overrides or {})


def diagram_from_node(
    root: Node, file: str, overrides: dict[str, str], origins: dict[str, Location] | None = None
) -> Diagram:
    from .signal_units import infer_signal_units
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
            problems.unknown_key(
                "diagram.unknown-key",
                f"key {key!r}",
                "not a diagram section",
                key,
                TOP_KEYS,
                root.key_locs[key],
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
    fluid_overrides = {k[6:]: v for k, v in overrides.items() if k.startswith("fluid.")}
    block_overrides = {
        k: v for k, v in overrides.items() if "." in k and not k.startswith("fluid.")
    }
    origins = origins or {}
    gq = resolve_globals(top.get("parameters"), global_overrides, problems, origins)
    fluid = resolve_fluid(top.get("fluid"), gq, problems, fluid_overrides, origins)
    instances = _instances(
        top.get("blocks"),
        gq,
        fluid,
        block_overrides,
        problems,
        root.loc,
        Path(file).parent,
        origins,
    )
    connections = _connections(top.get("connections"), problems)
    experiment = parse_experiment(
        top.get("experiment"), gq, block_overrides, problems, root.loc, origins
    )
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
        metrics=top.get("metrics"),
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
        infer_signal_units(diagram, problems)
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
    origins: dict[str, Location],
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
            if key not in ("type", "params", "unit"):
                problems.add(
                    "blocks.unknown-key",
                    f"block {bid!r}",
                    f"unknown key {key!r}",
                    location=bnode.key_locs[key],
                    expected="type, params, unit",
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
            pnode = _with_overrides(pnode, mine, bnode.loc, bid, origins)
        params = block_params(cls, pnode, gq, fluid, bid, problems, base_dir, loc)
        plocs = dict(pnode.key_locs) if pnode is not None and pnode.is_map else {}
        for k, v in pnode.value.items() if pnode is not None and pnode.is_map else ():
            plocs[k] = v.loc
        inst = Instance(bid, cls, params, loc, plocs)
        if pnode is not None and pnode.is_map:
            inst.param_units = written_units(cls, pnode, gq)
        if "unit" in bnode.value:
            inst.output_units = output_units(cls, bid, bnode.value["unit"], problems)
        out[bid] = inst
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
                cls.time_events(d.experiment.t_end, *cls.param_args(inst.params))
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


def _with_overrides(
    pnode: Node | None, mine: dict[str, str], loc: Location, bid: str, origins: dict
) -> Node:
    values = dict(pnode.value) if pnode is not None and pnode.is_map else {}
    key_locs = dict(pnode.key_locs) if pnode is not None and pnode.is_map else {}
    for k, v in mine.items():
        where = origins.get(f"{bid}.{k}", Location("--set"))
        values[k] = Node(v, where)
        key_locs[k] = where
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
