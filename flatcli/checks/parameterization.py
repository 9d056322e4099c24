"""The parameterization x = φ(y, ẏ, …), u = ψ(y, ẏ, …) of a certified flat output (DESIGN §2.5).

A certified flat output y of order K (see :mod:`flatcli.checks.certificate`)
determines x and u as functions of y, …, y^(K) (Fliess, Lévine, Martin,
Rouchon 1995, Def. 1).  Where sympy can solve the equations
y_i^(k)(x, u, u̇, …) = Y_{i,k} (k ≤ K) for x and u — one unknown at a time,
linear unknowns first, every step small — the functions φ, ψ are reported.
They are then *checked*, independently of how they were found, by
substitution at seeded random jets of Y:

    d/dt φ(Y) = f(φ(Y), ψ(Y))   and   y(φ(Y), ψ(Y)) = Y_0,

with d/dt = Σ Y_{i,k+1} ∂/∂Y_{i,k}.  Branches chosen by ``solve`` (atan,
sqrt, …) are kept only when this check passes; otherwise nothing is
reported.  The result is evidence for the report, never a verdict: the
certificate alone decides that y is flat.
"""
from __future__ import annotations

import time
from typing import Dict, List, Optional, Sequence

import sympy

from ..kernel.generic import GenericOracle, SingularPoint
from ..kernel.jets import ExplicitSystem, TotalDerivative
from ..model import jet_symbol, split_jet
from ..result import canonical

SOLVE_MAX_OPS = 300      # equations (tree nodes) larger than this are not handed to sympy.solve (it may not return)
LINEAR_MAX_OPS = 3000    # ... nor solved linearly (tree nodes; the solution would be unreadable anyway)
DISPLAY_MAX_OPS = 80     # solutions larger than this are shown unsimplified
DEFAULT_BUDGET = 1e9     # seconds (tests only: the default bound is deterministic, by sizes)


class _OutOfBudget(Exception):
    pass


def _flat_symbols(system: ExplicitSystem, outputs: Sequence[sympy.Expr], m: int) -> List[sympy.Symbol]:
    """Names Y1..Ym for the flat output, avoiding every name of the system."""
    taken = {s.name for e in list(system.f) + list(outputs) for s in sympy.sympify(e).free_symbols}
    taken |= {s.name for s in list(system.states) + list(system.inputs)}
    for prefix in ("Y", "Z", "F", "y_flat"):
        names = [f"{prefix}{i + 1}" for i in range(m)]
        if not any(split_jet(sympy.Symbol(n))[0] == split_jet(sympy.Symbol(t))[0] for n in names for t in taken):
            return [sympy.Symbol(n) for n in names]
    return [sympy.Dummy(f"Y{i + 1}") for i in range(m)]          # pragma: no cover - every prefix taken


def _solve_one(eq: sympy.Expr, unknown: sympy.Symbol, oracle: GenericOracle, single: bool) -> Optional[sympy.Expr]:
    """unknown as a function of the other symbols of ``eq = 0``, or None."""
    size = _size(eq)
    if size > LINEAR_MAX_OPS:
        return None
    coeff = sympy.diff(eq, unknown)
    if unknown not in coeff.free_symbols:                   # linear in the unknown
        try:
            if oracle.is_zero(coeff):
                return None
        except SingularPoint:
            return None
        return -eq.xreplace({unknown: 0}) / coeff
    if not single or size > SOLVE_MAX_OPS:
        return None
    via_tan = _solve_through_tangent(eq, unknown)
    if via_tan is not None:
        return via_tan
    try:
        sols = sympy.solve(eq, unknown, dict=False, check=False, simplify=False)
    except (NotImplementedError, ValueError, TypeError, ZeroDivisionError):
        return None
    sols = [s for s in sols if unknown not in sympy.sympify(s).free_symbols]
    if not sols:
        return None
    return sorted(sols, key=lambda s: (sympy.count_ops(s), canonical(s)))[0]


