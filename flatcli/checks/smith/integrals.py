"""First integrals of an integrable codistribution (Frobenius; Lévine 2011 §4.4, step
"integrate dy = Mω"): normalised closed forms integrated by quadratures, integrating factors
among the coefficients' factors.  Heuristic and sound: every result is checked by the oracle.
"""
from __future__ import annotations
from typing import Callable, Dict, List, Optional, Sequence, Tuple
import itertools

import sympy

from ...kernel.generic import PRIME
from ...kernel.ore import ops as expr_ops
from ...kernel.series import NoSeries
from .forms import Form, JetForms, ONE, ZERO
from .span import echelon, point_gradients, span_rank


def _base_value(expr: sympy.Expr, var: sympy.Symbol) -> Optional[sympy.Expr]:
    """expr with var set to a regular base value (0, 1, 2, ...)."""
    for b in (0, 1, 2, 3, -1, sympy.Rational(1, 2)):
        try:
            v = expr.subs(var, b)
        except (ZeroDivisionError, ValueError):
            continue
        if v.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            continue
        return v
    return None


INTEGRAND_SIZE_LIMIT = 300   # sympy.integrate is not attempted on larger integrands (deterministic bound)


class IntegrandTooLarge(Exception):
    """A quadrature was skipped: the integrand exceeds ``INTEGRAND_SIZE_LIMIT`` operations."""


def integrate1(g: sympy.Expr, v: sympy.Symbol) -> Optional[sympy.Expr]:
    """∫ g dv by sympy (heuristic; the result is checked by the caller), None if it fails.

    Raises :class:`IntegrandTooLarge` above the size bound (sympy's integrator has no
    work limit of its own and may run for minutes on large trigonometric integrands).
    """
    g = sympy.sympify(g)
    if g == 0:
        return ZERO
    if v not in g.free_symbols:
        return g * v
    if expr_ops(g) > INTEGRAND_SIZE_LIMIT:
        raise IntegrandTooLarge(v.name)
    for pre in (lambda e: e, sympy.cancel, sympy.trigsimp, sympy.simplify):
        try:
            h = sympy.integrate(pre(g), v)
        except Exception:  # sympy's integrator may raise on hard inputs: try the next form
            continue
        if h.has(sympy.Integral) or h.has(sympy.Piecewise):
            continue
        return h
    return None


def integrate_closed(F: JetForms, alpha: Dict[sympy.Symbol, sympy.Expr],
                     params: Sequence[sympy.Symbol] = ()) -> Optional[sympy.Expr]:
    """f with ∂f/∂z = alpha[z] for the non-parameter coordinates (alpha closed in them).

    Coordinates in ``params`` are held fixed (they are first integrals already).
    """
    params = set(params)
    order = sorted([c for c in alpha if c not in params], key=lambda c: (F.level(c), c.name))
    done: List[sympy.Symbol] = []
    f = ZERO
    for v in order:
        g = alpha[v] - sympy.diff(f, v)
        g = F.simp(g)
        for w in done:                    # g does not depend on w (closedness): drop it exactly
            if w in g.free_symbols:
                g2 = _base_value(g, w)
                if g2 is None:
                    return None
                g = F.simp(g2)
        h = integrate1(g, v)
        if h is None:
            return None
        f = f + h
        done.append(v)
    return f


def _normalized(F: JetForms, rows: Sequence[Dict[sympy.Symbol, sympy.Expr]],
                pivots: Sequence[sympy.Symbol]) -> Optional[List[Dict[sympy.Symbol, sympy.Expr]]]:
    """The basis α_c (c ∈ pivots) of span(rows) with α_c(∂/∂c') = δ_cc' for c' ∈ pivots."""
    r = len(pivots)
    A = [[row.get(c, ZERO) for c in pivots] for row in rows]
    if F.oracle.rank(A) < r:
        return None
    # LU with oracle pivots (sympy's inv() would verify invertibility with simplify)
    Ainv = sympy.Matrix(A).LUsolve(sympy.eye(r), iszerofunc=F.oracle.is_zero)
    out = []
    for i in range(r):
        acc: Dict[sympy.Symbol, sympy.Expr] = {}
        for k, row in enumerate(rows):
            w = Ainv[i, k]
            if w == 0:
                continue
            for c, v in row.items():
                acc[c] = acc.get(c, ZERO) + w * v
        acc = {c: F.simp(v) for c, v in acc.items()}
        for j, c in enumerate(pivots):
            acc[c] = ONE if i == j else ZERO
        out.append({c: v for c, v in acc.items() if v != 0 and (c in pivots or not F.oracle.is_zero(v))})
    return out


