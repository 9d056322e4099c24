"""Theorem 9 of Rathinam-Sluis 1995 on the codimension-2 restricted system, in dual form:
V^(0) = {W}, V^(k) = V^(k-1) + [X, V^(k-1)]; brackets as hash-consed DAGs evaluated at points.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import sympy

from ...kernel.generic import GenericOracle
from ...kernel.dag_walk import dag_size
from ...kernel.restrict import Differ, Restriction
from .lam import field_solve_residual

log = logging.getLogger(__name__)

MAX_BRACKET_NODES = 60000      # ... and of one bracket of the derived flag


# ----------------------------------------------------------------------------
# Theorem 9 on D_N = span{X, W}, with conditions on the unknowns


@dataclass
class FlagOutcome:
    """The outcome of Theorem 9 on the restricted system (Rathinam–Sluis 1995): flat, a stalled flag or
    a non-involutive level, with the dimensions, fields and pivots computed so far.
    """
    kind: str                          # flat | stall | noninvolutive
    level: int                         # the failing level (stall / noninvolutive)
    dims: List[int]                    # dim I^(k) computed so far
    integrable: List[bool]
    fields: List[tuple]                # W_0 .. W_k
    pivots: List[tuple] = field(default_factory=list)   # (level, rows, pivot columns)
    residuals: Optional[object] = None                   # fn(point) -> obstruction numerators


def flag_rows(fields):
    """The fields' components without the t-component, as matrix rows."""
    return [list(f[1:]) for f in fields]


def _pivot_columns(rows, oracle):
    """Columns of a generically nonsingular maximal minor."""
    cols = oracle.independent_rows([list(c) for c in zip(*rows)])
    return cols


def minor_at(rows, Q):
    """fn(point) -> [det of the minor (rows, Q)] for :func:`sample_span`."""
    def fn(sp):
        M = [[sp.fe(rows[i][c]) for c in Q] for i in range(len(rows))]
        try:
            _, det = field_solve_residual(M, [sp.F(0)] * len(Q), list(range(len(Q))))
        except ZeroDivisionError:          # singular minor: its determinant is 0 here
            return [sp.F(0).numer]
        return [det.numer]
    return fn


def residuals_at(rows, bad, Q):
    """fn(point) -> numerators of the residuals of the brackets ``bad`` modulo ``rows``.

    Values are computed gcd-free (:class:`LazyFrac`), the small elimination in the
    field Q(unknowns)."""
    def fn(sp):
        B = [[sp.fe(x) for x in r] for r in rows]
        out = []
        for C in bad:
            Cv = [sp.fe(x) for x in C[1:]]
            res, _det = field_solve_residual(B, Cv, Q)
            out += [x.numer for x in res]       # zeros too: same length at every point
        return out
    return fn


@dataclass
class FlagCache:
    """Brackets already computed for a parent case (reused after substitution)."""
    structure: tuple
    Ws: List[tuple]
    brackets: Dict[Tuple[int, int], tuple]

    def substituted(self, rep, differ: "Differ") -> "FlagCache":
        """The same brackets with ``rep`` substituted (lazily, on first use)."""
        if not rep:
            return self
        return _LazyCache(self, dict(rep), differ)


class _LazyCache(FlagCache):
    def __init__(self, parent: FlagCache, rep, differ):
        self.structure = parent.structure
        memo: dict = {}
        subst = lambda F: tuple(differ.xreplace(sympy.sympify(x), rep, memo) for x in F)  # noqa: E731
        # the involutivity brackets are only evaluated at points: their powers stay unevaluated
        # (the fields W_k are shown and integrated at a flat leaf, and keep sympy's)
        memo_b: dict = {}
        subst_b = lambda F: tuple(differ.xreplace(sympy.sympify(x), rep, memo_b, evaluate_powers=False)  # noqa: E731
                                  for x in F)
        self.brackets = _LazyBrackets(parent.brackets, subst_b)
        self.Ws = _LazyList(parent.Ws, subst)


class _LazyList(list):
    def __init__(self, base, subst):
        super().__init__()
        self._base = list(base)
        self._subst = subst
        self._done: Dict[int, tuple] = {}

    def __len__(self):
        return len(self._base)

    def __getitem__(self, i):
        if i not in self._done:
            self._done[i] = self._subst(self._base[i])
        return self._done[i]

    def append(self, v):
        """Append ``v`` as already substituted."""
        self._done[len(self._base)] = v
        self._base.append(v)


class _LazyBrackets(dict):
    def __init__(self, base, subst):
        super().__init__()
        self._base = dict(base)
        self._subst = subst

    def get(self, k, default=None):
        """The bracket of key ``k``, substituted on first access, or ``default``."""
        if dict.__contains__(self, k):
            return dict.__getitem__(self, k)
        if k in self._base:
            v = self._subst(self._base[k])
            dict.__setitem__(self, k, v)
            return v
        return default

    def items(self):
        """Every (key, bracket) pair, substituting the ones not yet read."""
        return [(k, self.get(k)) for k in set(self._base) | set(dict.keys(self))]


