"""Linear algebra of 1-forms over the differential field K and the derived flag
(Lévine 2011 §4.4, strong closedness: the largest integrable sub-codistribution of W_k).

Pivots and ranks are decided by the generic oracle (exact GF(p) values); Frobenius
columns from exact GF(p) gradients (:func:`point_gradients`), no symbolic derivative.
"""
from __future__ import annotations
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ...kernel.generic import PRIME, PointMatrix, rank_at
from ...kernel.ore import ops as expr_ops
from ...kernel.ore_values import input_jet_depth
from ...kernel.series import NoSeries
from ...kernel.series_ext import oracle_point_duals
from .forms import Form, JetForms, ONE, ZERO


def _cost(e: sympy.Expr) -> Tuple[int, int]:
    e = sympy.sympify(e)
    return (0 if e.is_number else 1, expr_ops(e))


def echelon(F: JetForms, forms: Sequence[Form]) -> Tuple[List[Form], List[sympy.Symbol]]:
    """Reduced echelon basis (pivot coefficient 1) of the K-span of 1-forms.

    Pivot columns are taken by decreasing jet level; within a level the entry
    with the simplest coefficient (a constant first) is preferred, then the
    later coordinate name.  Returns (basis, pivot coordinates).
    """
    rows = [dict((I[0], v) for I, v in f.items()) for f in forms]
    rows = [r for r in rows if r]
    coords = sorted({c for r in rows for c in r}, key=lambda c: (-F.level(c), c.name))
    levels = sorted({F.level(c) for c in coords}, reverse=True)
    free = list(range(len(rows)))
    basis: List[Dict] = []
    pivots: List[sympy.Symbol] = []
    zero_cache: Dict[sympy.Expr, bool] = {}

    def nz(v):
        if v == 0:
            return False
        hit = zero_cache.get(v)
        if hit is None:
            hit = F.oracle.is_zero(v)
            zero_cache[v] = hit
        return not hit

    for lev in levels:
        cols = [c for c in coords if F.level(c) == lev]
        while True:
            best = None
            for i in free:
                for c in cols:
                    if c in pivots:
                        continue
                    v = rows[i].get(c, ZERO)
                    if not nz(v):
                        continue
                    key = (_cost(v), tuple(-ord(ch) for ch in c.name), i)
                    if best is None or key < best[0]:
                        best = (key, i, c)
            if best is None:
                break
            _, i, c = best
            piv = rows[i][c]
            rows[i] = {k: F.simp(v / piv) for k, v in rows[i].items()}
            rows[i][c] = ONE
            for j in range(len(rows)):
                if j == i:
                    continue
                f = rows[j].get(c, ZERO)
                if f == 0:
                    continue
                new = dict(rows[j])
                for k, v in rows[i].items():
                    new[k] = F.simp(new.get(k, ZERO) - f * v)
                new[c] = ZERO
                rows[j] = {k: v for k, v in new.items() if v != 0}
            free.remove(i)
            pivots.append(c)
            basis.append(i)
    out = []
    for i in basis:
        r = {k: v for k, v in rows[i].items() if k == pivots[basis.index(i)] or nz(v)}
        out.append({(k,): v for k, v in r.items()})
    return out, pivots


def _matrix(F: JetForms, forms: Sequence[Form], coords: Sequence[sympy.Symbol]) -> List[List[sympy.Expr]]:
    return [[f.get((c,), ZERO) for c in coords] for f in forms]


def span_rank(F: JetForms, forms: Sequence[Form]) -> int:
    """The rank over K of the 1-forms (generic oracle on their coefficient matrix)."""
    coords = F.support(forms)
    if not forms or not coords:
        return 0
    return F.oracle.rank(_matrix(F, forms, coords))


def solve_in_span(F: JetForms, basis: Sequence[Form], target: Form) -> Optional[List[sympy.Expr]]:
    """Coefficients c with Σ c_i basis_i = target, or None if target is not in the span.

    ``basis`` must be independent.
    """
    coords = F.support(list(basis) + [target])
    B = _matrix(F, basis, coords)
    t = [target.get((c,), ZERO) for c in coords]
    r = len(basis)
    if F.oracle.rank(B + [t]) > r:
        return None
    # r independent columns: rows of B^T
    BT = [[B[i][j] for i in range(r)] for j in range(len(coords))]
    cols = F.oracle.independent_rows(BT)[:r]
    A = sympy.Matrix([[B[i][j] for j in cols] for i in range(r)])        # r×r
    rhs = sympy.Matrix([[t[j] for j in cols]])                               # 1×r
    sol = A.T.LUsolve(rhs.T, iszerofunc=F.oracle.is_zero)      # pivots decided by the oracle
    c = [F.simp(x) for x in sol]
    # Σ c_i basis_i − target = 0, decided by the oracle on the raw sums (no normalisation needed)
    check = [sum((ci * b.get((z,), ZERO) for ci, b in zip(c, basis)), ZERO) - target.get((z,), ZERO)
             for z in coords]
    if not F.oracle.all_zero(check):  # pragma: no cover - a generic LU pivot vanished
        return None
    return c