def is_closed(F: JetForms, a: Dict[sympy.Symbol, sympy.Expr], frozen: Sequence[sympy.Symbol]) -> bool:
    """d a = 0 in the coordinates not in ``frozen`` (those are held constant).

    Decided from exact GF(p) gradients at the oracle's points (∂a_q/∂p = ∂a_p/∂q); sympy
    derivatives and the oracle only for expressions outside the series evaluator.
    """
    vars_ = sorted((set(a) | {s for v in a.values() for s in F.coords(v)}) - set(frozen), key=lambda c: c.name)
    try:
        pts = point_gradients(F, [a.get(v, ZERO) for v in vars_], vars_)
    except NoSeries:
        pts = None
    if pts is not None:
        for gi, vals in pts:
            for i in range(len(vars_)):
                for j in range(i + 1, len(vars_)):
                    if (vals[j][gi[vars_[i]]] - vals[i][gi[vars_[j]]]) % PRIME:
                        return False
        return True
    exprs = []
    for i in range(len(vars_)):
        for j in range(i + 1, len(vars_)):
            p, q = vars_[i], vars_[j]
            e = sympy.diff(a.get(q, ZERO), p) - sympy.diff(a.get(p, ZERO), q)
            if e != 0:
                exprs.append(e)
    return F.oracle.all_zero(exprs)


FACTOR_SIZE_LIMIT = 200      # coefficients larger than this are not factored for integrating-factor candidates


def _integrating_factor(F: JetForms, a: Dict[sympy.Symbol, sympy.Expr], frozen: Sequence[sympy.Symbol],
                        max_trials: int = 81) -> Optional[sympy.Expr]:
    """λ with d(λ a) = 0 (frozen coordinates held constant), among products of the
    irreducible factors of the coefficients' numerators and denominators (powers -1, 0, 1, 2)."""
    factors = []
    for v in a.values():
        if expr_ops(v) > FACTOR_SIZE_LIMIT:        # factor_list is not attempted on large coefficients
            continue
        num, den = sympy.fraction(sympy.together(v))
        for part in (num, den):
            try:
                _, fl = sympy.factor_list(part)
            except (sympy.PolynomialError, NotImplementedError, TypeError, ValueError):
                continue
            for fac, _mult in fl:
                if F.coords(fac) and fac not in factors:
                    factors.append(fac)
    factors = sorted(factors, key=lambda e: (expr_ops(e), sympy.default_sort_key(e)))[:4]
    trials = 0
    for exps in sorted(itertools.product((0, 1, -1, 2), repeat=len(factors)),
                       key=lambda es: (sum(abs(e) for e in es), es)):
        if not any(exps):
            continue
        trials += 1
        if trials > max_trials:
            break
        lam = sympy.Mul(*[f ** e for f, e in zip(factors, exps)])
        b = {c: lam * v for c, v in a.items()}
        if is_closed(F, b, frozen):
            return lam
    return None


