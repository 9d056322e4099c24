"""The last flat output z of a flat restricted system: a first integral of {I^(n-1), dt}
(Rathinam-Sluis 1995, Theorem 9), found by a linear ansatz solved exactly at points, and its 1-form.
"""
from __future__ import annotations

import itertools
from typing import Optional

import sympy

from ...kernel.dag_oracle import FixedPoint, IdMemo, evaluate_dag_mod
from ...kernel.field_echelon import reduced_row_echelon
from ...kernel.distributions import Manifold, annihilator_at_points
from ...kernel.generic import PRIME, GenericPoint, NotExact, PointMatrix, SingularPoint, evaluate_exact, nullspace_at
from ...kernel.modular import evaluate_mod
from ...kernel.tower import ModP
from ...kernel.jets import TIME, ExplicitSystem
from ...kernel.dag_walk import dag_size
from ...kernel.restrict import Differ, Restriction
from ...kernel.seeds import purpose_seed
from ..derived import find_first_integral
from .points import SymbolicPoint
from .flag import flag_rows
from .show import PRINT_LIMIT, short, size_at_most

MAX_INTEGRATION_NODES = 2000   # fields larger than this (distinct DAG nodes) are not integrated symbolically
                               # (deterministic size limit: their kernel's symbolic solution swells)


# ----------------------------------------------------------------------------
# the last flat output


def _is_first_integral(M, fields, z, oracle) -> bool:
    return oracle.all_zero([M.apply(Y, z) for Y in fields]) and not oracle.all_zero(
        [sympy.diff(z, s) for s in M.coords[1:]])


def _ansatz_basis(support, X, coords, degree):
    """Monomials of degree 1..degree in the support coordinates and sin/cos of the angles among them."""
    angles = set()
    seen = set()
    stack = [sympy.sympify(e) for e in X]
    while stack:                      # the expression DAG, each shared node once
        e = stack.pop()
        if e in seen:
            continue
        seen.add(e)
        if isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
            angles |= e.args[0].free_symbols
        stack.extend(e.args)
    atoms = []
    for q in support:
        atoms.append(q)
        if q in angles:
            atoms += [sympy.cos(q), sympy.sin(q)]
    basis = []
    for d in range(1, degree + 1):
        for combo in itertools.combinations_with_replacement(atoms, d):
            # sin(q)**2 = 1 - cos(q)**2: at most one sine of each angle keeps the basis free
            if any(combo.count(sympy.sin(q)) > 1 for q in angles):
                continue
            m = sympy.Mul(*combo)
            if m not in basis:
                basis.append(m)
    return basis


def _ansatz_first_integral(fields, coords, support, X, unknowns, seed, oracle, M, degree, exact=True,
                           phases=False):
    """z = Σ c_b b over a monomial basis with Y(z) = 0 for every field (c_b in Q(λ)), or None.

    First at fully random points (λ too) to find which monomials occur and that the
    solution is unique (in GF(p) when the coefficients are then computed with λ symbolic, over Q
    when they are read off these points); then the coefficients with λ symbolic, at as few
    points as needed.  None at once for fields without exact values at rational points
    (``exact`` False): no exact coefficient can be read there -- unless ``phases`` (the family's
    symbolic points read sin/cos of nonlinear arguments by their phase terms,
    :class:`~.points.SymbolicPoint`) and λ is symbolic: the kernel is then found in GF(p) and
    its coefficients in Q(λ) at those points (z is checked by the oracle either way).
    """
    basis = _ansatz_basis(support, X, coords, degree)
    if not basis or len(basis) > 60 or not (exact or (phases and unknowns)):
        return None
    idx = [coords.index(q) for q in support]
    D = Differ()            # Y(b) as unevaluated DAG nodes: sympy's evaluation of products with the
    entries = [[D.add([D.mul([Y[1 + i], D.diff(b, coords[i])]) for i in idx]) for b in basis]
               for Y in fields]             # fields' large nodes asks assumptions of their whole trees
    at = GenericPoint(purpose_seed(seed, "reduction.last_output.unknowns"), 0)
    fixed = {u.name: at.value(u) for u in unknowns}
    ker = None
    if unknowns:
        try:
            ker = _ansatz_kernel(entries, len(basis), seed, fixed, True)
        except NotExact:
            pass
    if ker is None:
        ker = _ansatz_kernel(entries, len(basis), seed, fixed, False)
    if ker is None or len(ker) != 1:
        return None
    cols = [j for j, v in enumerate(ker[0]) if v != 0]
    if len(cols) == 1:
        z = basis[cols[0]]
    elif not unknowns:
        vec = ker[0]
        lead = vec[cols[0]]
        z = sum(sympy.Rational((vec[j] / lead).numerator, (vec[j] / lead).denominator) * basis[j] for j in cols)
    else:
        sub = [[entries[r][j] for j in cols] for r in range(len(entries))]
        srows = []
        for k in range(12):
            sp = SymbolicPoint(unknowns, purpose_seed(seed, "reduction.last_output.symbolic"), k, phases=phases)
            try:
                new_rows = [[sp.fe(x) for x in r] for r in sub]
            except (SingularPoint, ZeroDivisionError, NotExact):
                continue
            srows += [r for r in new_rows if any(x != 0 for x in r)]
            if len(srows) < len(cols) - 1:
                continue
            vec = _field_nullspace_one(srows)
            if vec is not None:
                break
        else:
            return None
        z = _clear_coefficients([c.as_expr() for c in vec], [basis[j] for j in cols])
    if z == 0:
        return None
    if _is_first_integral(M, fields, z, oracle):
        return z
    return None


