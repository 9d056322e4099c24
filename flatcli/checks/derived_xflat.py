"""x-flat outputs of two- and three-input systems whose second derivative sees one input direction.

The overhead crane's load, PVTOL's Huygens point and the satellite's two angles share one
structure: y = h(x) with ẏ free of u and ∂ÿ/∂u of rank one.  On the affine form
x' = f + g_1 v_1 + g_2 v_2 (G = span{g_1, g_2}) that reads: dy annihilates G, and since
L_g L_f y = −L_{ad_f g} y for g ∈ G, dy also annihilates ad_f g_c for the kernel direction g_c ∈ G of
∂ÿ/∂u.  The outputs are then first integrals of span{g_1, g_2, ad_f g_c} (Frobenius: of its
involutive closure), found by the linear ansatz of :mod:`flatcli.kernel.integrals`.

Which direction: in all these systems g_c is *isotropic* for the quadratic map
Q(g) = [g, ad_f g] mod G_1, G_1 = G + ad_f G (PVTOL: Q(a g_1 + b g_2) ∝ ab, the thrust and torque
directions; 2D crane: Q ∝ a(a sin θ + b), the direction g_1 − sin θ g_2 that the rope tension does
not see).  Q is tensorial (terms with derivatives of the coefficients fall in G_1) and invariant
under static feedback when G is involutive, so its isotropic directions are found pointwise, by
exact linear algebra at rational points, whatever the coordinates and the input basis.  This is a
way to *find* candidates, not a theorem: a direction is kept only through its outputs, and those
reach a verdict only through the certificate (Fliess–Lévine–Martin–Rouchon 1995, Def. 1).

The isotropic directions are roots of binary quadratic forms, two at a generic point; which root
at one point belongs to which root at another (the branch) is decided by continuity: the points
are a cluster of rational points near one seeded base point, and each root there is matched to
the nearest root at the base.  The linear algebra itself is exact (GF(p), rational reconstruction),
so a cluster of nearby points is as good for the ansatz as points far apart.

Coordinates: the search runs where every sine and cosine argument is an integer combination of the
coordinates (:func:`search_coordinates`: a rewritten model's sin(z_6 − z_5²/18), sin(z_4 − 1) or
sin(z_5/2) become sines of coordinates), so that the circle points give exact values; the outputs
found are mapped back and certified on the system as given.

With m = 3 inputs (the 3D crane) the same holds with ∂ÿ/∂u of rank one and a kernel K of rank 2:
dy annihilates G + ad_f K, and K is an isotropic plane of Q, the kernel ker l of a linear factor l of
Q (a reducible Q, as the crane's).  In general the candidates are the hyperplanes ker l of G for
the rational linear factors l of Q.

Scope (hypotheses; outside them the search returns nothing and the test stays inconclusive):
m = 2 or 3 inputs, at least 2m + 2 states (with fewer, Q has no room), an affine form with
rank G_1 = 2m, linear factors rational at rational points, and a model whose atoms are functions
of the coordinates' values (no log, atan, radicals, no sine of a non-linear argument: those get
independent values at each point, so nearby points would not be near in them).

Outside the scope: the planar coupled rigid bodies (Rathinam-Sluis 1995 §4.1, eq. (8)-(13);
/work/shared/acceptance/rs95_coupled_rigid_bodies.yaml, 8 states, inputs x'', y'', θ2'').  The
hypothesis that fails is the rank: for the paper's x-flat output (the body point of body 2,
x − l1 sin θ2, y + l1 cos θ2 with l1 = μ r2/(1 + μ − r1), and the combination of θ1, θ2 of eq. (13),
as the reduction test certifies it) ∂ÿ/∂u has rank 2, not 1 (exact, at a rational point with
rational parameters), so no isotropic direction or plane of Q belongs to it (the search reports none)
and dy annihilates G + ad_f K for K = ker ∂ÿ/∂u of rank 1 only, a distribution this search has no
way to select.  The three-input extension the issue cites, Hartl-Gstöttner-Schöberl, arXiv
2602.17562 ("On the Linearization of Flat Multi-Input Systems via Prolongations"; read: its abstract
and introduction, the full statements were not at hand), is about exactly such outputs (summaries of
it state that three-input flat systems with ∂_u φ^[K] of rank 2 become static feedback linearizable by
a minimal number of prolongations of suitably chosen inputs), but its sufficient conditions are
stated in terms of the flat output's derivatives and the prolonged inputs come after a static input
transformation built from that output: neither is known before the output is, so the hypotheses
cannot be checked exactly here, and the derived test's prolongation search (pure integrators on the
given inputs, derived_multi.prolongation_search) does not try input transformations.  This search
returns nothing on this model; :mod:`flatcli.checks.derived_config` (the configuration flat outputs of
systems underactuated by one control) finds and certifies the paper's output, in any configuration
coordinates.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..kernel import deadline
from ..kernel.distributions import component_bracket, fields_rank_generic
from ..kernel.generic import GenericOracle, GenericPoint, NotExact, SingularPoint, evaluate_exact, point_rng
from ..kernel.field_echelon import reduced_row_echelon
from ..kernel.forward import directional_derivatives_at
from ..kernel.angle_charts import search_coordinates
from ..kernel.integrals import (ansatz_bases, dictionary, independent_extension, kernel_functions,
                                kernel_functions_within, simplify_integral, subexpression_dictionary)
from ..kernel.jets import ExplicitSystem
from ..kernel.ring import NotInRing, gradient
from ..kernel.ring_fields import all_ring_fields, applied_rows
from ..kernel.ring_second import second_brackets_q
from ..kernel.packed_echelon import rref_mod
from ..kernel.seeds import purpose_seed
from ..kernel.tower import PRIME, reduce_fraction
from .common import system_parameters

XFLAT_SEARCH = ("x-flat output search (flatcli, derived_xflat): first integrals of G + ad_f K for the hyperplanes "
                "K = ker l of G = span{g_i}, l a linear factor of [g, ad_f g] mod G + ad_f G; a shown output is "
                "certified (Fliess-Levine-Martin-Rouchon 1995, Def. 1)")

NEARBY_INDEX = 500_000         # point indices of the cluster: far from the oracle's and the ansatz's
NEARBY_STEP = Fraction(1, 10 ** 9)   # the cluster's relative offsets are at most 1000 steps
FAR_INDEX = 600_000            # point indices of the rows of G (points anywhere; the cluster's seed)
EXTRA_POINTS = 6               # points beyond the ansatz's need, for the roots that cannot be matched


@dataclass
class NearbyPoint(GenericPoint):
    """A rational point at a small seeded offset from ``base``: every coordinate, circle point
    (through its tangent of the half angle) and exponential value moved by a few NEARBY_STEP."""
    base: Optional[GenericPoint] = None

    def _offset(self, key: str) -> Fraction:
        return point_rng(self.seed, self.index, key).randint(-1000, 1000) * NEARBY_STEP

    def value(self, sym: sympy.Symbol) -> Fraction:
        """The base point's value of ``sym`` plus a small offset (kept on the same side of 0)."""
        v = self._values.get(sym.name)
        if v is None:
            b = self.base.value(sym)
            v = b + self._offset("v:" + sym.name) * max(1, abs(b))
            if (b > 0) != (v > 0):
                v = b
            self._values[sym.name] = v
        return v

    def circle(self, sym: sympy.Symbol) -> Tuple[Fraction, Fraction]:
        """(cos q, sin q) at a half-angle tangent near the base point's."""
        cs = self._circle.get(sym.name)
        if cs is None:
            c0, s0 = self.base.circle(sym)
            if c0 == -1:
                cs = (c0, s0)
            else:
                t = s0 / (1 + c0)
                t = t + self._offset("c:" + sym.name) * max(1, abs(t))
                cs = ((1 - t * t) / (1 + t * t), 2 * t / (1 + t * t))
            self._circle[sym.name] = cs
        return cs

    def exp(self, sym: sympy.Symbol) -> Fraction:
        """The base point's exp(sym) times (1 + a small offset)."""
        e = self._exp.get(sym.name)
        if e is None:
            e = self.base.exp(sym) * (1 + self._offset("e:" + sym.name))
            self._exp[sym.name] = e
        return e


