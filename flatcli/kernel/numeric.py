"""Floating-point values of expressions at a real point, one evaluation per distinct subexpression.

The numeric fallback of :mod:`flatcli.kernel.generic` (expressions outside the exact tower) used
``sympy.Expr.evalf`` on each matrix entry.  evalf walks the expression as a *tree*: the
parameterization's substitution check of a rewritten system (entries of a few thousand distinct
nodes, shared many times over) made 843 000 evalf calls for 25 entries, 40 s.  Here every distinct
node is evaluated once (a memo shared by all entries of a matrix), in mpmath at a working precision
well above the digits the caller reads: a value is a plain floating-point evaluation, so a
cancellation of c digits leaves WORKING_FACTOR·digits − c correct ones, and the callers' zero test
(relative 1e-40 of 60 digits, :data:`flatcli.kernel.generic.NUMERIC_ZERO`) keeps a margin of 120
digits.  A sum that cancels to below 10^-(2/3 × working digits) of its largest term is taken as
exactly zero, as evalf does when no digit of a sum is significant (without it an identity's residual
would come out as rounding noise, which the callers' row scaling lifts to 1); a true value that
small relative to its terms at a random point is improbable for the same reason as a root.
Branches are those of the exact evaluators (kernel/numeric_tower.py, issue 19 item 4): |g| = σ_g·g
with σ_g the sign at the tower's reference point, log means log|·|, atan is read through the
tower's canonical arguments, radicals are products of roots of the factors (an even root of a
negative factor is complex); atoms whose arguments are outside the tower keep their principal
values.  The caller reads the final value (an identity of algebraic functions holds for every
consistent choice of the roots, so a point where the imaginary parts of the intermediate values
cancel is as good a test as a real one).  A node kind not listed here (Piecewise, Min, user functions)
raises :class:`Unsupported`, and the caller falls back to evalf for that entry (with |g| = σ_g·g
substituted first; evalf's other branches are the principal ones).
"""
from __future__ import annotations

from typing import Callable, Dict, Mapping

import mpmath
import sympy

from . import numeric_tower
from .tower import NotExact

WORKING_FACTOR = 3          # working digits = WORKING_FACTOR × the digits the caller reads
CANCELLED_SHARE = 2 / 3     # a sum below 10^-(share × working digits) of its largest term is 0
_CANCELLED: Dict[int, object] = {}

_FUNCTIONS: Dict[type, Callable] = {
    sympy.sin: mpmath.sin, sympy.cos: mpmath.cos, sympy.tan: mpmath.tan,
    sympy.exp: mpmath.exp, sympy.log: mpmath.log, sympy.atan: mpmath.atan,
    sympy.asin: mpmath.asin, sympy.acos: mpmath.acos,
    sympy.sinh: mpmath.sinh, sympy.cosh: mpmath.cosh, sympy.tanh: mpmath.tanh,
    sympy.Abs: abs, sympy.sign: mpmath.sign,
}
#: atoms read in the tower's branch convention (kernel/numeric_tower.py) where their argument allows
_TOWER_KINDS = (sympy.log, sympy.atan, sympy.exp, sympy.Abs, sympy.sign)


class Unsupported(Exception):
    """A node this evaluator does not know (the caller uses sympy's evalf instead)."""


def numeric_value(expr: sympy.Expr, values: Mapping[sympy.Symbol, object], memo: Dict) -> object:
    """The value (mpf or mpc, at the current mpmath precision) of ``expr`` where every symbol s
    has the value ``values[s]``.  ZeroDivisionError at a pole; :class:`Unsupported` for an
    unknown node kind.  Call inside ``mpmath.workdps(...)``; ``memo`` must not outlive it.

    Post-order over an explicit stack: expressions nest thousands of levels deep (a Taylor
    coefficient of a crane), deeper than Python's recursion limit."""
    hit = memo.get(expr)
    if hit is not None:
        return hit
    stack = [(expr, False)]
    while stack:
        node, children_done = stack.pop()
        if node in memo:
            continue
        if children_done:
            memo[node] = _combine(node, memo, values)
            continue
        leaf = _leaf(node, values)
        if leaf is not None:
            memo[node] = leaf
            continue
        stack.append((node, True))
        stack.extend((a, False) for a in _operands(node) if a not in memo)
    return memo[expr]


