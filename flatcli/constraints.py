"""Constraints of a ``mechanics:`` block, eliminated exactly (no multipliers as unknowns).

A constraint is an expression c(q, q') = 0 in the coordinates; whether a velocity q' occurs in
it decides its kind:

* holonomic, phi(q) = 0;
* Pfaffian, a(q) . q' = 0 (linear and homogeneous in the velocities; anything else is an error).

The equations of motion are the Lagrange--d'Alembert equations with multipliers (Bloch 2003,
*Nonholonomic Mechanics and Control*, §1.3 and §5.2; Murray, Li, Sastry 1994, *A Mathematical
Introduction to Robotic Manipulation*, §6.3)

    d/dt dL/dq' - dL/dq + dD/dq' = Q + A(q)^T lambda,      A(q) q' = 0,

with A = d phi / dq for the holonomic and the rows a(q) for the Pfaffian constraints.  The
multipliers are eliminated exactly, in two steps (the choice made here):

1. Holonomic constraints are *solved*: each phi_i(q) = 0 makes one coordinate dependent,
   q_d = h(q_ind) (:func:`solve_holonomic`: the unique solution of ``sympy.solve``, or the
   branch named under ``solve:``, checked to satisfy phi exactly at random points).  On the
   constraint manifold the equations with multipliers are Lagrange's equations of the
   restricted Lagrangian L(h(q_ind), J q_ind') with the forces of virtual work Q_red = J^T Q,
   J = dq/dq_ind (J^T A^T lambda = 0 since A J = 0): :func:`restrict`.  This is exact on the
   manifold itself; keeping all of q as states instead would make phi a first integral of the
   analysed system, which is then never flat.
2. Pfaffian constraints (restricted to q_ind) are eliminated by a basis S(q) of ker A(q)
   (:func:`kernel_basis`): q' = S(q) eta with new velocity states eta, and multiplying the
   equations by S^T removes A^T lambda (A S = 0); ``flatcli.mechanics.reduced_dynamics`` forms
   S^T (M (S eta)' + b) = 0.

Every zero test and rank is decided at seeded random points
(:class:`flatcli.kernel.generic.GenericOracle`), never by simplification.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from flatcli.kernel.generic import GenericOracle
from flatcli.model import Location, ModelError, jet_symbol

__all__ = ["HOLONOMIC", "PFAFFIAN", "CONSTRAINT_KEYS", "Constraint", "Restriction", "classify",
           "solve_holonomic", "restrict", "kernel_basis"]

HOLONOMIC = "holonomic"
PFAFFIAN = "pfaffian"
CONSTRAINT_KEYS = ("constraint", "solve")      # the mapping form {constraint: phi, solve: {q: h}}


@dataclass(frozen=True)
class Constraint:
    """One constraint c = 0: ``row`` holds a(q) of a Pfaffian constraint (one entry per
    coordinate), ``branch`` the solution (q_d, h) a holonomic one names under ``solve:``."""
    expression: sympy.Expr
    kind: str
    location: Location
    row: Tuple[sympy.Expr, ...] = ()
    branch: Optional[Tuple[sympy.Symbol, sympy.Expr]] = None

    @property
    def shown(self) -> str:
        """The constraint for display: "constraint c = 0"."""
        return f"constraint {sympy.sstr(self.expression)} = 0"


@dataclass(frozen=True)
class Restriction:
    """The mechanics restricted to the holonomic constraints (step 1 of the module doc).

    ``solution`` maps each dependent coordinate to h(q_ind), in the order solved; the other
    fields are in the independent coordinates (velocities as jet symbols ``q'``)."""
    coordinates: Tuple[sympy.Symbol, ...]
    solution: Dict[sympy.Symbol, sympy.Expr]
    kinetic: sympy.Expr
    potential: sympy.Expr
    dissipation: sympy.Expr
    forces: Tuple[sympy.Expr, ...]
    rows: Tuple[Tuple[sympy.Expr, ...], ...]


def _oracle() -> GenericOracle:
    return GenericOracle(seed=0)


def _zero(oracle: GenericOracle, expr, location: Location, what: str) -> bool:
    """Whether ``expr`` (or every expression of a list) vanishes at the random points."""
    try:
        return oracle.all_zero(expr) if isinstance(expr, list) else oracle.is_zero(expr)
    except ArithmeticError:          # SingularPoint: no regular point at all
        raise ModelError(f"{what} cannot be evaluated at any random point", location) from None


def classify(expr: sympy.Expr, coordinates: Sequence[sympy.Symbol], location: Location,
             branch: Optional[Tuple[sympy.Symbol, sympy.Expr]] = None) -> Constraint:
    """Holonomic (no velocity occurs) or Pfaffian a(q) . q' (Bloch 2003 §5.2): the row is
    a_j = dc/dq_j', checked at random points to be free of velocities (d^2 c / dq' dq' = 0)
    and to leave no velocity-free term (c - a . q' = 0)."""
    oracle = _oracle()
    jets = [jet_symbol(q, 1) for q in coordinates]
    shown = f"constraint {sympy.sstr(expr)} = 0"
    if _zero(oracle, expr, location, shown):
        raise ModelError(f"{shown} holds identically: it constrains nothing", location)
    used = expr.free_symbols
    if not any(v in used for v in jets):
        if not any(q in used for q in coordinates):
            raise ModelError(f"{shown} involves no coordinate", location)
        return Constraint(expr, HOLONOMIC, location, branch=branch)
    if branch is not None:
        raise ModelError(f"{shown} has velocities: solve: is for holonomic constraints phi(q) = 0",
                         location)
    row = [sympy.diff(expr, v) for v in jets]
    for v in jets:
        if not _zero(oracle, [sympy.diff(a, v) for a in row], location, shown):
            raise ModelError(f"{shown} is not linear in the velocities (its velocity coefficients "
                             f"depend on {v.name}): a Pfaffian constraint reads a(q).q' = 0", location)
    rest = expr - sum((a * v for a, v in zip(row, jets)), sympy.Integer(0))
    if not _zero(oracle, rest, location, shown):
        raise ModelError(f"{shown} has a term without velocities: a Pfaffian constraint reads "
                         "a(q).q' = 0 (homogeneous in q')", location)
    still = {v: sympy.Integer(0) for v in jets}
    return Constraint(expr, PFAFFIAN, location, row=tuple(sympy.expand(a.xreplace(still)) for a in row))


def solve_holonomic(constraints: Sequence[Constraint], coordinates: Sequence[sympy.Symbol]
                    ) -> Dict[sympy.Symbol, sympy.Expr]:
    """Step 1 of the module doc: the dependent coordinates q_d = h(q_ind), in the order solved.

    The holonomic constraints are taken in file order; each, with the earlier solutions
    substituted, must not vanish identically (else the constraints are dependent: rank
    d phi / dq < k on the manifold) and is solved for one coordinate still independent: the one
    named under ``solve:``, else the last coordinate (in ``coordinates`` order) for which
    ``sympy.solve`` gives exactly one solution.  The solution is checked at random points
    (phi(h) = 0 and d phi / dq_d != 0 there, the implicit function theorem's condition).
    """
    oracle = _oracle()
    solution: Dict[sympy.Symbol, sympy.Expr] = {}
    for c in (c for c in constraints if c.kind == HOLONOMIC):
        phi = c.expression.xreplace(solution)
        if _zero(oracle, phi, c.location, c.shown):
            raise ModelError(f"dependent constraints: {c.shown} follows from the holonomic "
                             "constraints before it (rank d phi/dq < k at random points)", c.location)
        free = [q for q in coordinates if q not in solution and q in phi.free_symbols]
        if not free:
            raise ModelError(f"{c.shown} contradicts the holonomic constraints before it (no "
                             "coordinate is left in it)", c.location)
        q, h = _chosen_branch(c, phi, solution) if c.branch else _unique_solution(c, phi, free[::-1])
        if not _zero(oracle, phi.xreplace({q: h}), c.location, c.shown):
            raise ModelError(f"{q.name} = {sympy.sstr(h)} does not satisfy {c.shown} (at random "
                             "points)", c.location)
        if _zero(oracle, sympy.diff(phi, q).xreplace({q: h}), c.location, c.shown):
            raise ModelError(f"{c.shown} is singular: its derivative in {q.name} vanishes on "
                             f"{q.name} = {sympy.sstr(h)}", c.location)
        solution = {d: e.xreplace({q: h}) for d, e in solution.items()}
        solution[q] = h
    return solution


def _chosen_branch(c: Constraint, phi: sympy.Expr, solution: Dict[sympy.Symbol, sympy.Expr]
                   ) -> Tuple[sympy.Symbol, sympy.Expr]:
    q, h = c.branch
    if q in solution:
        raise ModelError(f"solve: {q.name} is already a dependent coordinate (solved from an "
                         "earlier constraint)", c.location)
    if q not in phi.free_symbols:
        raise ModelError(f"solve: {c.shown} does not involve {q.name}", c.location)
    h = h.xreplace(solution)
    if q in h.free_symbols:
        raise ModelError(f"solve: the solution for {q.name} must not contain {q.name}", c.location)
    return q, h


def _unique_solution(c: Constraint, phi: sympy.Expr, candidates: Sequence[sympy.Symbol]
                     ) -> Tuple[sympy.Symbol, sympy.Expr]:
    counts: List[str] = []
    example = None
    for q in candidates:
        try:
            found = [s for s in sympy.solve(phi, q) if q not in s.free_symbols]
        except (NotImplementedError, ValueError, TypeError, sympy.PolynomialError):
            found = []
        if len(found) == 1:
            return q, found[0]
        counts.append(f"{q.name}: {len(found)} solutions")
        if found and example is None:
            example = (q, sorted(found, key=sympy.default_sort_key)[0])
    hint = ""
    if example is not None:
        hint = (f"; name the branch, e.g. {{constraint: \"{sympy.sstr(c.expression)}\", "
                f"solve: {{{example[0].name}: \"{sympy.sstr(example[1])}\"}}}}")
    raise ModelError(f"{c.shown} has no unique solution for a coordinate ({', '.join(counts)})"
                     + hint, c.location)


def restrict(constraints: Sequence[Constraint], coordinates: Sequence[sympy.Symbol],
             kinetic: sympy.Expr, potential: sympy.Expr, dissipation: sympy.Expr,
             forces: Sequence[sympy.Expr]) -> Restriction:
    """Step 1 of the module doc (Bloch 2003 §1.3): T, V, D on the manifold of the holonomic
    constraints, with q_d = h(q_ind) and q_d' = (dh/dq_ind) q_ind'; the forces by virtual work,
    Q_red = J^T Q with J = dq/dq_ind; the Pfaffian rows restricted, a(q(q_ind)) J."""
    solution = solve_holonomic(constraints, coordinates)
    independent = tuple(q for q in coordinates if q not in solution)
    if not independent:
        where = next(c.location for c in constraints if c.kind == HOLONOMIC)
        raise ModelError("the holonomic constraints leave no independent coordinate", where)
    jacobian = [[sympy.diff(solution[q], p) if q in solution else sympy.Integer(int(q == p))
                 for p in independent] for q in coordinates]
    subs: Dict[sympy.Symbol, sympy.Expr] = dict(solution)
    for i, q in enumerate(coordinates):
        if q in solution:
            subs[jet_symbol(q, 1)] = sum((jacobian[i][j] * jet_symbol(p, 1)
                                          for j, p in enumerate(independent)), sympy.Integer(0))

    def virtual_work(row: Sequence[sympy.Expr]) -> Tuple[sympy.Expr, ...]:
        """J^T row, in the independent coordinates."""
        return tuple(sympy.expand(sum((jacobian[i][j] * row[i].xreplace(subs)
                                       for i in range(len(coordinates))), sympy.Integer(0)))
                     for j in range(len(independent)))

    rows = tuple(virtual_work(c.row) for c in constraints if c.kind == PFAFFIAN)
    return Restriction(independent, solution, kinetic.xreplace(subs), potential.xreplace(subs),
                       dissipation.xreplace(subs), virtual_work(forces), rows)


def kernel_basis(rows: Sequence[Sequence[sympy.Expr]], coordinates: Sequence[sympy.Symbol],
                 location: Location) -> sympy.Matrix:
    """Step 2 of the module doc: an n x (n - k) basis S(q) of ker A(q) (Bloch 2003 §5.2).

    The k pivot columns are the generically independent columns of A taken from the last
    coordinate backwards (decided at random points), so the first coordinates stay free; each
    free column f gives the kernel vector with det(A_p) at f and -adj(A_p) A[:, f] at the
    pivots (Cramer's rule, division-free), divided by the gcd of its entries.  A S = 0 and
    rank S = n - k are checked at random points.
    """
    oracle = _oracle()
    a = sympy.Matrix(rows)
    k, n = a.shape
    rank = oracle.rank(a.tolist())
    if rank < k:
        raise ModelError(f"dependent constraints: the {k} Pfaffian constraints have rank {rank} "
                         "at random points (on the holonomic constraints)", location)
    if k == n:
        raise ModelError("the constraints leave no velocity free (as many independent "
                         "constraints as coordinates)", location)
    columns = [list(a[:, j]) for j in range(n)]
    pivots = sorted(oracle.independent_rows(columns, keep=list(range(n - 1, -1, -1))))
    pivot_block = a.extract(list(range(k)), pivots)
    det = sympy.expand(pivot_block.det(method="berkowitz"))
    adj = pivot_block.adjugate(method="berkowitz")
    vectors = []
    for f in (j for j in range(n) if j not in pivots):
        vector = [sympy.Integer(0)] * n
        vector[f] = det
        for i, p in zip(range(k), pivots):
            vector[p] = sympy.expand(-(adj[i, :] * a[:, f])[0, 0])
        vectors.append(_normalized(vector, f))
    basis = sympy.Matrix.hstack(*vectors)
    if not oracle.all_zero(list(a * basis)) or oracle.rank(basis.tolist()) != n - k:
        raise ArithmeticError("the kernel basis of the constraints failed its check at random points")
    return basis


def _normalized(vector: List[sympy.Expr], free: int) -> sympy.Matrix:
    """``vector`` divided by the gcd of its entries (cosmetic), its entry at ``free`` with a
    positive leading sign."""
    try:
        common = sympy.gcd_list([e for e in vector if e != 0])
    except (sympy.PolynomialError, sympy.polys.polyerrors.PolificationFailed, TypeError):
        common = sympy.Integer(1)
    if common != 0 and common != 1:
        vector = [sympy.expand(sympy.cancel(e / common)) for e in vector]
    if vector[free].could_extract_minus_sign():
        vector = [-e for e in vector]
    return sympy.Matrix(vector)