def _nullspace_q(rows: List[List[Fraction]], n: int) -> List[List[Fraction]]:
    """A basis of {ν : rows·ν = 0} over Q (exact Gauss–Jordan elimination)."""
    m, pivots = reduced_row_echelon(rows)
    out = []
    for free in (c for c in range(n) if c not in pivots):
        v = [Fraction(0)] * n
        v[free] = Fraction(1)
        for i, c in enumerate(pivots):
            v[c] = -m[i][free]
        out.append(v)
    return out


def _dot(a, b) -> Fraction:
    return sum((x * y for x, y in zip(a, b)), Fraction(0))


def _rank(S: List[List[Fraction]]) -> int:
    return len(reduced_row_echelon([list(r) for r in S])[1])


def _rational_sqrt(v: Fraction) -> Optional[Fraction]:
    """√v if it is rational (v ≥ 0 with square numerator and denominator), else None."""
    if v < 0:
        return None
    a, b = math.isqrt(v.numerator), math.isqrt(v.denominator)
    return Fraction(a, b) if a * a == v.numerator and b * b == v.denominator else None


def _binary_factors(p: Fraction, r: Fraction, s: Fraction) -> Optional[List[Tuple[Fraction, Fraction]]]:
    """The two rational linear factors (α, β) ↦ α y1 + β y2 of the rank-2 binary form
    p y1² + 2 r y1 y2 + s y2², or None when its roots are not real rationals (discriminant
    r² − ps not a rational square)."""
    d = _rational_sqrt(r * r - p * s)
    if d is None:
        return None
    if p == 0:                                   # y2 (2r y1 + s y2)
        return [(Fraction(0), Fraction(1)), (2 * r, s)]
    return [(Fraction(1), (r - d) / p), (Fraction(1), (r + d) / p)]   # p (y1 + ρ1 y2)(y1 + ρ2 y2)


