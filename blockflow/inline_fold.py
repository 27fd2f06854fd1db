"""Substitution, constant folding and dead-assignment pruning for ``inline_body.py``.

An inlined body's expressions are rewritten into the caller's names and the run's constants
(``Substitute``); a pure function of literals (``math.sqrt(2.0 / rho)``, ``int(signs)``, an item
of a module's tuple of numbers) becomes its value, computed by the same function on the same
floats; tests whose operands are then literals fold to their value (``fold``: comparisons,
``not``, ``and``/``or`` and ``x if c else y``).  Arithmetic is never rewritten (Python's
compiler folds literal arithmetic itself), so no result changes.  Assignments nothing reads
afterwards are dropped (``prune``: the block functions and their helpers are pure).
"""

from __future__ import annotations

import ast
import builtins
import copy
import math
import operator
import types
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .inline_body import BodyInliner

NOVALUE = object()


def target_names(target: ast.expr) -> list[str] | None:
    if isinstance(target, ast.Name):
        return [target.id]
    if isinstance(target, ast.Tuple) and all(isinstance(e, ast.Name) for e in target.elts):
        return [e.id for e in target.elts]  # type: ignore[attr-defined]
    return None


def constant(value: Any) -> ast.expr | None:
    """A literal for a finite number or a bool of the run (None for anything else)."""
    if isinstance(value, bool):
        return ast.Constant(value)
    if isinstance(value, int | float) and math.isfinite(value):
        # as the builtin type: a numpy float's repr is np.float64(...), a call
        plain = int(value) if isinstance(value, int) else float(value)
        return ast.parse(repr(plain), mode="eval").body
    return None


# ---- substitution and constant folding ---------------------------------------------------------


class Substitute(ast.NodeTransformer):
    """Rewrites one function's expressions into the caller's names and constants."""

    def __init__(self, gen: BodyInliner, fn: types.FunctionType, env: dict, once=frozenset()):
        self.gen = gen
        self.fn = fn
        self.env = env
        self.once = once

    def propagate(self, target: ast.expr, value: ast.expr) -> bool:
        """``x = literal`` (or ``a, b = lit, lit``) with the names assigned nowhere else: the
        names become the literals, and nothing is written."""
        names = target_names(target) or []
        if isinstance(target, ast.Tuple) and not isinstance(value, ast.Tuple):
            return False
        values = value.elts if isinstance(target, ast.Tuple) else [value]
        if len(values) != len(names) or not all(n in self.once for n in names):
            return False
        consts = [const_value(v) for v in values]
        if any(c is NOVALUE for c in consts):
            return False
        for name, node, const in zip(names, values, consts, strict=True):
            self.env[name] = (node, const)
        return True

    def expr(self, node: ast.expr) -> ast.expr:
        return fold(self.visit(copy.deepcopy(node)))

    def store(self, node: ast.expr) -> ast.expr:
        if isinstance(node, ast.Tuple):
            return ast.Tuple([self.store(e) for e in node.elts], ast.Store())
        assert isinstance(node, ast.Name)
        return ast.Name(self.env[node.id][0].id, ast.Store())

    def visit_Name(self, node: ast.Name) -> ast.expr:
        if node.id in self.env:
            new, value = self.env[node.id]
            new = copy.deepcopy(new)
            if value is not NOVALUE:
                new._bf_value = value  # type: ignore[attr-defined]  # for a helper's arguments
            return new
        value = self.fn.__globals__.get(node.id, NOVALUE)
        if value is NOVALUE:
            value = getattr(builtins, node.id)
        literal = constant(value)
        if literal is not None:
            return literal
        module = self.fn.__module__.replace(".", "_")
        return ast.Name(self.gen._global(f"G_{module}_{node.id}", value), ast.Load())

    def visit_Attribute(self, node: ast.Attribute) -> ast.expr:
        base = node.value
        if isinstance(base, ast.Name) and base.id not in self.env:
            value = self.fn.__globals__.get(base.id)
            if isinstance(value, types.ModuleType) and hasattr(value, node.attr):
                # math.sqrt: the function itself, one lookup fewer per use
                attr = getattr(value, node.attr)
                literal = constant(attr)
                if literal is not None:
                    return literal
                name = f"G_{value.__name__.replace('.', '_')}_{node.attr}"
                return ast.Name(self.gen._global(name, attr), ast.Load())
        if isinstance(base, ast.Name) and base.id in self.env:
            value = getattr(self.env[base.id][1], node.attr, NOVALUE)
            literal = constant(value) if value is not NOVALUE else None
            if literal is not None:  # a field of a parameter group: the run's constant
                return literal
        return self.generic_visit(node)

    def visit_Call(self, node: ast.Call) -> ast.expr:
        """A pure function (``math``'s, ``abs``, ``min``, ``max``, ``int``, ``float``) of
        literals: its value, computed now by the same function on the same floats
        (``sqrt(2.0 / rho)`` once per run instead of once per call).  One that raises stays a
        call, to raise when it runs."""
        self.generic_visit(node)
        fn = self._global_value(node.func)
        if node.keywords or not _pure(fn):
            return node
        values = [literal_value(a) for a in node.args]
        if any(v is NOVALUE for v in values):
            return node
        try:
            result = fn(*values)
        except (ValueError, ArithmeticError, TypeError):
            return node
        literal = constant(result)
        return node if literal is None else literal

    def visit_Subscript(self, node: ast.Subscript) -> ast.expr:
        """An item of a module's tuple of numbers at a literal index (``SIGNS[2]``)."""
        self.generic_visit(node)
        seq = self._global_value(node.value)
        index = literal_value(node.slice)
        if (
            isinstance(node.ctx, ast.Load)
            and isinstance(seq, tuple)
            and type(index) is int
            and -len(seq) <= index < len(seq)
        ):
            literal = _literal_tuple(seq[index])
            if literal is not None:
                return literal
        return node

    def _global_value(self, node: ast.expr) -> Any:
        """What a name written by ``visit_Name``/``visit_Attribute`` holds (a global of the
        generated module: no local may shadow one), else ``NOVALUE``."""
        if isinstance(node, ast.Name):
            return self.gen.namespace.get(node.id, NOVALUE)
        return NOVALUE


