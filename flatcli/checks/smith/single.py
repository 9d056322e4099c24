"""One input, decided by values: Lévine 2011, Corollary 5 (ω ∧ dω = 0) without the Smith decomposition.

For an explicit system ẋ = f(x, u) with one input whose tangent system is controllable
(:mod:`flatcli.checks.tangent`), the variational module is free of rank 1 and a basis is

    ω = λ·dx,   λ·B_j = 0 for j = 0 … n−2,   B_0 = ∂f/∂u,  B_{j+1} = (∂f/∂x)·B_j − Ḃ_j

(z = λ·δx: ż = (λ̇ + λA)·δx and (λ̇ + λA)·B_j = d/dt(λB_j) + λB_{j+1}, so z, ż, …, z^(n−1) span δx
and z^(n) brings δu with the coefficient λB_{n−1} ≠ 0: the Kalman-type construction of the
flat output of a controllable time-varying linear system, Silverman–Meadows 1967).  Any other basis
is a unit (a nonzero function) times ω, so Corollary 5 (flat ⇔ Ω closed ⇔ ω ∧ dω = 0) can be
decided on this ω.

Nothing is simplified: the B_j are raw sympy derivatives; λ and its gradient are computed at the
oracle's seeded points, exactly in GF(p), from the values and exact gradients of the B_j
(:func:`flatcli.checks.smith.span.point_gradients`; dλ from λT = 0 by implicit differentiation).
A nonzero coefficient of ω ∧ dω at one point proves ω ∧ dω ≠ 0 (a rational function with a
nonzero value is not zero); zero at every seeded point is the generic answer (DESIGN §1).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import sympy

from ...kernel.generic import PRIME
from ...kernel.jets import ExplicitSystem
from ...kernel.ore_diff import jet_derivative
from ...kernel.series import NoSeries
from .forms import JetForms
from .span import point_gradients

THEOREM_VALUES = ("Lévine 2011, Corollary 5: with one input, flatness is equivalent to ω ∧ dω = 0 for the "
                  "variational flat output ω = λ·dx, λ·B_j = 0 (j ≤ n−2), B_0 = ∂f/∂u, B_{j+1} = "
                  "(∂f/∂x)·B_j − Ḃ_j (its tangent system controllable); decided at seeded points in GF(p)")


@dataclass
class SingleInputForm:
    """Outcome of :func:`single_input_closedness`: ``closed`` at every point used, or a point index
    where a coefficient of ω ∧ dω is nonzero."""
    closed: bool
    points: int
    witness: Optional[int] = None


def kalman_columns(system: ExplicitSystem) -> List[List[sympy.Expr]]:
    """B_0 … B_{n−2} (raw sympy expressions, columns of length n) of a single-input system."""
    f = [sympy.sympify(e) for e in system.f]
    xs, (u,) = list(system.states), list(system.inputs)
    D = jet_derivative(system)
    A = [[sympy.diff(fi, x) for x in xs] for fi in f]
    cols = [[sympy.diff(fi, u) for fi in f]]
    for _ in range(len(xs) - 2):
        b = cols[-1]
        cols.append([sum((A[i][j] * b[j] for j in range(len(xs))), sympy.Integer(0)) - D(b[i])
                     for i in range(len(xs))])
    return cols


def _solve_row(T: List[List[int]], rhs: List[int]) -> Optional[List[int]]:
    """y with y·T = rhs mod p for a square T, or None when T is singular mod p."""
    n = len(T)
    M = [[T[j][i] % PRIME for j in range(n)] + [rhs[i] % PRIME] for i in range(n)]   # Tᵀ | rhs
    for c in range(n):
        r = next((r for r in range(c, n) if M[r][c]), None)
        if r is None:
            return None
        M[c], M[r] = M[r], M[c]
        inv = pow(M[c][c], PRIME - 2, PRIME)
        M[c] = [v * inv % PRIME for v in M[c]]
        for r2 in range(n):
            if r2 != c and M[r2][c]:
                k = M[r2][c]
                M[r2] = [(a - k * b) % PRIME for a, b in zip(M[r2], M[c])]
    return [M[i][n] for i in range(n)]


def _lambda_at(vals: List[List[List[int]]], n: int, ncoord: int):
    """λ (λ_k = 1) and its gradient ∂λ/∂z_c at one point, from T = (B_0 … B_{n−2}) and ∂T (dual values
    vals[i][j] = [T_ij, ∂T_ij/∂z_1, …]); None when no k leaves an invertible T_{¬k}."""
    for k in range(n):
        rows = [i for i in range(n) if i != k]
        Tk = [[vals[i][j][0] for j in range(n - 1)] for i in rows]
        sol = _solve_row(Tk, [-vals[k][j][0] for j in range(n - 1)])
        if sol is None:
            continue
        lam = [0] * n
        lam[k] = 1
        for s, i in enumerate(rows):
            lam[i] = sol[s]
        grad = []
        for c in range(1, ncoord + 1):          # ∂λ_{¬k}·T_{¬k} = −λ·∂T  (λ_k constant)
            rhs = [-sum(lam[i] * vals[i][j][c] for i in range(n)) for j in range(n - 1)]
            g = _solve_row(Tk, rhs)
            dl = [0] * n
            for s, i in enumerate(rows):
                dl[i] = g[s]
            grad.append(dl)
        return lam, grad
    return None


def _wedge_nonzero(lam: Sequence[int], grad: Sequence[Sequence[int]], state_idx: Sequence[int],
                   ncoord: int) -> bool:
    """Whether ω ∧ dω ≠ 0 mod p at the point: ω = Σ λ_i dz_{s(i)}, dω_ab = ∂_a ω_b − ∂_b ω_a."""
    w = [0] * ncoord
    for i, c in enumerate(state_idx):
        w[c] = lam[i] % PRIME

    def d(a, b):
        ob = sum(grad[a][i] for i, c in enumerate(state_idx) if c == b)
        oa = sum(grad[b][i] for i, c in enumerate(state_idx) if c == a)
        return (ob - oa) % PRIME
    dw: Dict = {(a, b): d(a, b) for a, b in itertools.combinations(range(ncoord), 2)}
    for a, b, c in itertools.combinations(range(ncoord), 3):
        if (w[a] * dw[(b, c)] - w[b] * dw[(a, c)] + w[c] * dw[(a, b)]) % PRIME:
            return True
    return False


def single_input_closedness(F: JetForms) -> Optional[SingleInputForm]:
    """Decide ω ∧ dω = 0 at the oracle's points (Corollary 5, see the module docstring); None when an
    expression is outside the series evaluator or no point has an invertible T_{¬k}."""
    system = F.system
    n = len(system.states)
    if len(system.inputs) != 1 or n < 2:
        return None
    cols = kalman_columns(system)
    exprs = [cols[j][i] for i in range(n) for j in range(n - 1)]
    try:
        pts = point_gradients(F, exprs, list(system.states) + list(system.inputs))
    except NoSeries:
        return None
    used = 0
    for p_i, (gi, flat) in enumerate(pts):
        ncoord = len(flat[0]) - 1
        vals = [[flat[i * (n - 1) + j] for j in range(n - 1)] for i in range(n)]
        got = _lambda_at(vals, n, ncoord)
        if got is None:
            continue
        used += 1
        lam, grad = got
        state_idx = [gi[x] - 1 for x in system.states]
        if _wedge_nonzero(lam, grad, state_idx, ncoord):
            return SingleInputForm(False, used, p_i)
    return SingleInputForm(True, used) if used else None
