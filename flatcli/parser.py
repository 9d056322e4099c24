"""Safe parser for the mathematical expressions of a model file.

A model file is untrusted input, so expressions are never given to ``eval`` or
``sympy.sympify``.  Instead the text is

1. checked with cheap textual bounds (length, ASCII only, parenthesis depth),
2. pre-tokenized to turn the derivative notation ``x'``, ``x''`` into private
   placeholder identifiers (Python cannot parse apostrophes),
3. parsed with :func:`ast.parse` in ``eval`` mode, and
4. converted to sympy by walking the tree with an explicit whitelist of node
   types: numbers, declared names, ``+ - * / **``, unary ``+``/``-`` and calls
   of a fixed table of math functions.

Everything else is rejected with a :class:`~flatcli.model.ModelError` located
in the model file.  Numeric powers are guarded so that no input can make sympy
compute an astronomically large number.
"""
from __future__ import annotations

import ast
import math
import re
import warnings
from dataclasses import dataclass
from typing import Dict, List, Mapping, Optional, Set, Tuple

import sympy

from flatcli.model import Location, ModelError, jet_symbol

__all__ = [
    "FUNCTIONS",
    "CONSTANTS",
    "RESERVED_NAMES",
    "NAME_PATTERN",
    "MAX_LENGTH",
    "MAX_PAREN_DEPTH",
    "MAX_TREE_DEPTH",
    "MAX_EXPONENT",
    "MAX_DIGITS",
    "MAX_EXP_ARGUMENT",
    "parse_expression",
    "is_valid_name",
]

#: Functions callable from expressions, with their number of arguments.
FUNCTIONS: Mapping[str, Tuple[object, int]] = {
    "sin": (sympy.sin, 1),
    "cos": (sympy.cos, 1),
    "tan": (sympy.tan, 1),
    "exp": (sympy.exp, 1),
    "log": (sympy.log, 1),
    "sqrt": (sympy.sqrt, 1),
    "sinh": (sympy.sinh, 1),
    "cosh": (sympy.cosh, 1),
    "tanh": (sympy.tanh, 1),
    "asin": (sympy.asin, 1),
    "acos": (sympy.acos, 1),
    "atan": (sympy.atan, 1),
    "atan2": (sympy.atan2, 2),
    "Abs": (sympy.Abs, 1),
    "sign": (sympy.sign, 1),
}

#: Named constants usable in expressions.
CONSTANTS: Mapping[str, sympy.Expr] = {"pi": sympy.pi, "E": sympy.E}

#: Names a model may not declare (they would shadow a function or a constant).
RESERVED_NAMES = frozenset(FUNCTIONS) | frozenset(CONSTANTS)

#: Syntax of a declared name (ASCII only: no Unicode look-alikes).
NAME_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_]*\Z")

MAX_LENGTH = 10_000        # characters of one expression
MAX_PAREN_DEPTH = 100      # nesting of (), [] and {}
MAX_TREE_DEPTH = 100       # nesting of operators and calls (chains of + or * count once)
MAX_EXPONENT = 1000        # largest magnitude of a numeric exponent
MAX_DIGITS = 4000          # largest number of decimal digits of a numeric constant
MAX_EXP_ARGUMENT = 10_000  # largest magnitude of a numeric argument of exp, sinh, cosh, tanh

_EXPONENTIAL = frozenset({"exp", "sinh", "cosh", "tanh"})

_MAX_BITS = int(MAX_DIGITS * math.log2(10))

# Lexical pieces of the pre-tokenizer.  Numbers are matched first so that the
# "e5" of "1e5" is not taken for an identifier.
_NUMBER = re.compile(r"(?:\d|\.\d)(?:[eE][+-]|[A-Za-z0-9_.])*")
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_QUOTES = re.compile(r"'+")

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**"}

