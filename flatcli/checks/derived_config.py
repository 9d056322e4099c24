"""Configuration flat outputs of mechanical systems underactuated by one control.

Setting (Rathinam & Murray, "Configuration flatness of Lagrangian systems underactuated by one
control", SIAM J. Control Optim. 36(1), 1998, 164-179): n configuration variables q, n − 1 inputs that
enter the accelerations through a matrix B(q) of the configuration alone, so that eliminating the
inputs leaves one equation

    E = a(q)·q̈ + q̇ᵀ Γ(q) q̇ + b(q)·q̇ + V(q) = 0,        a = ω, ω B = 0,

and a flat output y = h(q) (n − 1 functions of the configuration: Rathinam–Murray's configuration
flatness).  Their paper characterizes such outputs completely in Riemannian terms; its statements were
not at hand here, so this module implements the following elementary consequence and leaves every
verdict to the certificate (Fliess, Lévine, Martin, Rouchon 1995, Def. 1).

**The fibre condition.**  The level sets of y are curves; in coordinates (y, s) with q = φ(y, s) and
v = ∂φ/∂s the fibre direction, E becomes a·v s̈ + (a·∂_s v + Γ(v, v)) ṡ² + 2 Σ_i (a·∂_{y_i} v + Γ(v, φ_{y_i}))
ṡ ẏ_i + b·v ṡ + (terms free of s's derivatives).  If s is read from y, ẏ, ÿ (as the rope's direction
from the load's acceleration), ṡ contains y''' and E holds identically in y''': the coefficients of
s̈ and ṡ vanish.  With a·∂_w v = −(∂_w a)·v (a·v = 0 on the whole fibre) that is, pointwise,

    a·v = 0,   b·v = 0,   vᵀ (Γ − ∂a/∂q) = 0        ((∂a/∂q)_ij = ∂a_i/∂q_j),

n + 2 linear equations for v.  They are invariant under a multiplier of E (a → λa adds (a·v) dλ) and
under changes of configuration coordinates, so the direction is found by exact linear algebra at
random points whatever coordinates the model is written in (DESIGN §2.6).  Where the matrix has
rank n − 1, v is unique; y are then n − 1 independent first integrals of v, found by the linear ansatz
of :mod:`flatcli.kernel.integrals`: first at fixed random parameter values (mod p, the support and the
dimension), then on that support with the parameters symbolic (exact in Q(parameters), at the
symbolic points of :class:`flatcli.checks.reduction.points.SymbolicPoint`), so that coefficients such as
μ r₂/(1 + μ − r₁) come out as the rational functions they are.

Example: the planar coupled rigid bodies (Rathinam–Sluis 1995 §4.1, eq. (8)-(13); ../shared/acceptance/
rs95_coupled_rigid_bodies.yaml without its candidate family): v = (l₁ cos θ₂, l₁ sin θ₂, *, 1) in
(x, y, θ₁, θ₂), l₁ = μ r₂/(1 + μ − r₁); its first integrals are the paper's body point of body 2 and a
linear combination of the angles (eq. (12)-(13)).

Hypotheses (outside them the search returns nothing and the test stays inconclusive; a search, not a
criterion: finding no direction proves nothing, flatness with outputs that depend on velocities is not
excluded): a time-invariant system whose states pair into configurations q_i with q_i' = w_i and
velocities w_i; n − 1 inputs
entering w' affinely through B(q); the eliminated equation quadratic in the velocities; the matrix
above of rank n − 1 at random points; first integrals within the dictionaries (the coordinates, the
sines and cosines of the model's arguments, their products of degree ≤ 2).
"""
from __future__ import annotations

import itertools
import math
import random
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..kernel import deadline
from ..kernel.characteristics import nullspace_mod
from ..kernel.dag_oracle import FixedPoint
from ..kernel.generic import PRIME, GenericOracle, NotExact, SingularPoint, rational_reconstruction
from ..kernel.integrals import independent_extension
from ..kernel.modular import evaluate_mod
from ..kernel.packed_echelon import rref_mod
from ..kernel.generic import kernel_from_echelon
from ..kernel.seeds import purpose_seed
from ..kernel.jets import ExplicitSystem
from .common import system_parameters

