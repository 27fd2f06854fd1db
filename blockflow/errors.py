"""The one error hierarchy of blockflow.

``BlockflowError`` -> ``DiagramError`` (bad input, all problems collected), ``BlockDefinitionError``
(a block class breaks the block contract), ``SimulationError`` (a run failed: names block, variable,
time).  Every message reads ``file:line:col: subject: problem; expected X, got Y`` plus a ``hint:``.
"""

from __future__ import annotations

import difflib
import unicodedata
from collections.abc import Iterable, Sequence
from dataclasses import dataclass


def printable(text: str) -> str:
    """``text`` with control and format characters (escape sequences, bidi overrides) written as
    escapes, so that a hostile diagram cannot rewrite the terminal that shows its errors."""
    if text.isprintable():
        return text
    out = []
    for ch in text:
        if ch.isprintable() or ch == " ":
            out.append(ch)
        elif unicodedata.category(ch) in ("Cc", "Cf", "Cs", "Co", "Cn", "Zl", "Zp"):
            out.append(ch.encode("unicode_escape").decode("ascii"))
        else:
            out.append(ch)
    return "".join(out)


class BlockflowError(Exception):
    """Base class of every error blockflow raises on purpose."""


class BlockDefinitionError(BlockflowError):
    """A block class does not satisfy the block contract (raised when the class is defined)."""


MAX_MESSAGE_CHARS = 2000
MAX_PROBLEMS_SHOWN = 100  # in the message; ``problems`` keeps every one


def _cap(text: str) -> str:
    if len(text) <= MAX_MESSAGE_CHARS:
        return text
    return text[: MAX_MESSAGE_CHARS - 30] + f"... ({len(text)} characters)"


@dataclass(frozen=True)
class Location:
    """Where in a diagram file something was written (1-based line and column)."""

    file: str
    line: int = 0
    column: int = 0

    def __str__(self) -> str:
        if self.line:
            return f"{self.file}:{self.line}:{self.column}"
        return self.file


@dataclass(frozen=True)
class Problem:
    """One diagnosed problem; ``code`` is a stable identifier that tests pin."""

    code: str
    subject: str
    message: str
    location: Location | None = None
    expected: str | None = None
    got: str | None = None
    hint: str | None = None

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        text = f"{where}{self.subject}: {self.message}"
        if self.expected is not None and self.got is not None:
            text += f"; expected {self.expected}, got {self.got}"
        elif self.expected is not None or self.got is not None:
            text += f"; expected {self.expected}" if self.got is None else f"; got {self.got}"
        text = printable(_cap(text))
        if self.hint:
            text += f"\n    hint: {printable(_cap(self.hint))}"
        return text


class DiagramError(BlockflowError):
    """One or more problems in a diagram; ``problems`` holds every one that was found."""

    def __init__(self, problems: Iterable[Problem]):
        self.problems = list(problems)
        n = len(self.problems)
        head = f"{n} problem{'s' if n != 1 else ''} in diagram"
        shown = "\n".join(f"  {p}" for p in self.problems[:MAX_PROBLEMS_SHOWN])
        if n > MAX_PROBLEMS_SHOWN:
            shown += f"\n  ... and {n - MAX_PROBLEMS_SHOWN} more"
        super().__init__(head + ":\n" + shown)

    @property
    def codes(self) -> list[str]:
        return [p.code for p in self.problems]


class SimulationError(BlockflowError):
    """A run could not continue (non-finite value, solver failure)."""

    def __init__(
        self,
        message: str,
        *,
        block: str | None = None,
        variable: str | None = None,
        time: float | None = None,
    ):
        self.block = block
        self.variable = variable
        self.time = time
        super().__init__(message)


class ProblemList:
    """Collects problems while a phase runs, so that all of them are reported at once."""

    def __init__(self) -> None:
        self.items: list[Problem] = []
        #: globals whose own value is a reported problem: what uses them is not reported again
        self.failed_globals: set[str] = set()

    def add(self, code: str, subject: str, message: str, **kw: object) -> None:
        self.items.append(Problem(code, subject, message, **kw))  # type: ignore[arg-type]

    def unknown_key(
        self,
        code: str,
        subject: str,
        message: str,
        key: str,
        allowed: Sequence[str],
        location: Location,
    ) -> None:
        """A key that is not one of ``allowed``: the list as expected, a close match as hint."""
        self.add(
            code,
            subject,
            message,
            location=location,
            expected=", ".join(allowed),
            got=key,
            hint=suggest(key, allowed),
        )

    def raise_if_any(self) -> None:
        if self.items:
            raise DiagramError(self.items)

    def __bool__(self) -> bool:
        return bool(self.items)


MAX_SUGGEST_CHOICES = 200
#: after this many problems, hints that search names are left out (each search costs)
MAX_SUGGESTIONS = 50


def suggest(name: str, choices: Iterable[str]) -> str | None:
    """A 'did you mean' hint for a misspelt name, or None when nothing is close."""
    if len(name) > 100:
        return None  # difflib is quadratic; no real name is this long
    choices = list(choices)
    if len(choices) > MAX_SUGGEST_CHOICES:  # a huge diagram: only names that look alike
        head = name[:1].lower()
        choices = [c for c in choices if c[:1].lower() == head and abs(len(c) - len(name)) <= 3][
            :MAX_SUGGEST_CHOICES
        ]
    close = difflib.get_close_matches(name, choices, n=3, cutoff=0.6)
    if not close:
        lowered = {c.lower(): c for c in choices}
        if name.lower() in lowered:
            close = [lowered[name.lower()]]
    if not close:
        return None
    return "did you mean " + " or ".join(repr(c) for c in close) + "?"
