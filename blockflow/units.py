"""Units: YAML values such as ``160 mm``, ``9 MPa``, ``0.5 * bore`` become SI floats.

pint parses and converts (its parser is a tokenizer, never Python ``eval``).  A bare number is
taken as SI in the unit the declaration expects.  Names of diagram globals may appear in
expressions; a global shadows a unit of the same name inside expressions.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import math
import numbers
import os
import re
import tempfile
import tokenize
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .angles import check_angle
from .errors import suggest
from .unit_text import pretty

if TYPE_CHECKING:
    import pint
    from pint import pint_eval
else:

    class _LazyModule:
        """A module imported on its first attribute access (pint costs ~0.3 s to import, and a
        warm compiled run needs none of it: the block library's declarations are checked
        against the units already known, :func:`check_unit`); the global then names the
        module itself."""

        def __init__(self, global_name: str, module: str) -> None:
            self._global, self._module = global_name, module

        def __getattr__(self, attr: str) -> Any:
            module = importlib.import_module(self._module)
            globals()[self._global] = module
            return getattr(module, attr)

    pint = _LazyModule("pint", "pint")
    pint_eval = _LazyModule("pint_eval", "pint.pint_eval")

_SIGNAL_UNITS = ("", "1", "-")
#: a parameter declared in unit "1" is a pure number: a unit with a dimension is refused
DIMENSIONLESS = "1"
#: limits that keep a tiny hostile value ('9**9**9**9', a 100 kB unit string) fast to refuse
MAX_EXPRESSION_CHARS = 1000
MAX_NESTING = 32
MAX_UNIT_EXPONENT = 64.0


def cache_folder() -> Path | None:
    """Where pint keeps its parsed unit definitions between runs (building the registry from
    the text takes ~0.2 s, loading it ~0.02 s): ``$XDG_CACHE_HOME/blockflow/pint-<version>``,
    by default ``~/.cache/blockflow/...``; None (no cache) when that folder cannot be made or
    written."""
    try:
        base = os.environ.get("XDG_CACHE_HOME", "")
        root = Path(base) if os.path.isabs(base) else Path.home() / ".cache"
        folder = root / "blockflow" / f"pint-{pint_version()}"
        folder.mkdir(parents=True, exist_ok=True)
        return folder if os.access(folder, os.W_OK | os.X_OK) else None
    except (OSError, RuntimeError, ValueError):  # RuntimeError: no home folder
        return None


@functools.cache
def pint_version() -> str:
    """pint's installed version, without importing pint: the name of its ``.dist-info`` folder
    beside the package (``pint-0.25.3.dist-info``), else pint's own ``__version__``."""
    import importlib.util

    spec = importlib.util.find_spec("pint")
    if spec is not None and spec.origin:
        site = Path(spec.origin).parent.parent
        try:
            found = sorted(n for n in os.listdir(site) if re.fullmatch(r"pint-[^-]+\.dist-info", n))
        except OSError:
            found = []
        if len(found) == 1:
            return found[0][len("pint-") : -len(".dist-info")]
    return str(importlib.import_module("pint").__version__)


@functools.cache
def registry() -> pint.UnitRegistry:
    folder = cache_folder()
    try:
        ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=folder)
    except Exception:  # noqa: BLE001 - a damaged or half-written cache: rebuild it once
        try:
            for f in folder.glob("*.*") if folder else ():  # the folder holds pint's files only
                if f.suffix in (".json", ".pickle"):
                    f.unlink(missing_ok=True)
            ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=folder)
        except Exception:  # noqa: BLE001 - still failing: no cache
            ureg = pint.UnitRegistry(autoconvert_offset_to_baseunit=True)
    # hydraulic engineers write these; pint lacks or spells them differently
    ureg.define("lpm = liter / minute = Lpm")
    ureg.define("cc = centimeter ** 3")
    ureg.define("@alias revolution = rev")
    return ureg


class UnitProblem(ValueError):
    """A value or expression could not be read or has the wrong dimension."""

    def __init__(
        self,
        message: str,
        expected: str | None = None,
        got: str | None = None,
        hint: str | None = None,
    ):
        super().__init__(message)
        self.expected = expected
        self.got = got
        self.hint = hint


def is_signal_unit(unit: str) -> bool:
    return unit in _SIGNAL_UNITS


