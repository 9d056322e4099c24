"""Hyper-regularity of P(F) for explicit systems, decided by values (no Smith decomposition).

For ẋ = f(x, u), P(F) = (d/dt·I − A, −B) with A = ∂f/∂x, B = ∂f/∂u, and P(F) is hyper-regular
iff the variational module is free (Lévine 2011, Prop. 3 and its proof: F-controllability, after
Fliess 1990, Syst. Control Lett. 15, 391-396), i.e. iff the tangent linear system
δẋ = A δx + B δu over the differential field K has no torsion.  That is the Kalman-type rank
criterion of time-varying linear systems (Silverman, Meadows 1967, SIAM J. Control 5, 64-73):

    B_0 = B,   B_{k+1} = A B_k − Ḃ_k,   torsion-free  ⇔  rank_K (B_0, …, B_{n−1}) = n.

(⇒ of the contrapositive: the K-span S of the columns is stable under v ↦ Av − v̇; a covector
λ ≠ 0 with λS = 0 gives z = λ·δx with ż = (λ̇ + λA)·δx, again annihilating S (λB = 0), so z lies
in an (n − rank)-dimensional K-space closed under d/dt: a torsion element.)

The B_k are never built as expressions: at each of the oracle's seeded points of the jet space
their values are the Taylor coefficients of the series of A and B along the generic solution,
exactly in GF(p) (:class:`flatcli.kernel.series.SeriesEval`, the certificate's evaluator), or in
the model's GF(p^L) when it has roots of constants that are not residues mod p (√3, 3^(1/4):
:mod:`flatcli.kernel.series_ext`; a rank does not change under a field extension).  The
rank at a point is a lower bound of the rank over K (a nonzero minor mod p is a nonzero rational);
a rank below n at every one of the seeded points is the generic answer (DESIGN §1).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import List, Optional, Sequence

import sympy

from ..kernel.generic import PRIME, GenericOracle, PointMatrix, SingularPoint, rank_at
from ..kernel.jets import ExplicitSystem
from ..kernel.series import NoSeries
from ..kernel.series_ext import model_degree, series_evaluator

THEOREM = ("Lévine 2011, Prop. 3: a flat system has a hyper-regular P(F) (its variational module is free); "
           "for an explicit system P(F) = (d/dt·I − ∂f/∂x, −∂f/∂u) is hyper-regular iff its tangent linear "
           "system is controllable over K: rank (B_0, …, B_{n−1}) = n with B_0 = ∂f/∂u, B_{k+1} = "
           "(∂f/∂x)·B_k − Ḃ_k (Silverman–Meadows 1967; Fliess 1990)")


@dataclass
class TangentRanks:
    """Generic ranks of (B_0, …, B_k), k = 0 .. n−1 (maximum over the regular points)."""
    ranks: List[int]
    points: int                 # regular points used
    skipped: int                # points where a denominator vanished

    @property
    def n(self) -> int:
        """The number of states n (one rank per k = 0 .. n−1)."""
        return len(self.ranks)

    @property
    def controllable(self) -> bool:
        """Whether rank_K (B_0, …, B_{n−1}) = n: the tangent system is torsion-free (Lévine 2011, Prop. 3)."""
        return bool(self.ranks) and self.ranks[-1] == self.n


def _jacobians(system: ExplicitSystem):
    f = [sympy.sympify(e) for e in system.f]
    A = [[sympy.diff(fi, x) for x in system.states] for fi in f]
    B = [[sympy.diff(fi, u) for u in system.inputs] for fi in f]
    return A, B


def _ranks_at(system: ExplicitSystem, A, B, point, degree: int = 1) -> List[int]:
    """Ranks of (B_0, …, B_k) at one point (Taylor coefficients along the generic solution, in GF(p),
    or in GF(p^L) for a model with roots of non-residue constants: kernel/series_ext.py)."""
    n = len(system.states)
    ev = series_evaluator(system, point, n - 1, n - 1, degree, gradients=False)     # values only
    env = ev.trajectory()
    memo: dict = {}
    As = [[ev.evaluate(a, dict(env), memo) for a in row] for row in A]
    Bk = [[ev.evaluate(b, dict(env), memo) for b in row] for row in B]
    cols: List[List[int]] = []
    ranks = []
    for k in range(n):
        cols += [[ev.field_dual(Bk[i][j][0])[0] % PRIME for i in range(n)] for j in range(len(B[0]))]
        ranks.append(rank_at(PointMatrix(cols, True, PRIME)))
        if ranks[-1] == n:
            return ranks + [n] * (n - 1 - k)
        if k == n - 1:
            break
        nxt = []
        for i in range(n):
            row = []
            for j in range(len(B[0])):
                acc = ev.scal(-1, ev.deriv(Bk[i][j]))
                for l in range(n):
                    acc = ev.add(acc, ev.mul(As[i][l], Bk[l][j]))
                row.append(acc)
            nxt.append(row)
        Bk = nxt
    return ranks


def tangent_ranks(system: ExplicitSystem, oracle: GenericOracle) -> Optional[TangentRanks]:
    """The controllability ranks of the tangent system at the oracle's points, or None when an
    expression is outside the exact series evaluator (the caller then uses the Smith form)."""
    if not system.states or not system.inputs:
        return None
    A, B = _jacobians(system)
    degree = model_degree(list(system.f))
    if degree is None:
        return None
    best: Optional[List[int]] = None
    used = skipped = idx = 0
    while used < oracle.points and idx < oracle.max_tries:
        point = oracle.point(idx)
        idx += 1
        try:
            ranks = _ranks_at(system, A, B, point, degree)
        except (SingularPoint, ZeroDivisionError):
            skipped += 1
            continue
        except NoSeries:
            return None
        used += 1
        best = ranks if best is None else [max(a, b) for a, b in zip(best, ranks)]
        if best[-1] == len(system.states):
            break               # a full-rank point proves controllability
    if best is None:
        return None
    return TangentRanks(best, used, skipped)


def input_rank(system: ExplicitSystem, oracle: GenericOracle) -> int:
    """Generic rank of ∂f/∂u (the inputs are independent iff it is m)."""
    _, B = _jacobians(system)
    return oracle.rank(B) if B and B[0] else 0


def describe(ranks: Sequence[int]) -> str:
    """The ranks as a comma-separated string."""
    return ", ".join(str(r) for r in ranks)
