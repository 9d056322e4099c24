"""Smith (Jacobson) decomposition of matrices over K[d/dt] (Lévine 2011, Appendix A; Remark 8).

V·A·U = (Δ, 0) by elementary actions (:class:`flatcli.kernel.ore.Action`); a square matrix is
unimodular iff its Smith form is the identity.  Pivots and zero tests by the ring's oracle.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from .generic import factor_for_report
from .ore import (Action, OreAlgebra, OreError, OreMatrix, OrePoly, apply_left, apply_right, check_size, left_product,
                  left_product_inverse, ops, right_product, right_product_inverse)
# ---------------------------------------------------------------------------
# Smith (Jacobson) decomposition


def _cost(R: OreAlgebra, x: OrePoly, col_pref: int) -> tuple:
    """Pivot preference: low degree, a constant leading coefficient (ȧ = 0), small size."""
    lc = x.lc()
    size = sum(ops(c) for c in x.coeffs)
    # "constant": free of every coordinate that d/dt moves (parameters only).  A preference, not a
    # decision: the derivative of the coefficient itself (normalised) would cost more than the choice
    # saves; a non-trivial first integral is merely treated as non-constant.
    const = lc.is_number or all(R.derivative(s) == 0 for s in lc.free_symbols)
    return (x.degree(), 0 if const else 1, size, col_pref)


@dataclass
class SmithDecomposition:
    """V·A·U = (Δ, 0) (or (Δ; 0)) with the actions that produced V and U.

    ``diagonal`` are the diagonal entries of Δ (nonzero ones first, each of
    degree 0 normalised to 1); ``rank`` their number.  ``pivots`` the
    coefficients that were assumed nonzero (for the singular set).
    """
    A: OreMatrix
    form: OreMatrix
    left: List[Action]
    right: List[Action]
    diagonal: List[OrePoly]
    rank: int
    pivots: List[sympy.Expr] = field(default_factory=list)
    _cache: Dict[str, OreMatrix] = field(default_factory=dict, repr=False)

    @property
    def ring(self) -> OreAlgebra:
        """The Ore algebra K[d/dt] of the decomposed matrix."""
        return self.A.ring

    def _get(self, key, build):
        if key not in self._cache:
            self._cache[key] = build()
        return self._cache[key]

    def V(self) -> OreMatrix:
        """The left unimodular matrix V of V·A·U = (Δ, 0), the product of the left actions (computed once)."""
        return self._get("V", lambda: left_product(self.left, self.A.shape[0], self.ring))

    def V_inv(self) -> OreMatrix:
        """The inverse of V, the product of the inverse left actions (computed once)."""
        return self._get("Vi", lambda: left_product_inverse(self.left, self.A.shape[0], self.ring))

    def U(self) -> OreMatrix:
        """The right unimodular matrix U of V·A·U = (Δ, 0), the product of the right actions (computed once)."""
        return self._get("U", lambda: right_product(self.right, self.A.shape[1], self.ring))

    def U_inv(self) -> OreMatrix:
        """The inverse of U, the product of the inverse right actions (computed once)."""
        return self._get("Ui", lambda: right_product_inverse(self.right, self.A.shape[1], self.ring))

    @property
    def hyper_regular(self) -> bool:
        """Δ = I of full size (Lévine 2011, Definition 6)."""
        p, q = self.A.shape
        return self.rank == min(p, q) and all(d.degree() == 0 for d in self.diagonal)

    def torsion_degrees(self) -> List[int]:
        """Degrees of the diagonal entries (positive ones are torsion, Prop. 3)."""
        return [d.degree() for d in self.diagonal]

    def singular_set(self) -> List[str]:
        """The leading coefficients divided by (assumed nonzero), factored when small."""
        out = set()
        for p in self.pivots:
            p = sympy.sympify(p)
            if p.is_number:
                continue
            if sympy.count_ops(p) <= 60:
                out.add(factor_for_report(p))
            else:
                text = sympy.sstr(p, order="lex")
                out.add(text if len(text) <= 400 else f"<expression of {len(text)} characters>")
        return sorted(out)


class _Reduction:
    """The working matrix of :func:`smith` with the actions applied so far (Lévine 2011, Appendix A)."""

    def __init__(self, A: OreMatrix, column_preference: Optional[Sequence[int]]):
        self.R = A.ring
        self.W = A.copy()
        p, q = self.W.shape
        self.left: List[Action] = []
        self.right: List[Action] = []
        self.pivots: List[sympy.Expr] = []
        self.colid = list(range(q))          # original column currently at each position
        if column_preference is None:
            self.pref = {j: q - 1 - j for j in range(q)}
        else:
            self.pref = {j: column_preference[j] for j in range(q)}

    def do_right(self, act: Action) -> None:
        """Apply the right action ``act`` to the working matrix and record it (a swap also swaps the column ids)."""
        apply_right(self.W, act)
        self.right.append(act)
        if act.kind == "swap":
            self.colid[act.i], self.colid[act.j] = self.colid[act.j], self.colid[act.i]

    def do_left(self, act: Action) -> None:
        """Apply the left action ``act`` to the working matrix and record it."""
        apply_left(self.W, act)
        self.left.append(act)

    def note_pivot(self, piv: OrePoly) -> None:
        """Record the leading coefficient of the pivot ``piv`` as assumed nonzero (once; for the singular set)."""
        if piv.lc() not in self.pivots:
            self.pivots.append(piv.lc())

    def best_entry(self, t: int):
        """An entry of least degree (then simplest) in the lower right block from (t, t), or None."""
        p, q = self.W.shape
        best = None
        for i in range(t, p):
            for j in range(t, q):
                x = self.W.rows[i][j]
                if x.is_zero():
                    continue
                c = _cost(self.R, x, self.pref[self.colid[j]]) + (i,)
                if best is None or c < best[0]:
                    best = (c, i, j)
        return best

    def clear_row(self, t: int, piv: OrePoly) -> bool:
        """Right Euclidean division of row t by the pivot (column actions); True when a nonzero
        remainder was swapped in as the new pivot."""
        q = self.W.shape[1]
        rest, unit = [], None
        order = sorted((_cost(self.R, self.W.rows[t][j], self.pref[self.colid[j]]), j) for j in range(t + 1, q)
                       if not self.W.rows[t][j].is_zero())
        for _, j in order:
            qq, r = self.R.divmod_left(self.W.rows[t][j], piv)     # a = piv·qq + r
            if not qq.is_zero():
                self.do_right(Action("add", j, t, -qq))            # col_j ← col_j − col_t·qq
            if not r.is_zero():
                if r.degree() == 0 and piv.degree() > 0:
                    unit = j
                    break
                rest.append((_cost(self.R, r, self.pref[self.colid[j]]), j))
        if unit is not None or rest:
            self.do_right(Action("swap", t, unit if unit is not None else min(rest)[1]))
            return True
        return False

    def clear_column(self, t: int, piv: OrePoly) -> bool:
        """Left Euclidean division of column t by the pivot (row actions); True as in :meth:`clear_row`."""
        p = self.W.shape[0]
        rest, unit = [], None
        order = sorted((_cost(self.R, self.W.rows[i][t], 0), i) for i in range(t + 1, p)
                       if not self.W.rows[i][t].is_zero())
        for _, i in order:
            qq, r = self.R.divmod_right(self.W.rows[i][t], piv)    # a = qq·piv + r
            if not qq.is_zero():
                self.do_left(Action("add", i, t, -qq))             # row_i ← row_i − qq·row_t
            if not r.is_zero():
                if r.degree() == 0 and piv.degree() > 0:
                    unit = i
                    break
                rest.append((_cost(self.R, r, 0), i))
        if unit is not None or rest:
            self.do_left(Action("swap", t, unit if unit is not None else min(rest)[1]))
            return True
        return False


def smith(A: OreMatrix, right_prefix: Sequence[Action] = (), left_prefix: Sequence[Action] = (),
          column_preference: Optional[Sequence[int]] = None, max_steps: int = 10000,
          max_ops: Optional[int] = None) -> SmithDecomposition:
    """Smith (Jacobson) diagonal reduction V·A·U = (Δ, 0) by elementary actions.

    The algorithm of Lévine (2011), Appendix A: bring an entry of least degree
    to the pivot position, clear its row by right Euclidean division (column
    actions) and its column by left division (row actions); a nonzero
    remainder becomes the new pivot (its degree is smaller).  Degree-0 pivots
    are normalised to 1.  ``right_prefix``/``left_prefix`` are actions applied
    first (to start from a given partial decomposition, e.g. Lévine §5.2).
    ``column_preference`` ranks columns for ties between pivots of equal
    degree and simplicity (lower is preferred; default: later columns first,
    so that for an explicit system the inputs are eliminated first).
    ``max_ops``: raise :class:`TooLarge` when a pivot grows beyond this size
    (a deterministic bound on the work, instead of a wall-clock limit).
    """
    red = _Reduction(A, column_preference)
    for act in right_prefix:
        red.do_right(act)
    for act in left_prefix:
        red.do_left(act)
    p, q = red.W.shape
    diagonal: List[OrePoly] = []
    steps = 0
    t = 0
    while t < min(p, q):
        best = red.best_entry(t)
        if best is None:
            break
        _, i0, j0 = best
        if i0 != t:
            red.do_left(Action("swap", t, i0))
        if j0 != t:
            red.do_right(Action("swap", t, j0))
        # clear row t and column t: entries are reduced by the pivot in order of increasing
        # degree; a remainder that is a unit becomes the pivot at once, otherwise the simplest
        # remainder (of smaller degree) does.
        while True:
            steps += 1
            if steps > max_steps:  # pragma: no cover - degrees strictly decrease
                raise OreError("Smith decomposition did not terminate")
            piv = red.W.rows[t][t]
            red.note_pivot(piv)
            if max_ops is not None:
                check_size([piv], max_ops, "a pivot")
            if red.clear_row(t, piv) or red.clear_column(t, piv):
                continue
            break
        piv = red.W.rows[t][t]
        red.note_pivot(piv)
        if piv.degree() == 0 and piv.lc() != 1:
            red.do_right(Action("scale", t, -1, red.R.const(red.R.simplify(1 / piv.lc()))))
        diagonal.append(red.W.rows[t][t])
        t += 1
    return SmithDecomposition(A, red.W, red.left, red.right, diagonal, len(diagonal), red.pivots)


def is_unimodular(M: OreMatrix, max_ops: Optional[int] = None) -> Tuple[bool, Optional[SmithDecomposition]]:
    """A square matrix is unimodular iff its Smith form is the identity (Lévine 2011, Remark 8).

    A zero row or column is decided at once (not unimodular).  ``max_ops``: a pivot or a
    coefficient derivative larger than this raises :class:`TooLarge` (deterministic bound).
    """
    p, q = M.shape
    if p != q:
        return False, None
    if any(all(x.is_zero() for x in r) for r in M.rows) or \
            any(all(r[j].is_zero() for r in M.rows) for j in range(q)):
        return False, None
    R = M.ring
    saved = R.max_ops
    if max_ops is not None:
        R.max_ops = max_ops if saved is None else min(saved, max_ops)
    try:
        dec = smith(M, max_ops=max_ops)
    finally:
        R.max_ops = saved
    return dec.hyper_regular, dec


def inverse(M: OreMatrix, dec: Optional[SmithDecomposition] = None,
            max_ops: Optional[int] = None) -> Optional[OreMatrix]:
    """M⁻¹ for a unimodular M (from V·M·U = I: M⁻¹ = U·V), else None.

    ``dec``: a Smith decomposition of M already computed (reused); ``max_ops`` as in
    :func:`is_unimodular` (the product U·V is bounded by the same size).
    """
    if dec is None or dec.A is not M:
        ok, dec = is_unimodular(M, max_ops)
    else:
        ok = dec.hyper_regular
    if not ok:
        return None
    n = M.shape[0]
    U = right_product(dec.right, n, M.ring, max_ops=max_ops)
    return U * left_product(dec.left, n, M.ring)