FUNCTION_NAMES = frozenset({"max", "min", "sqrt", "abs"})
TEMP_PREFIX = "__bf"  # names of function results inside an expression; no global may start so
_FUNCTION_NAME = re.compile(r"\b(max|min|sqrt|abs)\s*\(")


def _call_arguments(text: str, open_at: int) -> tuple[list[str], int]:
    """Top-level comma-separated arguments of the call whose '(' is at ``open_at``."""
    depth, start, args = 0, open_at + 1, []
    for k in range(open_at, len(text)):
        ch = text[k]
        if ch == "(":
            depth += 1
        elif ch == ")":
            depth -= 1
            if depth == 0:
                args.append(text[start:k])
                return [x for x in args if x.strip()], k + 1
        elif ch == "," and depth == 1:
            args.append(text[start:k])
            start = k + 1
    raise UnitProblem(f"unbalanced parentheses in {text!r}")


def _functions(text: str, values: dict[str, pint.Quantity]) -> tuple[str, dict[str, pint.Quantity]]:
    """Evaluate ``max(a, b, ...)``, ``min``, ``sqrt``, ``abs``, which pint's parser lacks; each
    result becomes a temporary name the rest of the expression refers to."""
    values = dict(values)
    while (m := _FUNCTION_NAME.search(text)) is not None:
        texts, end = _call_arguments(text, m.end() - 1)
        args = [quantity(a, values) for a in texts]
        fn = m[1]
        if not args or (fn in ("sqrt", "abs") and len(args) != 1):
            raise UnitProblem(
                f"{fn}() takes {'one argument' if fn in ('sqrt', 'abs') else 'arguments'}"
            )
        if fn == "sqrt" and args[0].magnitude < 0:
            raise UnitProblem("sqrt() of a negative value", "a value >= 0", f"{args[0]:~P}")
        try:
            if fn in ("max", "min"):
                mags = [a.to(args[0].units).magnitude for a in args]
                result = args[mags.index(max(mags) if fn == "max" else min(mags))]
            elif fn == "sqrt":
                result = args[0] ** 0.5
            else:
                result = abs(args[0])
        except pint.DimensionalityError as exc:
            raise UnitProblem(f"{fn}() of values with different dimensions: {exc}") from None
        name = f"{TEMP_PREFIX}{len(values)}__"
        values[name] = result
        text = text[: m.start()] + name + text[end:]
    return text, values


def _short(text: str) -> str:
    return repr(text if len(text) <= 60 else text[:40] + "...")


def _check_text(text: str) -> None:
    """Refuse, before any evaluation, what would be slow or deep to evaluate."""
    if len(text) > MAX_EXPRESSION_CHARS:
        raise UnitProblem(
            f"value of {len(text)} characters is too long",
            f"at most {MAX_EXPRESSION_CHARS} characters",
            _short(text),
        )
    if not text.strip():
        raise UnitProblem("empty value", "a number or 'value unit'", repr(text))
    depth = 0
    for ch in text:
        depth += (ch == "(") - (ch == ")")
        if depth > MAX_NESTING:
            raise UnitProblem(
                "parentheses nested too deeply", f"at most {MAX_NESTING} levels", _short(text)
            )


def _plain_number(x: Any) -> float:
    if isinstance(x, pint.Quantity):
        if x.dimensionless:
            return float(x.to("").magnitude)
        raise UnitProblem(f"an exponent must be a plain number, not {x:~P}")
    return float(x)


def _power(left: Any, right: Any) -> Any:
    """``**`` with float arithmetic (an integer power tower overflows at once instead of
    computing a number with millions of digits) and a bounded exponent of a unit."""
    exp = _plain_number(right)
    if isinstance(left, pint.Quantity):
        if not left.unitless and abs(exp) > MAX_UNIT_EXPONENT:
            raise UnitProblem(f"exponent {exp:g} of a unit is too large")
        return left.__class__(float(left.magnitude), left.units) ** exp
    return float(left) ** exp


@functools.cache
def _binary() -> dict[str, Any]:
    return dict(pint_eval._BINARY_OPERATOR_MAP, **{"**": _power})