def _solve_through_tangent(eq: sympy.Expr, unknown: sympy.Symbol) -> Optional[sympy.Expr]:
    """θ = atan(T) when eq depends on θ only through sin θ, cos θ, tan θ and, with sin θ = T cos θ,
    becomes cos θ^k · g(T) with g free of θ (e.g. a·sin θ − b·cos θ = 0 gives θ = atan(b/a))."""
    trig = {f for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan) if unknown in f.free_symbols}
    if not trig or any(f.args[0] != unknown for f in trig):
        return None
    T = sympy.Dummy("T")
    c = sympy.cos(unknown)
    e = sympy.together(eq.xreplace({sympy.tan(unknown): T, sympy.sin(unknown): T * c}))
    num = sympy.factor(sympy.numer(e))
    factors = sympy.Mul.make_args(num)
    rest = sympy.Mul(*[f for f in factors if not (f == c or (f.is_Pow and f.base == c))])
    if unknown in rest.free_symbols or T not in rest.free_symbols:
        return None
    try:
        sols = [x for x in sympy.solve(rest, T, check=False, simplify=False) if T not in x.free_symbols]
    except (NotImplementedError, ValueError, TypeError, ZeroDivisionError):
        return None
    if not sols:
        return None
    return sympy.atan(sorted(sols, key=lambda x: (sympy.count_ops(x), canonical(x)))[0])


def _size(e: sympy.Expr, limit: int = LINEAR_MAX_OPS) -> int:
    """Number of nodes of the expression tree, counted up to ``limit + 1`` (deterministic, and
    cheap even on the huge trees of high derivatives)."""
    n = 0
    for _ in sympy.preorder_traversal(e):
        n += 1
        if n > limit:
            break
    return n


def _depends(e: sympy.Expr, u: sympy.Symbol, oracle: GenericOracle) -> bool:
    """Whether e really depends on u (sympy keeps terms such as v·sin θ − v·cos θ·tan θ):
    e(u) − e(u*) ≢ 0 for a fresh symbol u*, decided at random points (no symbolic derivative)."""
    if u not in e.free_symbols:
        return False
    other = sympy.Symbol(u.name + "_other_value", **u.assumptions0)
    try:
        return not oracle.is_zero(e - e.xreplace({u: other}))
    except SingularPoint:
        return True


def _clean(e: sympy.Expr, symbols, oracle: GenericOracle) -> sympy.Expr:
    """e with the symbols it does not really depend on set to 0 (or 1 where 0 is singular)."""
    for u in sorted(set(symbols) & e.free_symbols, key=lambda s: s.name):
        if not _depends(e, u, oracle):
            for value in (0, 1):
                cand = e.xreplace({u: sympy.Integer(value)})
                if not cand.has(sympy.nan, sympy.zoo):
                    e = cand
                    break
    return e


def _display(e: sympy.Expr) -> sympy.Expr:
    if sympy.count_ops(e) > DISPLAY_MAX_OPS:
        return e
    try:
        s = sympy.simplify(e)
    except Exception:  # display only
        return e
    return s if sympy.count_ops(s) <= sympy.count_ops(e) else e


