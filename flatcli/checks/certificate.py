"""Independent certificate of a claimed flat output (DESIGN §2.5).

y = (y_1..y_m), functions of t, x, u, u', ... is a flat output of x' = f(x, u)
on an open dense set iff, for some K, at a generic point of the jet space
(a) the differentials of y, ẏ, ..., y^(K) are independent (rank m(K+1)), and
(b) dx and du lie in their span (appending them does not raise the rank).
(a) for every K is the differential independence of y; (b) says x and u are
functions of finitely many derivatives of y (Fliess, Lévine, Martin, Rouchon
1995, Def. 1; Lévine 2011 Def. 2.1).  As a safety margin the rank at K+1 must
be m(K+2).  Every check that says ``flat`` passes its output through here.

The ranks only depend on the row spaces of the Jacobians at each point.  By default
they are computed along generic trajectories in GF(2^61−1): for rational expressions
from a reduced basis of span(dy, ..., dy^(K)) carried by the cotangent recursion
dy^(k+1) = L dy^(k) (:mod:`flatcli.kernel.reduced_jets`: the same spans, O(n²) for a
strict-feedback chain), at a point not generic for it from the gradients of truncated
Taylor series of dual numbers (:mod:`flatcli.kernel.sparse_series`,
:mod:`flatcli.kernel.series`): no symbolic derivative of y is built, so high orders K
cost polynomial time.  A model with roots of constants that are not residues mod p (√3, 5^(1/3))
is read in GF(p^L), the smallest field GF(p^L), L | p − 1, holding them (:mod:`flatcli.kernel.series_ext`:
L rows over GF(p) per row, every rank divided by L; the same K + 1 margin and points).
Expressions outside the series evaluator fall back to sympy derivatives with ranks decided by
the generic oracle.  Condition (b) is read as
rank J_K = (n + m) + rank of J_K without the columns of dx, du (the unit rows eliminate
those columns).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence

import sympy

from ..kernel.generic import NON_SQUARE_TRIES, GenericOracle, NonSquare, NotExact, SingularPoint
from ..kernel.modular import evaluate_field
from ..kernel.jets import TIME, ExplicitSystem, TotalDerivative, input_jet
from ..kernel.ore import normalize
from ..kernel.series import NoSeries, SeriesEval, plain_map, plain_system
from ..kernel.reduced_jets import DegeneratePoint, JetPlan, reduced_jet_rows
from ..kernel.series_ext import ExtSeriesEval, model_degree
from ..kernel.sparse_series import SparseEchelon, SparseTaylor, sparse_row
from ..model import split_jet
from ..kernel.deadline import check as check_deadline, phase

ZERO = sympy.Integer(0)
ONE = sympy.Integer(1)


@dataclass(frozen=True)
class Certificate:
    """The outcome of the flat-output certificate: conditions (a)-(b) at order K with the K+1 margin
    (Fliess–Lévine–Martin–Rouchon 1995, Def. 1; Lévine 2011 Def. 2.1; DESIGN §2.5).
    """
    ok: bool
    order: Optional[int]        # the K of (a)-(b) when ok
    reason: str
    details: Dict = field(default_factory=dict, compare=False)
    dependent: bool = False     # the derivatives of y are dependent: y is no flat output of any order
    bound: Optional[str] = None  # the bound that stopped the certificate (undecided, not a rejection)

    def to_dict(self) -> Dict:
        """The certificate for the report: ok, order, reason, the bound if one stopped it, and the details."""
        out = {"ok": self.ok, "order": self.order, "reason": self.reason}
        if self.bound:
            out["bound"] = self.bound
        out.update(self.details)
        return out

    def __getitem__(self, key):
        return self.to_dict()[key]


def _statement(K: int, r: int) -> str:
    return (f"rank d(y, ..., y^({K})) = {r} = m(K+1) and dx, du lie in its span "
            f"(x and u are functions of y, ..., y^({K}))")


def _dependent(K: int, r: int, m: int) -> Certificate:
    return Certificate(False, None, f"the derivatives of y up to order {K} are dependent "
                                    f"(rank {r} < {m * (K + 1)}): y is not differentially independent",
                       dependent=True)


def _next_order_fails(K: int, r: int, m: int) -> Certificate:
    return Certificate(False, None, f"dx, du lie in the span of dy, ..., dy^({K}) but the rank at order "
                                    f"{K + 1} is {r} < {m * (K + 2)}: y is not differentially independent",
                       dependent=True)


#: ``Certificate.bound`` of a certificate stopped by its order bound / by the search for regular points.
ORDER_BOUND = "certificate_max_order"
POINT_BOUND = "regular_point_tries"


def order_bound_reached(max_order: int) -> Certificate:
    """The order bound K <= ``max_order`` was reached: y may still be a flat output of
    a higher order, so this is undecided, not a rejection."""
    return Certificate(False, None, f"order bound reached (certificate_max_order: K <= {max_order}): dx, du are "
                                    f"not in the span of the derivatives of y up to order {max_order}; a flat "
                                    f"output of higher order is not excluded", bound=ORDER_BOUND)


def _no_regular_point(tries: int) -> Certificate:
    return Certificate(False, None, f"search bound reached: no regular point of the jet space among {tries} "
                                    f"random points (the certificate is undecided)", bound=POINT_BOUND)


def input_order(exprs: Sequence[sympy.Expr], system: ExplicitSystem) -> int:
    """1 + the highest input derivative occurring in ``exprs`` (0 when no input occurs)."""
    bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
    top = 0
    for e in exprs:
        for s in sympy.sympify(e).free_symbols:
            b, k = split_jet(s)
            if b in bases and k >= bases[b]:
                top = max(top, k - bases[b] + 1)
    return top


def _lower_order(system: ExplicitSystem) -> int:
    m = len(system.inputs)
    return max(0, -(-len(system.states) // m) - 1)       # m(K+1) ≥ n + m is needed for (b)


def _jet_rows_at(system: ExplicitSystem, outputs: Sequence[sympy.Expr], point, order: int, depth: int,
                 plan: Optional[JetPlan] = None, degree: int = 1):
    """(coordinates, rows[k] for k = 0..order+1) at one point, with span(rows[0..K]) the span of
    dy, ..., dy^(K) at the point: the reduced cotangent recursion (:mod:`flatcli.kernel.reduced_jets`,
    a sparse basis of these spans: O(n²) for a chain) where the expressions are rational; at a
    point that is not generic (or singular) for it, the gradients themselves by the sparse Taylor
    mode, else by SeriesEval (the same values at the same point, so the same ranks).  A model
    whose constants lie in GF(p^L), ``degree`` L > 1 (√3: kernel/extension.py), is read by
    :class:`~flatcli.kernel.series_ext.ExtSeriesEval`: L rows over GF(p) per row over GF(p^L)."""
    if degree > 1:
        ev = ExtSeriesEval(system, point, order + 1, depth, degree)
        return ev.coords, [[sparse_row(r) for r in level] for level in ev.jet_rows(outputs)]
    if plan is not None and plan.rational is not False:
        try:
            return reduced_jet_rows(system, outputs, point, order + 1, depth, plan)
        except (NoSeries, DegeneratePoint, SingularPoint, ZeroDivisionError):
            pass
    if plan is None or plan.rational is not False:    # outside the evaluator: so is the sparse mode
        try:
            ev = SparseTaylor(system, point, order + 1, depth)
            return ev.coords, ev.jet_rows(outputs)
        except NoSeries:
            pass
    ev = SeriesEval(system, point, order + 1, depth, unknown_constants=True)  # gradients only
    return ev.coords, [[sparse_row(r) for r in level] for level in ev.jet_rows(outputs)]


def _series_rows(system: ExplicitSystem, outputs: Sequence[sympy.Expr], oracle: GenericOracle, order: int,
                 degree: int = 1, singular: Optional[set] = None, radicals: Sequence[sympy.Expr] = ()):
    """Per regular point: (coordinates, rows[k], k = 0..order+1, spanning the gradients of y^(k),
    the degree L of the field GF(p^L) of the rows: L rows over GF(p) per row over GF(p^L)).
    ``singular`` collects the indices of the points found singular: a point is singular at every
    order or at none (the conditions depend on the values at t = 0 only, SeriesEval.trajectory), so
    a later call with a higher order skips them without evaluating again; the ``radicals`` of the
    expressions are read first (:func:`_radicals_at`)."""
    depth = input_order(outputs, system) + order + 2
    plan = JetPlan(system, outputs)             # the partial derivatives, once for all points
    singular = set() if singular is None else singular
    per_point = []
    idx, bound = 0, oracle.max_tries
    while len(per_point) < oracle.points and idx < bound:
        point = oracle.point(idx)
        idx += 1
        if idx - 1 in singular:
            continue
        try:
            _radicals_at(radicals, point)
            per_point.append(_jet_rows_at(system, outputs, point, order, depth, plan, degree) + (degree,))
        except NonSquare:       # a radicand that is not a q-th power here: the oracle's rule, further points
            singular.add(idx - 1)
            bound = min(bound + 1, NON_SQUARE_TRIES * oracle.max_tries)
        except (SingularPoint, ZeroDivisionError):
            singular.add(idx - 1)
    return per_point


def _radicals(exprs: Sequence[sympy.Expr]) -> List[sympy.Expr]:
    """The radicals b^(n/q) of the expressions, sorted (their values are read first at a point)."""
    out = set()
    for e in exprs:
        out.update(a for a in sympy.sympify(e).atoms(sympy.Pow) if a.args[1].is_Rational and not a.args[1].is_Integer)
    return sorted(out, key=sympy.default_sort_key)


def _radicals_at(radicals: Sequence[sympy.Expr], point) -> None:
    """Raise SingularPoint where a radical has no value at the point (a radicand that is not a q-th
    power there: kernel/tower.py's NonSquare, two points in three for a cube root), before any
    series is computed; the series would raise it at t = 0 as well, so the same points are kept."""
    for r in radicals:
        try:
            evaluate_field(r, point)
        except NotExact:
            continue


class _Ranks:
    """The echelons of one point: of J_K, and of J_K restricted to the columns after dx, du.
    Appending the unit rows dx, du to J_K gives rank (n + m) + rank(J_K restricted to the other
    columns) (the units eliminate the first n + m columns), so condition (b) is
    rank J_K = (n + m) + that rank: no copy of the echelon and no n + m reductions per K.
    Rows over GF(p^L) come as L rows over GF(p) (kernel/series_ext.py: coordinate c in the columns
    c·L .. c·L + L − 1): the ranks over GF(p) are divided by L."""

    def __init__(self, units: int, degree: int = 1):
        self.units, self.degree = units * degree, degree
        self.full, self.rest = SparseEchelon(), SparseEchelon()

    def add(self, row) -> None:
        """Add a row of J to both echelons."""
        self.full.add(row)
        rest = {c: x for c, x in row.items() if c >= self.units}
        if rest:
            self.rest.add(rest)

    @property
    def rank(self) -> int:
        """rank J_K (over the field of the rows)."""
        return self.full.rank // self.degree

    @property
    def rank_with_units(self) -> int:
        """rank(J_K with dx, du appended)."""
        return (self.units + self.rest.rank) // self.degree


def _series_certificate(system: ExplicitSystem, outputs: Sequence[sympy.Expr], oracle: GenericOracle,
                        max_order: int) -> Certificate:
    """The certificate with Jacobians from Taylor series (raises NoSeries to fall back).

    The series are computed to an order that grows (by half, at least 2) until K is decided or
    ``max_order`` is reached: the Taylor coefficients of low order do not
    depend on the truncation, so a short series decides a small K exactly.  The ranks of
    J_K = (dy, ..., dy^(K)) grow with K: each point keeps an echelon basis of J_K
    (:class:`SparseEchelon`) and adds the next level's rows to it, instead of eliminating
    J_K from scratch at every K.
    """
    m = len(system.inputs)
    lower = _lower_order(system)
    order = min(max_order, lower + 2)
    start = lower
    degree = model_degree(list(system.f) + list(outputs))      # GF(p^L) of the constants
    if degree is None:
        raise NoSeries("a root of a constant outside GF(p^K), K | p - 1")
    singular: set = set()
    radicals = _radicals(list(system.f) + list(outputs))
    while True:
        per_point = _series_rows(system, outputs, oracle, order, degree, singular, radicals)
        if not per_point:
            return _no_regular_point(len(singular))      # every point tried was singular
        coords0 = per_point[0][0]
        echelons = []
        for _, rows, degree in per_point:
            ech = _Ranks(len(system.states) + m, degree)      # dx, du: the first columns
            for k in range(start + 1):
                for r in rows[k]:
                    ech.add(r)
            echelons.append(ech)
        for K in range(start, order + 1):
            check_deadline()
            rJ = max(e.rank for e in echelons)
            rJE = max(e.rank_with_units for e in echelons)
            for ech, (_, rows, _) in zip(echelons, per_point):
                for r in rows[K + 1]:
                    ech.add(r)
            rN = max(e.rank for e in echelons)          # rank of J_K + level K+1 = J_{K+1}
            if rJ < m * (K + 1):
                return _dependent(K, rJ, m)
            if rJE != rJ:
                continue
            if rN != m * (K + 2):
                return _next_order_fails(K, rN, m)
            s0 = input_order(outputs, system)
            return Certificate(True, K, f"dx and du lie in the span of dy, ..., dy^({K})", {
                "rank": rJ, "rank_next_order": rN,
                "coordinates": [c.name for c in coords0[:len(system.states) + m * (s0 + K + 2)]],
                "seed": oracle.seed, "points": oracle.points, "method": _series_method(per_point[0][2]),
                "statement": _statement(K, rJ)})
        if order >= max_order:
            return order_bound_reached(max_order)
        start = order + 1
        order = min(max_order, order + max(2, order // 2))     # geometric growth, small steps first


def _series_method(degree: int) -> str:
    return "taylor series in GF(2^61-1)" if degree == 1 else f"taylor series in GF((2^61-1)^{degree})"


@dataclass(frozen=True)
class DerivativeSource:
    """Where the symbolic certificate takes its derivatives from: ``total(y)`` is dy/dt along
    the system, ``partial(y, c)`` is ∂y/∂c.  The default differentiates with sympy; the
    reduction test passes its memoized DAG differentiator (the total derivatives of the outputs
    of a trailer system are large nested expressions that sympy would rebuild at every order)."""
    total: Callable[[sympy.Expr], sympy.Expr]
    partial: Callable[[sympy.Expr, sympy.Symbol], sympy.Expr]


def sympy_derivatives(system: ExplicitSystem) -> DerivativeSource:
    """The default derivative source: total derivatives along ``system`` (normalized) and sympy partials."""
    D = TotalDerivative(system)
    return DerivativeSource(lambda e: normalize(D(e)), sympy.diff)


def _symbolic_certificate(system: ExplicitSystem, outputs: List[sympy.Expr], oracle: GenericOracle,
                          max_order: int, derivatives: Optional[DerivativeSource] = None) -> Certificate:
    """The same ranks from symbolic derivatives (any expression the oracle can evaluate)."""
    m = len(system.inputs)
    src = derivatives or sympy_derivatives(system)
    levels = [[normalize(y) for y in outputs] if derivatives is None else list(outputs)]

    def level(k):
        while len(levels) <= k:
            levels.append([src.total(e) for e in levels[-1]])
        return levels[k]

    unit_syms = list(system.states) + list(system.inputs)
    for K in range(_lower_order(system), max_order + 1):
        check_deadline()
        rows = [e for k in range(K + 1) for e in level(k)]
        L = input_order(rows + level(K + 1), system)
        coords = list(system.states) + [input_jet(u, k) for k in range(max(L, 1)) for u in system.inputs]
        jac = [[src.partial(e, c) for c in coords] for e in rows]
        try:
            r = oracle.rank(jac)
        except SingularPoint:
            return _no_regular_point(oracle.max_tries)
        if r < m * (K + 1):
            return _dependent(K, r, m)
        unit = [[ONE if c == s else ZERO for c in coords] for s in unit_syms]
        if oracle.rank(jac + unit) != r:
            continue
        r2 = oracle.rank(jac + [[src.partial(e, c) for c in coords] for e in level(K + 1)])
        if r2 != m * (K + 2):
            return _next_order_fails(K, r2, m)
        return Certificate(True, K, f"dx and du lie in the span of dy, ..., dy^({K})", {
            "rank": r, "rank_next_order": r2, "coordinates": [c.name for c in coords],
            "seed": oracle.seed, "points": oracle.points, "method": "symbolic jacobian",
            "statement": _statement(K, r)})
    return order_bound_reached(max_order)


def certify_flat_output(system: ExplicitSystem, outputs: Sequence, oracle: GenericOracle,
                        max_order: int = 6, method: str = "auto",
                        derivatives: Optional[DerivativeSource] = None) -> Certificate:
    """Check (a) and (b) of the module docstring for K = 0, 1, ..., ``max_order`` (see :func:`_certify`)."""
    with phase("the certificate of a flat output (Def. 1)"):
        return _certify(system, outputs, oracle, max_order, method, derivatives)


def _certify(system: ExplicitSystem, outputs: Sequence, oracle: GenericOracle, max_order: int, method: str,
             derivatives: Optional[DerivativeSource]) -> Certificate:
    """Check (a) and (b) of the module docstring for K = 0, 1, ..., ``max_order``.

    ``method``: "series" computes the Jacobian from Taylor series along a
    generic trajectory (exact, in GF(2^61-1), no symbolic derivatives; raises
    :class:`NoSeries` outside the evaluator); "symbolic" differentiates with
    sympy and asks the oracle; "auto" (default) uses the series where the
    expressions allow it (polynomial/rational functions, sin/cos/tan/exp of
    integer combinations of coordinates) and sympy otherwise.  ``derivatives`` replaces
    sympy in the symbolic method (it then receives the system and outputs as given: no
    renaming of the coordinates to assumption-free symbols).
    """
    outputs = [sympy.sympify(y) for y in outputs]
    m = len(system.inputs)
    if len(outputs) != m or m == 0:
        return Certificate(False, None, f"{len(outputs)} outputs for a system with {m} inputs")
    plain, rep = plain_system(system)
    rep = plain_map(outputs, system, rep)
    plain_outputs = [y.xreplace(rep) for y in outputs]
    timed = any(TIME in sympy.sympify(e).free_symbols for e in list(plain.f) + plain_outputs)
    if method in ("auto", "series") and not timed:
        try:
            return _series_certificate(plain, plain_outputs, oracle, max_order)
        except NoSeries:
            if method == "series":
                raise
    if derivatives is not None:
        return _symbolic_certificate(system, outputs, oracle, max_order, derivatives)
    return _symbolic_certificate(plain, plain_outputs, oracle, max_order)
