"""Decisions of the parameterization by values, and the per-process memos of what its jobs share.

Issue 15 item 1: the parameterization (:mod:`flatcli.checks.parameterization`) decides zero-ness,
dependence and choices at the seeded random points of its oracle
(:class:`flatcli.kernel.generic.GenericOracle`, exact arithmetic mod p,
:mod:`flatcli.kernel.modular`), and builds with sympy only what the report shows.  Two shortcuts
return the oracle's own answers with fewer evaluations:

* :func:`nonzero_at_first_point`: an expression with a nonzero exact value mod p at the oracle's
  first point is not identically zero, which is the oracle's generic answer (its rank is the
  maximum of the ranks at its regular points, and this point is the first of them): the other
  points are not evaluated;
* :class:`Decisions`: a dependence asked again in the same search (the flag order re-ranks every
  remaining equation at each step) is answered from a memo, charged to the search bound exactly as
  the first time, so that the deterministic bound (WORK_LIMIT) counts the same decisions.

:func:`remembered` keeps, per process, the parameterization of each (system, flat output, order,
oracle seed and points, search bound): two models with the same explicit system and flat output
(a model and its reduced twin) share it; :func:`solved_once` keeps the solution behind it (sympy
expressions and their displayed forms), which the outputs y = P z (P a permutation) of one representative z share
(:mod:`flatcli.checks.param_affine`).  :func:`displayed` keeps, per process, the simplified form shown for each expression
(``sympy.simplify`` is about 40 % of the step, and the derived and Smith jobs of one model, or two
models with the same explicit system, often show the same formulas); a pure function of the
expression, so the report is the same whatever ran before.  :class:`OutputDerivatives` keeps, for one
search, the flat output's total derivatives y^(k) = D^k y, which its two routes (the output
equations, then the flag order) both read: computed once, the same expressions.
"""
from __future__ import annotations

import copy
from typing import Callable, Dict, List, Sequence, Tuple

import sympy

from ..kernel.dag_walk import dag_xreplace
from ..kernel.generic import GenericOracle
from ..kernel.modular import evaluate_mod
from ..kernel.tower import NotExact, SingularPoint
from .param_chain import depends_numerically

DISPLAY_MEMO_SIZE = 4096  # entries of the display memo before it is cleared (bounded memory in sweeps)
FOUND_MEMO_SIZE = 256     # parameterizations kept (a few KB each) before the memo is cleared

_DISPLAYED: Dict[sympy.Expr, sympy.Expr] = {}
_FOUND: Dict[tuple, dict] = {}
_SOLVED: Dict[tuple, dict] = {}


def nonzero_at_first_point(e: sympy.Expr, oracle: GenericOracle) -> bool:
    """True when ``e`` has a nonzero exact value in GF(p) at the oracle's first point (then
    ``oracle.is_zero(e)`` is False: that point is regular and the generic rank is the maximum over
    the points); False says nothing (zero there, a pole, a non-square radicand, no exact value).
    A value is a proof of non-vanishing; only zero answers are probabilistic (Schwartz 1980,
    Zippel 1979: a nonzero rational function vanishes at a random point with small probability)."""
    try:
        return evaluate_mod(e, oracle.point(0)) != 0
    except (NotExact, SingularPoint, ZeroDivisionError):
        return False


def decide_dependence(e: sympy.Expr, u: sympy.Symbol, oracle: GenericOracle, work) -> bool:
    """Whether e really depends on u, a free symbol of e (the parameterization's ``_depends``):
    e(u) − e(u*) ≢ 0 for a fresh symbol u*, decided at the oracle's points; ``work`` (the search's
    bound) is charged one decision, ten more when numeric.  A nonzero value at the first point
    decides (:func:`nonzero_at_first_point`); an expression with no exact value there is decided
    numerically with one shared evaluation of each subexpression
    (:func:`flatcli.checks.param_chain.depends_numerically`)."""
    work.spend()
    other = sympy.Symbol(u.name + "_other_value", **u.assumptions0)
    difference = e - dag_xreplace(e, {u: other}, {})
    if nonzero_at_first_point(difference, oracle):
        return True
    if not exact_at(difference, oracle):
        work.spend(10)
        return depends_numerically(e, u, oracle)
    before = oracle.numeric_fallbacks
    try:
        return not oracle.is_zero(difference)
    except SingularPoint:
        return True
    finally:
        if oracle.numeric_fallbacks > before:       # numeric decisions cost ~100x exact ones
            work.spend(10)


