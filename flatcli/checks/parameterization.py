"""The parameterization x = φ(y, ẏ, …), u = ψ(y, ẏ, …) of a certified flat output (DESIGN §2.5).

A certified flat output y of order K (see :mod:`flatcli.checks.certificate`)
determines x and u as functions of y, …, y^(K) (Fliess, Lévine, Martin,
Rouchon 1995, Def. 1).  Where sympy can solve the equations
y_i^(k)(x, u, u̇, …) = Y_{i,k} (k ≤ K) for x and u — one unknown at a time:
linear unknowns first, then angles through their tangent and quadratics (general
``sympy.solve`` is never called), within deterministic size and work bounds —
the functions φ, ψ are reported.
They are then *checked*, independently of how they were found, by
substitution at seeded random jets of Y:

    d/dt φ(Y) = f(φ(Y), ψ(Y))   and   y(φ(Y), ψ(Y)) = Y_0,

with d/dt = Σ Y_{i,k+1} ∂/∂Y_{i,k}.  The branches chosen (atan of the
tangent, the +sqrt root) are kept only when this check passes; otherwise nothing is
reported.  The result is evidence for the report, never a verdict: the
certificate alone decides that y is flat.

When the output equations cannot be solved (too big, or no unknown in them alone), a
second route solves in flag order (:func:`_solve_by_flag`, Fliess-Levine-Martin-Rouchon
1995 §3): the states found first give, through their own equations x_s' = f_s(x, u), the
next unknowns, with every solved quantity and derivative kept as a placeholder (an angle
atan2(N, D) stays a name P: d/dt sin P = cos P·Ṗ, :mod:`flatcli.checks.param_chain`, so that the
`where` entries grow with the system, not exponentially); it records its branches and is
checked through the chain of placeholders (:func:`flatcli.checks.param_chain.check_chain`).  When nothing else solves, an
angle is taken from a factor a·sin θ + b·cos θ of its equation's numerator, written on the circle
as a homogeneous polynomial (:func:`flatcli.checks.param_solvers.solve_through_trig_factors`: the
satellite's θ, the pendulum of Lévine 2011 §5.3, a trailer's shifted angles), then from two
equations at once, each linear in (cos θ, sin θ) (:func:`_pair_step`, :mod:`flatcli.checks.param_pairs`:
the rope angles of the three-dimensional crane), then the larger output derivatives are added; an
equation transcendental in its angle is named in the reason.  Multiple angles (sin 2θ of a
Lagrangian model's explicit form) are written in sin θ, cos θ before solving; the check uses the
system as given.  A
solution whose radicand is negative at every exact point is checked numerically with the principal
complex roots (an identity of algebraic functions holds for every choice of the roots).
"""
from __future__ import annotations

import dataclasses
from typing import Dict, List, Optional, Sequence

import sympy

from ..kernel.generic import NUMERIC_DIGITS, GenericOracle, SingularPoint
from ..kernel.jets import ConversionError, ExplicitSystem, model_to_explicit
from ..kernel.ore_diff import diff, jet_derivative
from ..kernel.series import NoSeries
from ..model import Location, jet_symbol, split_jet
from ..parser import parse_expression
from ..result import CheckResult, canonical
from .certificate import Certificate, certify_flat_output
from ..kernel.deadline import TimeBudgetReached
from .param_pairs import expand_multiple_angles, is_angle_of, linear_on_circle, solve_angle_pair
from .param_factor import dict_comparisons, factor, linear_splitting
from .param_values import (Decisions, OutputDerivatives, decide_dependence, displayed, nonzero_at_first_point,
                           remembered, solved_once)
from .param_affine import affine_form, mapped
from .param_chain import FlagJets, back_substitute, hold_known, shown_chain, verified as _verified
from ..kernel.dag_walk import dag_free_symbols, dag_xreplace
from .param_solvers import (solve_quadratic, solve_through_sine, solve_through_tangent,
                            solve_through_tangent_reduced, solve_through_trig_factors, tree_size,
                            trig_obstruction)

#: the reason of a parameterization stopped by its job's time limit (the verdict stands)
PARAMETERIZATION_CUT = "interrupted by the job's time limit (--timeout)"

SOLVE_MAX_OPS = 150      # equations (tree nodes) larger than this are only solved when linear
LINEAR_MAX_OPS = 1200    # ... nor solved linearly (tree nodes; the solution would be unreadable anyway)
ABSTRACT_MAX_OPS = 20000  # flag order: equations up to this size, solved after their known parts are held
DISPLAY_MAX_OPS = 80     # solutions larger than this are shown unsimplified
WORK_LIMIT = 400         # oracle decisions (+10 when numeric) + 20 per nonlinear solve: a deterministic bound on the search


class _OutOfBudget(Exception):
    pass


class _Work:
    """Counts the expensive steps; beyond ``limit`` the search stops (same point on every machine)."""

    def __init__(self, limit: int):
        self.limit = limit
        self.spent = 0
        self.last_branch: Optional[str] = None    # the branch the last nonlinear solution took
        self.obstruction: Optional[str] = None    # why the last equation tried by factors has no closed form
        self.decisions = Decisions()              # the dependences already decided in this search

    def spend(self, n: int = 1) -> None:
        """Count ``n`` expensive steps; past the limit the search stops (a named bound, never a verdict)."""
        self.spent += n
        if self.spent > self.limit:
            raise _OutOfBudget()


