"""Walks of expression DAGs that visit each shared subexpression once (by identity).

Hash-consed expressions (the reduction's :class:`~flatcli.kernel.restrict.Differ`) and
back-substituted solutions (the parameterization) share their subexpressions: sympy's own
walks (``free_symbols``, ``xreplace``, ``sstr``, ``preorder_traversal``) treat them as trees and
take time exponential in their nesting.  These give the same results in time linear in the DAG.
"""
from __future__ import annotations

from typing import Dict, Optional, Tuple

import sympy
from sympy.printing.str import StrPrinter

from . import deadline


def dag_size(exprs, limit: Optional[int] = None) -> int:
    """Number of distinct nodes (by identity) of the expression DAGs; stops counting past ``limit``."""
    seen = set()
    stack = [sympy.sympify(e) for e in exprs]
    while stack:
        e = stack.pop()
        if id(e) in seen:
            continue
        seen.add(id(e))
        if limit is not None and len(seen) > limit:
            break
        if not len(seen) & 0xFFF:
            deadline.check()
        stack.extend(e.args)
    return len(seen)


def evaluated(e) -> sympy.Expr:
    """The expression rebuilt with sympy's evaluation (canonical form), for display only."""
    memo: Dict[int, Tuple[sympy.Basic, sympy.Basic]] = {}

    def go(x):
        hit = memo.get(id(x))
        if hit is not None:
            return hit[1]
        out = x.func(*[go(a) for a in x.args]) if x.args else x
        memo[id(x)] = (x, out)
        return out

    try:
        return go(sympy.sympify(e))
    finally:
        del go          # the self-reference of go: no reference cycle left behind


class _SharedStrPrinter(StrPrinter):
    """sympy's ``sstr`` printer that prints each shared node of a DAG once: a node's string does not
    depend on where it occurs (its parent adds the parentheses; only a top-level Float's digits
    depend on the nesting level, and atoms are not memoized), so the text is the same as
    ``sympy.sstr``'s, in time linear in the DAG rather than in the tree."""

    def __init__(self):
        super().__init__()
        self.memo: Dict[int, Tuple[sympy.Basic, str]] = {}

    def _print(self, expr, **kwargs) -> str:
        if kwargs or not isinstance(expr, sympy.Basic) or not expr.args:
            return super()._print(expr, **kwargs)
        hit = self.memo.get(id(expr))
        if hit is None:
            hit = self.memo[id(expr)] = (expr, super()._print(expr))
        return hit[1]


def dag_sstr(e) -> str:
    """``sympy.sstr(e)`` (the same text) for a hash-consed DAG of shared nodes (:class:`Differ`):
    the restriction's messages quote constraints of up to 150 000 characters whose tree printing
    took seconds."""
    return _SharedStrPrinter().doprint(e)


def dag_free_symbols(e: sympy.Expr) -> set:
    """``e.free_symbols``, each distinct subexpression visited once: sympy's property walks the
    tree, exponential in the depth of a back-substituted solution that shares its subexpressions
    (a rewritten ball and beam's eliminated inputs: 30 million visits for one set).  Nodes that
    bind variables (Derivative, Subs, Lambda...) are read by sympy itself."""
    seen: Dict[int, sympy.Basic] = {}      # by identity (equal trees compare in time of their size)
    out: set = set()
    stack = [e]
    while stack:
        node = stack.pop()
        if id(node) in seen:
            continue
        seen[id(node)] = node
        if node.is_Symbol:
            out.add(node)
        elif node.is_Atom:
            continue
        elif node.is_Add or node.is_Mul or node.is_Pow or isinstance(node, sympy.Function):
            stack.extend(node.args)
        else:
            out |= node.free_symbols
    return out


def dag_xreplace(e: sympy.Expr, rule: Dict, memo: Dict) -> sympy.Expr:
    """``e.xreplace(rule)``, the same expression, each subexpression object rebuilt once (``memo``,
    shared by the calls with the same ``rule``): sympy's xreplace walks the tree, exponential in
    the nesting of back-substituted solutions that share their subexpressions (nodes that bind
    variables are left to sympy)."""
    hit = memo.get(id(e))
    if hit is not None:
        return hit[1]
    if e.is_Atom or not e.args:
        out = rule.get(e, e)
    elif e in rule:
        out = rule[e]
    elif not (e.is_Add or e.is_Mul or e.is_Pow or isinstance(e, sympy.Function)):
        out = e.xreplace(rule)          # nodes that bind variables (Integral, Subs...): sympy's own
    else:
        args = []
        for a in e.args:        # a loop, not a comprehension: one interpreter frame per level of the recursion
            args.append(dag_xreplace(a, rule, memo) if isinstance(a, sympy.Basic) else a)
        out = e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e
    memo[id(e)] = (e, out)       # keyed by identity (equal trees compare in time of their size); e kept alive
    return out