def split_quadratic_form(S: List[List[Fraction]]) -> Optional[List[Tuple[Fraction, ...]]]:
    """The distinct rational linear factors of the quadratic form a ↦ aᵀ S a (S symmetric, non-zero),
    or None when it is not a product of rational linear forms.

    A quadratic form is a product of linear forms iff rank S ≤ 2.  Rank 1: S = c l lᵀ, l is any
    row with a non-zero diagonal entry.  Rank 2: both factors vanish on ker S, so the form is a
    binary form in the coordinates y_i = h_i·a of a basis h_1, h_2 of (ker S)^⊥, factored by its
    discriminant (exact rational square roots)."""
    m = len(S)
    rank = _rank(S)
    if rank == 1:
        i = next(i for i in range(m) if S[i][i] != 0)
        return [tuple(S[i])]
    if rank != 2:
        return None
    ker = _nullspace_q(S, m)                      # m = 2: none; m = 3: one vector k
    hs = _nullspace_q(ker, m) if ker else [[Fraction(int(i == j)) for j in range(m)] for i in range(m)]
    # dual vectors u_j (h_i·u_j = δ_ij): a = y1 u1 + y2 u2 + t k gives aᵀ S a = binary form in y
    H = [list(h) for h in hs]
    us = []
    for j in range(2):
        aug = [H[i] + [Fraction(int(i == j))] for i in range(2)]
        red, piv = reduced_row_echelon(aug)
        u = [Fraction(0)] * m
        for row, c in zip(red, piv):
            u[c] = row[m]
        us.append(u)
    quad = lambda x, y: _dot(x, [_dot(row, y) for row in S])  # noqa: E731
    p, r, s = quad(us[0], us[0]), quad(us[0], us[1]), quad(us[1], us[1])
    pair = _binary_factors(p, r, s)
    if pair is None:
        return None
    return [tuple(al * h1 + be * h2 for h1, h2 in zip(H[0], H[1])) for al, be in pair]


def _divides(l: Sequence[Fraction], S: List[List[Fraction]]) -> bool:
    """Whether the linear form l divides the quadratic form of S: the form vanishes on ker l."""
    vs = hyperplane_basis(l)
    return all(_dot(v, [_dot(row, w) for row in S]) == 0 for v in vs for w in vs)


def _proportional(S: List[List[Fraction]], T: List[List[Fraction]]) -> bool:
    flat_s = [x for row in S for x in row]
    flat_t = [x for row in T for x in row]
    i = next(i for i, x in enumerate(flat_s) if x != 0)
    c = flat_t[i] / flat_s[i]
    return all(t == c * x for x, t in zip(flat_s, flat_t))