def _flat_symbols(system: ExplicitSystem, outputs: Sequence[sympy.Expr], m: int) -> List[sympy.Symbol]:
    """Names Y1..Ym for the flat output, avoiding every name of the system."""
    taken = {s.name for e in list(system.f) + list(outputs) for s in sympy.sympify(e).free_symbols}
    taken |= {s.name for s in list(system.states) + list(system.inputs)}
    for prefix in ("Y", "Z", "F", "y_flat"):
        names = [f"{prefix}{i + 1}" for i in range(m)]
        if not any(split_jet(sympy.Symbol(n))[0] == split_jet(sympy.Symbol(t))[0] for n in names for t in taken):
            return [sympy.Symbol(n) for n in names]
    return [sympy.Dummy(f"Y{i + 1}") for i in range(m)]          # pragma: no cover - every prefix taken


def _solve_one(eq: sympy.Expr, unknown: sympy.Symbol, oracle: GenericOracle, single: bool,
               work: _Work, abstract: bool = False, factors: bool = False) -> Optional[sympy.Expr]:
    """unknown as a function of the other symbols of ``eq = 0``, or None (with ``factors``: only
    through :func:`_solve_by_factors`)."""
    if factors:
        return _solve_by_factors(eq, unknown, oracle, single, work)
    small, back = _abstract(eq, unknown) if abstract else (eq, {})
    if tree_size(small) > LINEAR_MAX_OPS:
        return None
    sol = _solve_small(small, unknown, oracle, single, work, extended=abstract)
    if sol is None:
        return None
    sol = sol.xreplace(back)
    flips = {a: sympy.atan2(-a.args[0], -a.args[1]) for a in sol.atoms(sympy.atan2)
             if a.args[1].could_extract_minus_sign()}
    return sol.xreplace(flips) if flips else sol     # atan2(-n, -d) -> atan2(n, d): cos θ of the sign of d


def _solve_small(eq: sympy.Expr, unknown: sympy.Symbol, oracle: GenericOracle, single: bool,
                 work: _Work, extended: bool = False) -> Optional[sympy.Expr]:
    """:func:`_solve_one` on an equation within the size bounds: linear, then angle (tangent; with
    ``extended``, the flag-order route, also asin/acos), then quadratic."""
    coeff = diff(eq, unknown)
    if unknown not in coeff.free_symbols:                   # linear in the unknown
        work.spend()
        try:
            if not nonzero_at_first_point(coeff, oracle) and oracle.is_zero(coeff):
                return None
        except SingularPoint:
            return None
        return -eq.xreplace({unknown: 0}) / coeff
    if not single or tree_size(eq) > SOLVE_MAX_OPS:
        return None
    work.spend(20)
    sol = solve_through_tangent(eq, unknown, two_argument=extended)
    if sol is not None:
        work.last_branch = (f"{unknown.name}: atan2(n, d), cos {unknown.name} with the sign of d; adding pi gives "
                            f"the other solution" if sol.has(sympy.atan2) else
                            f"{unknown.name}: atan, the angle (shifted by its offset) in (-pi/2, pi/2); "
                            f"adding pi gives the other solution")
        return sol
    sol = solve_through_tangent_reduced(eq, unknown, oracle) if extended else None
    if sol is not None:
        work.last_branch = (f"{unknown.name}: atan, the angle in (-pi/2, pi/2); adding pi gives the other "
                            f"solution")
        return sol
    sol = solve_through_sine(eq, unknown) if extended else None
    if sol is not None:
        work.last_branch = f"{unknown.name}: {'asin' if sol.has(sympy.asin) else 'acos'}, the principal value"
        return sol
    sol = solve_quadratic(eq, unknown)
    if sol is not None:
        work.last_branch = f"{unknown.name}: the root with +sqrt of the quadratic equation"
    return sol


def _solve_by_factors(eq: sympy.Expr, unknown: sympy.Symbol, oracle: GenericOracle, single: bool,
                      work: _Work) -> Optional[sympy.Expr]:
    """An angle from a factor a sin θ + b cos θ of the whole equation's numerator
    (:func:`solve_through_trig_factors`), the last resort of the flag order."""
    if not single:
        return None
    work.spend(20)
    work.obstruction = trig_obstruction(eq, unknown) or work.obstruction
    sol = solve_through_trig_factors(eq, unknown, oracle)
    if sol is not None:
        work.last_branch = (f"{unknown.name}: atan2(-b, a) for a factor a*sin({unknown.name}) + b*cos({unknown.name}) "
                            f"of its equation, cos {unknown.name} with the sign of a; adding pi gives the other "
                            f"solution")
    return sol


COMPACT_MAX_OPS = 2000   # expressions of the flat jets larger than this are differentiated as they are


def _compact(e: sympy.Expr) -> sympy.Expr:
    """e or factor(together(e)), the smaller (tree nodes): before a derivative on the flat jets, so that
    the back-substituted angle of one trailer does not double the size of the next equation."""
    if tree_size(e, COMPACT_MAX_OPS) > COMPACT_MAX_OPS:
        return e
    inner = {f: f.func(_compact(f.args[0])) for f in e.atoms(sympy.atan, sympy.sin, sympy.cos) if f.args[0].args}
    c = e.xreplace(inner) if inner else e
    if not (c.is_Add and all(isinstance(a, (sympy.atan, sympy.Symbol)) for a in c.args)):
        c = factor(sympy.together(c))       # sympy.factor (checks/param_factor.py)
    return c if tree_size(c) < tree_size(e) else e