def _apply(D: Differ, coords, tf, X, g):
    """X(g) for a field X over (t, *coords)."""
    out = []
    if X[0] != 0:
        out.append(D.mul([X[0], D.time_derivative(g, tf)]))
    for c, Xc in zip(coords, X[1:]):
        if Xc != 0 and D.has(g, c):
            out.append(D.mul([Xc, D.diff(g, c)]))
    return D.add(out)


def _bracket(D: Differ, coords, tf, X, Y):
    """[X, Y]^c = X(Y^c) - Y(X^c), built as an unevaluated DAG (only ever evaluated at points)."""
    return tuple(D.add([_apply(D, coords, tf, X, yc), D.mul([-1, _apply(D, coords, tf, Y, xc)])])
                 for xc, yc in zip(X, Y))


def _bracket_lie(D: Differ, coords, tf, X, Y):
    """[X, Y] as :func:`_bracket`, with X(Y^c) by :meth:`Differ.lie` (one pass over Y^c's DAG for the
    field X, not one per coordinate): the same vector field, a smaller DAG, for the involutivity
    brackets [W_i, W_k] (i < k) of Theorem 9, which are only evaluated at points.  Y(X^c) stays
    coordinate-wise: with the large W_k's components injected at the leaves of W_i's DAG, its
    values at points with the unknowns symbolic cost more than the partial derivatives do
    (measured on the 3D rigid body: brackets and GF(p) samples 35.5 -> 24.6 CPU s, the Q(λ) spans
    30 -> 36 s with both terms by ``lie``, 46 s)."""
    return tuple(D.add([D.lie(yc, X, coords, tf), D.mul([-1, _apply(D, coords, tf, Y, xc)])])
                 for xc, yc in zip(X, Y))


class BracketSizeLimit(Exception):
    """A bracket of the derived flag exceeds ``MAX_BRACKET_NODES``."""


def theorem9_flag(R: Restriction, oracle: GenericOracle, unknowns,
                  cache: Optional[FlagCache] = None, differ: Optional[Differ] = None
                  ) -> Tuple[FlagOutcome, FlagCache]:
    """Theorem 9 on span{X, W}: V^(k) = span{W, ad_X W, ..., ad_X^k W} when V^(k-1) is involutive.

    V^(k) is involutive iff [W_(k-1), W_k] ∈ V^(k), once V^(k-1) is: for i <= k-2 the Jacobi identity
    gives [W_i, W_k] = [W_i, [X, W_(k-1)]] = [X, [W_i, W_(k-1)]] + [W_(k-1), W_(i+1)], where
    [W_i, W_(k-1)] = Σ_(j<k) a_j W_j (V^(k-1) involutive) brackets with X into Σ X(a_j) W_j + a_j W_(j+1)
    ∈ V^(k), and [W_(k-1), W_(i+1)] is 0 or in V^(k-1) (every field here is a derivation of the functions
    of t, the coordinates and the jets of Y, X the total one).  So only that bracket is built and its
    residual is the obstruction (condition 2 of Theorem 9, Rathinam-Sluis 1995; with the unknowns
    random the oracle found every other bracket in V^(k) on the models here, as it must)."""
    coords = R.coords
    D = differ or Differ()
    tf = R.time_functions
    n = len(coords) - 1
    structure = (tuple(coords), tuple(s for s, _ in R.solved))
    if cache is None or cache.structure != structure:
        cache = FlagCache(structure, [tuple(R.W)], {})
    Ws = [tuple(R.W)]
    dims = [n]
    integrable = [True]
    pivots = []

    for k in range(1, n + 1):
        if k < len(cache.Ws):
            Wk = cache.Ws[k]
        else:
            Wk = _bracket(D, coords, tf, R.X, Ws[-1])
            size = dag_size(Wk, MAX_BRACKET_NODES)
            log.debug("bracket W%d: %d nodes", k, size)
            if size > MAX_BRACKET_NODES:
                raise BracketSizeLimit(f"the bracket ad_X^{k} W has more than {MAX_BRACKET_NODES} distinct "
                                       f"expression nodes (deterministic size limit)")
            cache.Ws.append(Wk)
        rows = flag_rows(Ws + [Wk])
        if oracle.rank(rows) < k + 1:
            return FlagOutcome("stall", k, dims + [n - k + 1], integrable, Ws, pivots=pivots), cache
        Ws.append(Wk)
        dims.append(n - k)
        Q = _pivot_columns(rows, oracle)
        pivots.append((k, rows, Q))
        if k == n:
            integrable.append(True)
            break
        bad = []
        C = cache.brackets.get((k - 1, k))      # the only bracket that can leave V^(k): see the docstring
        if C is None:
            C = _bracket_lie(D, coords, tf, Ws[k - 1], Wk)
            cache.brackets[(k - 1, k)] = C
        if oracle.rank(rows + [list(C[1:])]) > k + 1:
            bad.append(C)
        if not bad:
            integrable.append(True)
            continue
        integrable.append(False)
        out = FlagOutcome("noninvolutive", k, dims, integrable, Ws, pivots=pivots)
        out.residuals = residuals_at(rows, bad, Q) if unknowns else None
        return out, cache
    return FlagOutcome("flat", n, dims, integrable, Ws, pivots=pivots), cache