CONFIG_SEARCH = ("configuration flat output search (flatcli, derived_config): the level curves of y(q) along "
                 "the one direction v with a·v = b·v = 0 and vᵀ(Γ − ∂a/∂q) = 0 of the equation left by "
                 "the inputs (Rathinam-Murray 1998 setting), first integrals certified "
                 "(Fliess-Levine-Martin-Rouchon 1995, Def. 1)")

MAX_CONFIGURATIONS = 6        # cofactors of B and a dictionary of degree 2 stay small
MAX_EQUATION_OPS = 4000       # operations of the eliminated equation (deterministic size bound)
EXTRA_ROWS = 4                # ansatz rows beyond the number of unknowns (mod p)
PARAMETRIC_EXTRA_ROWS = 2     # and at the symbolic points (each row checks the one-dimensional kernel)
POINT_INDEX = 700_000         # point indices of this search: apart from the oracle's and the ansatz's


def mechanical_equation(system: ExplicitSystem, oracle: GenericOracle):
    """(q, w, a, b, Γ) of the module docstring, or (None, why): q the configuration states, w their
    velocity states (q_i' = w_i), a = ω the cofactor vector of B = ∂w'/∂u (ω B = 0), and the
    velocity coefficients of R = −ω·w'(u = 0) = b·w + wᵀΓw + V."""
    if not system.is_time_invariant():
        return None, "the equations depend on the time explicitly"
    rhs = system.rhs()
    states = set(system.states)
    pairs = [(s, e) for s, e in rhs.items() if isinstance(e, sympy.Symbol) and e in states and e != s]
    q = [s for s, _ in pairs]
    w = [e for _, e in pairs]
    n = len(q)
    if 2 * n != system.n or len(set(w)) != n or set(q) & set(w):
        return None, "the states are not configurations and their velocities (q' = w)"
    if system.m != n - 1 or n < 2:
        return None, f"{system.m} inputs for {n} configurations (the search needs n - 1)"
    if n > MAX_CONFIGURATIONS:
        return None, f"more than {MAX_CONFIGURATIONS} configurations (size bound of this search)"
    inputs = list(system.inputs)
    zero_u = {u: 0 for u in inputs}
    acc = [sympy.sympify(rhs[v]) for v in w]
    B = [[sympy.diff(e, u) for u in inputs] for e in acc]
    allowed = set(q) | set(system_parameters(system))
    if any(not (sympy.sympify(c).free_symbols <= allowed) for row in B for c in row):
        return None, "the inputs do not enter the accelerations through a matrix of the configuration alone"
    Bm = sympy.Matrix(B)
    omega = [(-1) ** i * Bm[[r for r in range(n) if r != i], :].det(method="berkowitz") for i in range(n)]
    R = -sum((o * e.xreplace(zero_u) for o, e in zip(omega, acc)), sympy.Integer(0))
    if sympy.count_ops(R) > MAX_EQUATION_OPS:
        return None, f"the eliminated equation exceeds {MAX_EQUATION_OPS} operations (size bound of this search)"
    zero_w = {v: 0 for v in w}
    b = [sympy.diff(R, v).xreplace(zero_w) for v in w]
    gamma = [[sympy.diff(R, w[i], w[j]).xreplace(zero_w) / 2 for j in range(n)] for i in range(n)]
    quad = R.xreplace(zero_w) + sum(bi * v for bi, v in zip(b, w)) + sum(
        gamma[i][j] * w[i] * w[j] for i in range(n) for j in range(n))
    if not oracle.all_zero([R - quad]):
        return None, "the equation left by the inputs is not quadratic in the velocities"
    return (q, w, omega, b, gamma), ""


def fibre_rows(q, a, b, gamma) -> List[List[sympy.Expr]]:
    """The rows of the linear conditions on the fibre direction v: a·v = 0, b·v = 0 (when b ≠ 0) and
    vᵀ(Γ − ∂a/∂q) = 0 (one row per column j: (Γ_ij − ∂a_i/∂q_j)_i)."""
    n = len(q)
    rows = [list(a)]
    if any(c != 0 for c in b):
        rows.append(list(b))
    rows += [[gamma[i][j] - sympy.diff(a[i], q[j]) for i in range(n)] for j in range(n)]
    return rows