def _abstract(eq: sympy.Expr, unknown: sympy.Symbol):
    """eq with its parts free of the unknown replaced by placeholders, and the map back: the terms
    free of it summed into one, and in each other term its factors free of it multiplied into one
    (the equation of θ0 of a car with trailers is a 500-node known part plus c·tan(θ0 − θ1))."""
    back: Dict[sympy.Symbol, sympy.Expr] = {}

    def hold(e: sympy.Expr) -> sympy.Expr:
        if e.is_number or e.is_Symbol:
            return e
        d = sympy.Dummy(f"k{len(back)}")
        back[d] = e
        return d

    free, terms = [], []
    for term in sympy.Add.make_args(eq):
        if unknown not in term.free_symbols:
            free.append(term)
            continue
        factors = sympy.Mul.make_args(term)
        known = [f for f in factors if unknown not in f.free_symbols]
        other = [f for f in factors if unknown in f.free_symbols]
        terms.append(hold(sympy.Mul(*known)) * sympy.Mul(*other))
    small = hold(sympy.Add(*free)) + sympy.Add(*terms)
    return small, back


def _depends(e: sympy.Expr, u: sympy.Symbol, oracle: GenericOracle, work: _Work) -> bool:
    """Whether e really depends on u (sympy keeps terms such as v·sin θ − v·cos θ·tan θ):
    e(u) − e(u*) ≢ 0 for a fresh symbol u*, decided at random points (no symbolic derivative):
    exactly mod p where the functions allow it (a nonzero value at the first point decides,
    :func:`flatcli.checks.param_values.nonzero_at_first_point`), else numerically with one shared
    evaluation of each subexpression (:func:`flatcli.checks.param_values.decide_dependence`; counted as 10
    decisions).  A
    question asked again in the same search is answered from its memo, charged the same
    (:class:`flatcli.checks.param_values.Decisions`)."""
    if u not in dag_free_symbols(e):
        return False
    return work.decisions.ask(e, u, work, lambda: decide_dependence(e, u, oracle, work))


def _clean(e: sympy.Expr, symbols, oracle: GenericOracle, work: _Work) -> sympy.Expr:
    """e with the symbols it does not really depend on set to 0 (or 1 where 0 is singular)."""
    for u in sorted(set(symbols) & dag_free_symbols(e), key=lambda s: s.name):
        if not _depends(e, u, oracle, work):
            e = _drop(e, [u])
    return e


def _drop(e: sympy.Expr, symbols) -> sympy.Expr:
    """e with the symbols (on which it does not really depend) set to 0, or 1 where 0 is singular."""
    for u in sorted(set(symbols) & dag_free_symbols(e), key=lambda s: s.name):
        for value in (0, 1):
            cand = dag_xreplace(e, {u: sympy.Integer(value)}, {})
            if not cand.has(sympy.nan, sympy.zoo):
                e = cand
                break
    return e


def _display(e: sympy.Expr) -> sympy.Expr:
    """The form of ``e`` the report shows: ``sympy.simplify`` when that is not longer (count_ops),
    once per process and expression (:func:`flatcli.checks.param_values.displayed`)."""
    return displayed(e, _simplified)


def _simplified(e: sympy.Expr) -> sympy.Expr:
    """simplify(e) when it has at most DISPLAY_MAX_OPS operations and the result is not longer."""
    ops = sympy.count_ops(e) if tree_size(e, 2000) <= 2000 else None
    if ops is None or ops > DISPLAY_MAX_OPS:
        return e
    try:
        with linear_splitting():    # sympy's factorizations, faster, the same result (checks/param_factor.py)
            s = sympy.simplify(e)
    except Exception:  # display only
        return e
    return s if sympy.count_ops(s) <= ops else e


def parameterize(system: ExplicitSystem, outputs: Sequence[sympy.Expr], order: int, oracle: GenericOracle,
                 work_limit: int = WORK_LIMIT) -> Dict:
    """φ, ψ for a flat output certified at ``order`` K, checked by substitution; JSON-ready.

    Returns ``{"found": True, "flat_symbols", "x": {state: φ}, "u": {input: ψ},
    "check": ...}`` or ``{"found": False, "reason": ...}``.  An output y = P z, P a permutation, of
    its representative z (in the system with plain states:
    :func:`flatcli.checks.param_affine.affine_form`) is parameterized through z's parameterization,
    Z = Pᵀ Y, checked on y (:func:`_through`); z's is computed once per process.
    """
    outputs = [sympy.sympify(y) for y in outputs]
    return remembered(_key(system, outputs, order, oracle, work_limit),
                      lambda: _parameterized(system, outputs, order, oracle, work_limit))


def _key(system: ExplicitSystem, outputs, order: int, oracle: GenericOracle, work_limit: int) -> tuple:
    return (tuple(system.states), tuple(system.inputs), tuple(sympy.sympify(e) for e in system.f), tuple(outputs),
            order, oracle.seed, oracle.points, oracle.max_tries, work_limit,
            (SOLVE_MAX_OPS, LINEAR_MAX_OPS, ABSTRACT_MAX_OPS, DISPLAY_MAX_OPS, COMPACT_MAX_OPS))


def _solved_shown(system: ExplicitSystem, outputs, order: int, oracle: GenericOracle, work_limit: int) -> Dict:
    """:func:`solve_parameterization` with the displayed forms (``shown``), once per process and key."""
    def compute():
        solved = solve_parameterization(system, outputs, order, oracle, work_limit)
        if solved["found"]:
            solved["shown"] = {u: _display(e) for u, e in solved["phi"].items()}
        return solved
    return solved_once(_key(system, outputs, order, oracle, work_limit), compute)