def parameterize(system: ExplicitSystem, outputs: Sequence[sympy.Expr], order: int, oracle: GenericOracle,
                 budget: float = DEFAULT_BUDGET) -> Dict:
    """φ, ψ for a flat output certified at ``order`` K, checked by substitution; JSON-ready.

    Returns ``{"found": True, "flat_symbols", "x": {state: φ}, "u": {input: ψ},
    "check": ...}`` or ``{"found": False, "reason": ...}``.
    """
    deadline = time.perf_counter() + budget
    outputs = [sympy.sympify(y) for y in outputs]
    m = system.m
    Ys = _flat_symbols(system, outputs, m)
    D = TotalDerivative(system)
    eqs: List[sympy.Expr] = []
    level = list(outputs)
    for k in range(order + 1):
        if any(_size(e) > LINEAR_MAX_OPS for e in level):
            return {"found": False, "reason": f"the derivatives of order {k} of the flat output exceed "
                                              f"{LINEAR_MAX_OPS} nodes: not solved"}
        eqs += [sympy.expand(e - jet_symbol(Y, k)) if e.is_polynomial() else e - jet_symbol(Y, k)
                for e, Y in zip(level, Ys)]
        if k < order:
            level = [D(e) for e in level]
    targets = list(system.states) + list(system.inputs)
    jets = set()
    for e in eqs:
        for s in e.free_symbols:
            b, kk = split_jet(s)
            if any(split_jet(u)[0] == b and kk > split_jet(u)[1] for u in system.inputs):
                jets.add(s)
    unknowns = targets + sorted(jets, key=lambda s: s.name)
    solved: Dict[sympy.Symbol, sympy.Expr] = {}
    try:
        remaining = list(eqs)
        while True:
            final = _back_substitute(solved)
            needed = [u for u in targets if u not in solved]
            needed += sorted({s for u in targets if u in final for s in final[u].free_symbols
                              if s in jets and s not in solved and _depends(final[u], s, oracle)},
                             key=lambda s: s.name)
            if not needed:
                break
            if time.perf_counter() > deadline:
                raise _OutOfBudget()
            step = _next_step(remaining, [u for u in unknowns if u not in solved], oracle, deadline)
            if step is None:
                return {"found": False, "reason": f"sympy could not solve the output equations for "
                                                  f"{', '.join(u.name for u in needed)}"}
            i, u, sol = step
            solved[u] = _clean(sympy.sympify(sol), unknowns, oracle)
            remaining = [sympy.sympify(e).xreplace({u: sol}) for j, e in enumerate(remaining) if j != i]
    except _OutOfBudget:
        return {"found": False, "reason": f"not found within the {budget:g} s budget"}
    flat_jets = {jet_symbol(Y, k) for Y in Ys for k in range(order + 2)}
    allowed = flat_jets | _parameter_symbols(system)
    for u in targets:
        final[u] = _clean(final[u], unknowns, oracle)
        extra = final[u].free_symbols - allowed
        if extra:
            return {"found": False, "reason": f"the solution for {u.name} still depends on "
                                              f"{', '.join(sorted(s.name for s in extra))}"}
    phi = {u: _clean(final[u], unknowns, oracle) for u in targets}
    check = _check(system, outputs, Ys, phi, order, oracle)
    if not check["ok"]:
        return {"found": False, "reason": f"the solution found by sympy fails the substitution check "
                                          f"({check['failed']})"}
    shown = {u: _display(e) for u, e in phi.items()} if time.perf_counter() < deadline else phi
    return {
        "found": True,
        "flat_symbols": {Y.name: canonical(y) for Y, y in zip(Ys, outputs)},
        "notation": f"{Ys[0].name}'' is the second derivative of {Ys[0].name}",
        "x": {u.name: canonical(shown[u]) for u in system.states},
        "u": {u.name: canonical(shown[u]) for u in system.inputs},
        "check": "x' = f(x, u) and y(x, u) = Y hold identically at the oracle's random jets of Y "
                 f"(seed {oracle.seed}, {oracle.points} points)",
    }


def _back_substitute(solved: Dict[sympy.Symbol, sympy.Expr]) -> Dict[sympy.Symbol, sympy.Expr]:
    """Solutions in the order found; each later one is free of the earlier unknowns."""
    final: Dict[sympy.Symbol, sympy.Expr] = {}
    for u, sol in reversed(list(solved.items())):
        final[u] = sympy.sympify(sol).xreplace(final)
    return final


def _parameter_symbols(system: ExplicitSystem) -> set:
    coords = set(system.states) | set(system.inputs)
    out = set()
    for e in system.f:
        for s in sympy.sympify(e).free_symbols:
            b, _ = split_jet(s)
            if s not in coords and not any(split_jet(u)[0] == b for u in system.inputs):
                out.add(s)
    return out