def exact_at(e: sympy.Expr, oracle: GenericOracle) -> bool:
    """Whether ``e`` has an exact value mod p at the oracle's first point (directly or through the
    tower's atoms at its reduction, :func:`flatcli.kernel.modular.evaluate_mod`); a pole counts as exact."""
    point = oracle.point(0)
    for at in (point, point.reduced()):
        try:
            evaluate_mod(e, at)
            return True
        except NotExact:
            continue
        except (SingularPoint, ZeroDivisionError):
            return True
    return False


class Decisions:
    """The answers of one search's dependence questions, with what each cost the search bound."""

    def __init__(self):
        self.answers: Dict[Tuple[sympy.Expr, sympy.Symbol], Tuple[bool, int]] = {}

    def ask(self, e: sympy.Expr, u: sympy.Symbol, work, decide: Callable[[], bool]) -> bool:
        """``decide()`` the first time (``work.spent`` grows by its charge), the recorded answer after,
        charged again through ``work.spend`` (which stops the search at the same decision)."""
        key = (e, u)
        known = self.answers.get(key)
        if known is not None:
            if known[1]:
                work.spend(known[1])
            return known[0]
        before = work.spent
        answer = decide()
        self.answers[key] = (answer, work.spent - before)
        return answer


class OutputDerivatives:
    """The derivatives y^(k) = D^k y of the flat output, ``self[k]`` (a list, one per component),
    each order computed once, on first use, by the total derivative ``D`` of the system solved
    (:func:`flatcli.kernel.ore_diff.jet_derivative`; Fliess-Levine-Martin-Rouchon 1995 Def. 1:
    the equations y^(k)(x, u, u', ...) = Y^(k))."""

    def __init__(self, D: Callable[[sympy.Expr], sympy.Expr], outputs: Sequence[sympy.Expr]):
        self.D = D
        self.levels: List[List[sympy.Expr]] = [list(outputs)]

    def __getitem__(self, k: int) -> List[sympy.Expr]:
        while len(self.levels) <= k:
            self.levels.append([self.D(e) for e in self.levels[-1]])
        return self.levels[k]


def displayed(e: sympy.Expr, simplify: Callable[[sympy.Expr], sympy.Expr]) -> sympy.Expr:
    """``simplify(e)``, computed once per process and expression (``simplify`` must be a pure
    function of its argument: the report's display form)."""
    shown = _DISPLAYED.get(e)
    if shown is None:
        if len(_DISPLAYED) >= DISPLAY_MEMO_SIZE:
            _DISPLAYED.clear()
        shown = _DISPLAYED[e] = simplify(e)
    return shown


def remembered(key: tuple, compute: Callable[[], dict]) -> dict:
    """``compute()`` (a JSON-ready dict, a pure function of ``key``), computed once per process and
    key; a copy is returned (a step interrupted by its time budget raises and is not kept)."""
    found = _FOUND.get(key)
    if found is None:
        if len(_FOUND) >= FOUND_MEMO_SIZE:
            _FOUND.clear()
        found = _FOUND[key] = compute()
    return copy.deepcopy(found)


def solved_once(key: tuple, compute: Callable[[], dict]) -> dict:
    """``compute()`` (a solution with sympy expressions, a pure function of ``key``), once per process
    and key; the same object is returned: callers read it and never change it."""
    found = _SOLVED.get(key)
    if found is None:
        if len(_SOLVED) >= FOUND_MEMO_SIZE:
            _SOLVED.clear()
        found = _SOLVED[key] = compute()
    return found
