"""Sizes of coefficients: ``sympy.count_ops``, memoised per subexpression.

The Smith test's bounds are sizes (a pivot, a coefficient derivative, the work budget's charges:
:mod:`flatcli.kernel.ore`), asked for again and again, and a derivative shares most of its
subexpressions with what it was derived from.  ``count_ops`` walks an expression pushing terms
(a negated term, the numerator and denominator of a fraction, the arguments), and a term's
count does not depend on where it occurs, so the walk is a sum over memoised subexpressions: the
same number as ``sympy.count_ops``, each subexpression counted once per process.
"""
from __future__ import annotations

from typing import Dict

import sympy
from sympy.core.operations import LatticeOp


_OPS: Dict[sympy.Basic, int] = {}


def ops(expr) -> int:
    """``sympy.count_ops`` of an expression (0 for an atom), memoised per subexpression (sizes
    are asked for again and again: pivot preferences, size bounds, the work budget's charges,
    and a derivative shares most of its subexpressions with what it was derived from).
    Bounded memo: cleared when it holds 200000 entries."""
    e = sympy.sympify(expr)
    if e.is_Atom:
        return 0
    if not isinstance(e, sympy.Expr) or e.is_Relational:
        return int(sympy.count_ops(e))
    try:
        return _count(e)
    except RecursionError:          # pragma: no cover - a nesting deeper than the interpreter's stack
        return int(sympy.count_ops(e))


def _count(a: sympy.Basic) -> int:
    """The operations ``sympy.count_ops`` counts in ``a`` and below (its walk is a sum over the
    terms it pushes, so a subexpression's count does not depend on where it occurs: memoised)."""
    hit = _OPS.get(a)
    if hit is None:
        if len(_OPS) > 200000:
            _OPS.clear()
        hit = _OPS[a] = _count_node(a)
    return hit


def _leading_negative(a: sympy.Basic) -> bool:
    """count_ops' test of a leading negative number (the first factor of a product)."""
    if a.is_Mul:
        a = a.args[0]
    return bool(a.is_Number and a.is_extended_negative)


def _count_node(a: sympy.Basic) -> int:
    """One step of ``sympy.count_ops``'s walk (NEG, DIV, SUB/ADD of rationals, products and sums),
    the rest in :func:`_count_rest`."""
    if a.is_Rational:
        if a is not sympy.S.One:
            return int(a.p < 0) + int(a.q != 1)
        return 0
    if a.is_Add:
        n = negs = 0
        for i, ai in enumerate(a.args):
            if _leading_negative(ai):
                negs += 1
                n += _count(-ai)
            else:
                n += _count(ai)
            n += 1 if i > 0 else 0          # SUB or ADD; "-x + y" is SUB + ADD − ADD: one
        return n + (1 if negs == len(a.args) else 0)      # -x - y = NEG + SUB
    if not a.is_Mul:
        return _count_rest(a)
    n = 0
    if _leading_negative(a):
        n += 1
        a = a.as_two_terms()[1] if a.args[0] is sympy.S.NegativeOne else -a
    num, den = sympy.fraction(a)
    if num.is_Integer:
        return n + 1 + (1 if num.is_negative else 0) + _count(den)
    if den is not sympy.S.One:
        return n + 1 + (0 if den.is_Integer else _count(den)) + _count(num)
    return n + _count_rest(a)


def _count_rest(a: sympy.Basic) -> int:
    """count_ops' step for what is no rational, sum or fraction: 1/b, exp, products' and
    functions' own operations, then the arguments."""
    if a.is_Pow and a.exp is sympy.S.NegativeOne:
        return 1 + _count(a.base)
    if a == sympy.S.Exp1:
        return 1
    if a.is_Pow and a.base == sympy.S.Exp1:
        return 1 + _count(a.exp)
    n = 0
    if a.is_Mul or isinstance(a, LatticeOp):
        n += len(a.args) - 1
    elif a.args and (a.is_Pow or a.is_Function or isinstance(a, (sympy.Derivative, sympy.Integral, sympy.Sum))):
        n += 1
    if not a.is_Symbol:
        n += sum(_count(b) for b in a.args)
    return n