def first_integrals(F: JetForms, basis: Sequence[Form], max_pivot_sets: int = 60,
                    stats: Optional[Dict[str, int]] = None) -> List[sympy.Expr]:
    """Independent functions f with df in the (integrable) span of ``basis``.

    Heuristic and sound (every result is checked by the oracle: df in the span,
    independent of the others), may return fewer functions than the rank:

    * coordinates c with dc in the span are first integrals ("frozen");
    * the span is filtered by jet level (echelon form, highest level first);
      for each level L, the part involving coordinates of level ≤ L is
      normalised on pivot sets of its coordinates (frozen ones held constant)
      and every normalised form that is closed is integrated by quadratures.
    """
    rows, piv = echelon(F, basis)
    if not rows:
        return []
    span = list(rows)
    found: List[sympy.Expr] = []
    found_d: List[Form] = []

    def accept(f) -> bool:
        f = sympy.sympify(f)
        df = F.d(f)
        if not df or span_rank(F, span + [df]) > len(span):
            return False
        if found_d and span_rank(F, found_d + [df]) <= len(found_d):
            return False
        found.append(f)
        found_d.append(df)
        return True

    support = F.support(span)
    frozen = [c for c in sorted(support, key=lambda c: (F.level(c), c.name))
              if span_rank(F, span + [{(c,): ONE}]) == len(span)]
    for c in frozen:
        accept(c)
    levels = sorted({F.level(p) for p in piv})
    for L in levels:
        sub = [r for r, p in zip(rows, piv) if F.level(p) <= L]
        # drop the frozen directions: the forms on the level sets of the frozen coordinates
        subp = [p for p in piv if F.level(p) <= L]
        red, redp = [], []
        for r, p in zip(sub, subp):
            x = {I[0]: v for I, v in r.items() if I[0] not in frozen}
            if x:
                red.append(x)
                redp.append(p)
        if not red:
            continue
        rr = F.oracle.rank([[r.get(c, ZERO) for c in F.support([{(k,): v for k, v in x.items()} for x in red])]
                            for r in red])
        if rr == 0:
            continue
        target = len([p for p in piv if F.level(p) <= L])
        if len(found) >= target:
            continue
        # an independent subset of the reduced rows
        cols = sorted({c for r in red for c in r}, key=lambda c: (F.level(c), c.name))
        idx = F.oracle.independent_rows([[r.get(c, ZERO) for c in cols] for r in red])
        red = [red[i] for i in idx]
        natural = tuple(redp[i] for i in idx)
        _integrate_level(F, red, cols, natural, frozen, target, found, accept, max_pivot_sets, stats)
    return found


def _integrate_level(F: JetForms, red: List[Dict], cols: List[sympy.Symbol], natural: Tuple[sympy.Symbol, ...],
                     frozen: Sequence[sympy.Symbol], target: int, found: List[sympy.Expr],
                     accept: Callable[[sympy.Expr], bool], max_pivot_sets: int,
                     stats: Optional[Dict[str, int]]) -> None:
    """One jet level of :func:`first_integrals`: the reduced rows ``red`` normalised on pivot sets
    (the natural one first), closed normal forms integrated by quadratures (then, second pass, with an
    integrating factor); every function found is handed to ``accept`` until ``target`` are found."""
    normals: List[List[Dict]] = []
    for use_factor in (False, True):           # closed normalisations first, then integrating factors
        sets = itertools.chain([natural] if all(p not in frozen for p in natural) else [],
                               (S for S in itertools.combinations(cols, len(red)) if set(S) != set(natural)))
        for n_set, S in enumerate(sets):
            if len(found) >= target or n_set >= max_pivot_sets:
                break
            if n_set >= len(normals):
                normals.append(_normalized(F, red, S))
            normal = normals[n_set]
            if normal is None:
                continue
            for a in normal:
                if len(found) >= target:
                    break
                if not is_closed(F, a, frozen):
                    if not use_factor:
                        continue
                    lam = _integrating_factor(F, a, frozen)
                    if lam is None:
                        continue
                    a = {c: F.simp(lam * v) for c, v in a.items()}
                elif use_factor:
                    continue
                try:
                    f = integrate_closed(F, a, frozen)
                except IntegrandTooLarge:
                    if stats is not None:
                        stats["quadratures_skipped_size"] = stats.get("quadratures_skipped_size", 0) + 1
                    continue
                if f is not None:
                    accept(f)