def _next_step(eqs: Sequence[sympy.Expr], live: Sequence[sympy.Symbol], oracle: GenericOracle, deadline: float):
    """(equation index, unknown, solution): single-unknown equations first, then linear ones, smallest first."""
    live_set = set(live)
    order_of = {u: i for i, u in enumerate(live)}
    ranked = []
    for i, e in enumerate(eqs):
        e = sympy.sympify(e)
        size = _size(e)
        if size > LINEAR_MAX_OPS:
            continue
        us = sorted((u for u in e.free_symbols & live_set if _depends(e, u, oracle)), key=lambda s: order_of[s])
        if us:
            ranked.append((len(us) > 1, size, i, us))
    ranked.sort(key=lambda r: (r[0], r[1], r[2]))
    for multi, _, i, us in ranked:
        for u in us:
            if time.perf_counter() > deadline:
                raise _OutOfBudget()
            sol = _solve_one(_clean(sympy.sympify(eqs[i]), live_set - {u}, oracle) if not multi
                             else sympy.sympify(eqs[i]), u, oracle, single=not multi)
            if sol is not None:
                return i, u, sol
    return None


def _check(system: ExplicitSystem, outputs, Ys, phi: Dict[sympy.Symbol, sympy.Expr], order: int,
           oracle: GenericOracle) -> Dict:
    """x' = f(x, u) and y(x, u) = Y under x = φ(Y), u = ψ(Y), at random jets of Y."""
    def dY(e: sympy.Expr) -> sympy.Expr:
        out = sympy.Integer(0)
        for s in e.free_symbols:
            b, k = split_jet(s)
            for Y in Ys:
                if b == Y.name:
                    out += sympy.diff(e, s) * jet_symbol(Y, k + 1)
        return out

    residuals = [dY(phi[x]) - sympy.sympify(f).xreplace(phi) for x, f in zip(system.states, system.f)]
    residuals += [sympy.sympify(y).xreplace(phi) - Y for y, Y in zip(outputs, Ys)]
    try:
        ok = oracle.all_zero(residuals)
    except SingularPoint:
        return {"ok": False, "failed": "no regular point"}
    return {"ok": ok, "failed": "" if ok else "a residual is nonzero at a random jet"}



def _parse_outputs(model, strings: Sequence[str]) -> Optional[List[sympy.Expr]]:
    """The canonical flat-output strings of a result, read back with the safe parser."""
    from ..model import Location
    from ..parser import parse_expression
    table = {s.name: s for s in list(model.states) + list(model.inputs) + list(model.variables)}
    table.update({p.name: p.symbol for p in model.parameters})
    for c in model.candidates:
        table.update({u.name: u for u in c.unknowns})
    try:
        return [parse_expression(text, table, Location(model.path, 0, 0), allow_derivatives=True)
                for text in strings]
    except Exception:  # noqa: BLE001 - an output we cannot read back is simply not parameterized
        return None


def attach_parameterization(model, result, options) -> None:
    """Add ``evidence["parameterization"]`` to a ``flat`` result (in place; never changes the verdict)."""
    from ..kernel.jets import ConversionError, model_to_explicit
    from .certificate import certify_flat_output
    if result.verdict != "flat" or not result.flat_output or "parameterization" in result.evidence:
        return
    oracle = options.oracle()
    outputs = _parse_outputs(model, result.flat_output)
    if outputs is None:
        result.evidence["parameterization"] = {"found": False, "reason": "the flat output could not be read back"}
        return
    try:
        system = model_to_explicit(model, oracle)
    except ConversionError as exc:
        result.evidence["parameterization"] = {"found": False, "reason": f"no explicit form: {exc}"}
        return
    try:
        cert = certify_flat_output(system, outputs, oracle, options.certificate_max_order + system.n)
        if not cert.ok:
            found = {"found": False, "reason": "the flat output is not certified on the model's explicit form "
                                               "(it was found on a prolonged or restricted system)"}
        else:
            found = parameterize(system, outputs, cert.order, oracle)
    except BaseException as exc:  # noqa: BLE001
        # The job's wall-clock limit (runner.JobTimeout, matched by name: the checks never import the
        # runner) may fire here; the verdict was reached within the limit, only the evidence is cut short.
        if type(exc).__name__ != "JobTimeout":
            raise
        found = {"found": False, "reason": "interrupted by the job's time limit (--timeout)"}
    result.evidence["parameterization"] = found
