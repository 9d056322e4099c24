"""First integrals of a distribution by a linear ansatz decided at random points.

A function h is a first integral of span{Y_1..Y_r} when Y_i(h) = 0.  With the
ansatz h = Σ c_k b_k over a finite dictionary of basis functions b_k (the
coordinates, cos and sin of the angles that occur, products of two
coordinates) the conditions are linear in c: Σ c_k Y_i(b_k)(p) = 0 at every
point p.  Stacking enough exact random points gives a rational matrix whose
kernel contains every first integral in the span of the dictionary (and, with
probability 1, nothing else); each candidate is then re-verified by the
oracle.  No symbolic PDE solving; the linear algebra is done in GF(p) and the
(small rational) coefficients recovered by rational reconstruction.
"""
from __future__ import annotations

from fractions import Fraction
from typing import List, Sequence

import sympy

from .ring import NotInRing
from .ring_fields import all_ring_fields, applied_all_zero, applied_rows
from .generic import (PRIME, GenericOracle, GenericPoint, NotExact, SingularPoint, evaluate_numeric, kernel_from_echelon,
                      rational_reconstruction)
from .modular import evaluate_mod
from .packed_echelon import rref_mod

# indices far from the oracle's decision points, so the ansatz points are independent of them
_ANSATZ_POINT_OFFSET = 10_000


PARAMETER_PRODUCTS_UP_TO = 6   # degree-2 terms are also multiplied by parameters up to this many variables


def dictionary(variables: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr], degree: int = 2,
               parameters: Sequence[sympy.Symbol] = (), linear_phases: bool = True) -> List[sympy.Expr]:
    """Basis functions for the ansatz.

    Degree 1: the variables, cos and sin of the variables under trig in
    ``exprs``, and logarithmic terms (log x, log tan(q/2) = log((1 - cos q)/sin q)),
    so that first integrals such as x1/x2 = exp(log x1 - log x2) are found
    linearly; each also multiplied by each symbolic parameter (coefficients
    may depend on parameters).  Degree 2 adds products of two non-log terms (times each
    parameter too, for up to PARAMETER_PRODUCTS_UP_TO polynomial terms).  The model's elementary
    atoms (:func:`tower_dictionary_atoms`) are basis functions of degree 1, and their products with a
    variable of degree 2.  With ``linear_phases`` the linear trig arguments of ``exprs``
    (:func:`linear_trig_arguments`) are angles too.  Only derivatives of basis functions are ever evaluated, and those lie
    in the tower of kernel/tower.py: exact at the random points.
    """
    angles = set()
    for e in exprs:
        for t in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            for s in t.args[0].free_symbols:
                if s in variables:
                    angles.add(s)
    angles = sorted(angles, key=lambda s: s.name)
    phases = angles + (linear_trig_arguments(exprs, variables) if linear_phases else [])
    poly: List[sympy.Expr] = list(variables)
    for a in phases:
        poly += [sympy.cos(a), sympy.sin(a)]
    logs: List[sympy.Expr] = [sympy.log(v) for v in variables if v not in angles]
    logs += [sympy.log((1 - sympy.cos(a)) / sympy.sin(a)) for a in phases]
    atoms = [a for a in tower_dictionary_atoms(exprs, variables) if a not in logs]
    first = poly + logs + atoms
    basis = first + [p * b for p in parameters for b in first]
    if degree >= 2:
        products = [poly[i] * poly[j] for i in range(len(poly)) for j in range(i, len(poly))]
        products += [v * a for a in atoms for v in variables if not isinstance(a, sympy.log)]
        basis += products
        if len(poly) <= PARAMETER_PRODUCTS_UP_TO:     # th·x2² + c·x3²: parameter-weighted quadrics
            basis += [p * b for p in parameters for b in products]
    return basis


