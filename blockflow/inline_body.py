"""Inline whole block functions, and the library helpers they call, into the generated model.

The Python backend pays for every function call (the 20 positional arguments of a spool land,
the frame, the returned tuple), and a block's parameters are constants of a run: a land with
``regime = cubic`` and ``flow_force = off`` still tests both on every call.  ``BodyInliner``
writes a block function's statements into the generated function instead of calling it:

* arguments become the caller's expressions (a local, a literal parameter) or, when the
  expression is not a plain name or number, one temporary evaluated first, in argument order;
* the function's locals get fresh names (``_<block>_<local>``), so nothing leaks between blocks;
* a helper called as the whole right-hand side of an assignment (``q = orifice_flow(...)``,
  ``h, a, q, f = land(...)``) is inlined the same way, recursively;
* an ``if`` whose test is a constant once the parameters are literals keeps only the branch taken
  (``area_model == 0.0``, ``flow_force != 0.0``), and assignments nothing reads are dropped;
* a ``math`` function (or ``abs``/``min``/``max``/``int``/``float``) of literals is its value,
  computed once (``sqrt(2.0 / rho)``; fig11's rhs: 2.17 -> 2.00 us per call, 8 % less);
* early returns become ``if``/``else`` (``if x < 0.0: return a`` followed by the rest), so every
  ``return`` is the last statement on its path and writes the caller's targets.

The operations that remain are the function's own, in its order, on the same values: results are
bit-identical to calling it (``tests/test_inline_body.py`` checks every shipped diagram and
every block at each value of its choice parameters).  A function that does anything else
(loops, raises, subscripts assigned, closures, keyword calls of helpers) is called as before.
The rewriting of expressions, the folding of constant calls and tests and the dropping of
unread assignments are ``inline_fold.py``'s.
"""

from __future__ import annotations

import ast
import copy
import functools
import types
from dataclasses import dataclass
from typing import Any

from .inline import _SCOPING, ALLOWED_BUILTINS, parse_plain
from .inline_fold import (
    NOVALUE,
    Substitute,
    const_value,
    constant,
    prune,
    reads,
    target_names,
)

#: deepest helper nesting written out (block function -> land -> orifice_flow is 3)
MAX_DEPTH = 4

_STATEMENTS = (ast.Assign, ast.AugAssign, ast.If, ast.Return, ast.Pass)
#: what the single-expression inliner refuses, and starred or keyword arguments
_FORBIDDEN = (*_SCOPING, ast.Starred, ast.keyword)


@dataclass(frozen=True)
class Arg:
    """One argument of an inlined call: its source text and, when it is a constant of the run
    (a float parameter written as a literal), its value."""

    text: str
    value: Any = NOVALUE


@dataclass(frozen=True)
class Body:
    """A function that can be inlined: its argument names, its statements with every return in
    tail position, and the names it assigns."""

    fn: types.FunctionType
    args: tuple[str, ...]
    body: tuple[ast.stmt, ...]
    assigned: frozenset[str]
    #: locals assigned exactly once (a constant there replaces the name)
    once: frozenset[str] = frozenset()


# ---- which functions qualify ---------------------------------------------------------------


