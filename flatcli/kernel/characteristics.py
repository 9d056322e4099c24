"""The Cauchy characteristic of a distribution at points, and its first integrals.

The Cauchy characteristic of Δ = span{W_1, ..., W_r} is C(Δ) = {X ∈ Δ : [X, Δ] ⊂ Δ}
(Bryant-Chern-Gardner-Goldschmidt-Griffiths, Exterior Differential Systems, 1991, Ch. II §2).
For X = Σ c_i W_i the condition [X, W_j] ∈ Δ reads Σ c_i [W_i, W_j] ≡ 0 mod Δ (the terms
W_j(c_i) W_i lie in Δ), so it is C∞-linear in c: at a point p, C(Δ)(p) is the kernel of the
linear map c ↦ (Σ_i c_i [W_i, W_j](p) mod Δ(p))_j, computed here in GF(p) at the oracle's
random points.  No symbolic kernel is formed: a first integral h of C(Δ) is found by the linear
ansatz of :mod:`flatcli.kernel.integrals`, whose rows are Σ_i c_i(p) W_i(b)(p) for every basis
vector c(p) of the kernel at p and every dictionary function b.

:func:`flatcli.kernel.distributions.cauchy_characteristics` keeps only the generators W_i that are
characteristic themselves; after a change of coordinates the characteristic is spanned by
combinations of them, which this module finds (DESIGN §2.6, issue 12 item 3).
"""
from __future__ import annotations

from typing import List, Sequence

import sympy

from .generic import PRIME, GenericOracle, GenericPoint, NotExact, SingularPoint, kernel_from_echelon
from .integrals import first_integrals_from_rows, field_rows_and_check
from .modular import evaluate_mod
from .packed_echelon import rref_mod
from .ring import point_key
from .ring_fields import RingField

# indices of the ansatz points (as integrals.py's, shifted so the two never share points)
_POINT_OFFSET = 30_000


def field_values_mod(field, point: GenericPoint, memo: dict) -> List[int]:
    """The components of a field (RingField or tuple of expressions) in GF(p) at ``point``."""
    if isinstance(field, RingField):
        return list(field.values_mod(point))
    return [evaluate_mod(c, point, memo) for c in field]


def nullspace_mod(rows: Sequence[Sequence[int]], ncols: int) -> List[List[int]]:
    """A basis of {c : rows·c = 0} over GF(p), one vector per free column of the reduced echelon form."""
    rref, pivots = rref_mod([list(r) for r in rows], ncols, PRIME) if rows else ([], [])
    return kernel_from_echelon(rref, pivots, ncols, modulus=PRIME)


class Characteristic:
    """C(Δ) of Δ = span(fields) at points (module docstring), each point's kernel computed once
    (the ansatz of every dictionary meets the same seeded points)."""

    def __init__(self, manifold, fields: Sequence):
        self.manifold, self.fields = manifold, list(fields)
        self._at: dict = {}

    def at(self, point: GenericPoint) -> List[List[int]]:
        """Coefficient vectors c (over GF(p)) spanning C(Δ)(p) = {Σ c_i W_i(p)}, the fields independent
        at ``point``; raises SingularPoint / NotExact."""
        key = point_key(point)
        if key not in self._at:
            try:
                self._at[key] = characteristic_at(self.manifold, self.fields, point)
            except (SingularPoint, ZeroDivisionError) as exc:
                self._at[key] = exc
        out = self._at[key]
        if isinstance(out, Exception):
            raise out
        return out

    def dim(self, oracle: GenericOracle) -> int:
        """dim C(Δ) at generic points: the minimum over the oracle's regular points (the kernel
        can only grow on a singular set)."""
        dims = oracle.at_regular_points(lambda pt: len(self.at(pt)))
        return min(dims) if dims else 0

    def first_integrals(self, basis: Sequence[sympy.Expr], oracle: GenericOracle) -> List[sympy.Expr]:
        """First integrals in span(basis) of C(Δ), every one verified at the oracle's points (each
        C(Δ)(p)-vector annihilates its gradient); [] when the points are not exact."""
        apply = self.manifold.apply
        field_rows, _ = field_rows_and_check(apply, self.fields, basis, oracle)

        def rows_at(pt):
            return combined_rows(self.at(pt), field_rows(pt), len(basis))

        def verified(h):
            rows_h, _ = field_rows_and_check(apply, self.fields, [h], oracle)

            def annihilated(pt) -> bool:
                return not any(row[0] for row in combined_rows(self.at(pt), rows_h(pt), 1))
            try:
                return all(oracle.at_regular_points(annihilated))
            except NotExact:
                return False
        return first_integrals_from_rows(rows_at, basis, verified, oracle, _POINT_OFFSET)


def combined_rows(coeffs: Sequence[Sequence[int]], rows: Sequence[Sequence[int]], width: int) -> List[List[int]]:
    """The rows Σ_i c_i rows[i] (mod p), one per coefficient vector c."""
    return [[sum(c[i] * rows[i][k] for i in range(len(c)) if c[i]) % PRIME for k in range(width)] for c in coeffs]


def characteristic_at(manifold, fields: Sequence, point: GenericPoint) -> List[List[int]]:
    """Coefficient vectors c (over GF(p)) spanning C(Δ)(p) = {Σ c_i W_i(p)} for Δ = span(fields),
    the fields independent at ``point`` (module docstring); raises SingularPoint / NotExact."""
    memo: dict = {}
    W = [field_values_mod(F, point, memo) for F in fields]
    r, N = len(W), len(W[0])
    rref, pivots = rref_mod(W, N, PRIME)
    if len(pivots) < r:
        raise SingularPoint("the generators are dependent at this point")

    def reduce(v):
        v = list(v)
        for row, p in zip(rref, pivots):
            if v[p]:
                c = v[p]
                v = [(a - c * b) % PRIME for a, b in zip(v, row)]
        return v

    # column (j, coordinate) of the map c ↦ Σ c_i [W_i, W_j] mod Δ; row i holds the images of W_i
    images = [[0] * (r * N) for _ in range(r)]
    for i in range(r):
        for j in range(i + 1, r):
            b = reduce(field_values_mod(manifold.bracket(fields[i], fields[j]), point, memo))
            for k, x in enumerate(b):
                if x:
                    images[i][j * N + k] = x                 # [W_i, W_j] in the column block of W_j
                    images[j][i * N + k] = (-x) % PRIME      # [W_j, W_i] = -[W_i, W_j]
    transposed = [[images[i][col] for i in range(r)] for col in range(r * N) if any(images[i][col] for i in range(r))]
    return nullspace_mod(transposed, r)
