"""``sympy.diff(e, s)`` by one memoized walk, and the total derivative built on it.

The Smith test's derivation of K[d/dt] (Antritter-Lévine 2008 eq. 21: the coefficients' total
derivatives d/dt = ∂t + Σ f_i ∂x_i + Σ u^(k+1) ∂u^(k), DESIGN §1) and the parameterization's
derivatives are read, sized and charged as sympy writes them, so they must stay the very
expressions ``sympy.diff`` returns.  ``sympy.diff`` builds a ``Derivative`` for every node of the
tree: each one walks its subtree for ``free_symbols`` (a walk per ancestor) and asks ``is_zero`` of
its result (an assumption query over the whole derivative), which together were most of the
Smith test's derivative time (issue 15 item 1).  :func:`diff` applies, node by node, the same
rules the node's class applies (Add, Mul's Leibniz rule, Pow, a Function's chain rule through its
``fdiff``, a symbol), with each distinct subexpression differentiated once, and leaves every
other node to ``sympy.diff``.
"""
from __future__ import annotations

from typing import Dict, Optional

import sympy
from sympy.core.basic import Basic
from sympy.core.function import AppliedUndef, ArgumentIndexError, Function
from sympy.ntheory.multinomial import multinomial_coefficients_iterator

from .jets import ExplicitSystem, TotalDerivative

_ADD_RULE = sympy.Add._eval_derivative
_BASIC_N_TIMES = Basic._eval_derivative_n_times
_FUNCTION_RULE = Function._eval_derivative
_POW_RULE = sympy.Pow._eval_derivative
_MUL_N_TIMES = sympy.Mul._eval_derivative_n_times


def diff(e: sympy.Expr, s: sympy.Symbol, memo: Optional[Dict] = None) -> sympy.Expr:
    """``sympy.diff(e, s)`` for a symbol ``s``: the same expression (``memo``: by node, for one ``s``)."""
    memo = {} if memo is None else memo
    free: Dict[int, tuple] = {}
    return _d(e, s, memo, free)


def _has(e: Basic, s: sympy.Symbol, free: Dict[int, tuple]) -> bool:
    """Whether ``s`` is a free symbol of ``e`` (each node object once; ``sympy.diff``'s quick exit)."""
    hit = free.get(id(e))
    if hit is not None:
        return hit[1]
    if e.is_Symbol:
        out = e == s
    elif e.is_Atom or not e.args:
        out = s in e.free_symbols
    elif e.is_Add or e.is_Mul or e.is_Pow or isinstance(e, Function):
        # loops, not comprehensions, in these recursive walks: one interpreter frame per level (every
        # frame-stack chunk a recursion crosses is mapped and unmapped again, CPython 3.11)
        out = False
        for a in e.args:
            if _has(a, s, free):
                out = True
                break
    else:
        out = s in e.free_symbols
    free[id(e)] = (e, out)
    return out


def _d(e: Basic, s: sympy.Symbol, memo: Dict, free: Dict) -> sympy.Expr:
    """The derivative of one node by its class's own rule (``sympy.diff`` for any other class)."""
    if not _has(e, s, free):
        return sympy.S.Zero
    hit = memo.get(id(e))
    if hit is not None:
        return hit[1]
    cls = type(e)
    if e.is_Symbol:
        out = e._eval_derivative(s)
    elif cls is sympy.Add and cls._eval_derivative is _ADD_RULE:
        terms = []
        for a in e.args:            # a loop: one frame per level (see _has)
            terms.append(_d(a, s, memo, free))
        out = e.func(*terms)
    elif cls is sympy.Mul and cls._eval_derivative_n_times is _MUL_N_TIMES:
        out = _leibniz(e, s, memo, free)
    elif cls is sympy.Pow and cls._eval_derivative is _POW_RULE and cls._eval_derivative_n_times is _BASIC_N_TIMES:
        dbase = _d(e.base, s, memo, free)
        dexp = _d(e.exp, s, memo, free)
        out = e * (dexp * sympy.log(e.base) + dbase * e.exp / e.base)
    elif (isinstance(e, Function) and not isinstance(e, AppliedUndef) and cls._eval_derivative is _FUNCTION_RULE
          and cls._eval_derivative_n_times is _BASIC_N_TIMES):     # (sympy makes an undefined f's Derivative canonical)
        out = _chain_rule(e, s, memo, free)
    else:
        out = sympy.diff(e, s)
    memo[id(e)] = (e, out)       # keyed by identity, e kept alive
    return out


def _leibniz(e: sympy.Expr, s: sympy.Symbol, memo: Dict, free: Dict) -> sympy.Expr:
    """Mul's rule (``Mul._eval_derivative_n_times`` with n = 1: the multinomial terms in its order)."""
    args = e.args
    terms = []
    for kvals, c in multinomial_coefficients_iterator(len(args), 1):
        factors = []
        for k, arg in zip(kvals, args):     # a loop: one frame per level (see _has)
            factors.append(_d(arg, s, memo, free) if k else arg)
        terms.append(c * sympy.Mul(*factors))
    return sympy.Add(*terms)


def _chain_rule(e: sympy.Expr, s: sympy.Symbol, memo: Dict, free: Dict) -> sympy.Expr:
    """``Function._eval_derivative``: Σ fdiff(i)·(d arg_i), zero terms skipped as sympy skips them."""
    terms = []
    for i, a in enumerate(e.args, start=1):
        da = _d(a, s, memo, free)
        if da.is_zero:
            continue
        try:
            df = e.fdiff(i)
        except ArgumentIndexError:
            df = Function.fdiff(e, i)
        terms.append(df * da)
    return sympy.Add(*terms)


def jet_derivative(system: ExplicitSystem) -> TotalDerivative:
    """:class:`flatcli.kernel.jets.TotalDerivative` of ``system`` (the same expression: ∂t, then
    Σ ∂e/∂s · ṡ over the free symbols s sorted by name), each ∂e/∂s by :func:`diff`."""
    return TotalDerivative(system, partial=diff)