def isotropic_hyperplanes(values: Dict[str, tuple], m: int) -> Optional[List[Tuple[Fraction, ...]]]:
    """The rational linear factors l of Q(Σ a_i g_i) = [g, ad_f g] mod G_1 at one point (each gives the
    isotropic hyperplane K = ker l of G; with two inputs, the direction of the root), from the exact
    values of g_i, w_j = ad_f g_j and b_ij = [g_i, w_j] (keys "g1", "w1", "b12", …).  None where
    rank G_1 < 2m, Q vanishes identically or has a factor that is not a rational linear form.

    Q mod G_1 is one quadratic form per annihilator ν of G_1; the factors are those of their gcd,
    computed exactly over Q (:func:`split_quadratic_form`: no polynomial factorization)."""
    n = len(values["g1"])
    rows = [list(values[f"{k}{i}"]) for k in "gw" for i in range(1, m + 1)]
    ann = _nullspace_q(rows, n)
    if len(ann) != n - 2 * m or not ann:
        return None
    forms = []
    for nu in ann:
        c = [[_dot(nu, values[f"b{i + 1}{j + 1}"]) for j in range(m)] for i in range(m)]
        S = [[(c[i][j] + c[j][i]) / 2 for j in range(m)] for i in range(m)]
        if any(x != 0 for row in S for x in row):
            forms.append(S)
    if not forms:
        return None                       # every direction is isotropic: no candidate singled out
    factors = split_quadratic_form(forms[0])
    if all(_proportional(forms[0], T) for T in forms[1:]):
        return _canonical(factors) if factors is not None else None
    # the gcd of forms that are not proportional has degree ≤ 1: the common rational linear factors
    return _canonical([l for l in factors if all(_divides(l, T) for T in forms[1:])]) if factors else []


def _canonical(factors: List[Tuple[Fraction, ...]]) -> List[Tuple[Fraction, ...]]:
    """The factors scaled to a first non-zero coefficient 1, in a fixed order (sorted)."""
    out = []
    for l in factors:
        lead = next(c for c in l if c != 0)
        out.append(tuple(c / lead for c in l))
    return sorted(set(out))


def hyperplane_basis(l: Sequence[Fraction]) -> List[Tuple[Fraction, ...]]:
    """A basis of ker l (coefficient vectors of fields of G)."""
    piv = next(i for i, c in enumerate(l) if c != 0)
    out = []
    for j in range(len(l)):
        if j != piv:
            v = [Fraction(0)] * len(l)
            v[j] = Fraction(1)
            v[piv] = -l[j] / l[piv]
            out.append(tuple(v))
    return out


def _angle2(r, s) -> Fraction:
    """The squared sine of the angle between the vectors r and s (exact; 0 for parallel ones)."""
    rs = _dot(r, s)
    return 1 - rs * rs / (_dot(r, r) * _dot(s, s))


def _match(base_roots, roots):
    """roots reordered to follow base_roots (each the nearest by angle), or None when a matching is not
    clear: the nearest root must be 16 times closer (in sin²) than the next one."""
    if roots is None or len(roots) != len(base_roots):
        return None
    out = []
    for br in base_roots:
        dists = sorted((_angle2(br, r), i) for i, r in enumerate(roots))
        if len(dists) > 1 and dists[1][0] <= 16 * dists[0][0]:
            return None
        out.append(roots[dists[0][1]])
    return out