def _leaf(node: sympy.Expr, values):
    """The value of a symbol or constant; None for an inner node (Unsupported for an unknown one)."""
    if node.is_Symbol:
        return values[node]
    if node.is_Rational:
        return mpmath.mpf(int(node.p)) / int(node.q)
    if node.is_Add or node.is_Mul or node.is_Pow:
        return None
    if node.is_number and not node.free_symbols:        # pi, E, I, Floats, other constants
        re, im = node.evalf(mpmath.mp.dps).as_real_imag()
        return mpmath.mpc(_float(re), _float(im)) if im != 0 else _float(re)
    if (type(node) in _FUNCTIONS and len(node.args) == 1) or isinstance(node, sympy.atan2):
        return None
    raise Unsupported(type(node).__name__)


def _operands(node: sympy.Expr):
    if node.is_Pow and (node.exp.is_Integer or node.exp == sympy.S.Half):
        return (node.base,)
    return node.args


def _combine(node: sympy.Expr, memo: Dict, values):
    """The value of an inner node from its operands' values (tower atoms in the tower's branch
    convention, :func:`_tower_value`)."""
    if node.is_Add:
        terms = [memo[a] for a in node.args]
        v = mpmath.fsum(terms)
        # a sum that cancels to the last CANCELLED_SHARE of the working digits is exactly zero
        # (evalf's answer too: an identity's residual must not survive as rounding noise, which a
        # caller's row scaling would lift to 1)
        if v != 0 and abs(v) <= max(abs(t) for t in terms) * _cancelled():
            return mpmath.mpf(0)
        return v
    if node.is_Mul:
        return mpmath.fprod(memo[a] for a in node.args)
    if node.is_Pow:
        if node.base is sympy.E or (node.exp.is_Rational and not node.exp.is_Integer):
            v = _tower_value(node, memo, values)
            if v is not None:
                return v
        return _power(memo[node.base], node.exp, memo)
    if isinstance(node, sympy.atan2):
        return mpmath.atan2(memo[node.args[0]], memo[node.args[1]])
    if isinstance(node, _TOWER_KINDS):
        v = _tower_value(node, memo, values)
        if v is not None:
            return v
    return _FUNCTIONS[type(node)](memo[node.args[0]])


def _tower_value(node: sympy.Expr, memo: Dict, values):
    """The value of a tower atom in the convention of the exact evaluators (kernel/numeric_tower.py),
    or None when its argument has no exact form there (then the principal value is read)."""
    def value(e):
        return numeric_value(e, values, memo)

    try:
        if node.is_Pow:
            if node.base is sympy.E:
                return numeric_tower.exp_value(node.exp, value)
            return numeric_tower.power(node.base, node.exp, value)
        if isinstance(node, sympy.exp):
            return numeric_tower.exp_value(node.args[0], value)
        if isinstance(node, sympy.log):
            return numeric_tower.log_value(node.args[0], value)
        if isinstance(node, sympy.atan):
            return numeric_tower.atan_value(node.args[0], value)
    except NotExact:
        return None
    sigma = numeric_tower.reference_sign(node.args[0], lambda e, vals: numeric_value(e, vals, {}))
    if sigma is None:
        return None
    return sigma * memo[node.args[0]] if isinstance(node, sympy.Abs) else mpmath.mpf(sigma)


def _cancelled():
    dps = mpmath.mp.dps
    eps = _CANCELLED.get(dps)
    if eps is None:
        eps = _CANCELLED[dps] = mpmath.mpf(10) ** (-int(dps * CANCELLED_SHARE))
    return eps


def _float(x: sympy.Expr):
    if x.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo):
        raise ZeroDivisionError("a constant that is not finite")       # a pole, as evalf reads it
    if not x.is_Number:
        raise Unsupported(f"a constant without a numeric value: {type(x).__name__}")
    return mpmath.mpf(x._to_mpmath(mpmath.mp.prec)) if x.is_Float else mpmath.mpf(int(x.p)) / int(x.q)


def _power(base, e: sympy.Expr, memo: Dict):
    if e.is_Integer:
        k = int(e)
        if k < 0:
            if base == 0:
                raise ZeroDivisionError("a negative power of zero")
            return mpmath.mpf(1) / base ** (-k)
        return base ** k
    if e == sympy.S.Half:
        return mpmath.sqrt(base)
    return mpmath.power(base, memo[e])