def _parameterized(system: ExplicitSystem, outputs: List[sympy.Expr], order: int, oracle: GenericOracle,
                   work_limit: int) -> Dict:
    """:func:`parameterize`, computed."""
    form = affine_form(system, outputs)
    if form is not None:
        base = _solved_shown(form.system, list(form.z), order, oracle, work_limit)
        through = _through(form, base, system, outputs, oracle) if base["found"] else None
        if through is not None:
            return _report(system, outputs, through, oracle)
    return _report(system, outputs, _solved_shown(system, outputs, order, oracle, work_limit), oracle)


def _through(form, base: Dict, system: ExplicitSystem, outputs, oracle: GenericOracle) -> Optional[Dict]:
    """z's solution ``base`` written in the flat jets of y = P z and the system's own states, checked by
    substitution on y (:func:`_verified`), or None (then y is solved itself)."""
    Zs, Ys = base["flat_symbols"], _flat_symbols(system, outputs, system.m)
    raw, flag = base["raw"]
    raw = {form.targets.get(u, u): e for u, e in raw.items()}
    targets = list(raw)
    values = list(flag.values.items()) if flag is not None else []
    exprs = mapped([raw[u] for u in targets] + [v for _, v in values], form, Zs, Ys)
    phi = dict(zip(targets, exprs))
    if flag is not None:
        flag_y = FlagJets(Ys)
        flag_y.values = {p: e for (p, _), e in zip(values, exprs[len(targets):])}
        flag_y.dots, flag_y.branches = dict(flag.dots), list(flag.branches)
        flag = flag_y
    check, numeric = _verified(system, outputs, Ys, phi, flag, oracle)
    where = base.get("where") or []
    taken = {s.name for y in outputs for s in y.free_symbols}
    if not check["ok"] or any(w.name in taken for w, _ in where):
        return None
    shown = mapped(list(base["shown"].values()) + [e for _, e in where], form, Zs, Ys)
    return {**base, "flat_symbols": Ys, "numeric_check": numeric,
            "shown": {form.targets.get(u, u): e for u, e in zip(base["shown"], shown)},
            "where": [(w, e) for (w, _), e in zip(where, shown[len(base["shown"]):])]}


def _report(system: ExplicitSystem, outputs, solved: Dict, oracle: GenericOracle) -> Dict:
    """The JSON-ready parameterization of ``outputs`` from its solution with displayed forms."""
    if not solved["found"]:
        return {"found": False, "reason": solved["reason"]}
    Ys, shown = solved["flat_symbols"], solved["shown"]
    out = {
        "found": True,
        "flat_symbols": {Y.name: canonical(y) for Y, y in zip(Ys, outputs)},
        "notation": f"{Ys[0].name}'' is the second derivative of {Ys[0].name}",
        "x": {u.name: canonical(shown[u]) for u in system.states},
        "u": {u.name: canonical(shown[u]) for u in system.inputs},
        "check": "x' = f(x, u) and y(x, u) = Y hold identically at the oracle's random jets of Y "
                 f"(seed {oracle.seed}, {oracle.points} points)",
    }
    if solved.get("branches"):
        out["branches"] = solved["branches"]
    if solved.get("numeric_check"):
        out["check"] = ("x' = f(x, u) and y(x, u) = Y hold at the oracle's random jets of Y, evaluated with "
                        f"{NUMERIC_DIGITS} digits and the principal complex roots (a radicand is negative at "
                        f"these points; seed {oracle.seed}, {oracle.points} points)")
    if solved.get("where"):
        out["where"] = [[w.name, canonical(e)] for w, e in solved["where"]]
        out["notation"] += "; the names of `where` stand for their expressions, in this order"
        out["check"] = ("x' = f(x, u) and y(x, u) = Y hold at the oracle's random jets of Y, evaluated through "
                        f"`where` with {NUMERIC_DIGITS} digits (seed {oracle.seed}, {oracle.points} points)")
    return out


def _output_equations(levels: OutputDerivatives, Ys, order: int):
    """y_i^(k)(x, u, u', ...) - Y_i^(k) for k <= K, or a reason string when a derivative is too big."""
    eqs: List[sympy.Expr] = []
    for k in range(order + 1):
        level = levels[k]
        if any(tree_size(e) > LINEAR_MAX_OPS for e in level):
            return (f"size bound reached: the derivatives of order {k} of the flat "
                    f"output exceed LINEAR_MAX_OPS = {LINEAR_MAX_OPS} nodes: not solved")
        eqs += [sympy.expand(e - jet_symbol(Y, k)) if e.is_polynomial() else e - jet_symbol(Y, k)
                for e, Y in zip(level, Ys)]
    return eqs