def _bases(system: ExplicitSystem):
    """The ansatz dictionaries of the first-integral searches, and three more: degree 2 with the model's
    own subexpressions, their parameter multiples and the coordinates times their sines and cosines (a
    rewritten PVTOL's ε sin(2 z_2 − z_6/3) + z_1²/4 …, a rewritten crane's z_1 sin(2 z_2 − z_6/3)); degree 2
    with the factors the equations divide by (and their products) times the sines and cosines and their
    pairs; and degree 2 with the coordinates times those pairs."""
    states, f, params = list(system.states), list(system.f), system_parameters(system)
    # the search's coordinates already make the trigonometric arguments coordinates (search_coordinates)
    yield from ansatz_bases(states, f, params, linear_phases=False)
    subs = subexpression_dictionary(states, f)
    if subs:
        trig = [t for t in subs if isinstance(t, (sympy.sin, sympy.cos))]
        yield (dictionary(states, f, 2, params, linear_phases=False) + subs + [p * t for p in params for t in subs]
               + [v * t for v in states for t in trig])
    circle = [t for t in dictionary(states, f, 1, linear_phases=False) if isinstance(t, (sympy.sin, sympy.cos))]
    pairs = [a * b for i, a in enumerate(circle) for b in circle[i:]]
    if not circle:
        return
    # a point at distance r of a body turned by two angles, r sin θ cos φ, r cos θ (the 3D crane's load):
    # in spherical coordinates the equations divide by r and r sin θ (the metric's factors), which a
    # change of coordinates leaves as factors of the denominators (a rewritten crane's r = cos(2 z_7) − z_2)
    dens = denominator_factors(f, set(states))
    products = [sympy.Mul(*c) for k in range(1, len(dens) + 1) for c in itertools.combinations(dens, k)]
    if products:
        yield dictionary(states, f, 2, params, linear_phases=False) + [d * t for d in products for t in circle + pairs]
    yield dictionary(states, f, 2, params, linear_phases=False) + [v * t for v in states for t in pairs]


def denominator_factors(exprs, variables: set) -> List[sympy.Expr]:
    """The non-constant factors (without their powers) of the denominators of ``exprs`` in the
    ``variables`` alone, sorted."""
    out = set()
    for e in exprs:
        den = sympy.fraction(sympy.together(sympy.sympify(e)))[1]
        for factor in sympy.Mul.make_args(sympy.factor_terms(den)):
            base = factor.as_base_exp()[0]
            if base.free_symbols and base.free_symbols <= variables and not base.is_number:
                out.add(sympy.factor_terms(base).as_coeff_Mul()[1])
    return sorted(out, key=sympy.default_sort_key)


def _nonlocal_atoms(system: ExplicitSystem) -> bool:
    """Whether f has atoms whose values at the points are not functions of the coordinates' values:
    tower atoms (log, atan, radicals) and sines or cosines of non-linear arguments (a rewritten 3D
    crane's sin(4 z_5 − z_9 + cos(2 z_5)/3)); both get independent values per point, so a cluster
    of nearby points would not be near in them."""
    states = set(system.states)
    for e in system.f:
        e = sympy.sympify(e)
        for a in e.atoms(sympy.log, sympy.atan, sympy.Pow):
            if not a.is_Pow or (a.args[1].is_Rational and not a.args[1].is_Integer):
                return True
        for t in e.atoms(sympy.sin, sympy.cos, sympy.tan):
            arg = t.args[0]
            if not arg.is_polynomial(*states) or sympy.Poly(arg, *states).total_degree() > 1:
                return True
    return False


def rank_one_xflat_outputs(system: ExplicitSystem, oracle: GenericOracle, affine_of, evidence: Dict,
                           certify) -> Optional[List[sympy.Expr]]:
    """Certified x-flat outputs (y_1, …, y_m) found as in the module docstring, or None.

    ``affine_of(system)``: (manifold, f, [g_1, …, g_m], form) as by
    :func:`flatcli.checks.derived_multi._affine_fields`, or None; ``certify(outputs)``: the check's
    certificate on ``system`` (its ``ok`` decides).  The search runs in the coordinates of
    :func:`search_coordinates`; what it found is recorded in ``evidence["xflat_search"]``."""
    m = system.m
    if m not in (2, 3) or system.n < 2 * m + 2 or not system.is_time_invariant():
        return None
    scaled, back = search_coordinates(system)
    if _nonlocal_atoms(scaled):
        return None
    affine = affine_of(scaled)
    if affine is None:
        return None
    X, f0, G, _how = affine
    W = [X.bracket(f0, g) for g in G]
    if all_ring_fields(list(G) + W) is None or fields_rank_generic(oracle, list(G) + W) != 2 * m:
        return None
    named = list(G) + W
    values_at = exact_bracket_values(X.coords, f0, G)
    base = GenericPoint(purpose_seed(oracle.seed, "derived.xflat.nearby"), NEARBY_INDEX)
    record: Dict = {"directions": 0, "certified": False}
    evidence["xflat_search"] = record
    try:
        base_roots = isotropic_hyperplanes(values_at(base), m)
    except (SingularPoint, ZeroDivisionError, NotExact, NotInRing):
        base_roots = None
    if not base_roots:
        record["reason"] = "no rational isotropic direction of [g, ad_f g] mod G + ad_f G at the base point"
        return None
    record["directions"] = len(base_roots)

    matched: Dict[int, object] = {}

    def roots_at(k: int):
        """The factors at the k-th nearby point, matched to the base point's (None: skip the point);
        the same points serve every dictionary, so each is computed once."""
        if k not in matched:
            pt = NearbyPoint(base.seed, NEARBY_INDEX + k, base=base)
            try:
                matched[k] = (pt, _match(base_roots, isotropic_hyperplanes(values_at(pt), m)))
            except (SingularPoint, ZeroDivisionError, NotExact, NotInRing):
                matched[k] = (pt, None)
        return matched[k]

    def certified(ys):
        ys = [simplify_integral(sympy.sympify(y).xreplace(back)) for y in ys]
        return ys if certify(ys).ok else None
    for basis in _bases(scaled):
        outs = _outputs_for_basis(scaled, oracle, named, roots_at, len(base_roots), basis, certified)
        if outs is not None:
            record["certified"] = True
            return outs
    return None