def linear_trig_arguments(exprs: Sequence[sympy.Expr], variables: Sequence[sympy.Symbol]) -> List[sympy.Expr]:
    """The arguments of sin, cos and tan in ``exprs`` that are linear forms Σ c_i x_i + c_0 (rational
    c) other than a bare variable (those are the angles of :func:`dictionary`), sorted.

    After a change of coordinates an angle of the model is such a form (θ = 3 z3/2, or θ0 - θ1 =
    z1/2 - z3): cos θ, sin θ and log tan(θ/2) are then basis functions of their own, as cos z, sin z
    are for an angle z (DESIGN §2.6: the dictionary is read off the model)."""
    allowed = set(variables)
    out = set()
    for e in exprs:
        for t in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            arg = t.args[0]
            if arg.is_Symbol or not arg.free_symbols or not arg.free_symbols <= allowed:
                continue
            try:
                poly = sympy.Poly(arg, *sorted(arg.free_symbols, key=lambda v: v.name))
            except sympy.PolynomialError:
                continue
            if poly.total_degree() == 1 and all(c.is_Rational for c in poly.coeffs()):
                out.add(arg)
    return sorted(out, key=sympy.default_sort_key)


def tower_dictionary_atoms(exprs: Sequence[sympy.Expr], variables: Sequence[sympy.Symbol]) -> List[sympy.Expr]:
    """The elementary atoms of the model in the variables alone (kernel/tower.py): exp(±a), log a,
    atan a and the radicals b^(1/q), sorted.  Their derivatives are exact at the random points (the
    tower), so first integrals such as x1 + log x2 or x3·exp(−x1) are found by the linear ansatz
    (issue 19)."""
    allowed = set(variables)
    out = set()
    for e in exprs:
        e = sympy.sympify(e)
        for a in e.atoms(sympy.exp, sympy.log, sympy.atan, sympy.Pow):
            if not a.free_symbols or not a.free_symbols <= allowed:
                continue
            if isinstance(a, sympy.exp) or (a.is_Pow and a.args[0] == sympy.E):
                arg = a.exp if a.is_Pow else a.args[0]
                out |= {sympy.exp(arg), sympy.exp(-arg)}
            elif isinstance(a, (sympy.log, sympy.atan)):
                out.add(a)
            elif a.is_Pow and a.args[1].is_Rational and not a.args[1].is_Integer:
                out.add(a.args[0] ** sympy.Rational(1, a.args[1].q))
    return sorted(out, key=lambda t: (sympy.count_ops(t), sympy.default_sort_key(t)))


SUBEXPRESSIONS_UP_TO = 120    # largest subexpression dictionary (deterministic bound; beyond it: not found)


def subexpression_dictionary(variables: Sequence[sympy.Expr], exprs: Sequence[sympy.Expr],
                             limit: int = SUBEXPRESSIONS_UP_TO) -> List[sympy.Expr]:
    """Basis functions read off the model itself: every subexpression of ``exprs`` in the
    ``variables`` alone (sums, products, sin/cos/exp/log/atan atoms, radicals), without its rational factor and
    constant term, smallest first (at most ``limit``).

    Why: after a change of coordinates x = ψ⁻¹(z) the equations f(ψ⁻¹(z), ...) contain the
    old coordinates x_i(z) as subexpressions, and the flat outputs of a static feedback
    linearizable or Goursat system are often among them or their combinations (DESIGN §2.6,
    invariance: integrate, do not guess a fixed dictionary).
    """
    allowed = set(variables)
    seen = set()
    for e in exprs:
        for sub in sympy.preorder_traversal(sympy.sympify(e)):
            if sub.is_Atom or not sub.free_symbols or not sub.free_symbols <= allowed:
                continue
            if not (sub.is_Add or sub.is_Mul or isinstance(sub, (sympy.sin, sympy.cos, sympy.exp, sympy.log, sympy.atan))
                    or (sub.is_Pow and sub.args[1].is_Rational and not sub.args[1].is_Integer)):
                continue
            core = sub.as_coeff_Add()[1] if sub.is_Add else sub
            core = core.as_coeff_Mul()[1]
            if core.free_symbols and not core.is_Symbol:
                seen.add(core)
    return sorted(seen, key=lambda t: (sympy.count_ops(t), sympy.default_sort_key(t)))[:limit]


def ansatz_bases(variables: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr],
                 parameters: Sequence[sympy.Symbol] = (), linear_phases: bool = True):
    """The dictionaries a first-integral search tries, cheapest first: :func:`dictionary` of
    degree 1 and 2, then degree 1 with the model's own subexpressions
    (:func:`subexpression_dictionary`)."""
    yield dictionary(variables, exprs, 1, parameters, linear_phases)
    yield dictionary(variables, exprs, 2, parameters, linear_phases)
    first = dictionary(variables, exprs, 1, parameters, linear_phases)
    have = set(first)        # a function twice in the basis would only add a zero integral
    subs = [b for b in subexpression_dictionary(variables, exprs) if b not in have]
    if subs:
        yield first + subs