def solve_parameterization(system: ExplicitSystem, outputs: Sequence[sympy.Expr], order: int,
                           oracle: GenericOracle, work_limit: int = WORK_LIMIT) -> Dict:
    """``{"found": True, "flat_symbols": [Y1, ...], "phi": {x or u: expression in the jets of Y}}``
    (checked by substitution, unsimplified) or ``{"found": False, "reason"}``."""
    work = _Work(work_limit)
    Ys = _flat_symbols(system, outputs, system.m)
    checked, system = system, _without_multiple_angles(system)
    levels = OutputDerivatives(jet_derivative(system), outputs)     # shared by both routes
    eqs = _output_equations(levels, Ys, order)
    if isinstance(eqs, str):
        first = {"found": False, "reason": eqs}
    else:
        targets = list(system.states) + list(system.inputs)
        jets = set()
        for e in eqs:
            for s in e.free_symbols:
                b, kk = split_jet(s)
                if any(split_jet(u)[0] == b and kk > split_jet(u)[1] for u in system.inputs):
                    jets.add(s)
        unknowns = targets + sorted(jets, key=lambda s: s.name)
        first = _attempt(checked, outputs, Ys, order, oracle,
                         lambda: _solve_triangular(eqs, targets, jets, unknowns, oracle, work), work_limit)
        if first["found"]:
            first["raw"] = (first["phi"], None)
            return first
    # second route (flag order): the state equations of the states already known
    work = _Work(work_limit)
    flag = _attempt(checked, outputs, Ys, order, oracle,
                    lambda: _solve_by_flag(system, outputs, Ys, order, oracle, work, levels), work_limit)
    if flag["found"]:
        chain = flag.pop("flag")
        flag["raw"] = (flag["phi"], chain)        # what was checked (:func:`_through` maps it)
        flag["phi"], flag["where"] = shown_chain(flag["phi"], chain, system, outputs, Ys, LINEAR_MAX_OPS)
        flag["branches"] = list(chain.branches)
        return flag
    if work.obstruction:
        flag["reason"] += f" ({work.obstruction})"
    if flag["reason"] == first["reason"]:
        return first
    return {"found": False, "reason": f"{first['reason']}; in flag order: {flag['reason']}"}


def _without_multiple_angles(system: ExplicitSystem) -> ExplicitSystem:
    """The system solved: sin 2θ, cos 2θ, ... of its right-hand side written in sin θ, cos θ
    (:func:`flatcli.checks.param_pairs.expand_multiple_angles`; the explicit form of a Lagrangian
    crane holds them); the solution is checked on the system itself."""
    f = tuple(expand_multiple_angles(sympy.sympify(e)) for e in system.f)
    return system if f == tuple(system.f) else dataclasses.replace(system, f=f)


def _attempt(system: ExplicitSystem, outputs, Ys, order: int, oracle: GenericOracle, solver, work_limit: int) -> Dict:
    """Run one solver; its solution must depend on the flat jets only and pass the substitution check."""
    try:
        final = solver()
    except _OutOfBudget:
        return {"found": False, "reason": f"not found within the search bound ({work_limit} oracle decisions)"}
    if isinstance(final, str):
        return {"found": False, "reason": final}
    final, flag = final if isinstance(final, tuple) else (final, None)
    targets = list(system.states) + list(system.inputs)
    allowed = _allowed(system, Ys, order, outputs) | (set(flag.values) if flag else set())
    for u in targets:
        extra = dag_free_symbols(final[u]) - allowed
        if extra:
            return {"found": False, "reason": f"the solution for {u.name} still depends on "
                                              f"{', '.join(sorted(s.name for s in extra))}"}
    phi = {u: final[u] for u in targets}
    check, numeric = _verified(system, outputs, Ys, phi, flag, oracle)
    if not check["ok"]:
        return {"found": False, "reason": f"the solution found by sympy fails the substitution check "
                                          f"({check['failed']})"}
    return {"found": True, "flat_symbols": Ys, "phi": phi, "flag": flag, "numeric_check": numeric}


def _allowed(system: ExplicitSystem, Ys, order: int, outputs: Sequence[sympy.Expr] = ()) -> set:
    """The symbols a parameterization may contain: the flat jets up to K + 1 and the parameters
    (of the system, and the constants of the flat output, e.g. the distance lam of a point on a
    trailer's axis)."""
    return {jet_symbol(Y, k) for Y in Ys for k in range(order + 2)} | _parameter_symbols(system, outputs)


