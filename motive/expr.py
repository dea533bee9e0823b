"""A small, safe expression language for drives, goal predicates and context conditions.

No ``eval``: source -> tokens -> AST (Pratt parser) -> a tree of Python closures, built once
and evaluated many times against a mapping of percept scalars.

Syntax (lowest to highest precedence)::

    a if c else b          conditional (also: if c then a else b)
    or                     boolean or          (short-circuit)
    and                    boolean and         (short-circuit)
    not x                  boolean not
    < <= > >= == !=        comparisons; chains like 0 < x <= 1 mean (0 < x) and (x <= 1)
    + -                    sum, difference
    * / %                  product, quotient, remainder
    -x +x                  unary sign
    ^  (or **)             power, right-associative; -2^2 == -4
    f(args)  (expr)  42  1.5e-3  name  'text'  true  false

Names are percept scalar names (``[A-Za-z_][A-Za-z0-9_.]*``). Strings exist only to compare
categorical values (``focus_class == 'green_brick'``). Booleans are 1/0 in arithmetic.

Functions: min(a, b, ...) max(a, b, ...) abs(x) clip(x, lo, hi) tanh(x) exp(x) log(x)
log(x, base) pow(a, b) sqrt(x) logistic(x[, k[, x0]]) = 1 / (1 + exp(-k (x - x0))),
prev(name[, default]) = the value of ``name`` at the previous step (``default``, or the
current value when there is no previous step), delta(name) = name - prev(name).

Example:
    >>> e = compile_expr("1 - assembled * in_storage")
    >>> e({"assembled": 1.0, "in_storage": 1.0})
    0.0
    >>> compile_expr("delta(light) > 0.1")({"light": 0.9}, prev={"light": 0.2})
    True
    >>> sorted(compile_expr("x if clip(y, 0, 1) > 0.5 else prev(z)").names)
    ['x', 'y', 'z']
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "ExprError",
    "ExprSyntaxError",
    "ExprNameError",
    "ExprEvalError",
    "Expr",
    "Node",
    "parse",
    "compile_expr",
    "FUNCTIONS",
]

Env = Mapping[str, Any]


# --------------------------------------------------------------------------------- errors


class ExprError(ValueError):
    """Any error of the expression language; ``source`` is the expression text."""

    def __init__(self, msg: str, source: str = "", col: int | None = None):
        self.msg = msg
        self.source = source
        self.col = col
        where = f" at column {col + 1}" if col is not None else ""
        text = f"expression {source!r}{where}: {msg}"
        if col is not None and source:
            text += f"\n    {source}\n    {' ' * col}^"
        super().__init__(text)


class ExprSyntaxError(ExprError):
    """The source does not parse; ``col`` is the 0-based column of the offending token."""


class ExprNameError(ExprError, KeyError):
    """A name is not in the environment (or not in the allowed set at compile time)."""

    def __init__(self, name: str, source: str, known: Iterable[str] = (), col: int | None = None):
        self.name = name
        close = difflib.get_close_matches(name, list(known), n=3)
        hint = f"; did you mean {', '.join(close)}?" if close else ""
        super().__init__(f"unknown name {name!r}{hint}", source, col)

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class ExprEvalError(ExprError):
    """A runtime error (domain error, division by zero, wrong type)."""


# --------------------------------------------------------------------------------- tokens

_TOKEN_RE = re.compile(
    r"""
    (?P<ws>\s+)
  | (?P<num>(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_.]*)
  | (?P<str>'[^']*'|"[^"]*")
  | (?P<op>\*\*|<=|>=|==|!=|[-+*/%^<>(),])
    """,
    re.VERBOSE,
)
_KEYWORDS = {"and", "or", "not", "if", "then", "else", "true", "false"}


@dataclass(frozen=True, slots=True)
class Token:
    kind: str  # num name str op kw end
    text: str
    col: int


def tokenize(source: str) -> list[Token]:
    out: list[Token] = []
    pos = 0
    n = len(source)
    while pos < n:
        m = _TOKEN_RE.match(source, pos)
        if m is None:
            raise ExprSyntaxError(f"unexpected character {source[pos]!r}", source, pos)
        kind = m.lastgroup
        text = m.group()
        if kind != "ws":
            if kind == "name" and text in _KEYWORDS:
                kind = "kw"
            if kind == "op" and text == "**":
                text = "^"
            out.append(Token(kind, text, pos))
        pos = m.end()
    out.append(Token("end", "", n))
    return out


# --------------------------------------------------------------------------------- AST


@dataclass(frozen=True, slots=True)
class Node:
    """An AST node. kind: num str name unary binary cmp and or not cond call."""

    kind: str
    value: Any = None  # number, string, name, operator or function name
    args: tuple[Node, ...] = field(default=())
    col: int = 0

    def __str__(self) -> str:  # canonical, fully parenthesised source
        k = self.kind
        if k == "num":
            return repr(self.value)
        if k == "str":
            return repr(self.value)
        if k == "name":
            return self.value
        if k == "bool":
            return "true" if self.value else "false"
        if k == "unary":
            return f"({self.value}{self.args[0]})"
        if k == "not":
            return f"(not {self.args[0]})"
        if k in ("binary", "and", "or"):
            op = self.value if k == "binary" else k
            return f"({self.args[0]} {op} {self.args[1]})"
        if k == "cmp":
            parts = [str(self.args[0])]
            for op, a in zip(self.value, self.args[1:], strict=True):
                parts += [op, str(a)]
            return "(" + " ".join(parts) + ")"
        if k == "cond":
            return f"({self.args[1]} if {self.args[0]} else {self.args[2]})"
        if k == "call":
            return f"{self.value}({', '.join(str(a) for a in self.args)})"
        raise AssertionError(k)


# binding powers
_BP_COND = 1
_BP_OR = 2
_BP_AND = 3
_BP_NOT = 4
_BP_CMP = 5
_BP_ADD = 6
_BP_MUL = 7
_BP_UNARY = 8
_BP_POW = 9
_CMP_OPS = {"<", "<=", ">", ">=", "==", "!="}


class _Parser:
    def __init__(self, source: str):
        self.source = source
        self.toks = tokenize(source)
        self.i = 0

    def peek(self) -> Token:
        return self.toks[self.i]

    def next(self) -> Token:
        t = self.toks[self.i]
        self.i += 1
        return t

    def error(self, msg: str, tok: Token | None = None) -> ExprSyntaxError:
        tok = tok or self.peek()
        return ExprSyntaxError(msg, self.source, tok.col)

    def expect(self, text: str) -> Token:
        t = self.peek()
        if t.text != text or t.kind == "str":
            got = "end of expression" if t.kind == "end" else repr(t.text)
            raise self.error(f"expected {text!r}, got {got}")
        return self.next()

    def parse(self) -> Node:
        if self.peek().kind == "end":
            raise self.error("empty expression")
        node = self.expr(0)
        t = self.peek()
        if t.kind != "end":
            raise self.error(f"unexpected {t.text!r} after a complete expression")
        return node

    def expr(self, min_bp: int) -> Node:
        left = self.prefix()
        while True:
            t = self.peek()
            op = t.text if t.kind in ("op", "kw") else None
            if op == "if" and min_bp < _BP_COND:
                self.next()
                cond = self.expr(_BP_COND)
                self.expect("else")
                other = self.expr(_BP_COND - 1)  # right-associative
                left = Node("cond", None, (cond, left, other), t.col)
            elif op == "or" and min_bp < _BP_OR:
                self.next()
                left = Node("or", None, (left, self.expr(_BP_OR)), t.col)
            elif op == "and" and min_bp < _BP_AND:
                self.next()
                left = Node("and", None, (left, self.expr(_BP_AND)), t.col)
            elif op in _CMP_OPS and t.kind == "op" and min_bp < _BP_CMP:
                ops: list[str] = []
                args = [left]
                while self.peek().kind == "op" and self.peek().text in _CMP_OPS:
                    ops.append(self.next().text)
                    args.append(self.expr(_BP_CMP))
                left = Node("cmp", tuple(ops), tuple(args), t.col)
            elif op in ("+", "-") and t.kind == "op" and min_bp < _BP_ADD:
                self.next()
                left = Node("binary", op, (left, self.expr(_BP_ADD)), t.col)
            elif op in ("*", "/", "%") and t.kind == "op" and min_bp < _BP_MUL:
                self.next()
                left = Node("binary", op, (left, self.expr(_BP_MUL)), t.col)
            elif op == "^" and t.kind == "op" and min_bp < _BP_POW:
                self.next()
                # right-associative; the exponent may carry a sign: 2^-1
                left = Node("binary", "^", (left, self.expr(_BP_UNARY - 1)), t.col)
            else:
                return left

    def prefix(self) -> Node:
        t = self.next()
        if t.kind == "num":
            return Node("num", float(t.text), (), t.col)
        if t.kind == "str":
            return Node("str", t.text[1:-1], (), t.col)
        if t.kind == "name":
            if self.peek().text == "(" and self.peek().kind == "op":
                return self.call(t)
            return Node("name", t.text, (), t.col)
        if t.kind == "kw":
            if t.text in ("true", "false"):
                return Node("bool", t.text == "true", (), t.col)
            if t.text == "not":
                return Node("not", None, (self.expr(_BP_NOT - 1),), t.col)
            if t.text == "if":
                cond = self.expr(_BP_COND)
                self.expect("then")
                a = self.expr(_BP_COND)
                self.expect("else")
                b = self.expr(_BP_COND - 1)
                return Node("cond", None, (cond, a, b), t.col)
            raise self.error(f"unexpected keyword {t.text!r}", t)
        if t.kind == "op":
            if t.text in ("-", "+"):
                return Node("unary", t.text, (self.expr(_BP_UNARY),), t.col)
            if t.text == "(":
                inner = self.expr(0)
                self.expect(")")
                return inner
            raise self.error(f"unexpected {t.text!r}", t)
        raise self.error("unexpected end of expression", t)

    def call(self, name: Token) -> Node:
        self.expect("(")
        args: list[Node] = []
        if self.peek().text != ")":
            while True:
                args.append(self.expr(0))
                if self.peek().text == ",":
                    self.next()
                    continue
                break
        self.expect(")")
        fname = name.text
        if fname not in FUNCTIONS and fname not in ("prev", "delta"):
            close = difflib.get_close_matches(fname, [*FUNCTIONS, "prev", "delta"], n=3)
            hint = f"; did you mean {', '.join(close)}?" if close else ""
            raise ExprSyntaxError(f"unknown function {fname!r}{hint}", self.source, name.col)
        lo, hi = _ARITY[fname]
        if not (lo <= len(args) <= hi):
            want = f"{lo}" if lo == hi else (f"{lo} or more" if hi > 99 else f"{lo} to {hi}")
            raise ExprSyntaxError(
                f"{fname}() takes {want} argument(s), got {len(args)}", self.source, name.col
            )
        if fname in ("prev", "delta") and args[0].kind != "name":
            raise ExprSyntaxError(
                f"{fname}() needs a percept name as its first argument", self.source, args[0].col
            )
        return Node("call", fname, tuple(args), name.col)


def parse(source: str) -> Node:
    """Parse ``source`` into an AST; raises ExprSyntaxError naming the expression and column."""
    if not isinstance(source, str):
        raise ExprSyntaxError(f"an expression must be a string, got {type(source).__name__}")
    return _Parser(source).parse()


# --------------------------------------------------------------------------------- functions


def _logistic(x: float, k: float = 1.0, x0: float = 0.0) -> float:
    z = -k * (x - x0)
    if z > 700:
        return 0.0
    return 1.0 / (1.0 + math.exp(z))


def _clip(x: float, lo: float, hi: float) -> float:
    return lo if x < lo else hi if x > hi else x


def _log(x: float, base: float | None = None) -> float:
    return math.log(x) if base is None else math.log(x, base)


FUNCTIONS: dict[str, Callable[..., float]] = {
    "min": min,
    "max": max,
    "abs": abs,
    "clip": _clip,
    "tanh": math.tanh,
    "exp": math.exp,
    "log": _log,
    "pow": math.pow,
    "sqrt": math.sqrt,
    "logistic": _logistic,
}
_ARITY = {
    "min": (1, 999),
    "max": (1, 999),
    "abs": (1, 1),
    "clip": (3, 3),
    "tanh": (1, 1),
    "exp": (1, 1),
    "log": (1, 2),
    "pow": (2, 2),
    "sqrt": (1, 1),
    "logistic": (1, 3),
    "prev": (1, 2),
    "delta": (1, 1),
}


# --------------------------------------------------------------------------------- compiler

# A compiled node: f(env, prev) -> value. ``prev`` is the previous step's env or None.
_Fn = Callable[[Env, Env | None], Any]


class _Compiler:
    def __init__(self, source: str):
        self.source = source
        self.names: set[str] = set()

    def missing(self, name: str, env: Env, col: int) -> ExprNameError:
        return ExprNameError(name, self.source, env.keys(), col)

    def build(self, n: Node) -> _Fn:  # noqa: C901 - one case per node kind
        k = n.kind
        src = self.source
        if k in ("num", "str", "bool"):
            v = n.value
            return lambda e, p: v
        if k == "name":
            name = n.value
            self.names.add(name)
            col = n.col
            missing = self.missing

            def get(e: Env, p: Env | None) -> Any:
                try:
                    return e[name]
                except KeyError:
                    raise missing(name, e, col) from None

            return get
        if k == "unary":
            a = self.build(n.args[0])
            if n.value == "-":
                return lambda e, p: -a(e, p)
            return a
        if k == "not":
            a = self.build(n.args[0])
            return lambda e, p: not a(e, p)
        if k == "and":
            a, b = self.build(n.args[0]), self.build(n.args[1])
            return lambda e, p: bool(a(e, p)) and bool(b(e, p))
        if k == "or":
            a, b = self.build(n.args[0]), self.build(n.args[1])
            return lambda e, p: bool(a(e, p)) or bool(b(e, p))
        if k == "cond":
            c, a, b = (self.build(x) for x in n.args)
            return lambda e, p: a(e, p) if c(e, p) else b(e, p)
        if k == "binary":
            a, b = self.build(n.args[0]), self.build(n.args[1])
            op = n.value
            if op == "+":
                return lambda e, p: a(e, p) + b(e, p)
            if op == "-":
                return lambda e, p: a(e, p) - b(e, p)
            if op == "*":
                return lambda e, p: a(e, p) * b(e, p)
            col = n.col

            def guarded(f: Callable[[Any, Any], Any]) -> _Fn:
                def run(e: Env, p: Env | None) -> Any:
                    x, y = a(e, p), b(e, p)
                    try:
                        return f(x, y)
                    except (ZeroDivisionError, OverflowError, ValueError, TypeError) as exc:
                        raise ExprEvalError(f"{x!r} {op} {y!r}: {exc}", src, col) from None

                return run

            if op == "/":
                return guarded(lambda x, y: x / y)
            if op == "%":
                return guarded(lambda x, y: x % y)
            if op == "^":
                return guarded(lambda x, y: _pow(x, y))
            raise AssertionError(op)
        if k == "cmp":
            fs = [self.build(x) for x in n.args]
            ops = [_CMP_FN[o] for o in n.value]
            col = n.col
            if len(ops) == 1:
                a, b = fs
                f = ops[0]

                def cmp1(e: Env, p: Env | None) -> bool:
                    try:
                        return f(a(e, p), b(e, p))
                    except TypeError as exc:
                        raise ExprEvalError(str(exc), src, col) from None

                return cmp1

            def cmpn(e: Env, p: Env | None) -> bool:
                left = fs[0](e, p)
                for f, g in zip(ops, fs[1:], strict=True):
                    right = g(e, p)
                    try:
                        if not f(left, right):
                            return False
                    except TypeError as exc:
                        raise ExprEvalError(str(exc), src, col) from None
                    left = right
                return True

            return cmpn
        if k == "call":
            return self.build_call(n)
        raise AssertionError(k)

    def build_call(self, n: Node) -> _Fn:
        fname = n.value
        src = self.source
        col = n.col
        if fname in ("prev", "delta"):
            name = n.args[0].value
            self.names.add(name)
            cur = self.build(n.args[0])
            dflt = self.build(n.args[1]) if len(n.args) > 1 else cur

            def prev(e: Env, p: Env | None) -> Any:
                if p is None or name not in p:
                    return dflt(e, p)
                return p[name]

            if fname == "prev":
                return prev
            return lambda e, p: cur(e, p) - prev(e, p)
        fn = FUNCTIONS[fname]
        args = [self.build(a) for a in n.args]

        def call(e: Env, p: Env | None) -> Any:
            vals = [a(e, p) for a in args]
            try:
                return fn(*vals)
            except (ValueError, OverflowError, TypeError, ZeroDivisionError) as exc:
                shown = ", ".join(repr(v) for v in vals)
                raise ExprEvalError(f"{fname}({shown}): {exc}", src, col) from None

        if len(args) == 1:  # fast path for the common one-argument case
            a0 = args[0]

            def call1(e: Env, p: Env | None) -> Any:
                x = a0(e, p)
                try:
                    return fn(x)
                except (ValueError, OverflowError, TypeError, ZeroDivisionError) as exc:
                    raise ExprEvalError(f"{fname}({x!r}): {exc}", src, col) from None

            return call1
        return call


def _pow(x: Any, y: Any) -> float:
    r = x**y
    if isinstance(r, complex):
        raise ValueError("negative base with a fractional exponent")
    return r


_CMP_FN: dict[str, Callable[[Any, Any], bool]] = {
    "<": lambda x, y: x < y,
    "<=": lambda x, y: x <= y,
    ">": lambda x, y: x > y,
    ">=": lambda x, y: x >= y,
    "==": lambda x, y: x == y,
    "!=": lambda x, y: x != y,
}


class Expr:
    """A compiled expression. Call it: ``expr(env, prev=None)``.

    ``names`` is every percept name it reads (including inside prev/delta), ``source`` the
    text, ``ast`` the parsed tree. Compile once (``compile_expr``), evaluate often.
    """

    __slots__ = ("source", "ast", "names", "_fn")

    def __init__(self, source: str, allowed: Iterable[str] | None = None):
        self.source = source
        self.ast = parse(source)
        c = _Compiler(source)
        self._fn = c.build(self.ast)
        self.names = frozenset(c.names)
        if allowed is not None:
            allowed = set(allowed)
            for name in sorted(self.names):
                if name not in allowed:
                    raise ExprNameError(name, source, allowed, _first_col(self.ast, name))

    def __call__(self, env: Env, prev: Env | None = None) -> Any:
        return self._fn(env, prev)

    def eval(self, env: Env, prev: Env | None = None) -> Any:
        return self._fn(env, prev)

    def value(self, env: Env, prev: Env | None = None) -> float:
        """Evaluate and convert to float (bools -> 1.0/0.0); strings are an error."""
        v = self._fn(env, prev)
        if isinstance(v, str):
            raise ExprEvalError(f"result is the string {v!r}, not a number", self.source)
        return float(v)

    def truth(self, env: Env, prev: Env | None = None) -> bool:
        return bool(self._fn(env, prev))

    def __repr__(self) -> str:
        return f"Expr({self.source!r})"

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Expr) and other.source == self.source

    def __hash__(self) -> int:
        return hash(self.source)


def _first_col(node: Node, name: str) -> int | None:
    if node.kind == "name" and node.value == name:
        return node.col
    for a in node.args:
        c = _first_col(a, name)
        if c is not None:
            return c
    return None


_CACHE: dict[tuple[str, frozenset[str] | None], Expr] = {}


def compile_expr(source: str, allowed: Iterable[str] | None = None) -> Expr:
    """Compile ``source`` (cached by text). ``allowed``: if given, every name must be in it."""
    key = (source, frozenset(allowed) if allowed is not None else None)
    e = _CACHE.get(key)
    if e is None:
        e = Expr(source, allowed)
        if len(_CACHE) < 4096:
            _CACHE[key] = e
    return e