# Friendly names for rejected syntax.
_SYNTAX_NAMES = {
    ast.Attribute: "attribute access",
    ast.Subscript: "subscript",
    ast.Slice: "slice",
    ast.Lambda: "lambda",
    ast.ListComp: "list comprehension",
    ast.SetComp: "set comprehension",
    ast.DictComp: "dict comprehension",
    ast.GeneratorExp: "generator expression",
    ast.Compare: "comparison",
    ast.BoolOp: "boolean operator",
    ast.IfExp: "conditional expression",
    ast.NamedExpr: "assignment expression (:=)",
    ast.JoinedStr: "f-string",
    ast.FormattedValue: "f-string",
    ast.Starred: "starred expression",
    ast.List: "list",
    ast.Tuple: "tuple",
    ast.Set: "set",
    ast.Dict: "dict",
    ast.Await: "await",
    ast.Yield: "yield",
    ast.YieldFrom: "yield",
}

_OP_NAMES = {
    ast.BitXor: "'^' (use ** for powers)",
    ast.BitAnd: "'&'",
    ast.BitOr: "'|'",
    ast.LShift: "'<<'",
    ast.RShift: "'>>'",
    ast.FloorDiv: "'//' (use / for division)",
    ast.Mod: "'%'",
    ast.MatMult: "'@'",
    ast.Not: "'not'",
    ast.Invert: "'~'",
}


def is_valid_name(name: object) -> bool:
    """True if ``name`` is an ASCII identifier ``[A-Za-z][A-Za-z0-9_]*``."""
    return isinstance(name, str) and NAME_PATTERN.match(name) is not None


@dataclass
class _Source:
    """The expression text and how to turn offsets into file locations."""
    raw: str
    location: Location
    shift_columns: bool
    offsets: List[int]              # transformed-text index -> raw-text index
    line_starts: List[int]          # start index of each line of the transformed text

    def at_raw(self, index: int) -> Location:
        """Location of the raw-text character ``index``."""
        if not self.shift_columns:
            return self.location
        line = self.raw.count("\n", 0, index)
        if line == 0:
            return Location(self.location.path, self.location.line, self.location.col + index)
        start = self.raw.rfind("\n", 0, index) + 1
        return Location(self.location.path, self.location.line + line, index - start + 1)

    def at_node(self, node: ast.AST) -> Location:
        """Location of an AST node of the transformed text."""
        lineno = getattr(node, "lineno", None)
        col = getattr(node, "col_offset", None)
        if lineno is None or col is None:
            return self.location
        return self.at_transformed(lineno, col)

    def at_transformed(self, lineno: int, col: int) -> Location:
        """Location of (1-based line, 0-based column) of the transformed text."""
        if lineno - 1 >= len(self.line_starts):
            return self.location
        index = min(self.line_starts[lineno - 1] + max(col, 0), len(self.offsets) - 1)
        return self.at_raw(self.offsets[index])

    def error(self, message: str, node: Optional[ast.AST] = None) -> ModelError:
        """A ModelError at ``node`` (or at the source's location)."""
        return ModelError(message, self.at_node(node) if node is not None else self.location)