def _solve_by_flag(system: ExplicitSystem, outputs, Ys, order: int, oracle: GenericOracle, work: _Work,
                   levels: OutputDerivatives):
    """Triangular solving in the order of the flag (Fliess-Levine-Martin-Rouchon 1995, §3; the
    car with n trailers: x_n, y_n give θ_n, then θ_{n-1}, ..., θ_0, then v, w).

    Equations: y(x, u) = Y and, for every state s already known as φ_s(Y, ...), its own
    equation d/dt φ_s = f_s(x, u), with d/dt φ_s a placeholder (:class:`FlagJets`); the output
    derivatives of order 1, 2, ... are added one order at a time when these do not suffice
    (while they are within the size bound).  Unknowns are solved one at a time as in
    :func:`_solve_triangular`, the order decided by evaluation at random points
    (:func:`_depends`); sympy builds only the solutions.
    """
    targets = list(system.states) + list(system.inputs)
    eqs = [sympy.sympify(y) - Y for y, Y in zip(outputs, Ys)]
    later, extra = _flag_levels(levels, Ys, order)
    jets = _input_jets(system, eqs + [e for lv in later for e in lv])
    unknowns = targets + sorted(jets, key=lambda s: s.name)
    flag = FlagJets(Ys)
    allowed = _allowed(system, Ys, order, outputs)
    rhs = system.rhs()
    solved: Dict[sympy.Symbol, sympy.Expr] = {}
    eliminated: List[tuple] = []
    propagated: set = set()
    remaining = list(eqs)
    held: Dict[sympy.Symbol, sympy.Expr] = {}
    raw: List[sympy.Expr] = []       # the state equations before elimination (:func:`_direct_solutions`)
    while True:
        final = hold_known(solved, held, flag, allowed)
        for x in system.states:
            if x in held and x not in propagated:
                propagated.add(x)
                raw.append(flag.d(held[x]) - sympy.sympify(rhs[x]))
                remaining.append(raw[-1].xreplace(dict(eliminated)) if eliminated else raw[-1])
        needed = _still_needed(targets, final, solved, jets, oracle, work)
        if not needed:
            break
        work.last_branch = None
        step = _next_step(remaining, [u for u in unknowns if u not in solved], oracle, work, abstract=True)
        if step is None and later:
            for e in later.pop(0):
                for u, sol in eliminated:
                    e = e.xreplace({u: sol})
                remaining.append(e)
            continue
        if step is None:            # last resort: angles from the factors of whole equations
            step = _next_step(remaining, [u for u in unknowns if u not in solved], oracle, work, abstract=True,
                              factors=True)
        if step is None:            # then angles from two equations at once
            paired = _pair_step(remaining, [u for u in unknowns if u not in solved], oracle, work)
            if paired is not None:
                remaining, step = paired
        if step is None and extra:  # then the larger derivatives of the output, one order at a time
            later.append(extra.pop(0))
            new = _input_jets(system, later[-1]) - jets
            jets |= new
            unknowns += sorted(new, key=lambda s: s.name)
            continue
        if step is None:
            return f"sympy could not solve the equations for {', '.join(u.name for u in needed)}"
        i, u, sol = step
        if work.last_branch:
            flag.branches.append(work.last_branch)
        sol = _clean(sympy.sympify(sol), unknowns, oracle, work)
        solved[u] = sol
        remaining = [e for j, e in enumerate(remaining) if j != i]
        if sol.free_symbols & (set(unknowns) - set(solved)):
            eliminated.append((u, sol))
            remaining = [sympy.sympify(e).xreplace({u: sol}) for e in remaining]
    swollen = [u.name for u in targets if tree_size(final[u], ABSTRACT_MAX_OPS) > ABSTRACT_MAX_OPS]
    if swollen:
        # back-substitution nests the eliminated solutions: a DAG of a few hundred nodes can be a tree
        # of millions (a rewritten ball and beam), which no later step can write out or decide on
        return (f"size bound reached: the solutions for {', '.join(swollen)}, back-substituted in flag "
                f"order, exceed ABSTRACT_MAX_OPS = {ABSTRACT_MAX_OPS} tree nodes (expression swell): not solved")
    _direct_solutions(raw, [u for u, _ in eliminated if u in system.inputs], final, flag, allowed)
    return {u: _clean(final[u], unknowns, oracle, work) for u in targets}, flag


def _direct_solutions(raw, eliminated, final, flag: FlagJets, allowed: set) -> None:
    """Each input solved by elimination (from an equation that held other unknowns: the 3D crane's u1
    from Y1'' = ... together with u2, u3) solved again, once everything else is known, from a state
    equation linear in it alone with a nonzero number as its coefficient (its own integrator,
    x_s' = u1), the smallest such (tree nodes in placeholders, and of the placeholder values only it
    needs).  Solving a linear equation divides by its coefficient: the eliminated u1 divides by
    sin th cos ph cos th, a factor its numerator cancels only once u2, u3 are substituted (a
    removable singularity, not one of the flat output: the 2D crane's sin^2 th, zero at rest); a
    numeric coefficient adds none (Fliess-Levine-Martin-Rouchon 1995 §3: u = d/dt of the
    parameterized state).  ``final`` updated in place; the caller checks the result."""
    for u in eliminated:
        known = allowed | set(flag.values)
        others = {s: e for s, e in final.items() if s != u}
        best, cost = None, None
        for e in raw:
            if u not in e.free_symbols:
                continue
            e = e.xreplace(others)
            coeff = diff(e, u)
            if not (e.free_symbols <= known | {u}) or not coeff.is_number or coeff == 0:
                continue
            sol = -e.xreplace({u: 0}) / coeff
            if cost is None or _placeholder_cost(sol, final, u, flag) < cost:
                best, cost = sol, _placeholder_cost(sol, final, u, flag)
        if best is not None:
            final[u] = _compact_solution(best, final, u, flag)


def _compact_solution(sol: sympy.Expr, final, u: sympy.Symbol, flag: FlagJets) -> sympy.Expr:
    """``sol`` written out in the flat jets when that stays within LINEAR_MAX_OPS nodes, then
    :func:`_compact` (factor(together(.)): the 2D crane's u1, the derivative of its trolley velocity,
    is the physical formula over (g - Y1'')^3, 107 nodes for 572) if smaller; else with its
    placeholders one level down and compacted, if that costs less (:func:`_placeholder_cost`)."""
    expanded = flag.expand_within([sol], LINEAR_MAX_OPS)
    if expanded is not None:
        cand = _compact(expanded[0])
        return cand if tree_size(cand, LINEAR_MAX_OPS) < tree_size(expanded[0], LINEAR_MAX_OPS) else sol
    cand = _compact(sol.xreplace({p: flag.values[p] for p in sol.free_symbols if p in flag.values}))
    return cand if _placeholder_cost(cand, final, u, flag) < _placeholder_cost(sol, final, u, flag) else sol


def _placeholder_cost(sol: sympy.Expr, final, u: sympy.Symbol, flag: FlagJets) -> int:
    """Tree nodes of ``sol`` and of the placeholder values it needs that no other solution needs."""
    others = flag.used_by([e for s, e in final.items() if s != u])
    return tree_size(sol, ABSTRACT_MAX_OPS) + sum(tree_size(flag.values[p], ABSTRACT_MAX_OPS)
                                                   for p in flag.used_by([sol]) - others)


