"""The certificate's Taylor series in GF(p^L) for models with roots of non-residue constants (issue 19).

:class:`~flatcli.kernel.series.SeriesEval` computes the gradients of y, ẏ, …, y^(K) along a
generic trajectory in GF(p).  A model with √3, √7 or 5^(1/3) (constants that are not residues
mod p) has no image in GF(p); its field Q(c^(1/q), …)(x, tower) embeds into a field GF(p^K), K | p − 1
(kernel/extension.py), and its values lie in the smallest such field GF(p^L) that holds its
constants (L = 2 for square and 4th roots, 3 for cube roots, 9 for 5^(1/9)).  :class:`ExtSeriesEval` is SeriesEval with
coefficients in GF(p^L) = GF(p)[β]/(β^L − g):

* a dual number is L GF(p) dual numbers laid end to end (component l: the coordinate on β^l), so the
  GF(p)-linear operations of SeriesEval (sums, integer multiples, d/dt, ∫) run unchanged and
  only products, inverses and the starts of the atoms' series are computed here;
* the values at t = 0 are those of the oracle at the same point: GF(p) where the expression has one
  (kernel/modular.py: evaluate_mod), else GF(p^K) (evaluate_ext), so every decision at the point
  reads one ring homomorphism of the model's field;
* a gradient row v = Σ β^l v_l (v_l ∈ GF(p)^N) is handed to the certificate as the L rows β^j·v
  over GF(p), coordinate c of component l in column c·L + l: their GF(p)-span is the GF(p^L)-span
  of v, so every rank over GF(p) is L times the rank over GF(p^L), which is the rank over the
  model's field at the point (a rank does not change under a field extension), and the unit rows
  dx, du of condition (b) are the columns c·L + l of the first n + m coordinates.

The certificate (checks/certificate.py) divides the ranks by L: its statement, the K + 1 margin and
the number of points are those of the GF(p) series (DESIGN §2.5).  Schwartz-Zippel over GF(p^L)
bounds the chance that a point is not generic by degree/p^L ≤ degree/p.
"""
from __future__ import annotations

import functools
import math
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from .extension import G, ModPk, constant_root, coords_inverse, coords_mul, subfield_degree, to_subfield
from .generic import SingularPoint
from .modular import evaluate_field
from .series import NoSeries, SeriesEval
from .tower import NotExact, radical_parts


def model_degree(exprs: Sequence[sympy.Expr], strict: bool = False) -> Optional[int]:
    """The degree L of the smallest field GF(p^L) (L | p − 1) holding the constant roots of the
    expressions (1: GF(p) will do), or None when a root of a non-residue has no image there
    (``strict``: NotExact then)."""
    L = 1
    for e in exprs:
        try:
            d = expression_degree(sympy.sympify(e))
        except NotExact:
            if strict:
                raise
            return None
        L = L * d // math.gcd(L, d)
    return L


@functools.lru_cache(maxsize=8192)
def expression_degree(e: sympy.Expr) -> int:
    """:func:`model_degree` of one expression (cached: the Smith test asks per point set)."""
    roots = []
    for a in e.atoms(sympy.Pow):
        b, x = a.args
        if not x.is_Rational or x.is_Integer or b == sympy.E:
            continue
        try:
            parts = radical_parts(b, x, extension=True)
        except NotExact:
            continue                    # not a radical of the tower: the series refuses it itself
        roots += [constant_root(int(part[1]), part[3]) for part in parts if part[0] == "p" and part[4]]
    return subfield_degree(roots)


def series_evaluator(system, point, order: int, jet_depth: int, degree: int = 1, **options) -> SeriesEval:
    """SeriesEval in GF(p) (``degree`` 1) or ExtSeriesEval in GF(p^L), L = ``degree``
    (:func:`model_degree` of the model's expressions): the same series, the same points."""
    if degree == 1:
        return SeriesEval(system, point, order, jet_depth, **options)
    return ExtSeriesEval(system, point, order, jet_depth, degree, **options)


def oracle_point_duals(system, oracle, exprs: Sequence[sympy.Expr],
                       jet_depth: int) -> List[Tuple[Dict[sympy.Symbol, int], List[list]]]:
    """The dual numbers [v, ∂v/∂z_1, ...] at t = 0 of ``exprs`` at the oracle's regular points (the
    Smith test's exact gradients), with the index of each jet coordinate in a dual vector: in GF(p)
    (ints), or in the model's GF(p^L) (elements of kernel/extension.py, whose operators let the
    caller's GF(p) code run unchanged) when its constants need it.  A point where an expression is
    singular is skipped; NoSeries outside the series evaluator."""
    exprs = [sympy.sympify(e) for e in exprs]
    degree = model_degree(list(system.f) + exprs)
    if degree is None:
        raise NoSeries("a root of a constant outside GF(p^K), K | p - 1")
    out = []
    idx = 0
    while len(out) < oracle.points and idx < oracle.max_tries:
        ev = series_evaluator(system, oracle.point(idx), 0, jet_depth, degree)
        idx += 1
        env, _ = ev.initial_states()
        memo: Dict = {}
        try:
            vals = [ev.field_dual(ev.evaluate(e, env, memo)[0]) for e in exprs]
        except (SingularPoint, ZeroDivisionError):
            continue
        out.append(({c: i + 1 for c, i in ev.index.items()}, vals))
    return out