class _Parser:
    """Converts one whitelisted AST to sympy (one instance per expression)."""

    def __init__(self, source: _Source, symbols: Mapping[str, sympy.Symbol],
                 placeholders: Mapping[str, Tuple[str, int]]):
        self.source = source
        self.symbols = symbols
        self.placeholders = placeholders

    # -- entry point -------------------------------------------------------
    def convert(self, node: ast.AST) -> sympy.Expr:
        """Dispatch on the node type; anything not listed is rejected."""
        if isinstance(node, ast.Constant):
            return self.constant(node)
        if isinstance(node, ast.Name):
            return self.name(node)
        if isinstance(node, ast.BinOp):
            return self.binop(node)
        if isinstance(node, ast.UnaryOp):
            return self.unaryop(node)
        if isinstance(node, ast.Call):
            return self.call(node)
        what = _SYNTAX_NAMES.get(type(node), type(node).__name__)
        raise self.source.error(f"unsupported syntax: {what}", node)

    # -- leaves ------------------------------------------------------------
    def constant(self, node: ast.Constant) -> sympy.Expr:
        """A numeric literal as an exact sympy number (floats by their decimal string); other literals refused."""
        value = node.value
        if isinstance(value, bool) or value is None or value is Ellipsis:
            raise self.source.error(f"unsupported syntax: constant {value!r}", node)
        if isinstance(value, int):
            return sympy.Integer(value)
        if isinstance(value, float):
            if not math.isfinite(value):
                raise self.source.error("number out of range", node)
            return sympy.Rational(str(value))
        if isinstance(value, complex):
            raise self.source.error("unsupported syntax: complex number", node)
        if isinstance(value, (str, bytes)):
            raise self.source.error("unsupported syntax: string literal", node)
        raise self.source.error(
            f"unsupported syntax: constant of type {type(value).__name__}", node)

    def name(self, node: ast.Name) -> sympy.Expr:
        """The symbol, jet placeholder or constant a name stands for (ModelError for functions and undeclared names)."""
        ident = node.id
        if ident in self.placeholders:
            base, order = self.placeholders[ident]
            return jet_symbol(self.symbols[base], order)
        if ident in self.symbols:
            return self.symbols[ident]
        if ident in CONSTANTS:
            return CONSTANTS[ident]
        if ident in FUNCTIONS:
            raise self.source.error(f"'{ident}' is a function: write {ident}(...)", node)
        raise self.source.error(f"undeclared symbol '{ident}' ({self.declared()})", node)

    def declared(self) -> str:
        """The declared names for an error message."""
        names = sorted(self.symbols)
        if not names:
            return "nothing is declared"
        return "declared: " + ", ".join(names)

    # -- operators ---------------------------------------------------------
    def binop(self, node: ast.BinOp) -> sympy.Expr:
        """A binary operation: sums and products as chains with bounded numbers, else a power."""
        op = type(node.op)
        if op not in _BINOPS:
            raise self.source.error(f"unsupported operator {_OP_NAMES.get(op, op.__name__)}", node)
        if op in (ast.Add, ast.Sub):
            terms = self.chain(node, (ast.Add, ast.Sub))
            return sympy.Add(*self.checked_numbers(terms, node, adding=True))
        if op in (ast.Mult, ast.Div):
            factors = self.chain(node, (ast.Mult, ast.Div))
            return sympy.Mul(*self.checked_numbers(factors, node, adding=False))
        return self.power(node)

    def checked_numbers(self, parts: List[sympy.Expr], node: ast.AST,
                        adding: bool) -> List[sympy.Expr]:
        """Refuse to combine numbers whose exact sum or product would be too long.

        A product of rationals has at most the sum of their digits; a sum has
        at most the digits of all denominators plus those of the longest
        numerator.  Checking this bound first keeps sympy from ever building
        (slowly) a number that would be rejected anyway.
        """
        numerators = [0]
        denominators = 0
        for part in parts:
            for number in part.atoms(sympy.Rational):
                if abs(number.p) > 1:
                    numerators.append(_digits(number.p))
                if number.q > 1:
                    denominators += _digits(number.q)
        total = denominators + (max(numerators) if adding else sum(numerators))
        if total > MAX_DIGITS:
            raise self.source.error(f"number too large (more than {MAX_DIGITS} digits)", node)
        return parts

    def chain(self, node: ast.BinOp, family: Tuple[type, ...]) -> List[sympy.Expr]:
        """Terms (or factors) of a left-associative chain ``a + b - c ...``.

        The left spine is walked iteratively and the result is built with a
        single ``Add``/``Mul`` call: long sums stay linear in time.
        """
        parts: List[sympy.Expr] = []
        current: ast.AST = node
        while isinstance(current, ast.BinOp) and isinstance(current.op, family):
            right = self.convert(current.right)
            if isinstance(current.op, ast.Sub):
                right = -right
            elif isinstance(current.op, ast.Div):
                right = self.reciprocal(right, current)
            parts.append(right)
            current = current.left
        parts.append(self.convert(current))
        parts.reverse()
        return parts

    def reciprocal(self, value: sympy.Expr, node: ast.AST) -> sympy.Expr:
        """``1/value`` (exact and cheap for a rational ``value``)."""
        if value.is_Rational:
            if value == 0:
                raise self.source.error("division by zero", node)
            return sympy.Rational(value.q, value.p)
        return self.checked_pow(value, sympy.Integer(-1), node)

    def power(self, node: ast.BinOp) -> sympy.Expr:
        """base ** exponent (bounded by :meth:`checked_pow`)."""
        base = self.convert(node.left)
        exponent = self.convert(node.right)
        return self.checked_pow(base, exponent, node)

    def checked_pow(self, base: sympy.Expr, exponent: sympy.Expr, node: ast.AST) -> sympy.Expr:
        """``base ** exponent`` after checking that it cannot explode."""
        if exponent.is_Number:
            if not exponent.is_Rational:
                raise self.source.error("unsupported exponent", node)
            if abs(exponent) > MAX_EXPONENT:
                raise self.source.error(
                    f"exponent too large (numeric exponents are limited to {MAX_EXPONENT})", node)
            if base.is_Rational and base != 0:
                digits = abs(exponent) * (_digits(base.p) + _digits(base.q))
                if digits > MAX_DIGITS:
                    raise self.source.error(
                        f"number too large (more than {MAX_DIGITS} digits)", node)
            if base == 0 and exponent.is_negative:
                raise self.source.error("division by zero", node)
        elif not exponent.free_symbols and _magnitude(exponent) > MAX_EXPONENT:
            raise self.source.error(
                f"exponent too large (numeric exponents are limited to {MAX_EXPONENT})", node)
        result = sympy.Pow(base, exponent)
        if (isinstance(result, sympy.Pow) and result.exp.is_Number
                and abs(result.exp) > MAX_EXPONENT):
            raise self.source.error(
                f"exponent too large (numeric exponents are limited to {MAX_EXPONENT})", node)
        return result

    def unaryop(self, node: ast.UnaryOp) -> sympy.Expr:
        """Unary minus or plus (other unary operators refused)."""
        if isinstance(node.op, ast.USub):
            return -self.convert(node.operand)
        if isinstance(node.op, ast.UAdd):
            return self.convert(node.operand)
        op = type(node.op)
        raise self.source.error(f"unsupported operator {_OP_NAMES.get(op, op.__name__)}", node)

    # -- calls -------------------------------------------------------------
    def call(self, node: ast.Call) -> sympy.Expr:
        """A call of an allowed function with its number of positional arguments (numeric exp arguments bounded)."""
        func = node.func
        if not isinstance(func, ast.Name):
            what = _SYNTAX_NAMES.get(type(func), "call of an expression")
            raise self.source.error(f"unsupported syntax: {what}", func)
        if func.id not in FUNCTIONS:
            if func.id in self.symbols or func.id in self.placeholders or func.id in CONSTANTS:
                raise self.source.error(f"'{func.id}' is not a function", func)
            raise self.source.error(
                f"unknown function '{func.id}' (allowed: {', '.join(sorted(FUNCTIONS))})", func)
        if node.keywords:
            raise self.source.error(
                f"unsupported syntax: keyword argument in call of {func.id}", node)
        for arg in node.args:
            if isinstance(arg, ast.Starred):
                raise self.source.error("unsupported syntax: starred expression", arg)
        function, arity = FUNCTIONS[func.id]
        if len(node.args) != arity:
            plural = "argument" if arity == 1 else "arguments"
            raise self.source.error(
                f"{func.id} takes {arity} {plural}, got {len(node.args)}", node)
        args = [self.convert(arg) for arg in node.args]
        if func.id in _EXPONENTIAL and not args[0].free_symbols:
            # exp(n*log(10)) evaluates to the integer 10**n: bound n first.
            if _magnitude(args[0]) > MAX_EXP_ARGUMENT:
                raise self.source.error(
                    f"argument of {func.id} too large (numeric arguments are limited to "
                    f"{MAX_EXP_ARGUMENT})", node)
        return function(*args)