def exact_bracket_values(coords, f0, G):
    """values_at(point): the exact values of g_i, w_j = ad_f g_j and b_ij = [g_i, w_j] (keys as in
    :func:`bracket_values`).  Ring fields with their components at hand: from the values, gradients and
    Hessians of the components of f and g_i (:func:`flatcli.kernel.ring_second.second_brackets_q`,
    nothing differentiated symbolically); otherwise (or at a point the ring cannot serve, e.g. a tower
    atom without a rational value) from the bracket expressions (:func:`bracket_values`, built once)."""
    ring = all_ring_fields([f0] + list(G))
    symbolic: list = []

    def values_at(pt):
        if ring is not None and all(F.has_elems() for F in [f0] + list(G)):
            try:
                return second_brackets_q(ring, f0.elems, [g.elems for g in G], pt)
            except NotExact:
                pass
        if not symbolic:
            symbolic.append(bracket_expressions(coords, f0, G))
        return bracket_values(coords, symbolic[0], pt)
    return values_at


def bracket_expressions(coords, f0, G) -> Tuple[tuple, List[tuple]]:
    """The input fields g_i and w_j = ad_f g_j = [f, g_j] as sympy expressions, differentiated without
    simplification (their values at points are all that is used)."""
    def comps(F):
        return tuple(F.exprs()) if hasattr(F, "exprs") else tuple(sympy.sympify(c) for c in F)

    f = comps(f0)
    ges = tuple(comps(g) for g in G)
    return ges, [tuple(component_bracket(f, g, coords)) for g in ges]


def bracket_values(coords, fields: Tuple[tuple, List[tuple]], pt) -> Dict[str, tuple]:
    """The exact values at ``pt`` of g_i, w_j and b_ij = [g_i, w_j] = Dw_j·g_i − Dg_i·w_j (keys "g1",
    "w1", "b12", …) from :func:`bracket_expressions`: the second brackets by exact forward
    differentiation along the fields' values (:mod:`flatcli.kernel.forward`), never as
    expressions (the derivative of w_j is the large one)."""
    ges, ws = fields
    m = len(ges)
    memo: dict = {}
    gv = [[evaluate_exact(c, pt, memo) for c in g] for g in ges]
    wv = [[evaluate_exact(c, pt, memo) for c in w] for w in ws]
    all_w = [c for w in ws for c in w]
    all_g = [c for g in ges for c in g]
    n = len(gv[0])
    dw_along_g = [directional_derivatives_at(all_w, coords, pt, gv[i], memo) for i in range(m)]
    dg_along_w = [directional_derivatives_at(all_g, coords, pt, wv[j], memo) for j in range(m)]
    out: Dict[str, tuple] = {}
    for i in range(m):
        out[f"g{i + 1}"] = tuple(gv[i])
        out[f"w{i + 1}"] = tuple(wv[i])
        for j in range(m):
            out[f"b{i + 1}{j + 1}"] = tuple(a - b for a, b in zip(dw_along_g[i][n * j:n * (j + 1)],
                                                                  dg_along_w[j][n * i:n * (i + 1)]))
    return out


