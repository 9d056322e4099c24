"""Decisions of the Smith test on values, where the symbolic decomposition of P(F) reached a bound.

The Smith decomposition of P(F) is run on exact GF(p) values along generic trajectories
(:mod:`flatcli.kernel.ore_values`: coefficients as truncated Taylor series of dual numbers, no
symbolic derivative, so a change of coordinates that swells the symbolic coefficients costs
nothing here), at the oracle's seeded points:

* hyper-regularity (Lévine 2011, Prop. 3): a Smith form that is not (I, 0) at every point proves
  ``not_flat`` (used for implicit models; explicit ones have the tangent ranks);
* Frobenius at degree 0 (Lévine 2011, Theorems 3-4): when W_0 = span_K ω is integrable
  (dω_i vanishes on ker ω at every point), there are functions y with span dy = span ω, i.e.
  dy = Mω with M an invertible matrix of functions — unimodular of degree 0 — so y is a flat
  output: ``flat`` (a complete criterion; the output is not integrated, the reason says why).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import List, Optional

from ...kernel import deadline
from ...kernel.generic import SingularPoint
from ...kernel.ore_values import Exhausted, integrable_at, omega_at_point
from ...kernel.series import NoSeries
from ...kernel.series_ext import model_degree
from .variational import Variational


THEOREM_FROBENIUS = ("Lévine 2011, Theorems 3-4 and the Frobenius theorem: ω = Q̃₀ dz (eq. 25, the Smith "
                     "decomposition of P(F) on exact GF(p) values along generic trajectories) spans an integrable "
                     "codistribution (dω ≡ 0 mod ω), so dy = Mω with M an invertible matrix of functions "
                     "(unimodular of degree 0) for first integrals y: a flat output exists")


THEOREM_NOT_HYPER_REGULAR = ("Lévine 2011, Prop. 3: a flat system has a hyper-regular P(F); its Smith form "
                             "(computed on exact GF(p) values along generic trajectories) is not (I, 0)")


@dataclass
class ValueDecision:
    """The value-based Smith decomposition at ``points`` seeded points: the Smith degrees at each,
    and whether W_0 = span ω is integrable at every one (None: not decided)."""
    points: int = 0
    skipped: int = 0
    degrees: List[List[int]] = field(default_factory=list)
    integrable: Optional[bool] = None
    order: int = 0                  # the truncation of the series that sufficed
    rows: int = 0                   # the rows of P(F)

    @property
    def hyper_regular(self) -> Optional[bool]:
        """True / False when every point agrees (rank p and degree-0 diagonal), else None."""
        flags = {len(d) == self.rows and all(x == 0 for x in d) for d in self.degrees}
        return flags.pop() if len(flags) == 1 else None


def decide_on_values(V: Variational, budget=None) -> Optional[ValueDecision]:
    """The value-based decomposition at the oracle's seeded points (None outside the series
    evaluator or when no point is regular).  ``budget``: its clock is checked between points.  A
    point where P(F) is hyper-regular and W_0 is not integrable ends the search (neither verdict
    can follow: the points left would only confirm it)."""
    system = V.system
    if model_degree(list(system.f)) != 1:          # GF(p) only (the ring has no GF(p^L) layout)
        return None
    oracle = V.F.oracle
    P = [[list(x.coeffs) for x in row] for row in V.P.rows]
    n = len(system.states)
    orders = [n + 2, (3 * n) // 2 + 3, 2 * n + 3]     # the series' truncation: longer only when needed
    out = ValueDecision(rows=len(P))
    idx = 0
    flags = []
    while out.points < oracle.points and idx < oracle.max_tries:
        if budget is not None:
            budget.check_clock()
        point = oracle.point(idx)
        idx += 1
        pw = None
        for order in orders:
            if order < out.order:
                continue
            deadline.check()                # safe points of the job's and of the test's time budgets
            if budget is not None:
                budget.check_clock()
            try:
                pw = omega_at_point(system, point, V.variables, P, order)
                out.order = order
                break
            except Exhausted:
                continue
            except (SingularPoint, ZeroDivisionError):
                break
            except NoSeries:
                return None
        if pw is None:
            out.skipped += 1
            continue
        out.points += 1
        out.degrees.append(list(pw.degrees))
        flags.append(integrable_at(pw) if pw.omega else None)
        if flags[-1] is False:          # hyper-regular, W_0 not integrable: nothing to decide at other points
            break
    if not out.points:
        return None
    if out.hyper_regular:
        out.integrable = True if all(f is True for f in flags) else False if False in flags else None
    return out