def _dictionaries(q: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr]):
    """Degree 1: the coordinates and the sines and cosines of every argument under sin/cos in the
    equation; degree 2: their products."""
    args = set()
    for e in exprs:
        for t in sympy.sympify(e).atoms(sympy.sin, sympy.cos):
            if t.args[0].free_symbols & set(q):
                args.add(t.args[0])
    trig = []
    for arg in sorted(args, key=sympy.default_sort_key):
        trig += [sympy.sin(arg), sympy.cos(arg)]
    one = list(q) + sorted(set(trig), key=sympy.default_sort_key)
    yield one
    yield one + [a * c for i, a in enumerate(one) for c in one[i:]]


def _direction_mod(rows, pt, memo) -> Optional[List[int]]:
    """The fibre direction at ``pt`` (GF(p)), or None where the rows' kernel is not one-dimensional."""
    values = [[evaluate_mod(c, pt, memo) for c in row] for row in rows]
    ker = nullspace_mod(values, len(rows[0]))
    return ker[0] if len(ker) == 1 else None


def _kernel_mod(rows, q, grads, seed: int, fixed: Dict[str, Fraction]) -> Optional[List[List[int]]]:
    """The coefficient vectors (GF(p)) of the first integrals of the fibre direction within the basis
    whose gradients are ``grads``, at the parameter values ``fixed``: the kernel of the ansatz rows
    Σ_k c_k v(b_k) = 0 at seeded points; None when too few points give a direction."""
    ansatz: List[List[int]] = []
    k = 0
    while len(ansatz) < len(grads) + EXTRA_ROWS and k < 2 * (len(grads) + EXTRA_ROWS):
        deadline.check()
        pt = FixedPoint(seed, POINT_INDEX + k, fixed=fixed)
        k += 1
        memo: dict = {}
        try:
            v = _direction_mod(rows, pt, memo)
            if v is None:
                continue
            ansatz.append([sum(vi * evaluate_mod(g, pt, memo) for vi, g in zip(v, grad) if g != 0) % PRIME
                           for grad in grads])
        except (SingularPoint, ZeroDivisionError, NotExact):
            continue
    if len(ansatz) < len(grads) + EXTRA_ROWS:
        return None
    rref, pivots = rref_mod(ansatz, len(grads), PRIME)
    return kernel_from_echelon(rref, pivots, len(grads), modulus=PRIME)


def _independent_mod(vectors: List[List[int]], grads, seed: int, count: int) -> List[List[int]]:
    """Up to ``count`` of ``vectors`` (in order) whose functions have independent differentials: ranks of
    their gradients Σ c_k ∇b_k at two seeded points, mod p."""
    values = []
    for j in range(2):
        pt = FixedPoint(seed, POINT_INDEX - 100 - j)
        memo: dict = {}
        try:
            values.append([[evaluate_mod(g, pt, memo) for g in grad] for grad in grads])
        except (SingularPoint, ZeroDivisionError, NotExact):
            continue
    chosen: List[List[int]] = []
    for vec in vectors:
        if len(chosen) == count:
            break
        trial = chosen + [vec]
        if any(len(rref_mod([[sum(c * gv[k][i] for k, c in enumerate(t) if c) % PRIME for i in range(len(gv[0]))]
                               for t in trial], len(gv[0]), PRIME)[1]) == len(trial) for gv in values):
            chosen.append(vec)
    return chosen


def _polynomial_row(values) -> list:
    """The values of one row (LazyFracs: numerator over a factored denominator) times their common
    denominator: polynomials in the parameters with the same kernel, found without a polynomial gcd
    (the lcm of factored denominators is the maximum exponent of each factor)."""
    common: Dict[int, int] = {}
    for v in values:
        for i, e in v.d.items():
            common[i] = max(common.get(i, 0), e)
    return [v._lift(common) for v in values]


def _kernel_vector(R, rows, ncols: int, tries: int = 10):
    """The one kernel vector of a matrix of polynomials, or None when the kernel is not
    one-dimensional: the signed maximal minors (cofactors) of ncols − 1 rows (the first such choice
    with a non-zero vector; rows at random points are independent with probability 1), checked
    against every other row at random parameter values mod p.  Fraction-free determinants (exact
    division only): no polynomial gcd."""
    from sympy.polys.matrices import DomainMatrix
    rows = [r for r in rows if any(r)]
    if ncols == 1:                     # Σ c b with one (combined) function b: b itself, if every row is 0
        return [R.one] if not rows else None
    for chosen in itertools.islice(itertools.combinations(range(len(rows)), ncols - 1), tries):
        sub = [rows[i] for i in chosen]
        v = [DomainMatrix([[r[j] for j in range(ncols) if j != i] for r in sub], (ncols - 1, ncols - 1),
                          R).det() * (-1) ** i for i in range(ncols)]
        if not any(v):
            continue
        # the other rows are checked at random parameter values mod p (Schwartz-Zippel; the products
        # of the polynomials themselves cost more than the minors): the certificate decides anyway
        at = _random_values_mod(R, len(rows))
        vm = [_poly_mod(c, at) for c in v]
        ok = all(sum(_poly_mod(r[j], at) * vm[j] for j in range(ncols) if r[j] and v[j]) % PRIME == 0
                 for i, r in enumerate(rows) if i not in chosen)
        return v if ok else None
    return None