def _ansatz_kernel(entries, width: int, seed, fixed, modular: bool) -> Optional[list]:
    """The kernel of the ansatz's rows stacked over seeded points (``fixed``: the unknowns' values),
    in GF(p) (``modular``; NotExact where GF(p) cannot evaluate them) or over Q; None when too
    few nonzero rows are found or the entries have no exact value.

    Points are added until there are ``width + 3`` nonzero rows and the last point left the kernel's
    dimension unchanged: a field may have no component along the support at every point (a rewritten
    model's crane: two of the three fields' rows per point), so a count of rows alone stopped with
    the kernel still too large."""
    rows = []
    i = 0
    kernel = None
    while i < 4 * width + 12:
        point = FixedPoint(purpose_seed(seed, "reduction.last_output.points"), i, fixed=fixed)
        i += 1
        try:
            if modular:
                memo = IdMemo()
                m = PointMatrix([[evaluate_dag_mod(sympy.sympify(x), point, memo) for x in r] for r in entries],
                                True, PRIME)
            else:
                m = exact_values(entries, point)
        except (SingularPoint, ZeroDivisionError):
            continue
        if m is None:           # no exact value (a numeric one cannot give the exact coefficients)
            return None
        rows += [r for r in m.rows if any(x != 0 for x in r)]
        if len(rows) >= width + 3:
            previous, kernel = kernel, nullspace_at(PointMatrix(rows, True, PRIME if modular else None))
            if not kernel or (previous is not None and len(previous) == len(kernel)):
                return kernel
    if len(rows) < width:
        return None
    return nullspace_at(PointMatrix(rows, True, PRIME if modular else None))


def _clear_coefficients(coeffs, monomials):
    """Σ c_i m_i with rational-function coefficients scaled to coprime polynomials."""
    coeffs = [sympy.cancel(sympy.sympify(c)) for c in coeffs]
    dens = [sympy.fraction(c)[1] for c in coeffs]
    L = sympy.lcm_list(dens) if len(dens) > 1 else dens[0]
    nums = [sympy.expand(sympy.cancel(c * L)) for c in coeffs]
    g = sympy.gcd_list(nums) if len(nums) > 1 else nums[0]
    if g != 0:
        nums = [sympy.cancel(x / g) for x in nums]
    # a positive leading coefficient
    first = next((x for x in nums if x != 0), 1)
    syms = sorted(sympy.sympify(first).free_symbols, key=lambda x: x.name)
    try:
        lc = sympy.Poly(first, *syms).LC() if syms else first
    except sympy.PolynomialError:
        lc = 1
    if lc < 0:
        nums = [-x for x in nums]
    return sum(sympy.expand(x) * m for x, m in zip(nums, monomials))


def _field_nullspace_one(rows):
    """The unique (normalized) kernel vector of a matrix over Q(λ), or None if the kernel is not 1-dim."""
    ncols = len(rows[0])
    one = rows[0][0].field(1)
    rows, pivots = reduced_row_echelon(rows)
    free = [c for c in range(ncols) if c not in pivots]
    if len(free) != 1:
        return None
    f = free[0]
    vec = [one.field(0)] * ncols
    vec[f] = one
    for i, p in enumerate(pivots):
        vec[p] = -rows[i][f]
    lead = next(x for x in vec if x != 0)
    return [x / lead for x in vec]


def exact_values(entries, point) -> Optional[PointMatrix]:
    """The entries at ``point`` over Q, or at its reduction mod p where the tower's atoms (log,
    atan, radicals) enter; None where neither is exact (sin of a nonlinear argument): the
    caller then does without, instead of a 60-digit evaluation of the expression trees (which
    walks a DAG's shared nodes once per occurrence)."""
    memo: dict = {}
    try:
        return PointMatrix([[evaluate_exact(x, point, memo) for x in row] for row in entries], True)
    except NotExact:
        pass
    red, memo = point.reduced(), {}
    try:
        return PointMatrix([[ModP(evaluate_mod(x, red, memo)) for x in row] for row in entries], True)
    except NotExact:
        return None


def _kernels(fields, oracle, exact: bool):
    """The annihilator of the fields at the oracle's points (:func:`annihilator_at_points`), as
    (exact, basis) pairs.  Fields without exact values at rational points take their kernels in
    GF(p) at the oracle's modular points (the same rank decisions as the flag's; sin/cos of
    nonlinear arguments by the phase decomposition), not numerically."""
    if not exact:
        return [(True, nullspace_at(m)) if m.modulus else (m.exact, nullspace_at(m))
                for m in oracle.values_mod(flag_rows(fields))]
    return annihilator_at_points(fields, oracle)