_OPERATORS = frozenset({"+", "-", "*", "/", "**", "(", ")"})
_END = (tokenize.NEWLINE, tokenize.NL, tokenize.ENDMARKER, tokenize.INDENT, tokenize.DEDENT)
#: what "did you mean" offers for a misspelt unit
COMMON_UNITS = (
    *("m", "mm", "um", "cm", "km", "s", "ms", "us", "min", "h", "Hz", "kHz", "rpm"),
    *("kg", "g", "N", "kN", "Pa", "kPa", "MPa", "GPa", "bar", "mbar", "psi", "L", "mL", "cc"),
    *("lpm", "deg", "rad", "W", "kW", "J", "V", "A", "percent"),
)
#: names that are neither units nor globals but mean a number everywhere
CONSTANTS = frozenset({"pi"})
_SUPERSCRIPTS = re.compile("(⁻?[⁰¹²³⁴-⁹]+)")
_PLAIN_DIGITS = str.maketrans("⁰¹²³⁴⁵⁶⁷⁸⁹⁻", "0123456789-")
_PERCENT = re.compile(r"(\d\.?)\s*%")


def _prepare(text: str) -> str:
    """Unicode spellings to pint's plain syntax, keeping every space where it was (spaces decide
    where a unit ends): ``m²`` -> ``m**2``, ``N·m`` -> ``N*m``, ``^`` -> ``**``,
    ``90°`` -> ``90degree``, ``50 %`` -> ``50 percent``."""
    text = _SUPERSCRIPTS.sub(lambda m: "**" + m[1].translate(_PLAIN_DIGITS), text)
    text = text.replace("·", "*").replace("^", "**").replace("°", "degree")
    return _PERCENT.sub(r"\1 percent", text)


#: no unit's name is longer (pint's longest, with a prefix, is ~40 characters); pint's parse of
#: a long unknown word tries every prefix and suffix split, seconds for a 10 000-character name
MAX_UNIT_NAME = 64


@functools.cache
def is_unit(name: str) -> bool:
    """Whether pint reads ``name`` as a unit (with prefixes: ``kN``, ``um``, ``MPa``)."""
    if len(name) > MAX_UNIT_NAME:
        return False
    try:
        registry().parse_units(name)
    except Exception:  # noqa: BLE001 - pint raises several kinds for a name it does not know
        return False
    return True


def unit_name(name: str) -> str:
    """pint's long name of a unit: ``ps`` -> ``picosecond``."""
    try:
        return str(registry().parse_units(name))
    except Exception:  # noqa: BLE001
        return name


def _attached(a: Any, b: Any) -> bool:
    return a.end == b.start


def _classify(tokens: list[Any], names: Any) -> dict[int, str]:
    """Which NAME tokens (by index) are units and which are globals: the one rule of values.

    A unit is the word right after a number (``10 kN``, ``160mm``) and what is joined to it
    without spaces by ``*``, ``/`` and ``**`` (``10 kN/m``, ``5e4 N*s/m``, ``40 mm**2/s``), or
    written after it with a space (``3 N m``); ``100 1/s`` is a rate.  Inside that unit a
    word is always the unit, whatever globals exist.  Every other word is a global (or ``pi``,
    or a function).  A word right after a number that is no unit but a global multiplies
    (``0.5 bore``)."""
    kinds: dict[int, str] = {}
    in_unit = unit_before = False  # unit_before: the operand before an operator was a unit
    prev: Any = None
    for k, tok in enumerate(tokens):
        if tok.string in ("*", "/"):
            unit_before = in_unit
        if tok.type == tokenize.NAME:
            name = tok.string
            after_number = prev is not None and prev.type == tokenize.NUMBER
            continues = (
                in_unit
                and prev is not None
                and (
                    prev.type == tokenize.NAME
                    or (prev.string in ("*", "/") and _attached(prev, tok))
                )
            )
            if name.startswith(TEMP_PREFIX):
                kinds[k], in_unit = "global", False
            elif after_number or continues:
                if is_unit(name):
                    kinds[k], in_unit = "unit", True
                elif name in names:
                    kinds[k], in_unit = "global", False
                else:
                    raise UnitProblem(
                        f"unknown unit {name!r}",
                        "a unit pint knows (mm, MPa, L/min, N*s/m, ...) or a global",
                        repr(name),
                        hint=suggest(name, [*COMMON_UNITS, *names]),
                    )
            elif name in names:
                kinds[k], in_unit = "global", False
            elif name in CONSTANTS:
                kinds[k], in_unit = "unit", False
            elif is_unit(name):
                spaced = prev is not None and prev.string in ("*", "/") and unit_before
                raise UnitProblem(
                    f"{name!r} is no global of this diagram; as a unit ({unit_name(name)}) it "
                    "needs a number before it",
                    f"a global named {name!r}, or a number and the unit: '1 {name}'",
                    repr(name),
                    hint="a unit ends at a space: join its parts ('9.81 m/s**2', '5e4 N*s/m')"
                    if spaced
                    else f"a unit follows its number ('1 {name}', '2 1/{name}'); a name "
                    "elsewhere in a value is a global (define it under 'parameters:')",
                )
            else:
                raise UnitProblem(f"undefined global {name!r}", hint=suggest(name, names))
        elif tok.type == tokenize.NUMBER:
            # '100 1/s': a '1' written after the number begins a unit
            in_unit = (
                prev is not None
                and prev.type == tokenize.NUMBER
                and tok.string == "1"
                and not _attached(prev, tok)
            ) or (in_unit and prev is not None and prev.string == "**")
        elif tok.string in ("*", "/", "**"):
            in_unit = in_unit and prev is not None and _attached(prev, tok)
        else:
            in_unit = False
        prev = tok
    return kinds