def _pair_step(eqs, live: Sequence[sympy.Symbol], oracle: GenericOracle, work: _Work):
    """Two equations linear in (cos a, sin a) of one unknown angle a, both depending on other
    unknowns too (:mod:`flatcli.checks.param_pairs`; the three-dimensional crane's rope angles,
    Fliess-Levine-Martin-Rouchon 1995 §3, Lévine 2009): ``(equations, step)`` with the pair
    replaced by the equation it leaves free of a and ``step = (None, a, atan2(Sn·Δ, Cn·Δ))``
    (Cramer's rule), or, for a homogeneous pair, replaced by the condition Δ = 0 with
    ``step = (None, a, atan(−Q/P))`` from their combination P·sin a + Q·cos a; None when no pair
    applies.  Candidates: the equations in which a enters through sin, cos, tan of ±a + c only
    (syntactically), with their other unknowns decided at random points (:func:`_depends`) and the
    unknowns they do not depend on set aside (:func:`_drop`); pairs are tried in the order of the
    unknowns, then of the equations' sizes (5 decisions per linear form, 20 per pair)."""
    live_set = set(live)
    angles = {}                 # syntactically first: the unknowns in sin, cos, tan of ±u + c only
    for i, e in enumerate(eqs):
        e = sympy.sympify(e)
        if tree_size(e, ABSTRACT_MAX_OPS) <= ABSTRACT_MAX_OPS:
            angles[i] = {u for u in e.free_symbols & live_set if is_angle_of(e, u)}
    shared = {u for i in angles for u in angles[i] if sum(u in a for a in angles.values()) >= 2}
    cands = []
    for i in sorted(i for i in angles if angles[i] & shared):
        e = sympy.sympify(eqs[i])
        us = {u for u in e.free_symbols & live_set if _depends(e, u, oracle, work)}
        if len(us) >= 2:
            small = _drop(e, (e.free_symbols & live_set) - us)
            cands.append((tree_size(small, ABSTRACT_MAX_OPS), i, us & angles[i], small))
    cands.sort(key=lambda c: (c[0], c[1]))
    forms: Dict[tuple, Optional[tuple]] = {}

    def form(c, u):
        if (c[1], u) not in forms:
            work.spend(5)
            forms[c[1], u] = linear_on_circle(c[3], u, oracle)
        return forms[c[1], u]

    for u in live:
        angled = [c for c in cands if u in c[2]]
        for k, a in enumerate(angled):
            for b in angled[k + 1:]:
                if form(a, u) is None or form(b, u) is None:
                    continue
                work.spend(20)
                found = solve_angle_pair(form(a, u), form(b, u), oracle)
                if found is None:
                    continue
                rest = [e for j, e in enumerate(eqs) if j not in (a[1], b[1])]
                rest += [found[2]] if found[2] is not None else []
                work.last_branch = (f"{u.name}: atan2(Sn*D, Cn*D) from two equations linear in (cos {u.name}, "
                                    f"sin {u.name}), (sin, cos) = (Sn, Cn)/D by Cramer's rule (no branch)"
                                    if found[0] == "angle" else
                                    f"{u.name}: atan, the angle in (-pi/2, pi/2), from two equations homogeneous "
                                    f"in (cos {u.name}, sin {u.name}) whose determinant D = 0 is the equation left; "
                                    f"adding pi gives the other solution")
                return rest, (None, u, found[1])
    return None


def _flag_levels(levels: OutputDerivatives, Ys, order: int):
    """The equations y^(k) = Y^(k), k = 1..K, of the flag order: ``later``, the orders whose
    derivatives stay within SOLVE_MAX_OPS nodes, and ``extra``, the next ones within LINEAR_MAX_OPS
    (used only once everything else failed: the coupled rigid bodies need their accelerations)."""
    later, extra = [], []
    for k in range(1, order + 1):
        level = levels[k]
        size = max(tree_size(e) for e in level)
        if size > LINEAR_MAX_OPS:
            break
        (later if size <= SOLVE_MAX_OPS and not extra else extra).append(
            [e - jet_symbol(Y, k) for e, Y in zip(level, Ys)])
    return later, extra


def _input_jets(system: ExplicitSystem, eqs) -> set:
    """The derivatives of the inputs in ``eqs`` (unknowns of the flag order)."""
    return {s for e in eqs for s in e.free_symbols
            if any(split_jet(u)[0] == split_jet(s)[0] and split_jet(s)[1] > 0 for u in system.inputs)}


def _still_needed(targets, final, solved, jets, oracle: GenericOracle, work: "_Work") -> List[sympy.Symbol]:
    """The targets not solved yet, then the unsolved jets their solutions still depend on."""
    needed = [u for u in targets if u not in solved]
    needed += sorted({s for u in targets if u in final for s in dag_free_symbols(final[u])
                      if s in jets and s not in solved and _depends(final[u], s, oracle, work)},
                     key=lambda s: s.name)
    return needed