def _exact_somewhere(rows, oracle) -> bool:
    """Whether :func:`exact_values` of ``rows`` exists at the first of the oracle's points where
    they are regular (True when none is: the caller's own evaluation then reports it)."""
    for index in range(oracle.max_tries):
        try:
            return exact_values(rows, oracle.point(index)) is not None
        except (SingularPoint, ZeroDivisionError):
            continue
    return True


def _support(kernels):
    """Indices (over the vertical coordinates) on which the annihilator of the fields depends."""
    support = set()
    for exact, basis in kernels:
        if len(basis) != 1:
            return None
        for i, v in enumerate(basis[0]):
            if (v != 0) if exact else abs(v) > 1e-30:
                support.add(i)
    return sorted(support)


def integration_bound_reached(fields, oracle) -> bool:
    """Whether the fields exceed ``MAX_INTEGRATION_NODES`` (no symbolic integration of their
    kernel): as a DAG of distinct nodes, or, where they have no exact value at rational points (the
    integration then reads their kernel in 60-digit floats, a walk of the expression tree), as a
    tree with every shared node counted at each occurrence."""
    exprs = [x for f in fields for x in f]
    if dag_size(exprs, MAX_INTEGRATION_NODES) > MAX_INTEGRATION_NODES:
        return True
    return not _exact_somewhere(flag_rows(fields), oracle) and tree_size(exprs) > MAX_INTEGRATION_NODES


def tree_size(exprs) -> int:
    """The number of nodes of the expression trees, each shared node counted at every occurrence."""
    memo: dict = {}            # id(node) -> (node, tree size); an explicit stack (deep DAGs)
    total = 0
    for root in exprs:
        stack = [sympy.sympify(root)]
        while stack:
            e = stack[-1]
            if id(e) in memo:
                stack.pop()
                continue
            todo = [a for a in e.args if id(a) not in memo]
            if todo:
                stack.extend(todo)
                continue
            memo[id(e)] = (e, 1 + sum(memo[id(a)][1] for a in e.args))
            stack.pop()
        total += memo[id(sympy.sympify(root))][1]
    return total


def last_output(R: Restriction, fields, oracle, unknowns, seed, phases: bool = False) -> Optional[sympy.Expr]:
    """A first integral z of the fields (besides t): z spans {I^(n-1), dt} = {dz, dt} (``phases``: see
    :func:`_ansatz_first_integral`)."""
    M = Manifold((TIME,) + tuple(R.coords), R.time_functions)
    exact = _exact_somewhere(flag_rows(fields), oracle)
    sup = _support(_kernels(fields, oracle, exact))
    if not sup:
        return None
    coords = list(R.coords)
    support = [coords[i] for i in sup]
    for degree in (1, 2):
        z = _ansatz_first_integral(fields, coords, support, R.X, unknowns, seed, oracle, M, degree, exact, phases)
        if z is not None:
            return z
    if integration_bound_reached(fields, oracle):
        return None
    fake = ExplicitSystem(tuple(R.coords), (), tuple(sympy.Integer(0) for _ in R.coords))
    try:
        return find_first_integral(M, fields, fake, oracle)
    except (SingularPoint, ZeroDivisionError):
        return None


def alpha_string(z: sympy.Expr, R: Restriction, M: Manifold) -> str:
    """α = dz - X(z) dt, the generator of I^(n-1) on N."""
    terms = []
    for s in R.coords:
        c = sympy.diff(z, s)
        if c != 0:
            terms.append(f"({short(c)})*d{s}")
    zdot = M.apply(R.X, z)
    if zdot != 0:
        terms.append(f"-({short(sympy.cancel(zdot) if size_at_most(zdot, PRINT_LIMIT) else zdot)})*dt")
    return " + ".join(terms) if terms else "0"


def alpha_from_flag(R: Restriction, fields) -> Optional[str]:
    """α, the generator of I^(n-1) mod dt when no first integral z is found: the covector on
    (t, coords) that annihilates X and V^(n-1) = span(fields) (Rathinam-Sluis Theorem 9: {α, dt}
    is integrable, α = dz up to a factor and dt).  None when the fields are too large to show."""
    rows = [list(R.X)] + [list(f) for f in fields]
    if not all(size_at_most(e, PRINT_LIMIT // 4) for r in rows for e in r):
        return None
    ns = sympy.Matrix(rows).nullspace()
    if len(ns) != 1:
        return None
    a = ns[0]
    lead = next((c for c in a[1:] if c != 0), None)
    if lead is None:
        return None
    terms = [f"({short(sympy.cancel(c / lead))})*d{s}" for s, c in zip(R.coords, a[1:]) if c != 0]
    if a[0] != 0:
        terms.append(f"({short(sympy.cancel(a[0] / lead))})*dt")      # dt last, as in alpha_string
    return " + ".join(terms)