def simplify_integral(h: sympy.Expr) -> sympy.Expr:
    """Show a first integral simply: a sum of integer multiples of logs becomes a product."""
    terms = sympy.Add.make_args(h)
    if all(isinstance(t.as_coeff_Mul()[1], sympy.log) and t.as_coeff_Mul()[0].is_Integer for t in terms):
        return sympy.factor(sympy.powsimp(sympy.exp(h), force=True))
    return h


def real_log_form(h: sympy.Expr, oracle: GenericOracle) -> sympy.Expr:
    """h with every log(a) whose argument is negative at all of the oracle's real points written
    log(−a): the two differ by the constant iπ, so the differential (all a flat output's
    certificate looks at) is the same, and the shown function is real (e.g. sympy's
    ∫ sec gives log(sin θ − 1), read here as log(1 − sin θ))."""
    rep = {}
    for term in sorted(h.atoms(sympy.log), key=sympy.default_sort_key):
        a = term.args[0]
        signs = []
        for i in range(oracle.points):
            try:
                signs.append(evaluate_numeric(a, oracle.point(i)) < 0)
            except SingularPoint:
                continue
        if signs and all(signs):
            rep[term] = sympy.log(sympy.expand(-a))
    return h.xreplace(rep) if rep else h


def ansatz_first_integrals(apply, fields, basis: Sequence[sympy.Expr], oracle: GenericOracle) -> List[sympy.Expr]:
    """First integrals in span(basis) of the fields; ``apply(Y, g)`` is the derivative Y(g).

    Returns a basis of the solution space in reduced echelon form (few terms
    each), every element verified by the oracle; [] when the points are not exact.
    """
    rows_at, verified = field_rows_and_check(apply, fields, basis, oracle)
    return first_integrals_from_rows(rows_at, basis, verified, oracle, _ANSATZ_POINT_OFFSET)


def field_rows_and_check(apply, fields, basis: Sequence[sympy.Expr], oracle: GenericOracle):
    """(rows_at, verified): rows_at(point) = [[Y(b)(point) for b in basis] for Y in fields] in GF(p),
    and verified(h) = every Y(h) vanishes (the oracle's decision)."""
    R = all_ring_fields(fields)
    rows_at = None
    if R is not None:
        try:
            # values of Y(b) from the values of the fields and of the gradients: no symbolic
            # products (raises NotInRing, as the gradients do, when a basis function is outside)
            rows_at = applied_rows(fields, basis)
        except NotInRing:
            rows_at = None
    if rows_at is not None:

        def verified(h):
            try:
                return applied_all_zero(oracle, fields, h)
            except NotInRing:
                return oracle.all_zero([apply(Y, h) for Y in fields])
        return rows_at, verified
    derivs = [[apply(Y, b) for b in basis] for Y in fields]

    def rows_at(pt):
        memo: dict = {}
        return [[evaluate_mod(d, pt, memo) for d in drow] for drow in derivs]

    def verified(h):
        return oracle.all_zero([apply(Y, h) for Y in fields])
    return rows_at, verified


def first_integrals_from_rows(rows_at, basis: Sequence[sympy.Expr], verified, oracle: GenericOracle,
                              offset: int) -> List[sympy.Expr]:
    """The functions Σ c_k b_k with rows_at(p)·c = 0 at enough seeded points (indices from ``offset``,
    away from the oracle's decision points), in reduced echelon form, each passing ``verified``."""
    need = len(basis) + 4
    rows: List[List[int]] = []
    idx = offset + 1000 * oracle.seed
    tries = 0
    while len(rows) < need and tries < 4 * need + 40:
        pt = GenericPoint(oracle.seed, idx)
        idx += 1
        tries += 1
        try:
            block = rows_at(pt)
        except (SingularPoint, ZeroDivisionError):
            continue
        except NotExact:
            return []
        rows += [r for r in block if any(r)]      # a field that kills every basis function adds nothing
    if not rows:
        rows = [[0] * len(basis)]    # the fields kill every basis function: all of them are integrals
    # (fewer than ``need`` rows only widen the kernel; every candidate is verified below)
    return [h for h in kernel_functions(rows, basis) if verified(h)]     # simplest first, as sorted there