def _solve_triangular(eqs, targets, jets, unknowns, oracle: GenericOracle, work: _Work):
    """Solve the output equations one unknown at a time (:func:`_next_step`); the solutions in
    terms of the flat output (dict), or the reason string when an unknown cannot be solved."""
    solved: Dict[sympy.Symbol, sympy.Expr] = {}
    remaining = list(eqs)
    while True:
        final = back_substitute(solved)
        needed = _still_needed(targets, final, solved, jets, oracle, work)
        if not needed:
            break
        step = _next_step(remaining, [u for u in unknowns if u not in solved], oracle, work)
        if step is None:
            return f"sympy could not solve the output equations for {', '.join(u.name for u in needed)}"
        i, u, sol = step
        sol = _clean(sympy.sympify(sol), unknowns, oracle, work)
        solved[u] = sol
        remaining = [e for j, e in enumerate(remaining) if j != i]
        if sol.free_symbols & (set(unknowns) - set(solved)):
            # depends on unknowns still to be solved: eliminate u from the other equations
            remaining = [sympy.sympify(e).xreplace({u: sol}) for e in remaining]
        # else u is known: it stays a symbol in the other equations (no substitution swell,
        # and the oracle keeps evaluating exactly, e.g. sin u on the unit circle)
    return {u: _clean(final[u], unknowns, oracle, work) for u in targets}


def _parameter_symbols(system: ExplicitSystem, outputs: Sequence[sympy.Expr] = ()) -> set:
    """The symbols of f and of the flat output that are neither states, inputs nor input jets."""
    coords = set(system.states) | set(system.inputs)
    out = set()
    for e in list(system.f) + list(outputs):
        for s in sympy.sympify(e).free_symbols:
            b, _ = split_jet(s)
            if s not in coords and not any(split_jet(u)[0] == b for u in system.inputs):
                out.add(s)
    return out


def _next_step(eqs: Sequence[sympy.Expr], live: Sequence[sympy.Symbol], oracle: GenericOracle, work: _Work,
               abstract: bool = False, factors: bool = False):
    """(equation index, unknown, solution): single-unknown equations first, then linear ones, smallest first."""
    live_set = set(live)
    order_of = {u: i for i, u in enumerate(live)}
    ranked = []
    for i, e in enumerate(eqs):
        e = sympy.sympify(e)
        bound = ABSTRACT_MAX_OPS if abstract else LINEAR_MAX_OPS
        size = tree_size(e, bound)
        if size > bound:
            continue
        us = sorted((u for u in e.free_symbols & live_set if _depends(e, u, oracle, work)),
                    key=lambda s: order_of[s])
        if us:
            ranked.append((len(us) > 1, size, i, us))
    ranked.sort(key=lambda r: (r[0], r[1], r[2]))
    for multi, _, i, us in ranked:
        for u in us:
            sol = _solve_one(_clean(sympy.sympify(eqs[i]), live_set - {u}, oracle, work) if not multi
                             else sympy.sympify(eqs[i]), u, oracle, not multi, work, abstract, factors)
            if sol is not None:
                return i, u, sol
    return None


def parse_outputs(model, strings: Sequence[str]) -> Optional[List[sympy.Expr]]:
    """The canonical flat-output strings of a result, read back with the safe parser."""
    table = {s.name: s for s in list(model.states) + list(model.inputs) + list(model.variables)}
    table.update({p.name: p.symbol for p in model.parameters})
    for c in model.candidates:
        table.update({u.name: u for u in c.unknowns})
    try:
        return [parse_expression(text, table, Location(model.path, 0, 0), allow_derivatives=True)
                for text in strings]
    except Exception:  # noqa: BLE001 - an output we cannot read back is simply not parameterized
        return None


def with_parameterization(model, result: CheckResult, options) -> CheckResult:
    """``result`` with ``evidence["parameterization"]`` when it is ``flat`` with an output (a new
    result; the verdict never changes; issue 14: results stay frozen through the pipeline).

    The step is fed the sympy objects the check computed (``result.flat_output_exprs`` and
    ``result.system``, see :meth:`CheckResult.certified_flat`); a result built elsewhere with
    strings only (a report read back, a test) is read back with the safe parser instead."""
    if result.verdict != "flat" or not result.flat_output or "parameterization" in result.evidence:
        return result
    oracle = options.oracle()
    outputs = (list(result.flat_output_exprs) if result.flat_output_exprs is not None
               else parse_outputs(model, result.flat_output))
    if outputs is None:
        return _with(result, {"found": False, "reason": "the flat output could not be read back"})
    try:
        system = result.system if result.system is not None else model_to_explicit(model, oracle)
    except ConversionError as exc:
        return _with(result, {"found": False, "reason": f"no explicit form: {exc}"})
    try:
        # the order K: from the test's own certificate, else the fast series certificate only
        # (the sympy fallback of the certificate can take minutes on log or artanh outputs)
        given = result.evidence.get("certificate") or {}
        if isinstance(given, dict) and given.get("ok") and isinstance(given.get("order"), int):
            cert = Certificate(True, given["order"], "from the test's certificate")
        else:
            try:
                cert = certify_flat_output(system, outputs, oracle, options.certificate_max_order + system.n,
                                           method="series")
            except NoSeries:
                cert = Certificate(False, None, "outside the series evaluator")
        if not cert.ok:
            found = {"found": False, "reason": f"no certificate order on the model's explicit form "
                                               f"({cert.reason})"}
        else:
            with dict_comparisons():    # sympy's answers, without its dict conversions (checks/param_factor.py)
                found = parameterize(system, outputs, cert.order, oracle)
    except TimeBudgetReached:
        # the job's soft deadline: the verdict was reached within the limit, only the evidence is cut short
        found = {"found": False, "reason": PARAMETERIZATION_CUT}
    return _with(result, found)


def _with(result: CheckResult, found: dict) -> CheckResult:
    return dataclasses.replace(result, evidence={**result.evidence, "parameterization": found})
