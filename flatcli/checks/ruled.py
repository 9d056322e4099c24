"""Ruled-manifold test: the necessary flatness condition of Rouchon (1992) §3.

**Theorem 5** (Rouchon 1992; Sluis 1993).  If the first-order system
F(x, x') = 0 (n variables, n - m equations, ∂F/∂x' of generic rank n - m) is
flat, then through a generic point (x, p) of {F = 0} passes a line
{(x, p + λa), λ ∈ R} with a ≠ 0 contained in {F = 0}.  Expanding
F(x, p + λa) in λ (Rouchon's eq. (20), Lévine 2011 eq. (57)) gives homogeneous
polynomial equations in a; if they have no common nonzero root at a generic
point, the system is **not flat**.

**Theorem 6** (order r > 1).  If F(x, x', ..., x^(r)) = 0 (∂F/∂x^(r) of
generic rank n - m) is flat, then at a generic point (x, p_1, ..., p_r) there
are a ≠ 0 and polynomial corrections with, for all λ_1..λ_r,

    F(x, p_1 + λ_1 a, p_2 + λ_2 a + Q_1(λ_1), ...,
      p_r + λ_r a + Q_{r-1}(λ_1, ..., λ_{r-1})) = 0,

where the correction of the i-th derivative, Q_{i-1}, has degree ≤ i + 1 - k in
λ_k (proof of Thm 6: x^(i) is linear in y^(α+i) with coefficient A_{y^(α)} and
polynomial of degree ≤ i + 1 - k in y^(α+k)).  The statement of Thm 6 indexes the
correction of p_{i+1} as Q_i with the bound i + 1 - k, one less than the proof gives; the
§3.4 example (λb + λ²c in x'', degree 2 in λ_1) needs the proof's bound, which is used here
(more unknowns: weaker, hence sound).  The coefficients of Q are
further unknowns; (a, Q) ↦ (ta, Q(t·)) keeps solutions, so a may be
normalised.

Decision procedure (DESIGN §2.3).  At seeded random exact points of the
manifold (explicit models: random (x, u), p = f(x, u); implicit models: random
values for all jets except n - m in which F is affine, those solved for
exactly; cos/sin of a coordinate at an independent rational point of the unit
circle, see :mod:`flatcli.kernel.generic`), the identity in λ becomes a
polynomial system over Q.  A nonzero a exists iff for some k the system with
a_1 = … = a_{k-1} = 0, a_k = 1 has a solution: a reduced Gröbner basis {1}
means no complex (so no real) solution; a finite solution set is also
discarded when a univariate eliminant has no real root (the lines are real).
No direction ⇒ ``not_flat``; this is claimed only when at least 3 independent
regular points agree.  Otherwise the directions are reported per point (Gröbner
bases) and, where the λ-conditions can be solved in closed form, as a(x, x')
checked exactly at those points (display only, :func:`_symbolic_directions`).  Points
where a denominator vanishes or ∂F/∂x^(r) drops rank are skipped and counted.

Explicit models: control-affine f is trivially ruled (x' ∈ f0(x) + im G(x),
a = G v).  Otherwise the inputs are eliminated (:mod:`flatcli.kernel.eliminate`)
and Theorem 5 is applied to F exactly (F rational in x' after clearing
denominators: the λ-expansion is a finite polynomial).  If elimination fails,
the parametric form is used: a line through f(x, u0) in the image of
u ↦ f(x, u) needs a curve u(λ) = u0 + λc + λ²u_2 + … with
f(x, u(λ)) = p + λ f_u c; the Taylor conditions up to order N
(``CheckOptions.ruled_max_order``) are necessary, so "no nonzero c" still
proves ``not_flat``, while a solution only means "ruled up to order N".
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..kernel.eliminate import (EliminationError, eliminate_inputs, is_control_affine, polynomialize,
                                solve_linearly, velocity)
from ..kernel.generic import (GenericOracle, GenericPoint, NotExact, PointMatrix, SingularPoint,
                              evaluate_exact, factor_for_report, rank_at, row_echelon)
from ..kernel.jets import ExplicitSystem
from ..model import Model, jet_symbol, split_jet
from ..result import CheckResult, canonical, singular_set
from .options import CheckOptions

TEST = "ruled"
THEOREM_5 = "ruled-manifold criterion (Rouchon 1992 Thm 5 / Sluis 1993)"
THEOREM_6 = "higher-order ruled-manifold criterion (Rouchon 1992 Thm 6)"
MIN_POINTS = 3           # a verdict from random points is confirmed on at least this many
MAX_TRIES = 40           # point indices tried before giving up on regular points
MAX_SYMBOLIC_KERNEL = 8  # largest n for which ruling directions are also given symbolically

class _Skip(Exception):
    """This point is not usable (singular); the message says why."""


class _Unsupported(Exception):
    """The exact procedure does not apply to this model (message says why)."""


# ----------------------------------------------------------------------------
# entry point


def check(model: Model, options: CheckOptions) -> CheckResult:
    """Theorem 5 (first order) or Theorem 6 (order r > 1) of Rouchon (1992) on ``model``.

    ``not_flat`` only when no real ruling direction exists at every one of at
    least 3 regular random exact points; otherwise ``inconclusive`` (with the
    directions found) or ``not_applicable`` (hypotheses of the theorems fail).
    """
    oracle = options.oracle()
    try:
        if model.is_explicit:
            return check_explicit(model, options, oracle)
        return _check_implicit(model, options, oracle)
    except SingularPoint as exc:
        return CheckResult(TEST, "inconclusive", THEOREM_5, reason=f"no regular point found: {exc}",
                           assumptions=_assumptions(options, model))


def _assumptions(options: CheckOptions, model: Model, singular: Sequence[str] = (), extra: Optional[dict] = None):
    out = {
        "genericity": {"seed": options.seed, "points_required": max(MIN_POINTS, options.points),
                       "rule": "verdict confirmed at every regular random exact point; a direction set is "
                               "discarded only when it has no complex point or provably no real point "
                               "(finite sets: Sturm count of univariate eliminants)"},
        "singular_set": singular_set(list(singular)),
        "symbolic_parameters": sorted(s.name for s in model.symbolic_parameters()),
    }
    if extra:
        out.update(extra)
    return out


# ----------------------------------------------------------------------------
# explicit models


def check_explicit(model: Model, options: CheckOptions, oracle: Optional[GenericOracle] = None,
                   elimination: Sequence[str] = ("solve", "groebner")) -> CheckResult:
    """Theorem 5 on x' = f(x, u).  ``elimination`` lists the elimination methods to try before
    falling back to the parametric form (``()``: parametric form directly)."""
    oracle = oracle or options.oracle()
    system = ExplicitSystem(tuple(model.states), tuple(model.inputs), tuple(model.equations))
    n, m = system.n, system.m
    if m == 0 or m > n:
        return CheckResult(TEST, "not_applicable", THEOREM_5,
                           reason=f"{m} inputs for {n} states: Theorem 5 needs 0 < m <= n",
                           assumptions=_assumptions(options, model))
    fu = [[sympy.diff(e, u) for u in system.inputs] for e in system.f]
    if oracle.rank(fu) < m:
        return CheckResult(TEST, "not_applicable", THEOREM_5,
                           reason="∂f/∂u has generic rank < m (redundant inputs): the hypothesis of "
                                  "Theorem 5 fails", assumptions=_assumptions(options, model))
    if is_control_affine(system, oracle):
        zero = {u: 0 for u in system.inputs}
        cols = [[canonical(fu[i][j].xreplace(zero)) for i in range(n)] for j in range(m)]
        return CheckResult(
            TEST, "inconclusive", THEOREM_5,
            reason="f is affine in the inputs: every line x' = f(x, u) + λ·∂f/∂u·v lies in the image, "
                   "the ruled-manifold condition holds (Rouchon 1992 §3.2)",
            evidence={"form": "explicit, control-affine", "states": [s.name for s in system.states],
                      "ruling_directions": cols,
                      "ruling_directions_meaning": "columns of ∂f/∂u (components in the order of the states)"},
            assumptions=_assumptions(options, model))
    if m == n:
        return CheckResult(TEST, "inconclusive", THEOREM_5,
                           reason="as many inputs as states: no equation remains, every direction is a ruling",
                           evidence={"form": "explicit, fully actuated"}, assumptions=_assumptions(options, model))
    elim = None
    why = "no elimination method requested"
    if elimination:
        try:
            elim = eliminate_inputs(system, oracle, methods=tuple(elimination))
        except EliminationError as exc:
            why = str(exc)
    if elim is not None:
        problem = _ImplicitProblem(tuple(system.states), tuple(elim.equations), 1, {s: 1 for s in system.states})
        extra = {"form": f"explicit, inputs eliminated ({elim.method})",
                 "eliminated_from_rows": [system.states[i].name for i in elim.input_rows]}
        try:
            return _decide(model, options, oracle, problem,
                           lambda: _ExplicitSampler(system, oracle.seed, elim.pivots), extra, list(elim.singular))
        except _Unsupported as exc:
            why = f"inputs eliminated ({elim.method}) but {exc}"
    sampler = _ExplicitSampler(system, oracle.seed)
    outcome = _run_parametric(system, sampler, options)
    extra = {"form": "explicit, parametric (inputs not eliminated)", "elimination_failure": why}
    return _result(model, options, outcome, None, extra, [])


# ----------------------------------------------------------------------------
# implicit models


def _orders(variables, equations) -> Dict[sympy.Symbol, int]:
    names = {v.name: v for v in variables}
    order = {v: 0 for v in variables}
    for eq in equations:
        for s in eq.free_symbols:
            base, k = split_jet(s)
            if base in names and k > order[names[base]]:
                order[names[base]] = k
    return order


def _check_implicit(model: Model, options: CheckOptions, oracle: GenericOracle) -> CheckResult:
    variables = tuple(model.variables)
    eqs = tuple(sympy.sympify(e) for e in model.implicit)
    n, k = len(variables), len(eqs)
    theorem = THEOREM_5
    if k == 0 or k >= n:
        return CheckResult(TEST, "not_applicable", theorem,
                           reason=f"{k} equations in {n} variables: the criterion needs 0 < n - m < n",
                           assumptions=_assumptions(options, model))
    order = _orders(variables, eqs)
    r = max(order.values())
    if r == 0:
        return CheckResult(TEST, "not_applicable", theorem, reason="no derivative in the equations",
                           assumptions=_assumptions(options, model))
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    top = [jet_symbol(v, r) for v in variables]
    jac = [[sympy.diff(e, p) for p in top] for e in eqs]
    if oracle.rank(jac) < k:
        main = CheckResult(TEST, "not_applicable", theorem,
                           reason=f"∂F/∂x^({r}) has generic rank < {k} (number of equations): the hypothesis "
                                  f"of Theorem {5 if r == 1 else 6} fails (index > 1 or mixed orders)",
                           assumptions=_assumptions(options, model))
    else:
        problem = _ImplicitProblem(variables, eqs, r, order)
        try:
            main = _decide(model, options, oracle, problem, lambda: _ImplicitSampler(problem, oracle),
                           {"form": "implicit"}, [])
        except _Unsupported as exc:
            main = CheckResult(TEST, "inconclusive", theorem, reason=f"the exact procedure does not apply: {exc}",
                               evidence={"form": "implicit", "order": r}, assumptions=_assumptions(options, model))
    if r == 1 or main.verdict == "not_flat":
        return main
    # Theorem 5 on the first-order form can be stronger than Theorem 6 on the order-r form when the
    # variables have different orders relative to a flat output (e.g. x1'' = (x2')**2).
    first = _first_order_form(variables, eqs, order)
    fvars, feqs, names = first
    fproblem = _ImplicitProblem(fvars, feqs, 1, _orders(fvars, feqs))
    ftop = fproblem.jets(1)
    if oracle.rank([[sympy.diff(e, p) for p in ftop] for e in feqs]) < len(feqs):
        main.evidence["first_order_form"] = "not applicable: ∂F/∂x' of the first-order form has deficient rank"
        return main
    try:
        res5 = _decide(model, options, oracle, fproblem, lambda: _ImplicitSampler(fproblem, oracle),
                       {"form": "implicit, first-order form", "first_order_variables": names}, [])
    except _Unsupported as exc:
        main.evidence["first_order_form"] = f"Theorem 5 not applied: {exc}"
        return main
    if res5.verdict == "not_flat" or (main.verdict == "not_applicable" and res5.verdict != "not_applicable"):
        res5.evidence["theorem_6_on_order_%d_form" % r] = {"verdict": main.verdict, "reason": main.reason}
        res5.evidence["decided_by"] = "Theorem 5 (order 1) on the first-order form"
        return res5
    main.evidence["first_order_form"] = {"verdict": res5.verdict, "reason": res5.reason,
                                         "variables": names}
    return main


def _first_order_form(variables, eqs, order):
    """Velocity variables for the jets below each variable's own order: F(x, ..., x^(r)) = 0 becomes
    z_{v,j}' = z_{v,j+1}, F(z, z') = 0 (DESIGN §1, conversions).  Returns (variables, equations,
    {new variable: jet it stands for})."""
    taken = {v.name for v in variables} | {s.name for e in eqs for s in e.free_symbols}
    newvars = list(variables)
    rep = {}
    extra_eqs = []
    names = {}
    for v in variables:
        prev = v
        for j in range(1, order[v]):
            name = f"{v.name}_d{j}"
            while name in taken:
                name += "_"
            taken.add(name)
            z = sympy.Symbol(name, **v.assumptions0)
            newvars.append(z)
            names[name] = jet_symbol(v, j).name
            rep[jet_symbol(v, j)] = z
            extra_eqs.append(jet_symbol(prev, 1) - z)
            prev = z
        if order[v] >= 2:
            rep[jet_symbol(v, order[v])] = jet_symbol(prev, 1)
    feqs = tuple(extra_eqs) + tuple(e.xreplace(rep) for e in eqs)
    return tuple(newvars), feqs, dict(sorted(names.items()))


def _decide(model: Model, options: CheckOptions, oracle: GenericOracle, problem: "_ImplicitProblem",
            make_sampler, extra: dict, singular: List[str]) -> CheckResult:
    """Theorem 5 (r = 1) or 6 (r > 1) on F = ``problem.equations``; raises _Unsupported."""
    r = problem.r
    eqs = problem.equations
    n, k = len(problem.variables), len(eqs)
    top = problem.jets(r)
    jac = [[sympy.diff(e, p) for p in top] for e in eqs]
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    second = [sympy.diff(e, a, b) for e in eqs for i, a in enumerate(top) for b in top[i:]]
    affine_top = oracle.all_zero(second)
    if r == 1 and affine_top:
        ev = dict(extra)
        ev.update({"form": extra["form"] + ", affine in the derivatives", "order": 1,
                   "decided_by": "Theorem 5 (order 1)",
                   "equations": [canonical(e) for e in eqs],
                   "variables": [v.name for v in problem.variables],
                   "why": "F(x, p + λa) = F(x, p) + λ·∂F/∂x'·a: every a in the kernel of ∂F/∂x' "
                          f"(dimension {n - k} > 0) is a ruling direction"})
        kern = _symbolic_kernel(jac, oracle)
        if kern is not None:
            ev["ruling_directions"] = kern
            ev["ruling_directions_meaning"] = "basis of ker ∂F/∂x' (components in the order of the variables)"
        return CheckResult(TEST, "inconclusive", theorem,
                           reason="F is affine in the derivatives: the kernel of ∂F/∂x' gives ruling lines",
                           evidence=ev, assumptions=_assumptions(options, model, singular))
    sampler = make_sampler()
    outcome = _run_points(problem, sampler, options)
    extra = dict(extra)
    symbolic = _symbolic_directions(problem, outcome, sampler, oracle)
    if symbolic is not None:
        extra["ruling_directions"] = symbolic["directions"]
        extra["ruling_directions_meaning"] = (
            f"a(x, x') with {symbolic['normalization']}, solved symbolically from the λ-conditions "
            "(display only; checked exactly at every random point; components in the order of the variables)")
    if getattr(sampler, "solved", None):
        extra["solved_coordinates"] = [s.name for s in sampler.solved]
    if r > 1:
        extra["first_order_form"] = (
            "Theorem 5 on the first-order form (jets below order r as new variables) holds trivially: that "
            "form is affine in its derivatives" if affine_top else
            "examined only if Theorem 6 does not decide")
    return _result(model, options, outcome, problem, extra, singular)


def _symbolic_kernel(jac, oracle: GenericOracle) -> Optional[List[List[str]]]:
    """A basis of ker J (J = ∂F/∂x'), built symbolically for display (pivots chosen generically)."""
    k, n = len(jac), len(jac[0])
    if n > MAX_SYMBOLIC_KERNEL:
        return None
    cols = oracle.independent_rows([[jac[i][j] for i in range(k)] for j in range(n)])
    if len(cols) != k:
        return None
    J = sympy.Matrix(jac)
    JP = J[:, cols]
    out = []
    for j in range(n):
        if j in cols:
            continue
        sol = JP.LUsolve(-J[:, j])
        v = [sympy.Integer(0)] * n
        v[j] = sympy.Integer(1)
        for i, c in enumerate(cols):
            v[c] = sympy.together(sol[i])
        out.append([canonical(x) for x in v])
    return out


def _symbolic_directions(problem: "_ImplicitProblem", outcome: "_Outcome", sampler,
                         oracle: GenericOracle) -> Optional[dict]:
    """Ruling directions a(x, x') in closed form, for display (DESIGN §2.3: "report the ruling
    direction(s)"), or None.

    Only for r = 1, F rational in x', a ruling at every point with the same normalization
    a_1 = … = a_{k-1} = 0, a_k = 1 (Rouchon 1992 eq. (20): every λ-coefficient of the numerator of
    F(x, p + λa) vanishes).  The coefficients are solved one linear unknown at a time
    (:func:`flatcli.kernel.eliminate.solve_linearly`), a small quadratic remainder by
    ``sympy.solve``; unknowns left free are set to 0.  A solution is kept only if every
    λ-coefficient vanishes exactly at every random point of the manifold used for the verdict:
    nothing here decides anything.
    """
    pts = outcome.points
    if problem.r != 1 or not pts or any(p.direction is None or p.truncated for p in pts):
        return None
    norm = pts[0].direction["normalization"]
    if len(problem.variables) > MAX_SYMBOLIC_KERNEL or any(p.direction["normalization"] != norm for p in pts):
        return None
    vel = problem.jets(1)
    a = [_dir(v) for v in problem.variables]
    lam = _lam(1)
    line = {p: p + lam * av for p, av in zip(vel, a)}
    coeffs: List[sympy.Expr] = []
    for e in problem.equations:
        if not _is_rational_in(e, set(vel)):
            return None
        num = sympy.together(e).as_numer_denom()[0]
        P = sympy.Poly(sympy.expand(num.xreplace(line)), lam)
        coeffs.extend(c for (k,), c in P.terms() if k >= 1)
    cases = dict(part.split(" = ") for part in norm.split(", "))
    fixed = {av: sympy.Integer(int(cases[av.name])) for av in a if av.name in cases}
    unknowns = [av for av in a if av not in fixed]
    eqs = [q for q in (sympy.expand(c.xreplace(fixed)) for c in coeffs) if q != 0]
    sol, rest, left = solve_linearly(eqs, unknowns, oracle)
    branches: List[dict] = [{}]
    rest = [q for q in rest if q.free_symbols & set(left)]
    if rest:
        # a small quadratic remainder (e.g. a_2**2 = 1): sympy.solve, each branch checked below
        if len(left) > 2 or any(sympy.Poly(q, *left).total_degree() > 2 for q in rest):
            return None
        try:
            branches = sympy.solve(rest, left, dict=True)
        except (NotImplementedError, ValueError, TypeError):
            return None
    found = []
    for br in branches:
        full = dict(fixed)
        for av in unknowns:
            val = br.get(av, sympy.Integer(0)) if av in left else sol[av].xreplace(br)
            full[av] = sympy.sympify(val).xreplace({x: 0 for x in left if x not in br})
        direction = [full[av] for av in a]
        if _checked_at_points(coeffs, full, pts, sampler):
            found.append([canonical(_display_form(x)) for x in direction])
    if not found:
        return None
    return {"normalization": norm, "directions": sorted(found)}


def _display_form(expr: sympy.Expr) -> sympy.Expr:
    """``expr`` for display: trigonometric functions of symbols as (c, s), numerator and
    denominator reduced modulo c² + s² - 1 (exact on the real circle), cancelled, written back.
    Anything else (other transcendental functions) is returned unchanged."""
    try:
        (poly,), trig = polynomialize([expr])
    except EliminationError:
        return expr
    poly = sympy.cancel(poly)
    if not trig:
        return sympy.factor(poly)
    circle = []
    gens = []
    back = {}
    for q, (c, s) in sorted(trig.items(), key=lambda kv: kv[0].name):
        circle.append(s ** 2 + c ** 2 - 1)
        gens += [s, c]
        back.update({c: sympy.cos(q), s: sympy.sin(q)})
    gens += sorted(poly.free_symbols - set(gens), key=lambda g: g.name)
    num, den = sympy.fraction(poly)
    num = sympy.reduced(sympy.expand(num), circle, *gens, order="lex")[1]
    den = sympy.reduced(sympy.expand(den), circle, *gens, order="lex")[1]
    return sympy.factor(sympy.cancel(num / den)).xreplace(back)


def _checked_at_points(coeffs, full, pts, sampler) -> bool:
    """Every λ-coefficient vanishes and the direction is finite, exactly, at the verdict's points."""
    try:
        for p in pts:
            gp = sampler(p.index)
            memo: dict = {}
            vals = {}
            for av, x in full.items():
                v = evaluate_exact(x, gp, memo)
                vals[av] = sympy.Rational(v.numerator, v.denominator)
            if any(evaluate_exact(c.xreplace(vals), gp, memo) != 0 for c in coeffs):
                return False
    except (NotExact, SingularPoint, ZeroDivisionError, _Skip):
        return False
    return True


# ----------------------------------------------------------------------------
# points of the manifold


def _partial(expr: sympy.Expr, point: GenericPoint, keep: frozenset, memo: dict) -> sympy.Expr:
    """``expr`` with every subexpression free of ``keep`` replaced by its exact value at ``point``."""
    if not (expr.free_symbols & keep):
        v = evaluate_exact(expr, point, memo)
        return sympy.Rational(v.numerator, v.denominator)
    if expr.is_Symbol:
        return expr
    return expr.func(*[_partial(a, point, keep, memo) for a in expr.args])


@dataclass
class _ImplicitProblem:
    variables: Tuple[sympy.Symbol, ...]
    equations: Tuple[sympy.Expr, ...]
    r: int
    order: Dict[sympy.Symbol, int]

    def jets(self, i: int) -> List[sympy.Symbol]:
        return [jet_symbol(v, i) for v in self.variables]

    @property
    def perturbed(self) -> frozenset:
        return frozenset(j for i in range(1, self.r + 1) for j in self.jets(i))


class _ExplicitSampler:
    """Random (x, u); the velocities are forced to p = f(x, u) (exactly).  A point where a pivot
    of the elimination (``pivots``, expressions in x and u) vanishes is skipped."""

    def __init__(self, system: ExplicitSystem, seed: int, pivots: Sequence[sympy.Expr] = ()):
        self.system = system
        self.seed = seed
        self.pivots = tuple(pivots)
        self.forced = frozenset(velocity(x) for x in system.states)

    def __call__(self, index: int) -> GenericPoint:
        gp = GenericPoint(self.seed, index)
        memo: dict = {}
        for piv in self.pivots:
            if evaluate_exact(piv, gp, memo) == 0:
                raise _Skip(f"the elimination pivot {factor_for_report(piv)} vanishes here")
        vals = [evaluate_exact(e, gp, memo) for e in self.system.f]
        for x, v in zip(self.system.states, vals):
            gp._values[velocity(x).name] = v
        return gp


class _ImplicitSampler:
    """Random values for all jets except n - m of them, in which F is affine; those are solved for.

    The solved coordinates S are chosen once (generically, by the oracle):
    highest derivatives first, F jointly affine in S, ∂F/∂S of full rank.
    """

    def __init__(self, problem: _ImplicitProblem, oracle: GenericOracle):
        self.problem = problem
        self.seed = oracle.seed
        eqs = problem.equations
        k = len(eqs)
        present = set().union(*(e.free_symbols for e in eqs))
        cands = [j for i in range(problem.r, -1, -1) for j in problem.jets(i) if j in present]
        chosen: List[sympy.Symbol] = []
        for s in cands:
            trial = chosen + [s]
            second = [sympy.diff(e, s, t) for e in eqs for t in trial]
            if not oracle.all_zero(second):
                continue
            if oracle.rank([[sympy.diff(e, t) for t in trial] for e in eqs]) < len(trial):
                continue
            chosen = trial
            if len(chosen) == k:
                break
        if len(chosen) < k:
            raise _Unsupported("no set of coordinates in which F is affine with an invertible Jacobian: "
                               "cannot produce exact points of the manifold")
        self.solved = tuple(chosen)
        self.forced = frozenset(chosen)
        zero = {s: 0 for s in chosen}
        self.A = [[sympy.diff(e, s).xreplace(zero) for s in chosen] for e in eqs]
        self.b = [e.xreplace(zero) for e in eqs]

    def __call__(self, index: int) -> GenericPoint:
        gp = GenericPoint(self.seed, index)
        memo: dict = {}
        A = PointMatrix([[evaluate_exact(x, gp, memo) for x in row] for row in self.A], True)
        b = [evaluate_exact(x, gp, memo) for x in self.b]
        k = len(b)
        aug = PointMatrix([A.rows[i] + [-b[i]] for i in range(k)], True)
        rows, pivots = row_echelon(aug)
        if pivots != list(range(k)):
            raise _Skip("the equations cannot be solved for " + ", ".join(s.name for s in self.solved))
        for i, s in enumerate(self.solved):
            gp._values[s.name] = rows[i][k]
        return gp


# ----------------------------------------------------------------------------
# the line identity at one point


def _lam(i: int) -> sympy.Symbol:
    return sympy.Symbol(f"lambda_{i}")


def _dir(v: sympy.Symbol) -> sympy.Symbol:
    return sympy.Symbol(f"a_{v.name}")


def _correction_monomials(i: int) -> List[Tuple[int, ...]]:
    """Exponents (e_1..e_{i-1}) of the correction of the i-th derivative: e_k <= i + 1 - k, not all 0."""
    ranges = [range(0, i + 2 - k) for k in range(1, i)]
    return [e for e in itertools.product(*ranges) if any(e)]


def _monomial_str(e: Sequence[int], prefix: str = "lambda_") -> str:
    parts = []
    for k, d in enumerate(e, start=1):
        if d == 1:
            parts.append(f"{prefix}{k}")
        elif d > 1:
            parts.append(f"{prefix}{k}**{d}")
    return "*".join(parts) if parts else "1"


@dataclass
class _PointResult:
    index: int
    coordinates: Dict[str, str]
    circle: Dict[str, List[str]]
    conditions: List[str]
    truncated: bool
    direction: Optional[dict]


def _point_record(gp: GenericPoint) -> Tuple[Dict[str, str], Dict[str, List[str]]]:
    coords = {k: str(v) for k, v in sorted(gp._values.items())}
    circ = {k: [str(c), str(s)] for k, (c, s) in sorted(gp._circle.items())}
    return coords, circ


def _line_conditions(problem: _ImplicitProblem, gp: GenericPoint, forced: frozenset, max_order: int):
    """Polynomial conditions (over Q) on the unknowns (a, Q) at the point ``gp``.

    Returns (conditions, a-symbols, other unknowns, truncated).
    """
    r = problem.r
    keep = problem.perturbed
    memo: dict = {}
    parts = []
    for e in problem.equations:
        parts.append(_partial(e, gp, keep, memo))
    p0 = {s: gp.value(s) for s in keep}
    p0r = {s: sympy.Rational(v.numerator, v.denominator) for s, v in p0.items()}
    # the point lies on the manifold (exactly)
    for e in parts:
        if not _is_rational_in(e, keep):
            continue
        v = sympy.together(e.xreplace(p0r))
        if v != 0:
            raise _Unsupported(f"a sampled point is not on {{F = 0}} (F = {canonical(v)} there): the "
                               "equations do not vanish identically on the sampled set")
    # regularity: rank of ∂F/∂x^(r) at the point
    top = problem.jets(r)
    J = []
    for e in parts:
        row = []
        for s in top:
            d = sympy.diff(e, s)
            row.append(_value_at(d, gp, p0r, keep))
        J.append(row)
    if rank_at(PointMatrix(J, True)) < len(parts):
        raise _Skip(f"∂F/∂x^({r}) drops rank here")
    a = [_dir(v) for v in problem.variables]
    lams = [_lam(i) for i in range(1, r + 1)]
    extra: List[sympy.Symbol] = []
    subs = {}
    for i in range(1, r + 1):
        monos = _correction_monomials(i)
        for v, av in zip(problem.variables, a):
            s = jet_symbol(v, i)
            val = p0r[s] + lams[i - 1] * av
            for e in monos:
                q = sympy.Symbol(f"Q{i - 1}_{v.name}[{_monomial_str(e)}]")
                extra.append(q)
                val += q * sympy.Mul(*[lams[k] ** d for k, d in enumerate(e)])
            subs[s] = val
    conds: List[sympy.Poly] = []
    truncated = False
    gens = lams + a + extra
    for e in parts:
        if _is_rational_in(e, keep):
            num, den = sympy.together(e).as_numer_denom()
            if den.free_symbols & keep and sympy.together(den.xreplace(p0r)) == 0:
                raise _Skip("a denominator of F vanishes here")
            P = sympy.Poly(num.xreplace(subs), *gens, domain="QQ")
            conds.extend(_split_by_lambda(P, len(lams), a + extra))
        else:
            if r > 1:
                raise _Unsupported("F is not rational in the derivatives (Theorem 6 needs an exact expansion)")
            inside = set()
            for f in e.atoms(sympy.Function):
                inside |= f.free_symbols
            if inside & forced:
                raise _Unsupported("F is not rational in derivatives that are solved for at the sample points")
            conds.extend(_taylor_conditions(e, gp, keep, problem.jets(1), a, max_order))
            truncated = True
    return conds, a, extra, truncated


def _is_rational_in(e: sympy.Expr, syms) -> bool:
    return bool(e.is_rational_function(*sorted(syms & e.free_symbols, key=lambda s: s.name)))


def _value_at(expr: sympy.Expr, gp: GenericPoint, p0r, keep) -> Fraction:
    if _is_rational_in(expr, keep):
        v = sympy.together(expr.xreplace(p0r))
        if not v.is_Rational:
            raise _Skip(f"not finite here: {canonical(expr)}")
        return Fraction(int(v.p), int(v.q))
    return evaluate_exact(expr, gp)


def _split_by_lambda(P: sympy.Poly, nl: int, unknowns) -> List[sympy.Poly]:
    groups: Dict[Tuple[int, ...], Dict[Tuple[int, ...], object]] = {}
    for mon, c in P.terms():
        groups.setdefault(mon[:nl], {})[mon[nl:]] = c
    out = []
    for key in sorted(groups):
        if not any(key):
            if any(c != 0 for c in groups[key].values()):
                raise RuntimeError("internal: the identity fails at λ = 0")
            continue
        q = sympy.Poly.from_dict(groups[key], *unknowns, domain="QQ")
        if not q.is_zero:
            out.append(q)
    return out


def _taylor_conditions(e, gp, keep, vel, a, N) -> List[sympy.Poly]:
    """Coefficients of λ^k, 1 <= k <= N, of F(x, p + λa): Σ_{|β|=k} ∂^β F/β! a^β (truncated)."""
    out = []
    for k in range(1, N + 1):
        terms = sympy.Integer(0)
        for combo in itertools.combinations_with_replacement(range(len(vel)), k):
            d = e
            for j in combo:
                d = sympy.diff(d, vel[j])
            if d == 0:
                continue
            val = evaluate_exact(d, gp)
            beta = [combo.count(j) for j in range(len(vel))]
            coeff = sympy.Rational(val.numerator, val.denominator) / sympy.Mul(*[math.factorial(b) for b in beta])
            terms += coeff * sympy.Mul(*[a[j] ** beta[j] for j in range(len(vel))])
        q = sympy.Poly(terms, *a, domain="QQ")
        if not q.is_zero:
            out.append(q)
    return out


def nonzero_direction(conds: Sequence[sympy.Poly], a: Sequence[sympy.Symbol],
                      extra: Sequence[sympy.Symbol] = ()) -> Optional[dict]:
    """Can the polynomial system ``conds`` have a real solution with a ≠ 0?

    Case split a_1 = … = a_{k-1} = 0, a_k = 1 (valid: solutions are invariant
    under a ↦ ta, see the module docstring), each decided by a Gröbner basis
    over Q: basis {1} ⇒ no complex (hence no real) solution.  A
    zero-dimensional case is also excluded when, for some unknown, its
    univariate eliminant (lex basis) has no real root (Sturm count): the lines
    of Theorems 5/6 are real (a = A_{y^(α)}·v with v real).  Returns None if
    every case is excluded, else the first remaining case with its reduced
    Gröbner basis (canonical strings, sorted).  A returned case may still
    have only non-real points (positive-dimensional cases are not examined
    for real points): that only costs strength, never soundness.
    """
    exprs = [c.as_expr() for c in conds]
    for k in range(len(a)):
        fixed = {a[j]: 0 for j in range(k)}
        fixed[a[k]] = 1
        sys_k = []
        impossible = False
        for e in exprs:
            f = sympy.expand(e.xreplace(fixed))
            if f == 0:
                continue
            if f.is_number:
                impossible = True
                break
            sys_k.append(f)
        if impossible:
            continue
        case = ", ".join([f"{a[j].name} = 0" for j in range(k)] + [f"{a[k].name} = 1"])
        if not sys_k:
            return {"normalization": case, "groebner_basis": []}
        gens = [g for g in list(a[k + 1:]) + list(extra) if any(g in f.free_symbols for f in sys_k)]
        G = sympy.groebner(sys_k, *gens, order="grevlex", domain="QQ")
        if G.exprs == [1] or any(g.is_number and g != 0 for g in G.exprs):
            continue
        if G.is_zero_dimensional and _no_real_point(sys_k, gens):
            continue
        return {"normalization": case, "groebner_basis": sorted(canonical(g) for g in G.exprs),
                "dimension": "finitely many directions" if G.is_zero_dimensional else "positive-dimensional"}
    return None


def _no_real_point(system: Sequence[sympy.Expr], gens: Sequence[sympy.Symbol]) -> bool:
    """For a zero-dimensional ideal: some unknown's univariate eliminant has no real root."""
    for g in gens:
        order = [h for h in gens if h != g] + [g]
        lex = sympy.groebner(system, *order, order="lex", domain="QQ")
        last = lex.exprs[-1]
        if last.free_symbols <= {g} and not last.is_number:
            if sympy.Poly(last, g, domain="QQ").count_roots() == 0:
                return True
    return False


# ----------------------------------------------------------------------------
# parametric form (explicit, inputs not eliminated)


def _parametric_conditions(system: ExplicitSystem, gp: GenericPoint, N: int, cache: dict):
    """Taylor conditions of f(x, u0 + λc + λ²u_2 + …) = p + λ f_u c up to order N (necessary)."""
    m, n = system.m, system.n
    ins = list(system.inputs)
    memo: dict = {}
    T: Dict[Tuple[int, ...], List[Fraction]] = {}
    for deg in range(1, N + 1):
        for combo in itertools.combinations_with_replacement(range(m), deg):
            beta = tuple(combo.count(j) for j in range(m))
            key = beta
            if key not in cache:
                cache[key] = []
                for e in system.f:
                    d = e
                    for j in combo:
                        d = sympy.diff(d, ins[j])
                    cache[key].append(d)
            fact = 1
            for b in beta:
                fact *= math.factorial(b)
            T[beta] = [evaluate_exact(d, gp, memo) / fact for d in cache[key]]
    fu = [[T[tuple(1 if j == i else 0 for j in range(m))][row] for i in range(m)] for row in range(n)]
    if rank_at(PointMatrix([list(r) for r in fu], True)) < m:
        raise _Skip("∂f/∂u drops rank here")
    # m independent rows R of f_u
    R: List[int] = []
    for i in range(n):
        if rank_at(PointMatrix([fu[j] for j in R + [i]], True)) == len(R) + 1:
            R.append(i)
        if len(R) == m:
            break
    FR = sympy.Matrix([[sympy.Rational(x.numerator, x.denominator) for x in fu[i]] for i in R])
    FRinv = FR.inv()
    Fu = sympy.Matrix([[sympy.Rational(x.numerator, x.denominator) for x in row] for row in fu])
    lam = sympy.Symbol("lambda_1")
    c = [sympy.Symbol(f"c_{u.name}") for u in ins]
    gens = [lam] + c
    zero = sympy.Poly(0, *gens, domain="QQ")
    one = sympy.Poly(1, *gens, domain="QQ")

    def trunc(P: sympy.Poly, k: int) -> sympy.Poly:
        return sympy.Poly.from_dict({mon: v for mon, v in P.terms() if mon[0] <= k} or {(0,) * len(gens): 0},
                                    *gens, domain="QQ")

    def q(x: Fraction) -> sympy.Rational:
        return sympy.Rational(x.numerator, x.denominator)

    # u_j as polynomials in c (u_1 = c); δ(λ) = Σ_j λ^j u_j
    us: List[List[sympy.Poly]] = [[sympy.Poly(ci, *gens, domain="QQ") for ci in c]]
    conds: List[sympy.Poly] = []
    for k in range(2, N + 1):
        delta = [zero] * m
        for j, uj in enumerate(us):
            lj = sympy.Poly(lam ** (j + 1), *gens, domain="QQ")
            delta = [delta[i] + lj * uj[i] for i in range(m)]
        powers = [[one] for _ in range(m)]
        for i in range(m):
            for e in range(1, k + 1):
                powers[i].append(trunc(powers[i][-1] * delta[i], k))
        Rk = [zero] * n
        for beta, vals in T.items():
            if sum(beta) < 2 or sum(beta) > k:
                continue
            mono = one
            for j in range(m):
                if beta[j]:
                    mono = trunc(mono * powers[j][beta[j]], k)
            coeff = sympy.Poly.from_dict({(0,) + mon[1:]: v for mon, v in mono.terms() if mon[0] == k}
                                         or {(0,) * len(gens): 0}, *gens, domain="QQ")
            if coeff.is_zero:
                continue
            for row in range(n):
                if vals[row] != 0:
                    Rk[row] = Rk[row] + coeff * q(vals[row])
        uk = [zero] * m
        for a_ in range(m):
            for b_ in range(m):
                if FRinv[a_, b_] != 0:
                    uk[a_] = uk[a_] - Rk[R[b_]] * FRinv[a_, b_]
        for row in range(n):
            if row in R:
                continue
            resid = Rk[row]
            for a_ in range(m):
                if Fu[row, a_] != 0:
                    resid = resid + uk[a_] * Fu[row, a_]
            if not resid.is_zero:
                conds.append(sympy.Poly(resid.as_expr(), *c, domain="QQ"))
        us.append(uk)
    return conds, c, Fu


# ----------------------------------------------------------------------------
# running over points


@dataclass
class _Outcome:
    points: List[_PointResult] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    order: int = 1
    parametric: bool = False


def _run_points(problem: _ImplicitProblem, sampler, options: CheckOptions) -> _Outcome:
    need = max(MIN_POINTS, options.points)
    out = _Outcome(order=problem.r)
    idx = 0
    while len(out.points) < need and idx < MAX_TRIES:
        try:
            gp = sampler(idx)
            conds, a, extra, truncated = _line_conditions(problem, gp, sampler.forced, options.ruled_max_order)
            direction = nonzero_direction(conds, a, extra)
            coords, circ = _point_record(gp)
            out.points.append(_PointResult(idx, coords, circ, [canonical(c.as_expr()) for c in conds],
                                           truncated, direction))
        except (_Skip, SingularPoint, ZeroDivisionError) as exc:
            out.skipped.append(f"point {idx}: {exc}")
        except NotExact as exc:
            raise _Unsupported(f"a coefficient cannot be evaluated exactly ({exc})")
        idx += 1
    return out


def _run_parametric(system: ExplicitSystem, sampler: _ExplicitSampler, options: CheckOptions) -> _Outcome:
    need = max(MIN_POINTS, options.points)
    out = _Outcome(order=1, parametric=True)
    cache: dict = {}
    idx = 0
    N = max(2, options.ruled_max_order)
    while len(out.points) < need and idx < MAX_TRIES:
        try:
            gp = GenericPoint(sampler.seed, idx)
            conds, c, Fu = _parametric_conditions(system, gp, N, cache)
            direction = nonzero_direction(conds, c)
            if direction is not None:
                direction["a"] = "a = ∂f/∂u(x, u0)·c = " + canonical(list(Fu * sympy.Matrix(c)))
            gp2 = sampler(idx)  # same (x, u0), with the velocities p = f(x, u0) recorded
            coords, circ = _point_record(gp2)
            out.points.append(_PointResult(idx, coords, circ, [canonical(q.as_expr()) for q in conds],
                                           True, direction))
        except (_Skip, SingularPoint, ZeroDivisionError) as exc:
            out.skipped.append(f"point {idx}: {exc}")
        except NotExact as exc:
            out.skipped.append(f"point {idx}: not exact ({exc})")
        idx += 1
    return out


def _result(model: Model, options: CheckOptions, outcome: _Outcome, problem: Optional[_ImplicitProblem],
            extra: dict, singular: List[str]) -> CheckResult:
    r = outcome.order
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    truncated = any(p.truncated for p in outcome.points)
    N = max(2, options.ruled_max_order)
    if outcome.parametric:
        expansion = (f"parametric Taylor conditions up to order {N} in λ (necessary conditions; "
                     "a solution means 'ruled up to that order' only)")
    elif truncated:
        expansion = f"Taylor expansion in λ truncated at order {N} (F is not rational in the derivatives)"
    else:
        expansion = "exact: F rational in the derivatives, numerators expanded as polynomials in λ"
    unknowns = "a (direction)"
    if r > 1:
        unknowns += ("; coefficients Q{i-1}_x[monomial] of the correction of the i-th derivative, degree "
                     "<= i+1-k in lambda_k (Rouchon 1992 Thm 6)")
    if outcome.parametric:
        unknowns = "c = first-order input variation (a = ∂f/∂u·c)"
    evidence = dict(extra)
    evidence.update({
        "order": r,
        "decided_by": f"Theorem {5 if r == 1 else 6} (order {r})",
        "expansion": expansion,
        "unknowns": unknowns,
        "points": [
            {"index": p.index, "coordinates": p.coordinates, "unit_circle": p.circle,
             "conditions": p.conditions, "ruling": p.direction}
            for p in outcome.points
        ],
        "regular_points": len(outcome.points),
        "skipped_points": len(outcome.skipped),
        "skipped": outcome.skipped,
    })
    if problem is not None:
        evidence["equations"] = [canonical(e) for e in problem.equations]
        evidence["variables"] = [v.name for v in problem.variables]
    assumptions = _assumptions(options, model, singular)
    assumptions["genericity"].update({"regular_points": len(outcome.points),
                                      "skipped_points": len(outcome.skipped)})
    need = max(MIN_POINTS, options.points)
    if len(outcome.points) < need:
        return CheckResult(TEST, "inconclusive", theorem,
                           reason=f"only {len(outcome.points)} regular exact points found (need {need}); "
                                  f"{len(outcome.skipped)} skipped",
                           evidence=evidence, assumptions=assumptions)
    with_dir = [p for p in outcome.points if p.direction is not None]
    if not with_dir:
        if r == 1:
            why = ("no real a ≠ 0 with F(x, p + λa) ≡ 0 at any of the "
                   f"{len(outcome.points)} random points of the manifold: it is not ruled, the system is not flat")
            if outcome.parametric:
                why = ("no curve of inputs gives a line through f(x, u0) in the image of u ↦ f(x, u) "
                       f"(Taylor conditions up to order {N}) at any of the {len(outcome.points)} random points: "
                       "the system is not flat")
        else:
            why = (f"no real a ≠ 0 and corrections Q with the degree bounds of Theorem 6 make the order-{r} "
                   f"identity hold at any of the {len(outcome.points)} random points: the system is not flat")
        return CheckResult(TEST, "not_flat", theorem, reason=why, evidence=evidence, assumptions=assumptions)
    if len(with_dir) < len(outcome.points):
        evidence["genericity_conflict"] = sorted(p.index for p in outcome.points if p.direction is None)
        return CheckResult(TEST, "inconclusive", theorem,
                           reason="ruling directions exist at some random points and not at others: "
                                  "no generic conclusion",
                           evidence=evidence, assumptions=assumptions)
    if outcome.parametric:
        why = f"the necessary conditions up to order {N} admit nonzero directions at every random point"
    elif truncated:
        why = f"the λ-expansion up to order {N} admits nonzero directions at every random point"
    else:
        why = "the manifold is ruled: nonzero directions exist at every random point (necessary condition holds)"
    return CheckResult(TEST, "inconclusive", theorem, reason=why, evidence=evidence, assumptions=assumptions)
