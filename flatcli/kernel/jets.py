"""Jet coordinates, explicit systems and the total time derivative.

An :class:`ExplicitSystem` is x' = f(t, x, u).  Its jet space has coordinates
t, x and the input jets u, u', u'', ... (``jet_symbol``); the total derivative
is d/dt = ∂t + Σ f_i ∂x_i + Σ u^(k+1) ∂u^(k)  (DESIGN §1).

Implicit models F(q, q', ..., q^(r)) = 0 are turned into explicit systems by
:func:`implicit_to_explicit`: the jets of each variable below its highest order
become states (a variable that is never differentiated is an input itself),
the equations are solved (by linear algebra where they are
linear in the chosen highest derivatives, else by ``sympy.solve``) for as many
highest derivatives as there are equations, and the remaining highest
derivatives are the inputs.  The coefficient determinant is recorded in the
singular set.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from ..model import Model, jet_symbol, split_jet
from .generic import GenericOracle, factor_for_report

TIME = sympy.Symbol("t", real=True)

#: operations (a tree count, shared subexpressions counted at each use) of a solved right-hand side
#: beyond which it is handled only through its implicit equations (:class:`LinearImplicit`): no step
#: converts, differentiates or prints it as one expression (the steps that would are not run and say
#: so).  The models' own implicit forms have at most 1 686; the invariance benchmark's changes of
#: coordinates take the double pendulums' to 9 420-15 236 (benchmarks/results/invariance_implicit_derived.json)
SOLVED_FORM_BOUND = 5000


class ConversionError(Exception):
    """A model cannot be brought to the form a test needs (message says why)."""


class SolvedFormBound(Exception):
    """A step needs the solved right-hand side of an implicit model as one expression, and it is
    larger than :data:`SOLVED_FORM_BOUND` (the message names the bound)."""


def expression_size(exprs: Sequence[sympy.Expr]) -> int:
    """The largest tree size (operations, a shared subexpression counted at each use) of the
    expressions, counted over their DAG in linear time."""
    memo: Dict[sympy.Basic, int] = {}
    best = 0
    for e in exprs:
        stack = [(sympy.sympify(e), False)]
        while stack:
            x, done = stack.pop()
            if x in memo:
                continue
            if done:
                memo[x] = 1 + sum(memo[a] for a in x.args)
                continue
            stack.append((x, True))
            stack.extend((a, False) for a in x.args if a not in memo)
        best = max(best, memo[sympy.sympify(e)])
    return best


def solved_form_bound(system: "ExplicitSystem") -> Optional[str]:
    """The sentence naming :data:`SOLVED_FORM_BOUND` when the system's solved right-hand side (its
    :class:`LinearImplicit`) is larger, else None."""
    imp = system.implicit
    if imp is None or imp.size <= SOLVED_FORM_BOUND or not imp.describes(system):
        return None
    return (f"the solved right-hand side of the implicit equations has {imp.size} operations, over the bound of "
            f"{SOLVED_FORM_BOUND} (flatcli.kernel.jets.SOLVED_FORM_BOUND) for handling it as one expression")


@dataclass(frozen=True)
class LinearImplicit:
    """The solved highest derivatives h of an implicit model as the solution of A h + r = 0.

    ``matrix`` (A = ∂F/∂h) and ``rest`` (r = F at h = 0) are free of h; ``slots`` lists
    (state, j, expression): the state whose derivative is h_j, and the right-hand side the
    explicit system shows for it (the object itself, so that :meth:`describes` can tell a system
    whose right-hand side was replaced since)."""
    matrix: Tuple[Tuple[sympy.Expr, ...], ...]
    rest: Tuple[sympy.Expr, ...]
    slots: Tuple[Tuple[sympy.Symbol, int, sympy.Expr], ...]
    size: int = 0       # expression_size of the solved right-hand sides

    def describes(self, system: "ExplicitSystem") -> bool:
        """Whether the system's right-hand side at every slot is the solution recorded here."""
        rhs = dict(zip(system.states, system.f))
        return all(s in rhs and rhs[s] is e for s, _, e in self.slots)


