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
import itertools
from typing import Dict, List, Optional, Sequence

from ...kernel import deadline
from ...kernel.generic import SingularPoint
from ...kernel.ore_values import Exhausted, PointSeries, integrable_at, omega_at_point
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
    preference: Optional[List[int]] = None      # the columns left free when not the default decomposition
    preferences_tried: int = 0
    preferences_skipped: Optional[str] = None   # why the other decompositions were not tried

    @property
    def hyper_regular(self) -> Optional[bool]:
        """True / False when every point agrees (rank p and degree-0 diagonal), else None."""
        flags = {len(d) == self.rows and all(x == 0 for x in d) for d in self.degrees}
        return flags.pop() if len(flags) == 1 else None


MAX_PREFERENCES = 8      # column preferences (m free columns) tried after the default one (deterministic bound)


PREFERENCE_WORK = 3      # ... within this many times the work (dual-number products) of the default one
MAX_PREFERENCE_STATES = 8    # ... and only for systems of at most this many states: the rewritten models the
                             # search is for have 3-8; on the 10-12-state cranes and rigid body of models/ it
                             # found nothing and cost 7 of the first command's CPU seconds (deterministic bound)


def _preference(q: int, free: Sequence[int]) -> List[int]:
    """The column preference that pivots on the other columns first (later ones first, as the default)
    and leaves the columns ``free`` for last: another decomposition, another basis ω."""
    rest = [j for j in range(q) if j not in free]
    pref = [0] * q
    for r, j in enumerate(reversed(rest)):
        pref[j] = r
    for r, j in enumerate(free):
        pref[j] = q + r
    return pref


def _one_point(V: Variational, P, idx: int, orders, out: ValueDecision, pref, budget, cache: Dict):
    """ω at the seeded point ``idx`` with the shortest truncation that suffices (None: singular point);
    NoSeries raised.  ``cache``: the series of P(F) by (point, truncation), evaluated once in the test
    (they do not depend on the column preference ``pref``); an evaluation that raised raises again."""
    point = V.F.oracle.point(idx)
    for order in orders:
        if order < out.order:
            continue
        deadline.check()                # safe points of the job's and of the test's time budgets
        if budget is not None:
            budget.check_clock()
        try:
            series = cache.get((idx, order))
            if series is None:
                try:
                    series = PointSeries(V.system, point, V.variables, P, order)
                except (NoSeries, SingularPoint, ZeroDivisionError) as exc:     # again at the next use
                    cache[(idx, order)] = exc
                    raise
                cache[(idx, order)] = series
            elif isinstance(series, Exception):
                raise series
            pw = omega_at_point(V.system, point, V.variables, P, order, pref, series)
            out.order = order
            return pw
        except Exhausted:
            continue
        except (SingularPoint, ZeroDivisionError):
            return None
    return None


def decide_on_values(V: Variational, budget=None) -> Optional[ValueDecision]:
    """The value-based decomposition at the oracle's seeded points (None outside the series
    evaluator or when no point is regular).  ``budget``: its clock is checked between points.

    Hyper-regularity is decided with the default column preference of the Smith algorithm.  When
    W_0 is not integrable there, the decompositions that leave other m columns free (another basis
    ω = N ω' of the same free module, N unimodular: Lévine 2011, Theorems 3-4 hold for any of them)
    are tried at the first regular point (systems of at most ``MAX_PREFERENCE_STATES`` states), at
    most ``MAX_PREFERENCES`` of them and within
    ``PREFERENCE_WORK`` times the work of the default one; one that makes W_0 integrable there is
    confirmed at the other points."""
    system = V.system
    if model_degree(list(system.f)) != 1:          # GF(p) only (the ring has no GF(p^L) layout)
        return None
    oracle = V.F.oracle
    P = [[list(x.coeffs) for x in row] for row in V.P.rows]
    n = len(system.states)
    orders = [n + 2, (3 * n) // 2 + 3, 2 * n + 3]     # the series' truncation: longer only when needed
    out = ValueDecision(rows=len(P))
    cache: Dict = {}        # the series of P(F) by (point, truncation), shared by the column preferences
    regular = []            # (index, ω) of the regular points
    idx = 0
    flags = []
    while len(regular) < oracle.points and idx < oracle.max_tries:
        try:
            pw = _one_point(V, P, idx, orders, out, None, budget, cache)
        except NoSeries:
            return None
        idx += 1
        if pw is None:
            out.skipped += 1
            continue
        regular.append((idx - 1, pw))
        out.degrees.append(list(pw.degrees))
        flags.append(integrable_at(pw) if pw.omega else None)
        if flags[-1] is False:          # hyper-regular, W_0 not integrable: try other decompositions
            break
    if not regular:
        return None
    out.points = len(regular)
    if not out.hyper_regular:
        return out
    if all(f is True for f in flags):
        out.integrable = True
        return out
    out.integrable = False if False in flags else None
    if out.integrable is False and n > MAX_PREFERENCE_STATES:
        out.preferences_skipped = f"more than MAX_PREFERENCE_STATES = {MAX_PREFERENCE_STATES} states"
    elif out.integrable is False:
        try:
            _other_preferences(V, P, orders, out, regular[0], budget, cache)
        except NoSeries:
            pass
    return out


def _other_preferences(V: Variational, P, orders, out: ValueDecision, first, budget, cache: Dict) -> None:
    """The bounded search of a column preference whose ω spans an integrable W_0 (see
    :func:`decide_on_values`); sets ``out.integrable``, ``out.preference`` when one is found."""
    oracle = V.F.oracle
    q = len(P[0])
    limit = PREFERENCE_WORK * max(first[1].work, 1)
    spent = 0
    for tried, free in enumerate(itertools.combinations(range(q), V.m)):
        if tried >= MAX_PREFERENCES or spent + first[1].work > limit:     # the next one would pass the bound
            out.preferences_tried = tried
            return
        pref = _preference(q, free)
        pw = _one_point(V, P, first[0], orders, out, pref, budget, cache)
        spent += pw.work if pw is not None else 0
        if pw is None or not pw.omega or integrable_at(pw) is not True:
            continue
        confirmed, idx, points = True, first[0] + 1, 1
        while points < oracle.points and idx < oracle.max_tries:
            other = _one_point(V, P, idx, orders, out, pref, budget, cache)
            idx += 1
            if other is None:
                continue
            points += 1
            if not other.omega or integrable_at(other) is not True:
                confirmed = False
                break
        if confirmed:
            out.integrable, out.preference, out.preferences_tried = True, list(free), tried + 1
            out.points = points
            return
    out.preferences_tried = min(MAX_PREFERENCES, tried + 1) if q else 0