def _tokens(text: str) -> list[Any]:
    tokens = [t for t in pint_eval.tokenizer(text.strip()) if t.type not in _END]
    for tok in tokens:
        if tok.type == tokenize.OP and tok.string not in _OPERATORS:
            raise UnitProblem(
                f"{tok.string!r} is not an operator of values",
                "numbers, units and globals with + - * / ** ( )",
                _short(text),
            )
        if tok.type not in (tokenize.OP, tokenize.NAME, tokenize.NUMBER):
            raise UnitProblem(
                f"{tok.string!r} cannot appear in a value",
                "numbers, units and globals with + - * / ** ( )",
                _short(text),
            )
    return tokens


def referenced_globals(text: str, names: Any) -> set[str]:
    """The globals a value uses under the rule of :func:`_classify` (``10 kN/m`` uses no
    global ``m``); an unreadable value refers to every known name it mentions."""
    try:
        tokens = _tokens(_prepare(text))
        kinds = _classify(tokens, names)
    except (UnitProblem, tokenize.TokenError, SyntaxError, IndentationError):
        return {n for n in _word_set(text) if n in names}
    return {tokens[k].string for k, kind in kinds.items() if kind == "global"}


def shadowed_globals(text: str, names: Any) -> set[str]:
    """Globals whose name a value uses as a unit (``10 kN/m`` with a global ``m``)."""
    try:
        tokens = _tokens(_prepare(text))
        kinds = _classify(tokens, names)
    except (UnitProblem, tokenize.TokenError, SyntaxError, IndentationError):
        return set()
    return {tokens[k].string for k, kind in kinds.items() if kind == "unit"} & set(names)


def _word_set(text: str) -> set[str]:
    return set(re.findall(r"[A-Za-z_]\w*", text))


def _parse(ureg: pint.UnitRegistry, text: str, values: dict[str, pint.Quantity]) -> Any:
    """Evaluate ``text`` with the names classified by :func:`_classify`: integers read as
    floats, a safe ``**``, implicit products made explicit."""
    tokens = _tokens(_prepare(text))
    kinds = _classify(tokens, values)
    stream: list[Any] = []
    operand_end = (tokenize.NAME, tokenize.NUMBER)
    for k, tok in enumerate(tokens):
        if stream:
            last = stream[-1]
            if (last.type in operand_end or last.string == ")") and (
                tok.type in operand_end or tok.string == "("
            ):
                stream.append(tokenize.TokenInfo(tokenize.OP, "*", last.end, tok.start, ""))
        if tok.type == tokenize.NAME:
            tok = tok._replace(string=("G" if kinds[k] == "global" else "U") + tok.string)
        stream.append(tok)

    def token(tok: Any) -> Any:
        if tok.type == tokenize.NAME:
            kind, name = tok.string[0], tok.string[1:]
            if kind == "G":
                return ureg.Quantity(values[name])
            return ureg.Quantity(1.0, name)  # pi too: pint's unit, exact in conversions
        value = ureg._eval_token(tok)
        if isinstance(value, int) and not isinstance(value, bool):
            return float(value)  # OverflowError for an integer beyond the float range
        return value

    if not stream:
        raise UnitProblem("empty value", "a number or 'value unit'", repr(text))
    end = stream[-1].end
    stream.append(tokenize.TokenInfo(tokenize.ENDMARKER, "", end, end, ""))
    return pint_eval.build_eval_tree(iter(stream)).evaluate(token, bin_op=_binary())


