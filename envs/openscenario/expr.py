"""OpenSCENARIO 1.x parameter references and expressions, evaluated without Python ``eval``.

An attribute value ``$name`` is the value of parameter ``name``; ``${...}`` is an expression. The grammar, in
increasing order of precedence (every binary operator is left-associative)::

    expr     := or
    or       := and ("or" and)*
    and      := not ("and" not)*
    not      := "not" not | equality
    equality := relation (("==" | "!=") relation)*
    relation := sum (("<" | "<=" | ">" | ">=") sum)*
    sum      := product (("+" | "-") product)*
    product  := unary (("*" | "/" | "%") unary)*
    unary    := "-" unary | primary
    primary  := NUMBER | "true" | "false" | "pi" | "$" NAME | FUNC "(" expr ("," expr)* ")" | "(" expr ")"

with the functions ``sign``, ``abs``, ``min``, ``max``, ``round``, ``floor``, ``ceil``, ``sqrt`` and ``pow``, and
the trigonometric ``sin``, ``cos``, ``tan``, ``asin``, ``acos`` and ``atan`` (radians) that Euro NCAP's turning
scenarios use (esmini evaluates them too).
So ``$a/$b*$c`` is ``($a/$b)*$c`` and ``-2*3`` is ``(-2)*3``. Numbers are doubles (``%`` is the C remainder,
``round`` rounds half away from zero); booleans only meet ``and``, ``or``, ``not``, ``==`` and ``!=``. Anything
else (an unknown name or function, a string, a stray character, division by zero, a result that is not finite)
raises :class:`ExpressionError`; expressions are at most :data:`MAX_LENGTH` characters and nest at most
:data:`MAX_NESTING` levels, so no input can exhaust the stack.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping

Value = float | bool | str
"""A parameter value: a number (as float), a boolean or a string."""

MAX_LENGTH = 2000
"""Longest expression accepted [characters]."""
MAX_NESTING = 40
"""Deepest nesting of parentheses, unary operators and function calls."""

_TOKEN = re.compile(r"\s*(?:(\d+\.?\d*(?:[eE][+-]?\d+)?|\.\d+(?:[eE][+-]?\d+)?)|(\$[A-Za-z_][A-Za-z0-9_]*)"
                    r"|([A-Za-z_][A-Za-z0-9_]*)|(==|!=|<=|>=|[-+*/%(),<>]))")
_REFERENCE = re.compile(r"^\$[A-Za-z_][A-Za-z0-9_]*$")


class ExpressionError(ValueError):
    """A malformed or unevaluable expression (the message says what and where)."""


def _round_half_away(x: float) -> float:
    return math.copysign(math.floor(abs(x) + 0.5), x)


FUNCTIONS: dict[str, tuple[int, Callable[..., float]]] = {
    "sign": (1, lambda x: float((x > 0) - (x < 0))),
    "abs": (1, abs),
    "min": (2, min),
    "max": (2, max),
    "round": (1, _round_half_away),
    "floor": (1, lambda x: float(math.floor(x))),
    "ceil": (1, lambda x: float(math.ceil(x))),
    "sqrt": (1, math.sqrt),
    "pow": (2, math.pow),
    "sin": (1, math.sin),
    "cos": (1, math.cos),
    "tan": (1, math.tan),
    "asin": (1, math.asin),
    "acos": (1, math.acos),
    "atan": (1, math.atan),
}
"""Function name → (number of arguments, implementation on floats)."""
CONSTANTS: dict[str, Value] = {"true": True, "false": False, "pi": math.pi}


def is_reference(text: str) -> bool:
    """Whether an attribute value is a parameter reference (``$name``) or an expression (``${...}``)."""
    return text.startswith("$")


def substitute(text: str, lookup: Callable[[str], Value]) -> Value | str:
    """An attribute value with its reference or expression replaced by the value; other text unchanged.

    :param lookup: parameter name (without ``$``) → value; raises ``KeyError`` for an unknown name
    """
    if text.startswith("${"):
        if not text.endswith("}"):
            raise ExpressionError("an expression must end with '}'")
        return evaluate(text[2:-1], lookup)
    if text.startswith("$"):
        if not _REFERENCE.match(text):
            raise ExpressionError(f"not a parameter reference or expression: {text[:60]!r}")
        return _lookup(lookup, text[1:])
    return text


def _lookup(lookup: Callable[[str], Value], name: str) -> Value:
    try:
        return lookup(name)
    except KeyError:
        raise ExpressionError(f"unknown parameter ${name}") from None


def evaluate(source: str, lookup: Callable[[str], Value] | Mapping[str, Value]) -> Value:
    """Evaluate the text inside ``${...}``; ``lookup`` resolves ``$name`` (a callable or a mapping)."""
    if isinstance(lookup, Mapping):
        table = lookup
        lookup = table.__getitem__
    if len(source) > MAX_LENGTH:
        raise ExpressionError(f"expression longer than {MAX_LENGTH} characters")
    return _Parser(source, lookup).parse()


class _Parser:
    """Recursive-descent evaluator: one method per grammar rule, evaluating as it parses."""

    def __init__(self, source: str, lookup: Callable[[str], Value]) -> None:
        self.source = source
        self.lookup = lookup
        self.tokens = self._tokenize(source)
        self.pos = 0
        self.depth = 0

    @staticmethod
    def _tokenize(source: str) -> list[tuple[str, str]]:
        tokens: list[tuple[str, str]] = []
        i = 0
        while i < len(source):
            if source[i].isspace():
                i += 1
                continue
            m = _TOKEN.match(source, i)
            if not m:
                raise ExpressionError(f"unexpected character {source[i]!r} at position {i + 1}")
            group = next(k for k in range(4) if m.group(k + 1) is not None)  # the alternatives are exclusive
            tokens.append((("number", "param", "name", "op")[group], m.group(group + 1)))
            i = m.end()
        return tokens

    # ------------------------------------------------------------------------------------------- helpers

    def _peek(self) -> str | None:
        return self.tokens[self.pos][1] if self.pos < len(self.tokens) else None

    def _take(self) -> tuple[str, str]:
        if self.pos >= len(self.tokens):
            raise ExpressionError("unexpected end of expression")
        token = self.tokens[self.pos]
        self.pos += 1
        return token

    def _expect(self, op: str) -> None:
        kind, text = self._take()
        if text != op or kind != "op":
            raise ExpressionError(f"expected {op!r}, got {text!r}")

    def _enter(self) -> None:
        self.depth += 1
        if self.depth > MAX_NESTING:
            raise ExpressionError(f"nested deeper than {MAX_NESTING} levels")

    @staticmethod
    def _number(x: Value, op: str) -> float:
        if isinstance(x, bool) or not isinstance(x, float):
            raise ExpressionError(f"{op!r} needs numbers (got {x!r})")
        return x

    @staticmethod
    def _boolean(x: Value, op: str) -> bool:
        if not isinstance(x, bool):
            raise ExpressionError(f"{op!r} needs booleans (got {x!r})")
        return x

    @staticmethod
    def _finite(x: float) -> float:
        if not math.isfinite(x):
            raise ExpressionError("the result is not a finite number")
        return x

    # ------------------------------------------------------------------------------------------- grammar

    def parse(self) -> Value:
        if not self.tokens:
            raise ExpressionError("empty expression")
        value = self._or()
        if self.pos != len(self.tokens):
            raise ExpressionError(f"unexpected {self.tokens[self.pos][1]!r}")
        return value

    def _or(self) -> Value:
        left = self._and()
        while self._peek() == "or":
            self._take()
            right = self._and()
            left = self._boolean(left, "or") | self._boolean(right, "or")
        return left

    def _and(self) -> Value:
        left = self._not()
        while self._peek() == "and":
            self._take()
            right = self._not()
            left = self._boolean(left, "and") & self._boolean(right, "and")
        return left

    def _not(self) -> Value:
        if self._peek() == "not":
            self._take()
            self._enter()
            value = not self._boolean(self._not(), "not")
            self.depth -= 1
            return value
        return self._equality()

    def _equality(self) -> Value:
        left = self._relation()
        while self._peek() in ("==", "!="):
            op = self._take()[1]
            right = self._relation()
            if isinstance(left, bool) != isinstance(right, bool):
                raise ExpressionError(f"{op!r} compares a boolean with a number")
            left = (left == right) if op == "==" else (left != right)
        return left

    def _relation(self) -> Value:
        left = self._sum()
        while self._peek() in ("<", "<=", ">", ">="):
            op = self._take()[1]
            a, b = self._number(left, op), self._number(self._sum(), op)
            left = {"<": a < b, "<=": a <= b, ">": a > b, ">=": a >= b}[op]
        return left

    def _sum(self) -> Value:
        left = self._product()
        while self._peek() in ("+", "-"):
            op = self._take()[1]
            a, b = self._number(left, op), self._number(self._product(), op)
            left = self._finite(a + b if op == "+" else a - b)
        return left

    def _product(self) -> Value:
        left = self._unary()
        while self._peek() in ("*", "/", "%"):
            op = self._take()[1]
            a, b = self._number(left, op), self._number(self._unary(), op)
            if op != "*" and b == 0.0:
                raise ExpressionError("division by zero")
            left = self._finite(a * b if op == "*" else a / b if op == "/" else math.fmod(a, b))
        return left

    def _unary(self) -> Value:
        if self._peek() == "-" and self.tokens[self.pos][0] == "op":
            self._take()
            self._enter()
            value = -self._number(self._unary(), "-")
            self.depth -= 1
            return value
        return self._primary()

    def _primary(self) -> Value:
        kind, text = self._take()
        if kind == "number":
            return self._finite(float(text))
        if kind == "param":
            value = _lookup(self.lookup, text[1:])
            if isinstance(value, str):
                raise ExpressionError(f"${text[1:]} is a string ({value[:40]!r}); "
                                      "expressions take numbers and booleans")
            return float(value) if not isinstance(value, bool) else value
        if kind == "name":
            if text in FUNCTIONS:
                return self._call(text)
            if text in CONSTANTS:
                return CONSTANTS[text]
            raise ExpressionError(f"unknown name {text!r} (functions: {', '.join(FUNCTIONS)})")
        if text == "(":
            self._enter()
            value = self._or()
            self._expect(")")
            self.depth -= 1
            return value
        raise ExpressionError(f"unexpected {text!r}")

    def _call(self, name: str) -> float:
        arity, fn = FUNCTIONS[name]
        self._enter()
        self._expect("(")
        args = [self._number(self._or(), name)]
        while self._peek() == ",":
            self._take()
            args.append(self._number(self._or(), name))
        self._expect(")")
        self.depth -= 1
        if len(args) != arity:
            raise ExpressionError(f"{name}() takes {arity} argument{'s' if arity > 1 else ''} (got {len(args)})")
        if name == "sqrt" and args[0] < 0:
            raise ExpressionError("sqrt() of a negative number")
        try:
            return self._finite(float(fn(*args)))
        except (OverflowError, ValueError):
            raise ExpressionError(f"{name}() is not defined for {', '.join(f'{a:g}' for a in args)}") from None