@functools.cache
def body_of(fn: Any) -> Body | None:
    """The inlinable form of ``fn``, or None when it has to be called."""
    parsed = parse_plain(fn)
    if parsed is None:
        return None
    fdef, stmts = parsed
    a = fdef.args
    body = _tail_returns(stmts)
    if body is None or not _always_returns(body):
        return None
    args = tuple(x.arg for x in a.args)
    _IN_PROGRESS.add(fn)
    try:
        body = _Hoist(fn, {n.id for n in ast.walk(fdef) if isinstance(n, ast.Name)}).block(body)
    finally:
        _IN_PROGRESS.discard(fn)
    assigned: set[str] = set()
    count: dict[str, int] = {}
    for node in ast.walk(ast.Module(body=body, type_ignores=[])):
        if isinstance(node, ast.stmt) and not isinstance(node, _STATEMENTS):
            return None
        if isinstance(node, _FORBIDDEN):
            return None
        if isinstance(node, ast.Assign | ast.AugAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            for target in targets:
                names = target_names(target)
                if names is None:
                    return None
                assigned |= set(names)
                for name in names:
                    count[name] = count.get(name, 0) + 1
    known = set(args) | assigned
    for node in ast.walk(ast.Module(body=body, type_ignores=[])):
        if isinstance(node, ast.Name) and node.id not in known:
            if node.id not in fn.__globals__ and node.id not in ALLOWED_BUILTINS:
                return None
    once = frozenset(n for n, k in count.items() if k == 1 and n not in args)
    return Body(fn, args, tuple(body), frozenset(assigned), once)


_IN_PROGRESS: set[Any] = set()


class _Hoist:
    """Moves the calls of inlinable helpers out of expressions into assignments of their own
    (``return f + _contact(v, x)`` -> ``r = _contact(v, x); return f + r``), where they can be
    inlined.  A call in a branch of ``a if c else b`` or after the first operand of
    ``and``/``or`` stays: it may not run.  The calls keep their order; the rest of the
    expression is pure, so evaluating it after them changes nothing."""

    def __init__(self, fn: types.FunctionType, used: set[str]):
        self.fn = fn
        self.used = used | set(fn.__globals__)
        self.n = 0

    def block(self, stmts: list[ast.stmt]) -> list[ast.stmt]:
        out: list[ast.stmt] = []
        for s in stmts:
            pre: list[ast.stmt] = []
            if isinstance(s, ast.If):
                s = ast.If(self.expr(s.test, pre), self.block(s.body), self.block(s.orelse))
            elif isinstance(s, ast.Assign | ast.AugAssign):
                s.value = self.expr(s.value, pre, top=isinstance(s, ast.Assign))
            elif isinstance(s, ast.Return) and s.value is not None:
                s.value = self.expr(s.value, pre)
            out += pre + [s]
        return out

    def expr(self, node: ast.expr, pre: list[ast.stmt], top: bool = False) -> ast.expr:
        if isinstance(node, ast.IfExp):
            node.test = self.expr(node.test, pre)
            return node
        if isinstance(node, ast.BoolOp):
            node.values[0] = self.expr(node.values[0], pre)
            return node
        for field, value in ast.iter_fields(node):
            if isinstance(value, ast.expr):
                setattr(node, field, self.expr(value, pre))
            elif isinstance(value, list):
                setattr(
                    node,
                    field,
                    [self.expr(v, pre) if isinstance(v, ast.expr) else v for v in value],
                )
        if top or not self._inlinable(node):
            return node
        self.n += 1
        name = f"{node.func.id}_r{self.n}"  # type: ignore[attr-defined]
        while name in self.used:
            self.n += 1
            name = f"{node.func.id}_r{self.n}"  # type: ignore[attr-defined]
        self.used.add(name)
        pre.append(_assign(name, node))
        return ast.Name(name, ast.Load())

    def _inlinable(self, node: ast.expr) -> bool:
        if not isinstance(node, ast.Call) or node.keywords or not isinstance(node.func, ast.Name):
            return False
        callee = self.fn.__globals__.get(node.func.id)
        if (
            callee is self.fn
            or callee in _IN_PROGRESS
            or not isinstance(callee, types.FunctionType)
        ):
            return False
        b = body_of(callee)
        return b is not None and len(b.args) == len(node.args)


def calls_helpers(t: Any) -> bool:
    """Whether a single-expression template (``inline.template``) calls a helper whose body can
    be written out (its expression alone would still call it)."""
    return any(isinstance(v, types.FunctionType) and body_of(v) is not None for _, v in t.free)


def _always_returns(stmts: list[ast.stmt]) -> bool:
    if not stmts:
        return False
    last = stmts[-1]
    if isinstance(last, ast.Return):
        return True
    if isinstance(last, ast.If):
        return _always_returns(last.body) and _always_returns(last.orelse)
    return False


def _tail_returns(stmts: list[ast.stmt]) -> list[ast.stmt] | None:
    """``stmts`` with every return last on its path: ``if c: ...return`` followed by the rest
    becomes ``if c: ... else: rest``.  None when a return cannot be moved there."""
    out: list[ast.stmt] = []
    for i, s in enumerate(stmts):
        rest = stmts[i + 1 :]
        if isinstance(s, ast.Return):
            return out + [s]  # what follows a return is never run
        if isinstance(s, ast.If) and _has_return(s):
            body, orelse = _tail_returns(s.body), _tail_returns(s.orelse)
            if body is None or orelse is None:
                return None
            if rest:
                if _always_returns(body):
                    orelse = _tail_returns(orelse + rest) if orelse else _tail_returns(rest)
                elif orelse and _always_returns(orelse):
                    body = _tail_returns(body + rest)
                else:
                    return None
            if body is None or orelse is None:
                return None
            return out + [ast.If(test=s.test, body=body, orelse=orelse)]
        out.append(s)
    return out


def _has_return(node: ast.AST) -> bool:
    return any(isinstance(n, ast.Return) for n in ast.walk(node))


# ---- writing a call out ----------------------------------------------------------------------


class BodyInliner:
    """Writes inlined function bodies for one generated module.

    ``namespace`` receives the globals the written code needs (helpers still called, ``math``
    functions, tuples); ``taken`` are the names already used (locals, globals, reserved), and
    every name this writes is added to it; ``owner`` maps each temporary to its block."""

    def __init__(self, namespace: dict[str, Any], taken: set[str]):
        self.namespace = namespace
        self.taken = taken
        self.owner: dict[str, str] = {}

    def block_call(
        self, fn: Any, args: list[Arg], targets: list[tuple[int, str]], bid: str
    ) -> list[ast.stmt] | None:
        """Statements that assign ``targets`` (``(index of the returned tuple, local)``) as a
        call ``fn(*args)`` would, or None when ``fn`` cannot be inlined."""
        b = body_of(fn)
        if b is None or len(b.args) != len(args):
            return None
        pre, env = self._bind(b, args, bid)
        stmts = pre + self._body(b, env, bid, ("pick", targets), 1)
        if stmts is None:
            return None
        return prune(stmts, {name for _, name in targets})

    # -- arguments and names --

    def fresh(self, bid: str, name: str) -> str:
        base = f"_{bid}_{name}"
        cand, n = base, 1
        while cand in self.taken:
            n += 1
            cand = f"{base}_{n}"
        self.taken.add(cand)
        self.owner[cand] = bid
        return cand

    def _global(self, base: str, value: Any) -> str:
        """A namespace global holding ``value`` (reused when one already holds it)."""
        cand, n = base, 1
        while True:
            if self.namespace.get(cand, NOVALUE) is value:
                return cand
            if cand not in self.taken and cand not in self.namespace:
                break
            n += 1
            cand = f"{base}_{n}"
        self.namespace[cand] = value
        self.taken.add(cand)
        return cand

    def _bind(self, b: Body, args: list[Arg], bid: str) -> tuple[list[ast.stmt], dict]:
        """Statements evaluating the arguments that need it, and the environment: each name of
        the function -> (the expression that replaces it, its value when a run's constant)."""
        pre: list[ast.stmt] = []
        env: dict[str, tuple[ast.expr, Any]] = {}
        for name, arg in zip(b.args, args, strict=True):
            node = constant(arg.value) if arg.value is not NOVALUE else None
            if node is None and (arg.text.isidentifier() or _number(arg.text)):
                node = ast.parse(arg.text, mode="eval").body
            if node is not None and name not in b.assigned:
                env[name] = (node, arg.value)
                continue
            # evaluated once, in argument order; a known value (a parameter group) is kept, so
            # its fields still fold to literals and the temporary is dropped when unread
            temp = self.fresh(bid, name)
            pre.append(_assign(temp, ast.parse(arg.text, mode="eval").body))
            env[name] = (ast.Name(temp, ast.Load()), arg.value)
        for name in sorted(b.assigned - set(b.args)):
            env[name] = (ast.Name(self.fresh(bid, name), ast.Load()), NOVALUE)
        return pre, env

    def _body(self, b: Body, env: dict, bid: str, ret: tuple, depth: int) -> list[ast.stmt] | None:
        sub = Substitute(self, b.fn, env, b.once)
        out: list[ast.stmt] = []
        for stmt in b.body:
            written = self._stmt(stmt, sub, bid, ret, depth)
            if written is None:
                return None
            out += written
        return out

    def _stmt(self, s: ast.stmt, sub: Substitute, bid: str, ret: tuple, depth: int):
        if isinstance(s, ast.Return):
            value = sub.expr(s.value) if s.value is not None else ast.Constant(None)
            return _returned(value, ret, self, bid)
        if isinstance(s, ast.If):
            test = sub.expr(s.test)
            known = const_value(test)
            if known is not NOVALUE:
                branch = s.body if known else s.orelse
                return self._block(branch, sub, bid, ret, depth)
            body = self._block(s.body, sub, bid, ret, depth)
            orelse = self._block(s.orelse, sub, bid, ret, depth)
            if body is None or orelse is None:
                return None
            return [ast.If(test=test, body=body or [ast.Pass()], orelse=orelse)]
        if isinstance(s, ast.Pass):
            return []
        if isinstance(s, ast.AugAssign):
            return [ast.AugAssign(target=sub.store(s.target), op=s.op, value=sub.expr(s.value))]
        assert isinstance(s, ast.Assign)
        if len(s.targets) == 1 and depth < MAX_DEPTH:
            nested = self._nested(s, sub, bid, depth)
            if nested is not None:
                return nested
        value = sub.expr(s.value)
        if len(s.targets) == 1 and sub.propagate(s.targets[0], value):
            return []  # a constant assigned once: its uses read the literal
        return [ast.Assign(targets=[sub.store(t) for t in s.targets], value=value)]

    def _block(self, stmts, sub, bid, ret, depth) -> list[ast.stmt] | None:
        out: list[ast.stmt] = []
        for stmt in stmts:
            written = self._stmt(stmt, sub, bid, ret, depth)
            if written is None:
                return None
            out += written
        return out

    def _nested(self, s: ast.Assign, sub: Substitute, bid: str, depth: int):
        """``target = helper(args)``: the helper's body, when it qualifies."""
        call = s.value
        if not isinstance(call, ast.Call) or call.keywords or not isinstance(call.func, ast.Name):
            return None
        fn = sub.fn.__globals__.get(call.func.id) if call.func.id not in sub.env else None
        b = body_of(fn) if fn is not None else None
        if b is None or len(b.args) != len(call.args) or b.fn is sub.fn:
            return None
        args = [_arg_of(sub.expr(a)) for a in call.args]
        pre, env = self._bind(b, args, bid)
        target = sub.store(s.targets[0])
        body = self._body(b, env, bid, ("assign", target), depth + 1)
        return None if body is None else pre + body


def _returned(value: ast.expr, ret: tuple, gen: BodyInliner, bid: str) -> list[ast.stmt]:
    """The assignments a ``return value`` becomes at the call site."""
    how, where = ret
    if how == "pick":  # the block function: the schedule's outputs, by index
        if isinstance(value, ast.Tuple):
            return [_assign(name, value.elts[k]) for k, name in where]
        temp = gen.fresh(bid, "ret")
        out = [_assign(temp, value)]
        for k, name in where:
            item = ast.Subscript(ast.Name(temp, ast.Load()), ast.Constant(k), ast.Load())
            out.append(_assign(name, item))
        return out
    target = where
    if (
        isinstance(target, ast.Tuple)
        and isinstance(value, ast.Tuple)
        and len(target.elts) == len(value.elts)
        # one by one only when no element reads a name assigned before it
        and not (reads(value) & set(target_names(target) or []))
    ):
        return [
            ast.Assign(targets=[copy.deepcopy(t)], value=v)
            for t, v in zip(target.elts, value.elts, strict=True)
        ]
    return [ast.Assign(targets=[copy.deepcopy(target)], value=value)]


def _assign(name: str, value: ast.expr) -> ast.Assign:
    return ast.Assign(targets=[ast.Name(name, ast.Store())], value=value)


def _arg_of(node: ast.expr) -> Arg:
    """A helper's argument: its text, and its value when known (a literal, or a caller's
    argument of known value passed on by name)."""
    value = getattr(node, "_bf_value", NOVALUE)
    if value is NOVALUE:
        value = const_value(node)
        value = value if isinstance(value, float) else NOVALUE
    return Arg(ast.unparse(node), value)


def _number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return text.strip() == text and "_" not in text and text.lower() not in ("nan", "inf")


def source_lines(stmts: list[ast.stmt], indent: str = "    ") -> list[str]:
    """The statements as lines of source at ``indent``."""
    text = ast.unparse(ast.fix_missing_locations(ast.Module(body=stmts, type_ignores=[])))
    return [indent + line for line in text.splitlines()]
