"""The generic oracle with one persistent evaluation memo per point, for hash-consed DAGs.

The reduction test (Rathinam-Sluis 1995 §3) asks about growing matrices whose entries share most
of their expression DAG (:class:`~flatcli.kernel.restrict.Differ`): keeping one memo per point
across questions evaluates each node once per point (DESIGN §1, random-point evaluation).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict

from sympy import sympify

from . import deadline
from .generic import PRIME, GenericOracle, GenericPoint, NotExact, PointMatrix, SingularPoint
from .modular import evaluate_mod


# ----------------------------------------------------------------------------
# evaluation at a coordinate point with the unknowns kept symbolic


@dataclass
class FixedPoint(GenericPoint):
    """A generic point where the unknowns keep the same values at every index."""
    fixed: Dict[str, Fraction] = field(default_factory=dict)

    def value(self, sym):
        """The fixed value of ``sym`` if it has one, else the point's seeded random rational value."""
        v = self.fixed.get(sym.name)
        return v if v is not None else super().value(sym)

    def value_mod(self, sym):
        """The fixed value of ``sym`` reduced mod PRIME if it has one, else the point's own GF(p) value."""
        v = self.fixed.get(sym.name)
        if v is None:
            return super().value_mod(sym)
        return v.numerator % PRIME * pow(v.denominator % PRIME, PRIME - 2, PRIME) % PRIME


def int_power_mod(b: int, k: int) -> int:
    """b**k in GF(PRIME) for an integer k (SingularPoint for 0 to a negative power)."""
    if k < 0:
        if not b:
            raise SingularPoint("division by zero")
        b, k = pow(b, -1, PRIME), -k
    return pow(b, k, PRIME)


def evaluate_dag_mod(e, point: GenericPoint, memo: "IdMemo") -> int:
    """:func:`~flatcli.kernel.modular.evaluate_mod` for DAG nodes, with the same values and
    the same memo: sums, products and integer powers are evaluated here (the memo read as the
    plain dict it is), every other node by ``evaluate_mod`` (DESIGN §1, random-point evaluation)."""
    hit = dict.get(memo, id(e))
    if hit is not None:
        return hit[1]
    p = PRIME
    get = dict.get
    if e.is_Add:
        v = 0
        for a in e.args:
            h = get(memo, id(a))             # most arguments are shared nodes met before
            v += h[1] if h is not None else evaluate_dag_mod(a, point, memo)
        v %= p
    elif e.is_Mul:
        v = 1
        for a in e.args:
            h = get(memo, id(a))
            v = v * (h[1] if h is not None else evaluate_dag_mod(a, point, memo)) % p
    elif e.is_Pow and e.args[1].is_Integer:
        v = int_power_mod(evaluate_dag_mod(e.args[0], point, memo), int(e.args[1]))
    else:
        return evaluate_mod(e, point, memo)
    dict.__setitem__(memo, id(e), (e, v))
    return v


def evaluate_dag_mod3(e, points, memo: "IdMemo", memos) -> tuple:
    """The values of ``e`` at three points at once (a tuple), in one walk of the DAG: the same values
    as :func:`evaluate_dag_mod` at each point, each node dispatched once instead of three times
    (``memo``: the three values by node; ``memos``: each point's own memo, for the nodes that
    :func:`~flatcli.kernel.modular.evaluate_mod` evaluates).  Raises :class:`SingularPoint` when a
    division by zero occurs at any of the points (the caller then asks point by point)."""
    hit = dict.get(memo, id(e))
    if hit is not None:
        return hit[1]
    p = PRIME
    get = dict.get
    if e.is_Add or e.is_Mul:
        add = e.is_Add
        s0 = s1 = s2 = 0 if add else 1
        for a in e.args:
            h = get(memo, id(a))
            a0, a1, a2 = h[1] if h is not None else evaluate_dag_mod3(a, points, memo, memos)
            if add:
                s0 += a0
                s1 += a1
                s2 += a2
            else:
                s0 = s0 * a0 % p
                s1 = s1 * a1 % p
                s2 = s2 * a2 % p
        v = (s0 % p, s1 % p, s2 % p)
    elif e.is_Pow and e.args[1].is_Integer:
        k = int(e.args[1])
        v = tuple(int_power_mod(x, k) for x in evaluate_dag_mod3(e.args[0], points, memo, memos))
    else:
        v = tuple(evaluate_mod(e, pt, m) for pt, m in zip(points, memos))
    dict.__setitem__(memo, id(e), (e, v))
    return v


class IdMemo(dict):
    """An evaluation memo keyed by node identity (the node is kept alive with its value): the
    DAGs are hash-consed (:class:`Differ`), and equality of deep unevaluated trees is slow."""

    def get(self, k, default=None):
        """The memoized value of the node ``k`` (looked up by identity), or ``default``."""
        hit = dict.get(self, id(k))
        return default if hit is None else hit[1]

    def __setitem__(self, k, v):
        dict.__setitem__(self, id(k), (k, v))


@dataclass
class DagOracle(GenericOracle):
    """The generic oracle (same seeded points, same GF(p) decisions) with one evaluation memo
    per point that persists across questions: the derived flag asks about growing matrices
    whose entries share most of their DAG (DESIGN §1, random-point evaluation)."""
    _memos: Dict[int, IdMemo] = field(default_factory=dict, repr=False)
    _points: Dict[int, GenericPoint] = field(default_factory=dict, repr=False)
    _memo3: IdMemo = field(default_factory=IdMemo, repr=False)

    def forget_values(self) -> None:
        """Drop the memoized node values (they keep their DAG nodes alive): for the end of a family
        of questions whose DAGs are not asked about again.  Only time depends on the memo."""
        self._memos.clear()
        self._memo3.clear()

    def point(self, index: int) -> GenericPoint:
        """The generic point of ``index`` (created once from the seed, then reused with its memo)."""
        p = self._points.get(index)
        if p is None:
            p = self._points[index] = GenericPoint(self.seed, index)
        return p

    def _eval_matrix_at_points(self, entries, modular: bool = True):
        if not modular:
            return super()._eval_matrix_at_points(entries, modular)
        if self.points == 3 and self.max_tries >= 3:
            # the first three points in one walk; where one of them is singular, point by point below
            # (the same matrices, the same points skipped)
            deadline.check()
            pts = [self.point(i) for i in range(3)]
            memos = [self._memos.setdefault(i, IdMemo()) for i in range(3)]
            try:
                vals = [[evaluate_dag_mod3(sympify(x), pts, self._memo3, memos) for x in row] for row in entries]
            except (SingularPoint, ZeroDivisionError, NotExact):
                pass
            else:
                return [PointMatrix([[v[j] for v in row] for row in vals], True, PRIME) for j in range(3)]
        out = []
        idx = 0
        while len(out) < self.points and idx < self.max_tries:
            deadline.check()        # a safe point of the job's time budget
            memo = self._memos.setdefault(idx, IdMemo())
            try:
                out.append(PointMatrix([[evaluate_dag_mod(sympify(x), self.point(idx), memo) for x in row]
                                        for row in entries],
                                       True, PRIME))
            except (SingularPoint, ZeroDivisionError):
                self.skipped += 1
            except NotExact:
                return super()._eval_matrix_at_points(entries, modular)
            idx += 1
        if not out:
            raise SingularPoint("no regular point found: the expressions are singular everywhere sampled")
        return out