@dataclass(frozen=True)
class ExplicitSystem:
    """x' = f(t, x, u) with named states and inputs.

    ``singular`` lists (as factored strings) the expressions assumed nonzero to
    obtain this form (e.g. the pivot used to solve an implicit equation).
    ``origin`` maps back to the model: "explicit" or "implicit".
    """
    states: Tuple[sympy.Symbol, ...]
    inputs: Tuple[sympy.Symbol, ...]
    f: Tuple[sympy.Expr, ...]
    singular: Tuple[str, ...] = ()
    origin: str = "explicit"
    implicit: Optional[LinearImplicit] = field(default=None, compare=False, repr=False)

    @property
    def n(self) -> int:
        """The number of states."""
        return len(self.states)

    @property
    def m(self) -> int:
        """The number of inputs."""
        return len(self.inputs)

    def rhs(self) -> Dict[sympy.Symbol, sympy.Expr]:
        """The right-hand side as {state: f_state}."""
        return dict(zip(self.states, self.f))

    def is_time_invariant(self) -> bool:
        """Whether no right-hand side depends explicitly on the time t."""
        return not any(TIME in e.free_symbols for e in self.f)

    def is_control_affine(self) -> bool:
        """Whether f is affine in the inputs (every second derivative in the inputs is zero)."""
        return all(sympy.diff(e, a, b) == 0 for e in self.f for a in self.inputs for b in self.inputs)

    def is_driftless(self) -> bool:
        """Whether f is control-affine with zero drift: f(x, 0) = 0."""
        zero = {u: 0 for u in self.inputs}
        return self.is_control_affine() and all(sympy.expand(e.xreplace(zero)) == 0 for e in self.f)


def input_jet(u: sympy.Symbol, k: int) -> sympy.Symbol:
    """k-th derivative of an input, as a jet coordinate (``u'``, ``u''``...)."""
    base, order = split_jet(u)
    return jet_symbol(sympy.Symbol(base, **u.assumptions0), order + k)


@dataclass
class TotalDerivative:
    """d/dt on the jet space of an explicit system (inputs prolonged on demand)."""
    system: ExplicitSystem
    _rhs: Dict[sympy.Symbol, sympy.Expr] = field(default_factory=dict)
    checkpoint: Optional[Callable[[], None]] = None     # a caller's safe point, between the partial derivatives
    partial: Callable[[sympy.Expr, sympy.Symbol], sympy.Expr] = sympy.diff    # ∂e/∂s (kernel/ore_diff.diff: the same)

    def __post_init__(self):
        self._rhs = self.system.rhs()
        self._input_bases = {split_jet(u)[0]: u for u in self.system.inputs}

    def __call__(self, expr: sympy.Expr) -> sympy.Expr:
        expr = sympy.sympify(expr)
        out = sympy.diff(expr, TIME) if TIME in expr.free_symbols else sympy.Integer(0)
        for s in sorted(expr.free_symbols, key=lambda s: s.name):
            if self.checkpoint is not None:
                self.checkpoint()
            if s in self._rhs:
                out += self.partial(expr, s) * self._rhs[s]
            else:
                d = self._derivative_of_input_jet(s)
                if d is not None:
                    out += self.partial(expr, s) * d
        return out

    def _derivative_of_input_jet(self, s: sympy.Symbol):
        for u in self.system.inputs:
            ub, uo = split_jet(u)
            sb, so = split_jet(s)
            if sb == ub and so >= uo:
                return input_jet(s, 1)
        return None

    def jet_coordinates(self, order: int) -> List[sympy.Symbol]:
        """t-free coordinates of the jet space up to input derivatives of ``order``."""
        coords = list(self.system.states)
        for k in range(order + 1):
            coords += [input_jet(u, k) for u in self.system.inputs]
        return coords


def model_to_explicit(model: Model, oracle: GenericOracle) -> ExplicitSystem:
    """The explicit system of a model (implicit models are converted)."""
    if model.is_explicit:
        return ExplicitSystem(tuple(model.states), tuple(model.inputs), tuple(model.equations))
    return implicit_to_explicit(model.variables, model.implicit, oracle)