def _real(q: pint.Quantity, text: Any) -> pint.Quantity:
    m = q.magnitude
    if isinstance(m, complex) or not isinstance(m, numbers.Real):
        raise UnitProblem("not a real number", "a real value", f"{m!r} from {_short(str(text))}")
    return q


def quantity(text: Any, values: dict[str, pint.Quantity] | None = None) -> pint.Quantity:
    """Parse a number, a ``number unit`` string or an arithmetic expression into a Quantity.

    Expressions may call ``max``, ``min``, ``sqrt`` and ``abs``.
    """
    ureg = registry()
    values = {k: v for k, v in (values or {}).items() if isinstance(v, pint.Quantity)}
    if isinstance(text, bool):
        raise UnitProblem(
            "a boolean is not a number", "a number or 'value unit'", repr(text).lower()
        )
    if isinstance(text, int | float):
        try:
            return ureg.Quantity(float(text))
        except OverflowError:
            raise UnitProblem("number too large", "a finite number", _short(str(text))) from None
    if not isinstance(text, str):
        raise UnitProblem("not a number or quantity", "a number or 'value unit'", repr(text))
    _check_text(text)
    original = text
    if "(" in text:
        text, values = _functions(text, values)
    try:
        q = _parse(ureg, text, values)
    except UnitProblem:
        raise
    except pint.UndefinedUnitError as exc:
        names = ", ".join(sorted(exc.unit_names)) if hasattr(exc, "unit_names") else str(exc)
        raise UnitProblem(f"unknown unit or undefined global {names!s}") from None
    except (pint.DimensionalityError, pint.DefinitionSyntaxError, SyntaxError) as exc:
        raise UnitProblem(f"cannot evaluate {_short(original)}: {exc}") from None
    except (OverflowError, ZeroDivisionError) as exc:
        what = "overflow" if isinstance(exc, OverflowError) else "division by zero"
        raise UnitProblem(f"cannot evaluate {_short(original)}: {what}") from None
    except Exception as exc:  # pint raises plain exceptions for malformed input
        raise UnitProblem(
            f"cannot evaluate {_short(original)}: {type(exc).__name__}: {str(exc)[:200]}"
        ) from None
    if not isinstance(q, pint.Quantity):
        try:
            q = ureg.Quantity(float(q))
        except (TypeError, ValueError):
            raise UnitProblem(
                "not a real number", "a real value", f"{q!r} from {_short(original)}"
            ) from None
    return _real(q, original)


def to_si(q: pint.Quantity, unit: str) -> float:
    """Convert to the expected SI unit; a bare number is taken as already SI.

    A signal (unit ``""``) takes any unit and is converted to SI base units; a pure number (unit
    ``"1"``) takes a bare number or a dimensionless one (``50 %``); any other unit needs a value
    of its dimension (``1 deg`` is no time) and its power of angle (``25 Hz`` is no speed in
    rad/s: ``blockflow.angles``)."""
    ureg = registry()
    bare = q.units == ureg.dimensionless
    try:
        if unit == DIMENSIONLESS:
            if not q.dimensionless:
                raise UnitProblem(
                    "wrong dimension: a pure number takes no unit",
                    expected="a number without a unit (dimensionless)",
                    got=f"{q:~P} ({q.dimensionality})",
                )
            value = q.to("").magnitude
        elif is_signal_unit(unit):
            # signals carry whatever the user means; a unit, if given, becomes SI base units
            value = q.to_base_units().magnitude
        elif bare:
            value = q.magnitude
        else:
            value = q.to(unit).magnitude
            check_angle(q, unit)
        value = float(value)
    except pint.DimensionalityError:
        got = f"{q:~P}" if not bare else str(q.magnitude)
        raise UnitProblem(
            "wrong dimension",
            expected=f"a value in {pretty(unit)} ({ureg.Unit(unit).dimensionality})",
            got=f"{got} ({q.dimensionality})",
        ) from None
    except (TypeError, OverflowError):
        raise UnitProblem("not a real number", "a finite real value", repr(q.magnitude)) from None
    if not math.isfinite(value):
        raise UnitProblem("value is not finite", "a finite number", repr(value))
    return value