def left_kernel(F: JetForms, C: List[List[sympy.Expr]]) -> List[List[sympy.Expr]]:
    """A basis of {c : c·C = 0} over K (rows of coefficients)."""
    r = len(C)
    if r == 0:
        return []
    if not C[0]:
        return [[ONE if i == j else ZERO for j in range(r)] for i in range(r)]
    rank = F.oracle.rank(C)
    if rank == 0:
        return [[ONE if i == j else ZERO for j in range(r)] for i in range(r)]
    CT = [[C[i][j] for i in range(r)] for j in range(len(C[0]))]
    cols = F.oracle.independent_rows(CT)[:rank]
    Cs = [[C[i][j] for j in cols] for i in range(r)]
    rows = F.oracle.independent_rows(Cs)[:rank]
    B = sympy.Matrix([Cs[i] for i in rows])                       # rank×rank, invertible
    out = []
    for k in range(r):
        if k in rows:
            continue
        y = B.T.LUsolve(sympy.Matrix(Cs[k]), iszerofunc=F.oracle.is_zero)     # y·B = Cs[k]
        c = [ZERO] * r
        c[k] = ONE
        for s, i in enumerate(rows):
            c[i] = F.simp(-y[s])
        out.append(c)
    check = [sum((c[i] * C[i][j] for i in range(r)), ZERO) for c in out for j in range(len(C[0]))]
    if not F.oracle.all_zero(check):  # pragma: no cover - the oracle chose an invertible block
        raise ArithmeticError("left kernel: the computed combinations do not annihilate C")
    return out


def _x_apply(A, piv, j, f) -> sympy.Expr:
    """X_j(f) = ∂f/∂z_j − Σ_i a_ij ∂f/∂z_{p_i} (kernel field of the echelon basis)."""
    out = sympy.diff(f, j)
    for i, p in enumerate(piv):
        a = A[i].get(j, ZERO)
        if a != 0:
            out -= a * sympy.diff(f, p)
    return out


def point_gradients(F: JetForms, exprs: Sequence[sympy.Expr],
                    extra: Sequence[sympy.Symbol] = ()) -> List[Tuple[Dict[sympy.Symbol, int], List[list]]]:
    """Exact values and gradients in GF(p) of ``exprs`` at the oracle's regular points.

    Per point: (index of each jet coordinate in a dual vector, dual values [v, ∂v/∂z_1, ...]);
    the same seeded points as :class:`GenericOracle` (a point where an expression is singular is
    skipped).  No symbolic derivative is built.  Raises NoSeries when an expression is outside the
    series evaluator or no regular point is found.  ``extra``: coordinates that must get an index.
    """
    exprs = [sympy.sympify(e) for e in exprs]
    depth = max(input_jet_depth(F.system, exprs), input_jet_depth(F.system, extra))
    out = oracle_point_duals(F.system, F.oracle, exprs, depth)     # GF(p), or GF(p^L) for √3 (series_ext)
    if not out:
        raise NoSeries("no regular point")
    return out


def _frobenius_columns(F: JetForms, W: List[Form], piv: List[sympy.Symbol], N: List[sympy.Symbol]):
    """Pairs (j, k) of non-pivot coordinates whose Frobenius columns dβ_l(X_j, X_k) = X_j(a_lk) − X_k(a_lj)
    are a basis of the column space, decided at the oracle's points from exact gradients in GF(p)
    (no symbolic differentiation).  Empty list: W is integrable.  Raises NoSeries when an expression
    is outside the evaluator."""
    pairs = [(N[a], N[b]) for a in range(len(N)) for b in range(a + 1, len(N))]
    if not pairs:
        return []
    exprs = [b.get((j,), ZERO) for b in W for j in N]
    mats = []
    for gi, flat in point_gradients(F, exprs, list(piv) + list(N)):
        vals = [{j: flat[l * len(N) + t] for t, j in enumerate(N)} for l in range(len(W))]
        rows = []
        for l in range(len(W)):
            row = []
            for (j, k) in pairs:
                def X(jj, g):       # X_jj applied to the function with dual value g
                    out = g[gi[jj]]
                    for i, p_ in enumerate(piv):
                        a = vals[i][jj][0]
                        if a:
                            out -= a * g[gi[p_]]
                    return out
                row.append((X(j, vals[l][k]) - X(k, vals[l][j])) % PRIME)
            rows.append(row)
        mats.append(rows)
    if not mats:
        raise NoSeries("no regular point")
    best = max(mats, key=lambda M: rank_at(PointMatrix(M, True, PRIME)))
    rank = rank_at(PointMatrix(best, True, PRIME))
    if rank == 0:
        return []
    chosen: List[int] = []
    T = [[best[l][c] for l in range(len(W))] for c in range(len(pairs))]
    for c in range(len(pairs)):
        if rank_at(PointMatrix([T[i] for i in chosen + [c]], True, PRIME)) == len(chosen) + 1:
            chosen.append(c)
            if len(chosen) == rank:
                break
    return [pairs[c] for c in chosen]


