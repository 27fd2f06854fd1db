"""Load YAML keeping the line and column of every value, so that errors can point at them.

The loader is hardened against hostile files: a size cap, UTF-8 text only (a binary or
mis-encoded file is located at its first bad byte), a nesting-depth cap, a cap on the nodes of
the document as written and as expanded through aliases ("billion laughs"), no tags beyond the
plain YAML ones (``!!python/...``, ``!!binary``, ``!custom`` are refused where they are written),
YAML 1.2 booleans (``on``/``off``/``yes``/``no`` stay words) and mapping keys always read as the
text written (a block named ``on`` or ``1`` keeps that name; no dates).
"""

from __future__ import annotations

import os
import re
import stat
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from yaml.composer import Composer
from yaml.constructor import SafeConstructor
from yaml.resolver import Resolver

from .errors import DiagramError, Location, Problem

#: limits of what a diagram file may be (far beyond any real diagram, small enough to stay fast)
MAX_FILE_BYTES = 2 * 1024 * 1024
MAX_DEPTH = 50  # nesting of mappings and lists as written
MAX_EXPANDED_DEPTH = 100  # nesting after aliases are expanded
MAX_NODES = 100_000  # YAML nodes as written
MAX_EXPANDED_NODES = 500_000  # YAML nodes after aliases are expanded
MAX_NUMBER_CHARS = 400  # digits of a YAML integer or float literal

_STD = "tag:yaml.org,2002:"
ALLOWED_TAGS = {_STD + t for t in ("str", "int", "float", "bool", "null", "map", "seq", "merge")}


@dataclass
class Node:
    """A YAML value with its location: ``value`` is a dict of Nodes, a list of Nodes or a scalar."""

    value: Any
    loc: Location
    key_locs: dict[str, Location] = field(default_factory=dict)

    def get(self, key: str) -> Node | None:
        if isinstance(self.value, dict):
            return self.value.get(key)
        return None

    @property
    def is_map(self) -> bool:
        return isinstance(self.value, dict)

    @property
    def is_list(self) -> bool:
        return isinstance(self.value, list)

    def plain(self) -> Any:
        """The value without locations (for storing the diagram in a trace)."""
        if isinstance(self.value, dict):
            return {k: v.plain() for k, v in self.value.items()}
        if isinstance(self.value, list):
            return [v.plain() for v in self.value]
        return self.value


class _Refused(Exception):
    def __init__(self, problem: Problem):
        self.problem = problem


def _loc(file: str, mark: yaml.Mark) -> Location:
    return Location(file, mark.line + 1, mark.column + 1)


_INT = re.compile(r"^(?:[-+]?[0-9][0-9_]*|0o[0-7_]+|0x[0-9a-fA-F_]+|0b[01_]+)$")
_FLOAT = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)?\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.X,
)


def _resolvers() -> dict:
    """SafeLoader's implicit types as YAML 1.2 reads them: booleans only true/false (``on``,
    ``no`` are words), no timestamps, decimal integers (``010`` is ten, not eight; ``1:30``
    is text, not 90), ``0o``/``0x``/``0b`` prefixes, floats with an exponent or a dot."""
    dropped = {_STD + t for t in ("bool", "timestamp", "int", "float")}
    out: dict = {}
    for first, pairs in Resolver.yaml_implicit_resolvers.items():
        kept = [(tag, rx) for tag, rx in pairs if tag not in dropped]
        if kept:
            out[first] = kept
    words = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
    for first in "tTfF":
        out.setdefault(first, []).insert(0, (_STD + "bool", words))
    for first in "-+0123456789.":
        out.setdefault(first, []).extend([(_STD + "int", _INT), (_STD + "float", _FLOAT)])
    return out


def _construct_int(loader: SafeConstructor, node: yaml.ScalarNode) -> int:
    text = node.value.replace("_", "")
    sign = -1 if text.startswith("-") else 1
    text = text.lstrip("+-")
    for prefix, base in (("0o", 8), ("0x", 16), ("0b", 2)):
        if text.startswith(prefix):
            return sign * int(text[2:], base)
    return sign * int(text, 10)


try:  # libyaml's scanner and parser (5x faster); the composer stays PyYAML's, with the limits
    from yaml.cyaml import CParser as _Parser

    _BYTE_OFFSETS = True  # libyaml reports a reader error's position in bytes of UTF-8