def kernel_functions(rows: Sequence[Sequence[int]], basis: Sequence[sympy.Expr]) -> List[sympy.Expr]:
    """The functions Σ c_k b_k whose coefficient vectors span the kernel of rows·c = 0 over GF(p), one
    per free column of the reduced echelon form, with the coefficients recovered by rational
    reconstruction (those of a genuine first integral are small rationals; a column whose
    coefficients do not reconstruct is dropped).  Not verified: the caller decides."""
    rref, pivots = rref_mod(rows, len(basis), PRIME)
    return functions_of_vectors(kernel_from_echelon(rref, pivots, len(basis), modulus=PRIME), basis)


def kernel_functions_within(echelon, rows: Sequence[Sequence[int]], basis: Sequence[sympy.Expr]) -> List[sympy.Expr]:
    """:func:`kernel_functions` of ``E + rows`` for rows E whose reduced echelon form ``echelon`` =
    (rref, pivots) is at hand, without eliminating E again: the kernel of E + rows is
    {Σ a_j k_j : rows·Σ a_j k_j = 0} over the kernel basis k_j of E, so only the rows projected on
    that basis (dim ker E columns) are eliminated.  The same functions: the kernel basis of
    :func:`kernel_functions` is the one whose vector for a free column f is 1 at f and 0 at the other
    free columns, and the free columns of a matrix are the columns its kernel's basis picks greedily
    from the right (matroid duality: the complement of the lexicographically first basis of the
    column matroid is the last basis of the dual, the kernel's); the reduced echelon form of the
    kernel's basis with the columns reversed is that basis."""
    ncols = len(basis)
    rref, pivots = echelon
    inner = kernel_from_echelon(rref, pivots, ncols, modulus=PRIME)
    if not inner:
        return []
    support = [[(k, x) for k, x in enumerate(v) if x] for v in inner]
    projected = [[sum(r[k] * x for k, x in sup) % PRIME for sup in support] for r in rows]
    projected = [r for r in projected if any(r)]
    if projected:
        red, piv = rref_mod(projected, len(inner), PRIME)
        coeffs = kernel_from_echelon(red, piv, len(inner), modulus=PRIME)
    else:
        coeffs = [[int(i == j) for j in range(len(inner))] for i in range(len(inner))]
    if not coeffs:
        return []
    combined = []
    for a in coeffs:
        v = [0] * ncols
        for aj, sup in zip(a, support):
            if aj:
                for k, x in sup:
                    v[k] += aj * x
        combined.append([x % PRIME for x in reversed(v)])
    canonical, _ = rref_mod(combined, ncols, PRIME)
    return functions_of_vectors([row[::-1] for row in canonical], basis)


def functions_of_vectors(vectors: Sequence[Sequence[int]], basis: Sequence[sympy.Expr]) -> List[sympy.Expr]:
    """Σ c_k b_k for each coefficient vector over GF(p), the c_k by rational reconstruction (a vector
    with a coefficient that does not reconstruct is dropped), simplest first."""
    out = []
    for v in vectors:
        coeffs = {}
        for k, x in enumerate(v):
            if x:
                c = rational_reconstruction(x)
                if c is None:
                    coeffs = None
                    break
                coeffs[k] = c
        if coeffs is not None:
            out.append(sum(sympy.Rational(c.numerator, c.denominator) * basis[k] for k, c in sorted(coeffs.items())))
    out.sort(key=lambda h: (len(sympy.Add.make_args(h)), sympy.count_ops(h), sympy.sstr(h)))
    return out


def independent_extension(known: Sequence[sympy.Expr], candidates: Sequence[sympy.Expr],
                          variables: Sequence[sympy.Symbol], oracle: GenericOracle, count: int) -> List[sympy.Expr]:
    """Pick up to ``count`` candidates whose differentials extend those of ``known`` independently."""
    chosen: List[sympy.Expr] = []
    base = [[sympy.diff(k, v) for v in variables] for k in known]
    r = oracle.rank(base) if base else 0
    for c in candidates:
        if len(chosen) == count:
            break
        trial = base + [[sympy.diff(c, v) for v in variables]]
        rt = oracle.rank(trial)
        if rt > r:
            base, r = trial, rt
            chosen.append(c)
    return chosen