def _magnitude(expr: sympy.Expr) -> float:
    """Approximate ``|expr|`` of a numeric expression (``inf`` if it cannot be evaluated)."""
    try:
        real, imag = expr.evalf(15).as_real_imag()
        return max(abs(float(real)), abs(float(imag)))
    except (TypeError, ValueError, ArithmeticError, AttributeError, RecursionError):
        return math.inf


def _digits(n: int) -> int:
    """Number of decimal digits of ``|n|`` (fast upper bound via bit length)."""
    return int(abs(int(n)).bit_length() * 0.30103) + 1


# -- textual checks and pre-tokenizer ------------------------------------------

def _check_text(text: str, loc: _Source) -> None:
    """Length, blank text, character set, balanced brackets and their depth."""
    if len(text) > MAX_LENGTH:
        raise ModelError(f"expression too long ({len(text)} characters, limit {MAX_LENGTH})",
                         loc.location)
    if not text.strip():
        raise ModelError("empty expression", loc.location)
    for index, char in enumerate(text):
        if ord(char) > 127:
            raise ModelError(
                f"non-ASCII character {char!r} (U+{ord(char):04X}) in expression: "
                "names and numbers must be plain ASCII", loc.at_raw(index))
        if ord(char) < 32 and char not in "\t\n\r":
            raise ModelError(f"control character U+{ord(char):04X} in expression",
                             loc.at_raw(index))
    opened: List[int] = []
    for index, char in enumerate(text):
        if char in "([{":
            opened.append(index)
            if len(opened) > MAX_PAREN_DEPTH:
                raise ModelError(f"parentheses nested too deeply (limit {MAX_PAREN_DEPTH})",
                                 loc.at_raw(index))
        elif char in ")]}":
            if not opened:
                raise ModelError(f"unbalanced parentheses: {char!r} without an opening one",
                                 loc.at_raw(index))
            opened.pop()
    if opened:
        raise ModelError(f"unbalanced parentheses: {text[opened[-1]]!r} is never closed",
                         loc.at_raw(opened[-1]))