except ImportError:  # pragma: no cover - PyYAML without libyaml
    _BYTE_OFFSETS = False
    from yaml.parser import Parser as _Parser
    from yaml.reader import Reader as _Reader
    from yaml.scanner import Scanner as _Scanner

    class _Parser(_Reader, _Scanner, _Parser):  # type: ignore[no-redef]
        def __init__(self, stream: str):
            _Reader.__init__(self, stream)
            _Scanner.__init__(self)
            yaml.parser.Parser.__init__(self)


class _Loader(Composer, _Parser, SafeConstructor, Resolver):
    """SafeLoader that counts nodes and nesting while it composes, and remembers aliases."""

    yaml_implicit_resolvers = _resolvers()

    def __init__(self, stream: str, file: str):
        _Parser.__init__(self, stream)
        SafeConstructor.__init__(self)
        Resolver.__init__(self)
        Composer.__init__(self)
        self.file = file
        self.depth = 0
        self.nodes = 0
        self.aliases: list[tuple[yaml.Mark, str, yaml.Node]] = []

    def compose_node(self, parent, index):  # noqa: ANN001 - PyYAML's signature
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            node = Composer.compose_node(self, parent, index)
            self.aliases.append((event.start_mark, event.anchor, node))
            return node
        self.nodes += 1
        if self.nodes > MAX_NODES:
            raise _Refused(
                Problem(
                    "yaml.too-large",
                    "YAML",
                    f"more than {MAX_NODES} values in the document",
                    _loc(self.file, event.start_mark),
                    hint="a diagram this large is refused; split it or generate fewer blocks",
                )
            )
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise _Refused(
                Problem(
                    "yaml.too-deep",
                    "YAML",
                    f"nesting deeper than {MAX_DEPTH} levels",
                    _loc(self.file, event.start_mark),
                    expected=f"at most {MAX_DEPTH} nested mappings or lists",
                    got=f"more than {MAX_DEPTH}",
                )
            )
        try:
            return Composer.compose_node(self, parent, index)
        finally:
            self.depth -= 1


_Loader.add_constructor(_STD + "int", _construct_int)


def _check_expansion(root: yaml.Node, loader: _Loader, file: str) -> None:
    """Refuse documents whose aliases expand to too many nodes, too deep, or into themselves."""
    size: dict[int, int] = {}
    depth: dict[int, int] = {}
    busy: set[int] = set()

    def children(node: yaml.Node) -> list[yaml.Node]:
        if isinstance(node, yaml.MappingNode):
            return [c for pair in node.value for c in pair]
        if isinstance(node, yaml.SequenceNode):
            return list(node.value)
        return []

    def walk(root: yaml.Node) -> None:
        """Post-order over the node graph, iteratively (aliases make it deeper than written)."""
        stack = [(root, False)]
        while stack:
            node, done = stack.pop()
            key = id(node)
            if done:
                busy.discard(key)
                kids = children(node)
                size[key] = 1 + sum(size[id(c)] for c in kids)
                depth[key] = 1 + max((depth[id(c)] for c in kids), default=0)
                continue
            if key in size:
                continue
            if key in busy:
                raise _Refused(
                    Problem(
                        "yaml.recursive-alias",
                        "YAML",
                        "an alias refers to a value that contains it",
                        _loc(file, node.start_mark),
                        hint="a diagram value cannot contain itself",
                    )
                )
            busy.add(key)
            stack.append((node, True))
            stack.extend((c, False) for c in children(node) if id(c) not in size)

    if not loader.aliases:
        return
    walk(root)
    total, deepest = size[id(root)], depth[id(root)]
    if total <= MAX_EXPANDED_NODES and deepest <= MAX_EXPANDED_DEPTH:
        return
    mark, anchor, node = max(loader.aliases, key=lambda a: (size[id(a[2])], depth[id(a[2])]))
    what = (
        f"{total} values (limit {MAX_EXPANDED_NODES})"
        if total > MAX_EXPANDED_NODES
        else f"{deepest} levels of nesting (limit {MAX_EXPANDED_DEPTH})"
    )
    raise _Refused(
        Problem(
            "yaml.alias-bomb",
            f"alias *{anchor}",
            f"aliases expand the document to {what}; this one alone stands for "
            f"{size[id(node)]} values",
            _loc(file, mark),
            hint="write the values out, or use fewer nested aliases",
        )
    )