def total_derivative(expr: sympy.Expr, variables: Sequence[sympy.Symbol], order: int) -> sympy.Expr:
    """D expr for an expression in the jets of ``variables`` up to ``order``: D = Σ_z Σ_l z^(l+1) ∂/∂z^(l)."""
    return sum((sympy.diff(expr, jet_symbol(z, l)) * jet_symbol(z, l + 1)
                for z in variables for l in range(order + 1) if expr.has(jet_symbol(z, l))), sympy.Integer(0))


def jet_orders(variables, equations) -> Dict[sympy.Symbol, int]:
    """The highest derivative order of each variable occurring in the equations (0 if none)."""
    names = {v.name: v for v in variables}
    order = {v: 0 for v in variables}
    for eq in equations:
        for s in eq.free_symbols:
            base, k = split_jet(s)
            if base in names and k > order[names[base]]:
                order[names[base]] = k
    return order


def implicit_to_explicit(variables: Sequence[sympy.Symbol], equations: Sequence[sympy.Expr],
                         oracle: GenericOracle) -> ExplicitSystem:
    """Solve F(q, ..., q^(r)) = 0 for some highest derivatives (DESIGN §1, conversions).

    Pivot choice: among the highest derivatives, prefer those that enter the
    equations linearly and whose coefficient is a nonzero constant, then the
    simplest coefficient; later-declared variables first on ties (so the
    choice is deterministic).  The choice must give a
    generically invertible Jacobian ∂F/∂(chosen).
    """
    order = jet_orders(variables, equations)
    k = len(equations)
    highest = [jet_symbol(v, order[v]) for v in variables if order[v] > 0]
    if len(highest) < k:
        raise ConversionError("fewer differentiated variables than equations: the system is not "
                              "solvable for its highest derivatives (index > 1 systems are not supported)")
    jac = [[sympy.diff(eq, h) for h in highest] for eq in equations]
    if oracle.rank(jac) < k:
        raise ConversionError("the equations cannot be solved for their highest derivatives "
                              "(∂F/∂q^(r) has rank < number of equations; index > 1 systems are not supported)")

    def score(j):
        col = [jac[i][j] for i in range(k)]
        linear = all(sympy.diff(c, highest[j]) == 0 for c in col)
        nz = [c for c in col if c != 0]
        const = all(c.is_number for c in nz)
        size = sum(sympy.count_ops(c) for c in nz)
        return (not linear, not const, size, -j)

    cols = sorted(range(len(highest)), key=score)

    def linear_in(chosen_cols):
        hs = [highest[c] for c in chosen_cols]
        return all(sympy.diff(jac[i][a], h) == 0 for i in range(k) for a in chosen_cols for h in hs)

    def pick(require_linear: bool) -> List[int]:
        chosen: List[int] = []
        for j in cols:
            trial = chosen + [j]
            if require_linear and not linear_in(trial):
                continue
            sub = [[jac[i][c] for c in trial] for i in range(k)]
            if oracle.rank(sub) == len(trial):
                chosen = trial
            if len(chosen) == k:
                break
        return chosen

    chosen = pick(True)
    linear = len(chosen) == k
    if not linear:
        chosen = pick(False)
    solved = [highest[j] for j in chosen]
    singular: List[str] = []
    A = sympy.Matrix([[jac[i][j] for j in chosen] for i in range(k)])
    singular.append(factor_for_report(A.det(method="berkowitz")))
    if linear:
        rest = sympy.Matrix([eq.xreplace({h: 0 for h in solved}) for eq in equations])
        sol_vec = A.LUsolve(-rest)
        # over the bound the solved form is only shown by name (SOLVED_FORM_BOUND): not brought together
        large = expression_size(list(sol_vec)) > SOLVED_FORM_BOUND
        sol = {h: sol_vec[i] if large else sympy.together(sol_vec[i]) for i, h in enumerate(solved)}
        system = _first_order(variables, order, sol, singular)
        return _with_linear_implicit(system, A, rest, solved)
    sol = _triangular_solve(list(equations), solved, oracle)
    return _first_order(variables, order, sol, singular)