def derived_flag_limit(F: JetForms, forms: Sequence[Form], min_dim: int = 0) -> Tuple[List[Form], List[int]]:
    """The last term of the derived flag of span{forms}: its largest integrable sub-codistribution.

    W⁽ⁱ⁺¹⁾ = {α ∈ W⁽ⁱ⁾ : dα ≡ 0 mod W⁽ⁱ⁾}, computed on the kernel vector
    fields X_j = ∂_j − Σ a_ij ∂_{p_i} of the echelon basis β_i = dz_{p_i} + Σ a_ij dz_j.
    Returns (basis of the limit, dimensions of the flag).  As soon as a term of
    the flag has dimension < ``min_dim`` the computation stops (the last
    dimension is then an upper bound of the limit's) and the basis is empty.
    """
    W, piv = echelon(F, forms)
    dims = [len(W)]
    while W:
        if len(W) < min_dim:
            return [], dims
        coords = F.support(W)
        N = [c for c in coords if c not in piv]
        try:
            cols_idx = _frobenius_columns(F, W, piv, N)
        except NoSeries:
            cols_idx = None
        if cols_idx is not None:
            if not cols_idx:                    # dβ ≡ 0 mod W for every β: integrable
                break
            if len(W) - len(cols_idx) < min_dim:
                dims.append(len(W) - len(cols_idx))
                return [], dims
            A = [{c: b.get((c,), ZERO) for c in N} for b in W]
            C = []
            for b_l in range(len(W)):
                row = []
                for (j, k) in cols_idx:
                    row.append(_x_apply(A, piv, j, A[b_l][k]) - _x_apply(A, piv, k, A[b_l][j]))
                C.append(row)
            W, piv = _next_flag_term(F, W, C)
            dims.append(len(W))
            continue
        dW = [F.dform(b, simplify=False) for b in W]
        coords = F.support(W)                       # d does not bring new coordinates
        N = [c for c in coords if c not in piv]
        X = {}
        for j in N:
            v = {j: ONE}
            for b, p in zip(W, piv):
                a = b.get((j,), ZERO)
                if a != 0:
                    v[p] = -a
            X[j] = v
        cols: List[List[sympy.Expr]] = []
        for a_i in range(len(N)):
            for b_i in range(a_i + 1, len(N)):
                Xa, Xb = X[N[a_i]], X[N[b_i]]
                col = []
                for om in dW:
                    val = ZERO
                    for (s, t), w in om.items():
                        xs, xt = Xa.get(s, ZERO), Xa.get(t, ZERO)
                        ys, yt = Xb.get(s, ZERO), Xb.get(t, ZERO)
                        val += w * (xs * yt - xt * ys)
                    col.append(val)
                if any(x != 0 for x in col):
                    cols.append(col)
        if not cols:
            break
        C = [[cols[j][i] for j in range(len(cols))] for i in range(len(W))]
        rank = F.oracle.rank(C)
        if rank == 0:
            break
        if len(W) - rank < min_dim:
            dims.append(len(W) - rank)
            return [], dims
        W, piv = _next_flag_term(F, W, C)
        dims.append(len(W))
    return W, dims


def _next_flag_term(F: JetForms, W: List[Form], C) -> Tuple[List[Form], List[sympy.Symbol]]:
    """The forms of span W whose dβ vanish mod W (left kernel of the Frobenius columns C), in
    echelon form; ([], []) when none is left."""
    new = [f for f in (F.add(*W, coeffs=c) for c in left_kernel(F, C)) if f]
    return echelon(F, new) if new else ([], [])
