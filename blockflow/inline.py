"""Inline small block functions into the generated model code.

A block function whose body is a single ``return (expr, ...)`` (a gain, a lag's derivative, a
piston's flow) costs more to call than to compute.  Its returned expressions are parsed once,
and the generator writes them into the model with the argument names replaced by the actual
argument expressions, computing only the outputs the schedule needs.  The arithmetic is the
same operations in the same order, so results are bit-identical to calling the function.
Anything else (several statements, closures, defaults, names that are not arguments, module
constants, modules or a few builtins) is called as before.
"""

from __future__ import annotations

import ast
import builtins
import copy
import functools
import inspect
import math
import re
import textwrap
import types
from dataclasses import dataclass
from typing import Any

ALLOWED_BUILTINS = ("abs", "min", "max", "float", "int", "pow")
_SCOPING = (
    ast.Lambda,
    ast.NamedExpr,
    ast.ListComp,
    ast.SetComp,
    ast.DictComp,
    ast.GeneratorExp,
    ast.Await,
    ast.Yield,
    ast.YieldFrom,
)


@dataclass(frozen=True)
class Template:
    args: tuple[str, ...]
    returns: tuple[ast.expr, ...]
    #: names the expressions use besides the arguments, with their values
    free: tuple[tuple[str, Any], ...]


def parse_plain(fn: Any) -> tuple[ast.FunctionDef, list[ast.stmt]] | None:
    """The definition of a plain function of positional arguments (no closure, no defaults)
    and its statements without docstrings, or None."""
    if not isinstance(fn, types.FunctionType) or fn.__closure__ or fn.__defaults__:
        return None
    try:
        fdef = ast.parse(textwrap.dedent(inspect.getsource(fn))).body[0]
    except (OSError, TypeError, SyntaxError, IndexError):
        return None
    if not isinstance(fdef, ast.FunctionDef):
        return None
    a = fdef.args
    if a.vararg or a.kwarg or a.kwonlyargs or a.posonlyargs or a.defaults:
        return None
    body = [
        s for s in fdef.body if not (isinstance(s, ast.Expr) and isinstance(s.value, ast.Constant))
    ]
    return fdef, body


@functools.cache
def template(fn: Any) -> Template | None:
    """The returned expressions of ``fn`` if it can be inlined, else None."""
    parsed = parse_plain(fn)
    if parsed is None:
        return None
    fdef, body = parsed
    a = fdef.args
    if len(body) != 1 or not isinstance(body[0], ast.Return):
        return None
    value = body[0].value
    if not isinstance(value, ast.Tuple) or any(isinstance(e, ast.Starred) for e in value.elts):
        return None
    args = tuple(x.arg for x in a.args)
    free: dict[str, Any] = {}
    for node in ast.walk(value):
        if isinstance(node, _SCOPING):
            return None
        if isinstance(node, ast.Name) and node.id not in args:
            if node.id in fn.__globals__:
                free[node.id] = fn.__globals__[node.id]
            elif node.id in ALLOWED_BUILTINS:
                free[node.id] = getattr(builtins, node.id)
            else:
                return None
    return Template(args, tuple(value.elts), tuple(sorted(free.items())))


class _Substitute(ast.NodeTransformer):
    def __init__(self, args: dict[str, ast.expr], names: dict[str, ast.expr]):
        self.args = args
        self.names = names

    def visit_Name(self, node: ast.Name) -> ast.expr:
        if node.id in self.args:
            return copy.deepcopy(self.args[node.id])
        return copy.deepcopy(self.names[node.id])


def expand(t: Template, k: int, args: list[str], namespace: dict[str, Any], module: str) -> str:
    """Source of returned expression ``k`` with ``args`` (source strings, in argument order)
    substituted; free names become literals (numbers) or entries of ``namespace``.

    The arguments are not parsed: each becomes a placeholder name in the template, replaced by
    the parenthesised argument text after unparsing.  A parenthesised operand is exactly what
    substituting its tree would give (the same operations in the same order), and an argument
    that sums thousands of drivers costs no recursion here.  The unparsed template is made once
    per template, expression and module (a sweep's worker generates the same model each run)."""
    text, entries = _unparsed(t, k, module)
    namespace.update(entries)
    return _PLACEHOLDER.sub(lambda m: f"({args[int(m[1])]})", text)


#: (id(template), k, module) -> (template, text with placeholders, namespace entries); the
#: templates live as long as :func:`template`'s cache, the check of identity is for safety
_UNPARSED: dict[tuple[int, int, str], tuple[Template, str, tuple[tuple[str, Any], ...]]] = {}


def _unparsed(t: Template, k: int, module: str) -> tuple[str, tuple[tuple[str, Any], ...]]:
    found = _UNPARSED.get((id(t), k, module))
    if found is not None and found[0] is t:
        return found[1], found[2]
    arg_nodes: dict[str, ast.expr] = {
        name: ast.Name(f"_bf_arg{n}_", ast.Load()) for n, name in enumerate(t.args)
    }
    names: dict[str, ast.expr] = {}
    entries: list[tuple[str, Any]] = []
    for name, value in t.free:
        if (
            isinstance(value, bool)
            or not isinstance(value, int | float)
            or not math.isfinite(value)
        ):
            key = f"G_{module.replace('.', '_')}_{name}"
            entries.append((key, value))
            names[name] = ast.Name(key, ast.Load())
        else:
            names[name] = ast.parse(repr(value), mode="eval").body
    tree = _Substitute(arg_nodes, names).visit(copy.deepcopy(t.returns[k]))
    text = ast.unparse(ast.fix_missing_locations(tree))
    _UNPARSED[(id(t), k, module)] = (t, text, tuple(entries))
    return text, tuple(entries)


_PLACEHOLDER = re.compile(r"\b_bf_arg(\d+)_\b")