def _with_linear_implicit(system: ExplicitSystem, A: sympy.Matrix, rest: sympy.Matrix,
                          solved: Sequence[sympy.Symbol]) -> ExplicitSystem:
    """``system`` with its :class:`LinearImplicit` (A h + r = 0 for the solved derivatives h)."""
    where = {h: j for j, h in enumerate(solved)}
    slots = []
    for s, e in zip(system.states, system.f):
        base, k = split_jet(s)
        h = jet_symbol(sympy.Symbol(base, **s.assumptions0), k + 1)
        if h in where:
            slots.append((s, where[h], e))
    implicit = LinearImplicit(tuple(tuple(A.row(i)) for i in range(A.rows)), tuple(rest), tuple(slots),
                              expression_size([e for _, _, e in slots]))
    return ExplicitSystem(system.states, system.inputs, system.f, system.singular, system.origin, implicit)


def _triangular_solve(equations: List[sympy.Expr], unknowns: List[sympy.Symbol],
                      oracle: GenericOracle) -> Dict[sympy.Symbol, sympy.Expr]:
    """The unique solution of F = 0 for ``unknowns`` by exact back-substitution: repeatedly an
    equation in which one remaining unknown h enters linearly, with a coefficient free of the
    other remaining unknowns and generically nonzero (decided at the oracle's points), gives
    h = -F|_{h=0} / (∂F/∂h).  When no equation is linear in a remaining unknown, the solution has
    branches (a root of a nonlinear equation) or needs elimination: ConversionError, at once —
    ``sympy.solve`` on such systems (a change of coordinates makes mechanical equations quadratic
    in every velocity) ran without bound."""
    eqs, left, sol = list(equations), list(unknowns), {}
    while left:
        step = next(((i, h, coef) for i, eq in enumerate(eqs) for h in left
                     for coef in [_linear_pivot(eq, h, left, oracle)] if coef is not None), None)
        if step is None:
            raise ConversionError(f"the equations are nonlinear in every remaining highest derivative "
                                  f"({', '.join(map(str, left))}): no branch-free explicit form was found; "
                                  f"write the model in explicit form")
        i, h, coef = step
        eq = eqs.pop(i)
        value = sympy.together(-eq.xreplace({h: 0}) / coef)
        left.remove(h)
        sol = {k: v.xreplace({h: value}) for k, v in sol.items()}
        sol[h] = value
        eqs = [e.xreplace({h: value}) for e in eqs]
    return sol


def _linear_pivot(eq: sympy.Expr, h: sympy.Symbol, left: Sequence[sympy.Symbol], oracle: GenericOracle):
    """∂eq/∂h when eq is affine in h with a coefficient free of the other unknowns ``left`` and not
    identically zero, else None."""
    coef = sympy.diff(eq, h)
    if coef.has(*left) or oracle.all_zero([coef]):
        return None
    return coef


def _first_order(variables: Sequence[sympy.Symbol], order: Dict, sol: Dict, singular: List[str]) -> ExplicitSystem:
    """The first-order system of the jets q, ..., q^(r-1) of each variable, with the solved highest
    derivatives ``sol``; a highest derivative not solved for is an input."""
    states: List[sympy.Symbol] = []
    f: List[sympy.Expr] = []
    inputs: List[sympy.Symbol] = []
    for v in variables:
        r = order[v]
        for j in range(r):
            states.append(jet_symbol(v, j))
            nxt = jet_symbol(v, j + 1)
            f.append(sol.get(nxt, nxt))
        # a variable that appears undifferentiated only is free: an input of order 0
        top = jet_symbol(v, r)
        if top not in sol:
            inputs.append(top)
    # a state equation may still contain another solved derivative: substitute
    f = [sympy.sympify(e).xreplace(sol) for e in f]
    return ExplicitSystem(tuple(states), tuple(inputs), tuple(f), tuple(singular), origin="implicit")