def _random_values_mod(R, salt: int) -> List[int]:
    """Seeded random values mod p of the polynomial ring's generators."""
    rng = random.Random(1_000_003 * salt + len(R.symbols))
    return [rng.randrange(1, PRIME) for _ in R.symbols]


def _poly_mod(p, values: Sequence[int]) -> int:
    """The value mod p of a polynomial over Q at ``values`` (mod p) of its generators."""
    out = 0
    for monom, c in p.terms():
        t = int(c.numerator) % PRIME * pow(int(c.denominator) % PRIME, PRIME - 2, PRIME) % PRIME
        for x, e in zip(values, monom):
            if e:
                t = t * pow(x, e, PRIME) % PRIME
        out += t
    return out % PRIME


def _parametric_integrals(rows, q, supports: List[List[sympy.Expr]], params, seed: int) -> List[sympy.Expr]:
    """One first integral Σ c_k b_k per support (the basis functions of one integral found at fixed
    parameter values) with c_k polynomials in the parameters: the one-dimensional kernel of the ansatz
    rows at symbolic points (exact in Q[parameters]); [] when a kernel is not one-dimensional."""
    # (imported here: the reduction package imports the derived test)
    from .reduction.points import LazyFrac, SymbolicPoint, lazy_sum
    need = max(len(sp) for sp in supports) + PARAMETRIC_EXTRA_ROWS
    directions = []                                   # (point, fibre direction over Q[parameters])
    k = 0
    while len(directions) < need and k < 3 * need:
        deadline.check()
        pt = SymbolicPoint(params, seed, POINT_INDEX + 1000 + k, phases=True)
        k += 1
        try:
            R = pt.ring.to_domain()
            v = _kernel_vector(R, [_polynomial_row([pt.ev(c) for c in row]) for row in rows], len(q))
        except (SingularPoint, ZeroDivisionError, NotExact):
            continue
        if v is not None:
            directions.append((pt, R, v))
    if len(directions) < need:
        return []
    out = []
    for support in supports:
        grads = [[sympy.diff(f, x) for x in q] for f in support]
        ansatz = []
        for pt, R, v in directions[:len(support) + PARAMETRIC_EXTRA_ROWS]:
            row = []
            for grad in grads:
                gv = [(vi, pt.ev(g)) for vi, g in zip(v, grad) if g != 0 and vi]
                row.append(lazy_sum([LazyFrac(vi * x.n, x.d, x.A) for vi, x in gv], pt.zero()))
            ansatz.append(_polynomial_row(row))
        c = _kernel_vector(directions[0][1], ansatz, len(support))
        if c is None:
            return []
        out.append(_primitive_combination(c, support))
    return out


def _primitive_combination(vec, support: List[sympy.Expr]) -> sympy.Expr:
    """Σ c_k b_k for a kernel vector of polynomials in the parameters, divided by their gcd (so that
    they have no common factor; the first one with a positive leading coefficient)."""
    nonzero = [c for c in vec if c]
    g = nonzero[0]
    for c in nonzero[1:]:
        g = g.gcd(c)
    polys = [c.exquo(g) if c else c for c in vec]
    coeffs = [sympy.Rational(x) for p in polys if p for x in p.coeffs()]
    scale = sympy.Rational(math.lcm(*[x.q for x in coeffs]), math.gcd(*[x.p for x in coeffs]))
    if next(p for p in polys if p).LC < 0:
        scale = -scale
    return sum(((p.as_expr() * scale).expand() * f for p, f in zip(polys, support) if p), sympy.Integer(0))