def _pretokenize(text: str, loc: _Source, allow_derivatives: bool,
                 bases: Set[str]) -> Tuple[str, List[int], Dict[str, Tuple[str, int]]]:
    """Replace ``x'...'`` by placeholders; reject ``_names`` and stray apostrophes.

    Returns the transformed text, the map from its indices to raw indices
    (one entry per character plus one for the end) and the placeholders.
    """
    out: List[str] = []
    offsets: List[int] = []
    placeholders: Dict[str, Tuple[str, int]] = {}
    by_jet: Dict[Tuple[str, int], str] = {}
    i = 0

    def emit(piece: str, raw_index: int, spread: bool) -> None:
        out.append(piece)
        offsets.extend((raw_index + k if spread else raw_index) for k in range(len(piece)))

    while i < len(text):
        char = text[i]
        number = _NUMBER.match(text, i) if (char.isdigit() or char == ".") else None
        if number and number.end() > i:
            emit(number.group(), i, True)
            i = number.end()
            continue
        ident = _IDENT.match(text, i)
        if ident:
            name = ident.group()
            if name.startswith("_"):
                raise ModelError(f"names must not start with '_' ({name!r})", loc.at_raw(i))
            quotes = _QUOTES.match(text, ident.end())
            if quotes is None:
                emit(name, i, True)
                i = ident.end()
                continue
            order = len(quotes.group())
            if not allow_derivatives:
                raise ModelError("derivatives are only allowed in implicit equations",
                                 loc.at_raw(ident.end()))
            if name not in bases:
                allowed = ", ".join(sorted(bases)) or "none"
                raise ModelError(
                    f"cannot differentiate '{name}': derivatives are written after a "
                    f"variable (variables: {allowed})", loc.at_raw(i))
            key = (name, order)
            if key not in by_jet:
                by_jet[key] = f"__jet{len(by_jet)}__"
                placeholders[by_jet[key]] = key
            emit(by_jet[key], i, False)
            i = quotes.end()
            continue
        if char == "'":
            if not allow_derivatives:
                raise ModelError("derivatives are only allowed in implicit equations",
                                 loc.at_raw(i))
            raise ModelError("unexpected apostrophe: derivatives are written x', x'', ... "
                             "directly after a variable name", loc.at_raw(i))
        emit(char, i, True)
        i += 1
    offsets.append(len(text))
    return "".join(out), offsets, placeholders


def _tree_depth_ok(tree: ast.AST, source: _Source) -> None:
    """Reject ASTs nested more than :data:`MAX_TREE_DEPTH` (iteratively).

    The left operand of ``a + b`` (``a * b``) counts at the same level when it
    is itself a ``+``/``-`` (``*``/``/``) operation: long chains are flat.
    """
    families = ((ast.Add, ast.Sub), (ast.Mult, ast.Div))
    stack: List[Tuple[ast.AST, int]] = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_TREE_DEPTH:
            raise source.error(f"expression nested too deeply (limit {MAX_TREE_DEPTH})", node)
        for child in ast.iter_child_nodes(node):
            same_chain = False
            if (isinstance(node, ast.BinOp) and child is node.left
                    and isinstance(child, ast.BinOp)):
                same_chain = any(isinstance(node.op, f) and isinstance(child.op, f)
                                 for f in families)
            stack.append((child, depth if same_chain else depth + 1))


