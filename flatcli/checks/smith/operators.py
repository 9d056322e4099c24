"""Operators Σ_α μ_α ∧ D^α with form coefficients: products and 𝔡 (Lévine 2011 §4.5, μ = −M⁻¹𝔡(M);
Antritter–Lévine 2008 §4.3, formulas (21)-(30))."""
from __future__ import annotations
from math import comb
from typing import List, Sequence

from ...kernel.ore import OreAlgebra, OrePoly
from .forms import Form, JetForms


FormOp = List[Form]   # Σ_α μ_α ∧ D^α  (coefficients are p-forms)


class FormOps:
    """Products and 𝔡 of matrices of operators with function or form coefficients."""

    def __init__(self, F: JetForms, R: OreAlgebra):
        self.F = F
        self.R = R

    def lift_poly(self, p: OrePoly) -> FormOp:
        """The Ore polynomial Σ a_k D^k as an operator with 0-form coefficients."""
        return [{(): c} if c != 0 else {} for c in p.coeffs]

    def frak_d_poly(self, p: OrePoly) -> FormOp:
        """𝔡 of a polynomial: Σ d(a_α) D^α."""
        return [self.F.d(c) for c in p.coeffs]

    def frak_d(self, mu: FormOp) -> FormOp:
        """𝔡 of an operator: d applied to every coefficient (Lévine 2011 §4.5)."""
        return [self.F.dform(c) for c in mu]

    def mul(self, a: FormOp, b: FormOp) -> FormOp:
        """(Σ a_i D^i)(Σ b_j D^j) = Σ C(i,l) a_i ∧ (D^(i-l) b_j) D^(j+l)."""
        F = self.F
        out: List[List[Form]] = [[] for _ in range(max(len(a) + len(b) - 1, 0))]
        for i, ai in enumerate(a):
            if not ai:
                continue
            for j, bj in enumerate(b):
                if not bj:
                    continue
                for l in range(i + 1):
                    bd = F.lie_k(bj, i - l)
                    if not bd:
                        continue
                    out[j + l].append(F.scale(comb(i, l), F.wedge(ai, bd)))
        return [F.add(*terms) if terms else {} for terms in out]

    def add(self, a: FormOp, b: FormOp, sign: int = 1) -> FormOp:
        """a + sign·b, degree by degree."""
        n = max(len(a), len(b))
        return [self.F.add(a[k] if k < len(a) else {}, b[k] if k < len(b) else {}, coeffs=[1, sign])
                for k in range(n)]

    def matmul(self, A: List[List[FormOp]], B: List[List[FormOp]]) -> List[List[FormOp]]:
        """The product of two matrices of operators."""
        out = []
        for i in range(len(A)):
            row = []
            for j in range(len(B[0])):
                acc: FormOp = []
                for l in range(len(B)):
                    acc = self.add(acc, self.mul(A[i][l], B[l][j]))
                row.append(acc)
            out.append(row)
        return out

    def apply(self, A: List[List[FormOp]], vec: Sequence[Form]) -> List[Form]:
        """(A κ)_i = Σ_j Σ_α A_ij,α ∧ D^α κ_j."""
        F = self.F
        out = []
        for row in A:
            terms = []
            for j, op in enumerate(row):
                for alpha, c in enumerate(op):
                    if c:
                        terms.append(F.wedge(c, F.lie_k(vec[j], alpha)))
            out.append(F.add(*terms) if terms else {})
        return out

    def is_zero(self, A: List[List[FormOp]]) -> bool:
        """Whether every coefficient of every entry vanishes (generic oracle)."""
        vals = [v for row in A for op in row for c in op for v in c.values()]
        return self.F.oracle.all_zero(vals)