def _tag_problem(node: yaml.Node, file: str) -> Problem:
    tag = "!!" + node.tag[len(_STD) :] if node.tag.startswith(_STD) else node.tag
    return Problem(
        "yaml.tag",
        "YAML",
        f"tag {tag!r} is not allowed",
        _loc(file, node.start_mark),
        expected="plain values (numbers, text, lists, mappings)",
        got=tag,
        hint="diagrams take no YAML tags: remove it (quote the value if it is text)",
    )


def _scalar(node: yaml.ScalarNode, file: str, constructor: _Loader) -> Any:
    if node.tag in (_STD + "int", _STD + "float") and len(node.value) > MAX_NUMBER_CHARS:
        raise _Refused(
            Problem(
                "yaml.bad-value",
                "YAML",
                f"number literal of {len(node.value)} characters",
                _loc(file, node.start_mark),
                expected=f"at most {MAX_NUMBER_CHARS} characters",
                got=f"{node.value[:20]}...",
            )
        )
    try:
        return constructor.construct_object(node)
    except (ValueError, OverflowError, yaml.YAMLError) as exc:
        raise _Refused(
            Problem(
                "yaml.bad-value",
                "YAML",
                f"cannot read the value: {exc}",
                _loc(file, node.start_mark),
                got=repr(node.value[:40]),
            )
        ) from None


def _convert(node: yaml.Node, file: str, constructor: _Loader) -> Node:
    loc = _loc(file, node.start_mark)
    if node.tag not in ALLOWED_TAGS and not (
        isinstance(node, yaml.ScalarNode) and node.tag == _STD + "str"
    ):
        raise _Refused(_tag_problem(node, file))
    if isinstance(node, yaml.MappingNode):
        out: dict[str, Node] = {}
        key_locs: dict[str, Location] = {}
        merged: list[tuple[str, Node, Location]] = []
        for knode, vnode in node.value:
            if knode.tag == _STD + "merge":
                merged += _merge(_convert(vnode, file, constructor), _loc(file, knode.start_mark))
                continue
            if not isinstance(knode, yaml.ScalarNode):
                raise _Refused(
                    Problem(
                        "yaml.bad-key",
                        "YAML",
                        "a key must be a name or a number, not a list or a mapping",
                        _loc(file, knode.start_mark),
                        got=f"a {'list' if isinstance(knode, yaml.SequenceNode) else 'mapping'}",
                    )
                )
            if knode.tag not in ALLOWED_TAGS:
                raise _Refused(_tag_problem(knode, file))
            key = knode.value  # the text as written: 'on', '1', '2001-12-14' stay names
            if key in out:
                raise _Refused(
                    Problem(
                        "yaml.duplicate-key",
                        f"key {key!r}",
                        "appears twice in the same mapping",
                        _loc(file, knode.start_mark),
                        hint=f"first defined at line {key_locs[key].line}",
                    )
                )
            key_locs[key] = _loc(file, knode.start_mark)
            out[key] = _convert(vnode, file, constructor)
        for key, value, kloc in merged:  # '<<: *defaults': keys written here win
            if key not in out:
                out[key] = value
                key_locs[key] = kloc
        return Node(out, loc, key_locs)
    if isinstance(node, yaml.SequenceNode):
        return Node([_convert(n, file, constructor) for n in node.value], loc)
    return Node(_scalar(node, file, constructor), loc)


def _merge(value: Node, loc: Location) -> list[tuple[str, Node, Location]]:
    maps = value.value if value.is_list else [value]
    out: list[tuple[str, Node, Location]] = []
    for m in maps:
        if not m.is_map:
            raise _Refused(
                Problem(
                    "yaml.bad-merge",
                    "YAML",
                    "'<<' merges mappings only",
                    m.loc,
                    expected="<<: *anchor of a mapping",
                    got=repr(m.plain())[:60],
                )
            )
        out += [(k, v, m.key_locs.get(k, loc)) for k, v in m.value.items()]
    return out


def _position(text: str, index: int, file: str) -> Location:
    line = text.count("\n", 0, index) + 1
    return Location(file, line, index - (text.rfind("\n", 0, index) + 1) + 1)


def _char(c: str) -> str:
    return f"U+{ord(c):04X}"