def _far_rows(G, basis, seed: int, need: int) -> List[List[int]]:
    """Rows g_i(b) (GF(p)) of the basis functions b at seeded points anywhere: dy annihilates G on
    every branch, so these rows need neither the cluster nor exact values; ``need`` rows (non-zero)
    or as many as the points give."""
    rows_at = applied_rows(list(G), basis)
    rows: List[List[int]] = []
    k = 0
    while len(rows) < need and k < need + EXTRA_POINTS:
        deadline.check()
        pt = GenericPoint(seed, FAR_INDEX + k)
        k += 1
        try:
            rows += [r for r in rows_at(pt) if any(r)]
        except (SingularPoint, ZeroDivisionError, NotExact, NotInRing):
            continue
    return rows


def _cluster_rows(named, roots_at, n_branches: int, basis, need_w: int, need: int):
    """Rows g_i(b) and (Σ_j k_j w_j)(b), k over a basis of the branch's hyperplane (GF(p)), of each
    branch at nearby points (``named``: the fields g_1..g_m, w_1..w_m; ``roots_at(k)``: the k-th point
    and its matched factors), until a branch has ``need_w`` rows of ad_f K or ``need`` rows in all (or
    as many as the points give); per branch (rows, how many of them are rows of ad_f K)."""
    m = len(named) // 2
    rows_at = applied_rows(named, basis)
    per_branch: List[Tuple[List[List[int]], List[int]]] = [([], [0]) for _ in range(n_branches)]

    def enough(b):
        return b[1][0] >= need_w or len(b[0]) >= need
    k = 0
    while not enough(per_branch[0]) and k < min(need, need_w) + 3 * EXTRA_POINTS:
        deadline.check()
        k += 1
        pt, roots = roots_at(k)
        if roots is None:
            continue
        try:
            block = rows_at(pt.reduced())
        except (SingularPoint, ZeroDivisionError, NotExact, NotInRing):
            continue
        g_rows, w_rows = block[:m], block[m:]
        for (rows, count), l in zip(per_branch, roots):
            rows += [r for r in g_rows if any(r)]
            for kvec in hyperplane_basis(l):
                ks = [int(reduce_fraction(c)) for c in kvec]      # the factors' entries may be mpq
                combo = [sum(c * r[i] for c, r in zip(ks, w_rows)) % PRIME for i in range(len(basis))]
                if any(combo):
                    rows.append(combo)
                    count[0] += 1
    return [(rows, count[0]) for rows, count in per_branch]


def _inside_ring(R, basis):
    """The basis functions whose gradients lie in the fields' ring (a dictionary atom cos(q) of a
    coordinate q that the system has under no sine or cosine has no generator there: left out)."""
    out = []
    for b in basis:
        try:
            gradient(R, b)
        except NotInRing:
            continue
        out.append(b)
    return out


def _outputs_for_basis(system, oracle, named, roots_at, n_branches: int, basis, certify):
    """Certified outputs among the functions of ``basis`` annihilated by G and by ad_f K of one branch.
    The exact values at the cluster points are the expensive part, so the rows of G also come from
    points anywhere (:func:`_far_rows`, mod p): the cluster then needs only as many rows of ad_f K as
    the kernel of G's rows has dimensions (plus 4), or, when fewer points give them, len(basis) + 4
    rows in all (of G and ad_f K at the cluster points, as before the far rows)."""
    m = len(named) // 2
    basis = _inside_ring(named[0].ring, basis)
    need = len(basis) + 4
    try:
        far = _far_rows(named[:m], basis, purpose_seed(oracle.seed, "derived.xflat.nearby"), need)
        far_echelon = rref_mod(far, len(basis), PRIME) if far else ([], [])
        need_w = len(basis) - len(far_echelon[1]) + 4
        per_branch = _cluster_rows(named, roots_at, n_branches, basis, need_w, need)
    except NotInRing:
        return None
    for rows, count in per_branch:
        if count < need_w and len(rows) < need:
            continue
        # the far rows only where the cluster stopped at need_w (else its own rows are enough)
        found = kernel_functions(rows, basis) if len(rows) >= need else kernel_functions_within(far_echelon, rows, basis)
        cands = [h for h in found if h.free_symbols & set(system.states)]
        chosen = independent_extension([], cands, list(system.states), oracle, system.m)
        if len(chosen) == system.m:
            outs = certify(chosen)
            if outs is not None:
                return outs
    return None