def _parse_ast(text: str, source: _Source) -> ast.Expression:
    """``ast.parse`` with every failure turned into a located ModelError."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")     # e.g. "invalid decimal literal" in 1if
            return ast.parse(text, mode="eval")
    except SyntaxError as exc:
        message = exc.msg or "invalid syntax"
        if "digits" in message and "integer" in message:
            message = "number too large"
        loc = source.location
        if exc.lineno is not None and exc.offset is not None:
            loc = source.at_transformed(exc.lineno, exc.offset - 1)
        raise ModelError(f"syntax error: {message}", loc) from None
    except (RecursionError, MemoryError):
        raise ModelError("expression too complex or nested too deeply for the parser",
                         source.location) from None
    except ValueError as exc:
        raise ModelError(f"syntax error: {exc}", source.location) from None


def _check_result(expr: sympy.Expr, source: _Source) -> None:
    """Reject undefined, complex or oversized results."""
    if expr.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
        raise ModelError("expression is undefined (division by zero?)", source.location)
    if expr.has(sympy.I) or any(p.base.is_negative and p.exp.is_Rational and not p.exp.is_integer
                                for p in expr.atoms(sympy.Pow)):
        raise ModelError("expression is not real (contains the imaginary unit)", source.location)
    for number in expr.atoms(sympy.Rational):
        if abs(number.p).bit_length() + number.q.bit_length() > _MAX_BITS:
            raise ModelError(f"number too large (more than {MAX_DIGITS} digits)", source.location)
    for power in expr.atoms(sympy.Pow):
        if power.exp.is_Rational and abs(power.exp) > MAX_EXPONENT:
            raise ModelError(f"exponent too large (numeric exponents are limited to "
                             f"{MAX_EXPONENT})", source.location)


def parse_expression(text: str, symbols: Mapping[str, sympy.Symbol], location: Location,
                     allow_derivatives: bool = False, bases: Optional[Set[str]] = None,
                     *, shift_columns: bool = True) -> sympy.Expr:
    """Parse ``text`` into a sympy expression over the declared ``symbols``.

    Parameters
    ----------
    text:
        The expression, e.g. ``"u*tan(phi)/l"`` or ``"a*theta'' - sin(theta)"``.
    symbols:
        Declared names and the sympy objects they stand for.
    location:
        Where the first character of ``text`` is in the model file.
    allow_derivatives:
        Accept ``x'``, ``x''``, ... (implicit equations); they become
        ``jet_symbol(symbols[x], k)``.
    bases:
        Names that may be differentiated (default: all of ``symbols``).
    shift_columns:
        When true, error locations are offset by the position inside ``text``;
        set it to false when ``text`` does not appear verbatim in the file
        (escapes, folded lines): errors then point at ``location``.

    Raises
    ------
    ModelError
        For anything outside the whitelist, with a ``path:line:col`` location.
    """
    source = _Source(text if isinstance(text, str) else "", location, shift_columns, [], [])
    if not isinstance(text, str):
        raise ModelError(f"expected an expression string, got {type(text).__name__}", location)
    _check_text(text, source)
    base_names = set(symbols) if bases is None else set(bases) & set(symbols)
    transformed, offsets, placeholders = _pretokenize(text, source, allow_derivatives, base_names)
    # Brackets are balanced, so wrapping in parentheses only groups the whole
    # text; it allows leading blanks and line breaks (YAML block scalars).
    transformed = "(" + transformed + ")"
    source.offsets = [0] + offsets[:-1] + [len(text), len(text)]
    source.line_starts = [0] + [m.end() for m in re.finditer("\n", transformed)]
    tree = _parse_ast(transformed, source)
    _tree_depth_ok(tree, source)
    try:
        expr = _Parser(source, symbols, placeholders).convert(tree.body)
        _check_result(expr, source)
    except ModelError:
        raise
    except RecursionError:
        raise ModelError("expression nested too deeply", location) from None
    except Exception as exc:  # sympy failing on a strange input: still the user's error
        raise ModelError(f"invalid expression ({type(exc).__name__}: {exc})", location) from None
    return expr