def load_yaml(text: str, file: str = "<string>") -> Node:
    """Parse YAML text into a located Node tree; malformed YAML becomes a DiagramError."""
    if len(text) > MAX_FILE_BYTES:
        raise DiagramError(
            [
                Problem(
                    "file.too-large",
                    file,
                    "the diagram is too large",
                    Location(file, 1, 1),
                    expected=f"at most {MAX_FILE_BYTES} characters",
                    got=f"{len(text)}",
                )
            ]
        )
    try:
        loader = _Loader(text, file)
        try:
            root = loader.get_single_node()
            if root is None:
                return Node({}, Location(file, 1, 1))
            _check_expansion(root, loader, file)
            return _convert(root, file, loader)
        finally:
            getattr(loader, "dispose", lambda: None)()
    except _Refused as exc:
        raise DiagramError([exc.problem]) from None
    except yaml.reader.ReaderError as exc:
        index = exc.position
        if _BYTE_OFFSETS:
            index = len(text.encode("utf-8")[:index].decode("utf-8", "ignore"))
        loc = _position(text, index, file)
        what = (
            f"control character {_char(chr(exc.character))}"
            if isinstance(exc.character, int)
            else "a character"
        )
        raise DiagramError(
            [
                Problem(
                    "yaml.bad-character",
                    "YAML",
                    f"{what} is not allowed in a diagram",
                    loc,
                    hint='remove it; write it as an escape ("\\x07") inside a quoted string',
                )
            ]
        ) from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        loc = _loc(file, mark) if mark else Location(file, 1, 1)
        raise DiagramError(
            [
                Problem(
                    "yaml.syntax",
                    "YAML",
                    f"malformed YAML: {exc.problem or exc.context or 'unreadable'}",
                    loc,
                    hint="check indentation and that 'key: value' pairs use a space after ':'",
                )
            ]
        ) from None
    except (yaml.YAMLError, RecursionError) as exc:
        raise DiagramError(
            [
                Problem(
                    "yaml.syntax",
                    "YAML",
                    f"malformed YAML: {type(exc).__name__}",
                    Location(file, 1, 1),
                )
            ]
        ) from None


def _unreadable(path: Path, message: str, loc: Location | None = None, **kw: Any) -> DiagramError:
    return DiagramError(
        [
            Problem(
                "file.unreadable", "diagram file", message, loc or Location(str(path), 1, 1), **kw
            )
        ]
    )


def read_bounded(path: Path, limit: int) -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; OSError/ValueError otherwise
    (a FIFO, a device, a directory is never opened for reading)."""
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        kind = "a directory" if stat.S_ISDIR(st.st_mode) else "not a regular file"
        raise ValueError(f"{kind} (a FIFO, a device or a socket is never read)")
    if st.st_size > limit:
        raise ValueError(f"file of {st.st_size} bytes; at most {limit} bytes are read")
    fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):  # swapped since the stat
            raise ValueError("not a regular file")
        data = fh.read(limit + 1)
    if len(data) > limit:
        raise ValueError(f"file larger than {limit} bytes")
    return data


def decode_text(data: bytes, file: str) -> str:
    """UTF-8 text of a file, or a located DiagramError at the first byte that is not."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise _unreadable(
            Path(file),
            "not UTF-8: the file starts with a UTF-16 byte-order mark",
            hint="save the file as UTF-8",
        )
    nul = data.find(b"\x00")
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        at = exc.start if nul < 0 else min(nul, exc.start)
        kind = "a binary file" if nul >= 0 and nul <= exc.start else "not UTF-8"
        raise _bad_byte(data, at, file, kind) from None
    if nul >= 0:
        raise _bad_byte(data, nul, file, "a binary file")
    return text[1:] if text.startswith("\ufeff") else text


def _bad_byte(data: bytes, at: int, file: str, kind: str) -> DiagramError:
    line = data.count(b"\n", 0, at) + 1
    column = len(data[data.rfind(b"\n", 0, at) + 1 : at].decode("utf-8", "replace")) + 1
    return _unreadable(
        Path(file),
        f"not a text file ({kind}): byte {data[at]:#04x} at byte offset {at}",
        Location(file, line, column),
        expected="a YAML text file in UTF-8",
        hint="a diagram is a YAML text file saved as UTF-8",
    )


def load_file(path: str | Path) -> Node:
    path = Path(path)
    try:
        data = read_bounded(path, MAX_FILE_BYTES)
    except OSError as exc:
        raise _unreadable(path, f"cannot read the file: {exc.strerror or exc}") from None
    except ValueError as exc:
        raise _unreadable(path, f"cannot read the file: {exc}") from None
    return load_yaml(decode_text(data, str(path)), str(path))