_PURE_BUILTINS = (abs, min, max, int, float)
_ARITHMETIC = (ast.Constant, ast.UnaryOp, ast.BinOp, ast.unaryop, ast.operator)


def _pure(fn: Any) -> bool:
    if any(fn is b for b in _PURE_BUILTINS):
        return True
    return isinstance(fn, types.BuiltinFunctionType) and getattr(fn, "__module__", "") == "math"


def literal_value(node: ast.expr) -> Any:
    """The value of arithmetic on number literals (``2.0 / 850.0``, ``-1.5``), evaluated as
    Python evaluates it (which folds such constants when it compiles the code anyway), else
    ``NOVALUE``."""
    for n in ast.walk(node):
        if not isinstance(n, _ARITHMETIC):
            return NOVALUE
        if isinstance(n, ast.Constant) and type(n.value) not in (int, float):
            return NOVALUE
    try:
        code = compile(
            ast.fix_missing_locations(ast.Expression(copy.deepcopy(node))), "<c>", "eval"
        )
        return eval(code, {"__builtins__": {}})  # noqa: S307 - number literals and operators only
    except (ArithmeticError, ValueError, TypeError):
        return NOVALUE


def _literal_tuple(value: Any) -> ast.expr | None:
    """A literal for a number or a (nested) tuple of numbers, else None."""
    if isinstance(value, tuple):
        items = [_literal_tuple(v) for v in value]
        if any(i is None for i in items):
            return None
        return ast.Tuple(items, ast.Load())  # type: ignore[arg-type]
    return constant(value)


_COMPARE = {
    ast.Eq: operator.eq,
    ast.NotEq: operator.ne,
    ast.Lt: operator.lt,
    ast.LtE: operator.le,
    ast.Gt: operator.gt,
    ast.GtE: operator.ge,
}


def const_value(node: ast.expr) -> Any:
    """The value of a constant expression (numbers, comparisons, not/and/or of them), else
    ``NOVALUE``.  Only tests are folded, never arithmetic, so no result changes."""
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float | bool):
        return node.value
    if isinstance(node, ast.UnaryOp):
        v = const_value(node.operand)
        if v is NOVALUE:
            return NOVALUE
        if isinstance(node.op, ast.USub):
            return -v
        if isinstance(node.op, ast.Not):
            return not v
        return NOVALUE
    if isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _COMPARE:
        left, right = const_value(node.left), const_value(node.comparators[0])
        if left is NOVALUE or right is NOVALUE:
            return NOVALUE
        return _COMPARE[type(node.ops[0])](left, right)
    return NOVALUE


def fold(node: ast.expr) -> ast.expr:
    """Folds constant tests: comparisons, ``x if c else y``, ``c and y``, ``c or y``."""
    for field, value in ast.iter_fields(node):
        if isinstance(value, ast.expr):
            setattr(node, field, fold(value))
        elif isinstance(value, list):
            setattr(node, field, [fold(v) if isinstance(v, ast.expr) else v for v in value])
    if isinstance(node, ast.Compare):
        v = const_value(node)
        return ast.Constant(v) if v is not NOVALUE else node
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not):
        v = const_value(node)
        return ast.Constant(v) if v is not NOVALUE else node
    if isinstance(node, ast.IfExp):
        v = const_value(node.test)
        if v is not NOVALUE:
            return node.body if v else node.orelse
    if isinstance(node, ast.BoolOp):
        values = list(node.values)
        while len(values) > 1:
            v = const_value(values[0])
            if v is NOVALUE:
                break
            # ``a and b`` is b when a is true, a when a is false (``or`` the other way)
            if bool(v) == isinstance(node.op, ast.And):
                values.pop(0)
            else:
                return values[0]
        return values[0] if len(values) == 1 else ast.BoolOp(node.op, values)
    return node


# ---- dropping what nothing reads ---------------------------------------------------------------


def prune(stmts: list[ast.stmt], live_out: set[str]) -> list[ast.stmt]:
    """``stmts`` without the assignments whose names nothing after them reads (the code is
    pure: the block functions and their helpers have no side effects)."""
    kept, _ = _prune_block(stmts, set(live_out))
    return kept


def _prune_block(stmts: list[ast.stmt], live: set[str]) -> tuple[list[ast.stmt], set[str]]:
    out: list[ast.stmt] = []
    for s in reversed(stmts):
        if isinstance(s, ast.Pass):
            continue
        if isinstance(s, ast.If):
            body, live_b = _prune_block(s.body, set(live))
            orelse, live_o = _prune_block(s.orelse, set(live))
            if not body and not orelse:
                continue
            live = live_b | live_o | reads(s.test)
            out.append(ast.If(test=s.test, body=body or [ast.Pass()], orelse=orelse))
            continue
        target = s.targets[0] if isinstance(s, ast.Assign) else s.target  # type: ignore[attr-defined]
        names = target_names(target) or []
        if not any(n in live for n in names):
            continue
        if isinstance(s, ast.Assign):
            live -= set(names)
        live |= reads(s.value) | (set(names) if isinstance(s, ast.AugAssign) else set())
        out.append(s)
    out.reverse()
    return out, live


def reads(node: ast.AST) -> set[str]:
    return {n.id for n in ast.walk(node) if isinstance(n, ast.Name)}