def parse_si(text: Any, unit: str, values: dict[str, pint.Quantity] | None = None) -> float:
    """``parse_si('160 mm', 'm') == 0.16``.

    A text that names no global (``9 MPa``, ``2 * 5 ms``) has one value whatever the globals:
    it is parsed once per process (a sweep's worker reads the same diagram each run; pint's
    parse is most of a load).  A text that fails is parsed again with the globals, for the
    error that names them."""
    if isinstance(text, str) and len(text) <= MAX_LITERAL_CACHED:
        if not values or not any(w in values for w in _word_set(text)):
            try:
                return _literal_si(text, unit)
            except UnitProblem:
                pass
    return to_si(quantity(text, values), unit)


#: the longest text :func:`parse_si` remembers (a few hundred distinct texts per diagram)
MAX_LITERAL_CACHED = 200


@functools.lru_cache(maxsize=8192)
def _literal_si(text: str, unit: str) -> float:
    return to_si(quantity(text), unit)  # a float: nothing a caller can change


def check_unit(unit: str) -> None:
    """Raise ValueError when ``unit`` is not a unit pint knows (used by block declarations).

    A unit pint accepted once is remembered on disk (:func:`_known_units`), so importing the
    block library does not import pint; an unknown unit always goes to pint, which raises."""
    if is_signal_unit(unit) or unit in _known_units():
        return
    registry().Unit(unit)
    _remember_unit(unit)


@functools.cache
def _known_units_file() -> Path | None:
    """The file of units pint has accepted, for this pint and these definitions (this module's
    source: it defines ``lpm`` and ``cc``): a new pint or a changed module gives a new file."""
    folder = cache_folder()
    if folder is None:
        return None
    stamp = hashlib.sha256(Path(__file__).read_bytes() + pint_version().encode()).hexdigest()
    return folder / f"known-units-{stamp[:16]}.txt"


@functools.cache
def _known_units() -> set[str]:
    path = _known_units_file()
    try:
        return set(path.read_text(encoding="utf-8").split("\n")) - {""} if path else set()
    except (OSError, UnicodeDecodeError):
        return set()


def _remember_unit(unit: str) -> None:
    """Add ``unit`` to the file (written to a temporary name and renamed: another process
    reads the old file or the new one, never half of one)."""
    known = _known_units()
    known.add(unit)
    path = _known_units_file()
    if path is None or "\n" in unit or len(unit) > MAX_EXPRESSION_CHARS:
        return
    try:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".known-units-", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write("\n".join(sorted(known)) + "\n")
        os.replace(tmp, path)
    except OSError:  # a read-only cache: pint is asked again next time
        pass


def parse_rule(rule: str, names: set[str]) -> ast.expr:
    """Check a unit rule when a block class is defined: names, ``* / **`` and ``same(...)``
    (here, not in ``signal_units``, which loads the diagram's modules: defining a block class
    imports this module only; its units are checked by :func:`check_unit`)."""
    tree = ast.parse(rule, mode="eval").body

    def check(node: ast.AST) -> None:
        if isinstance(node, ast.Name):
            if node.id not in names:
                check_unit(node.id)  # raises for an unknown name
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Mult | ast.Div):
            check(node.left)
            check(node.right)
        elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
            check(node.left)
            if not (isinstance(node.right, ast.Constant) and isinstance(node.right.value, int)):
                raise ValueError("an exponent in a unit rule is an integer")
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            if node.func.id != "same" or not node.args or node.keywords:
                raise ValueError("the only function of a unit rule is same(a, b, ...)")
            for a in node.args:
                check(a)
        elif isinstance(node, ast.Constant) and node.value == 1:
            pass
        else:
            raise ValueError(f"not allowed in a unit rule: {ast.unparse(node)!r}")

    check(tree)
    return tree