def _same_support(vec: List[int], others: List[List[int]]) -> Optional[List[int]]:
    """The vector among ``others`` (the integrals found at other parameter values) with the support of
    ``vec``, or None (kernel bases at different values need not list the integrals in one order)."""
    support = [k for k, c in enumerate(vec) if c]
    hits = [o for o in others if [k for k, c in enumerate(o) if c] == support]
    return hits[0] if len(hits) == 1 else None


def _parameter_classes(versions: Sequence[List[int]], basis: Sequence[sympy.Expr]) -> Optional[List[sympy.Expr]]:
    """The basis functions of one first integral, found at several sets of parameter values
    (``versions``: GF(p) coefficient vectors with one support), grouped into classes whose coefficient
    ratios are the same at all of them: each class becomes one combined function Σ (c_k / c_r) b_k (the
    ratios do not depend on the parameters: small rationals, by rational reconstruction), so that only
    the ratios that do are unknowns at the symbolic points.  None where a ratio does not reconstruct."""
    first = versions[0]
    classes: List[Tuple[int, List[int]]] = []
    for k in (k for k, c in enumerate(first) if c):
        for rep, members in classes:
            if all((c[k] * first[rep] - first[k] * c[rep]) % PRIME == 0 for c in versions[1:]):
                members.append(k)
                break
        else:
            classes.append((k, [k]))
    out = []
    for rep, members in classes:
        inv = pow(first[rep], PRIME - 2, PRIME)
        terms = []
        for k in members:
            r = rational_reconstruction(first[k] * inv % PRIME)
            if r is None:
                return None
            terms.append(sympy.Rational(r.numerator, r.denominator) * basis[k])
        out.append(sympy.Add(*terms))
    return out


def configuration_flat_outputs(system: ExplicitSystem, oracle: GenericOracle, evidence: Dict,
                               certify) -> Optional[List[sympy.Expr]]:
    """Certified configuration flat outputs found as in the module docstring, or None; what the search
    found is recorded in ``evidence["configuration_search"]`` (``certify(outputs).ok`` decides)."""
    mech, why = mechanical_equation(system, oracle)
    if mech is None:
        if "size bound" in why:       # a mechanical system, but too large for this search: say so
            evidence["configuration_search"] = {"not_attempted": why}
        return None                   # not a mechanical system underactuated by one control: no record
    record: Dict = {}
    evidence["configuration_search"] = record
    q, w, a, b, gamma = mech
    rows = fibre_rows(q, a, b, gamma)
    rank = oracle.rank(rows)
    if rank != len(q) - 1:
        record["fibre_direction"] = (f"none: the conditions have rank {rank}" if rank == len(q) else
                                     f"not unique: the conditions have rank {rank} < {len(q) - 1}")
        return None
    record["fibre_direction"] = "unique (rank n - 1)"
    params = sorted(system_parameters(system), key=lambda s: s.name)
    seed = purpose_seed(oracle.seed, "derived.configuration")
    # three sets of parameter values: which coefficient ratios of an integral depend on the parameters
    # (small values: the integrals' coefficients must come back from GF(p) by rational reconstruction)
    rng = random.Random(seed)
    fixed = [{p.name: Fraction(rng.randint(1, 40), rng.randint(1, 9)) for p in params} for _ in range(3 if params else 1)]
    exprs = [c for row in rows for c in row]
    for basis in _dictionaries(q, exprs):
        grads = [[sympy.diff(f, x) for x in q] for f in basis]
        found = [_kernel_mod(rows, q, grads, seed, f) for f in fixed]
        if not found[0] or any(other is None for other in found[1:]):
            continue
        first = _independent_mod(found[0], grads, seed, len(q) - 1)
        versions = [[vec] + [_same_support(vec, other) for other in found[1:]] for vec in first]
        classes = [None if None in v else _parameter_classes(v, basis) for v in versions]
        if len(first) < len(q) - 1 or None in classes:
            continue
        if params:
            from .reduction.points import QLambdaSizeLimit
            try:
                exact = _parametric_integrals(rows, q, classes, params, seed)
            except QLambdaSizeLimit as exc:
                record["not_attempted"] = f"the integrals over Q(parameters): {exc}"
                return None
            chosen = independent_extension([], exact, q, oracle, len(q) - 1)
        else:
            chosen = [sympy.Add(*c) for c in classes]       # one class each: Σ (c_k / c_r) b_k
        if len(chosen) < len(q) - 1:
            continue
        record["candidates"] = [str(h) for h in chosen]
        if certify(chosen).ok:
            record["certified"] = True
            return chosen
    return None