class ExtSeriesEval(SeriesEval):
    """SeriesEval in GF(p^L) (module docstring); ``degree`` is L (a divisor of p − 1: 2, 3, 6, 9, ...)."""

    def __init__(self, system, point, order: int, jet_depth: int, degree: int, unknown_constants: bool = True,
                 gradients: bool = True):
        super().__init__(system, point, order, jet_depth, unknown_constants=unknown_constants, gradients=gradients)
        self.L = degree
        self.M = self.N + 1                 # the length of one component
        self._parts_memo: dict = {}

    # -- the layout: L components of length M ------------------------------------------------
    def _zero(self):
        return [0] * (self.L * self.M)

    def _parts(self, d):
        """[(l, value, gradient)] of the non-zero components l of the dual number d (cached per
        dual number: a coefficient meets every coefficient of the other factor in a product;
        dual numbers are never changed once made)."""
        hit = self._parts_memo.get(id(d))
        if hit is not None and hit[0] is d:
            return hit[1]
        M = self.M
        out = []
        for l in range(self.L):
            seg = d[l * M:(l + 1) * M]
            if any(seg):
                out.append((l, seg[0], seg[1:]))
        self._parts_memo[id(d)] = (d, out)
        return out

    def _coords(self, v) -> tuple:
        """A value (int or coordinates) as L coordinates mod p."""
        if isinstance(v, int):
            return (v % self.p,) + (0,) * (self.L - 1)
        return tuple(x % self.p for x in v)

    def const(self, v):
        """The series of a constant value (an int of GF(p) or coordinates in GF(p^L))."""
        s = [self._zero() for _ in range(self.T)]
        for l, x in enumerate(self._coords(v)):
            s[0][l * self.M] = x
        return s

    def _value(self, d):
        if d[0] is None:
            return None
        return tuple(d[l * self.M] for l in range(self.L))

    def _start(self, v0, w, d, c: int = 1):
        """Value v0, gradient c·w·(gradient of d), in GF(p^L)."""
        M, p = self.M, self.p
        grad = list(d)
        for l in range(self.L):
            grad[l * M] = 0
        out = self._dmul(self._dual(c * x for x in self._coords(w)), grad)
        if v0 is None:
            out[0] = None
            return out
        for l, x in enumerate(self._coords(v0)):
            out[l * M] = x % p
        return out

    def _dual(self, coords):
        d = self._zero()
        for l, x in enumerate(coords):
            d[l * self.M] = x % self.p
        return d

    def _inverse_value(self, v):
        return coords_inverse(self._coords(v), self.L, G)

    def _dinv(self, a0):
        iv = self._inverse_value(self._value(a0))
        return self._start(iv, coords_mul(iv, iv, self.L, G), a0, -1)

    # -- products --------------------------------------------------------------------------------
    def _dmul(self, x, y):
        return self._dconv([(1, x, y)])

    def _dconv(self, terms):
        """Σ c·(x ⊙ y) in GF(p^L) (β^L = g), reduced once at the end."""
        L, N, p = self.L, self.N, self.p
        vals = [0] * L
        grads = [[0] * N for _ in range(L)]
        for c, x, y in terms:
            py = self._parts(y)
            if not py:
                continue
            for i, x0, xg in self._parts(x):
                for j, y0, yg in py:
                    l = i + j
                    w = c * G if l >= L else c
                    l %= L
                    a0, b0 = w * x0, w * y0
                    vals[l] += a0 * y0
                    if a0 and b0:
                        grads[l] = [u + a0 * s + b0 * r for u, r, s in zip(grads[l], xg, yg)]
                    elif a0:
                        grads[l] = [u + a0 * s for u, s in zip(grads[l], yg)]
                    elif b0:
                        grads[l] = [u + b0 * r for u, r in zip(grads[l], xg)]
        out = []
        for l in range(L):
            out.append(vals[l] % p)
            out += [u % p for u in grads[l]]
        return out

    # -- values at the point -------------------------------------------------------------------
    def _generic_value(self, e):
        """The value at t = 0: GF(p) where the oracle has one, else GF(p^K) in the model's field GF(p^L)."""
        try:
            v = evaluate_field(e, self.pt)
            return v % self.p if isinstance(v, int) else to_subfield(v, self.L)
        except NotExact as exc:
            raise NoSeries(str(exc)) from None

    def field_dual(self, d) -> list:
        """[value, ∂/∂z_1, ...] of d as elements of GF(p^L) (ints where they lie in GF(p))."""
        M = self.M
        out = []
        for i in range(M):
            v = ModPk(d[i::M]) if d[i] is not None else None
            out.append(v.c[0] if v is not None and v.in_base else v)
        return out

    def _gradient_rows(self, d, fact: int) -> List[List[int]]:
        """The L rows β^j·v, j < L, over GF(p) of the gradient v of d (module docstring)."""
        L, M, N, p = self.L, self.M, self.N, self.p
        comps = [[g * fact % p for g in d[l * M + 1:(l + 1) * M]] for l in range(L)]
        rows = []
        for j in range(L):
            row = [0] * (N * L)
            for l, v in enumerate(comps):
                m = l + j
                w = G if m >= L else 1
                m %= L
                for col, x in enumerate(v):
                    if x:
                        row[col * L + m] = w * x % p
            rows.append(row)
        return rows
