"""Exact directional derivatives at a rational point (forward-mode differentiation over Q).

A dual number a + b ε (ε² = 0) carries, for h evaluated at x + εu, the value h(x) and the
directional derivative Dh·u.  The real parts are the exact values of
:func:`~flatcli.kernel.generic.evaluate_exact` (sin, cos and exp of the point's coordinates are exact
there, DESIGN §1); the ε parts follow the chain rule f(a + bε) = f(a) + f'(a) b ε.

Used where the values of Lie brackets at points are all that is needed: [X, Y] = DY·X − DX·Y at a
point needs directional derivatives of Y's components along X's value, never the symbolic
derivative of a large expression (whose size, not its value, is what costs).
"""
from __future__ import annotations

from fractions import Fraction
from typing import Dict, List, Sequence

import sympy

from .generic import GenericPoint, NotExact, SingularPoint, evaluate_exact

_ZERO = Fraction(0)


class Dual:
    """a + b ε over Q (ε² = 0): a value and one directional derivative."""
    __slots__ = ("a", "b")

    def __init__(self, a, b=_ZERO):
        self.a, self.b = a, b

    def __add__(self, o: "Dual") -> "Dual":
        return Dual(self.a + o.a, self.b + o.b)

    def __mul__(self, o: "Dual") -> "Dual":
        return Dual(self.a * o.a, self.a * o.b + self.b * o.a)

    def apply(self, f0, f1) -> "Dual":
        """f(self) for a function with f(a) = f0 and f'(a) = f1."""
        return Dual(f0, f1 * self.b)


class ForwardPass:
    """One evaluation of expressions at ``point`` + εu (``u``: a value per coordinate), memoized by
    node; ``exact_memo`` holds the exact real values and may be shared between passes."""

    def __init__(self, point: GenericPoint, coords: Sequence[sympy.Symbol], u: Sequence[Fraction],
                 exact_memo: dict):
        self.point, self.exact = point, exact_memo
        self.seeds = {c: Dual(evaluate_exact(c, point, exact_memo), ui) for c, ui in zip(coords, u)}
        self.memo: Dict[int, tuple] = {}

    def value(self, e: sympy.Expr) -> Dual:
        """The dual value of ``e`` (NotExact / SingularPoint as :func:`evaluate_exact`)."""
        hit = self.memo.get(id(e))
        if hit is not None:
            return hit[1]
        v = self._value(e)
        self.memo[id(e)] = (e, v)          # the node is kept alive with its value: ids stay unique
        return v

    def _real(self, e) -> Fraction:
        return evaluate_exact(e, self.point, self.exact)

    def _value(self, e) -> Dual:
        if e.is_Symbol or e.is_Number:
            seed = self.seeds.get(e)
            return seed if seed is not None else Dual(self._real(e))
        if e.is_Add:
            out = Dual(_ZERO)
            for a in e.args:
                out = out + self.value(a)
            return out
        if e.is_Mul:
            out = Dual(Fraction(1))
            for a in e.args:
                out = out * self.value(a)
            return out
        if e.is_Pow and e.args[1].is_Integer:
            base, k = self.value(e.args[0]), int(e.args[1])
            if base.a == 0 and k < 0:
                raise SingularPoint(f"division by zero in {e}")
            return base.apply(base.a ** k, k * base.a ** (k - 1) if k != 1 else Fraction(1))
        arg = e.args[0] if e.args else None
        if isinstance(e, sympy.sin):
            return self.value(arg).apply(self._real(e), self._real(sympy.cos(arg)))
        if isinstance(e, sympy.cos):
            return self.value(arg).apply(self._real(e), -self._real(sympy.sin(arg)))
        if isinstance(e, sympy.tan):
            t = self._real(e)
            return self.value(arg).apply(t, 1 + t * t)
        if isinstance(e, sympy.exp) or (e.is_Pow and e.args[0] == sympy.E):
            x = self._real(e)
            return self.value(e.args[0] if isinstance(e, sympy.exp) else e.args[1]).apply(x, x)
        raise NotExact(f"no exact derivative rule for {type(e).__name__}")


def directional_derivatives_at(exprs: Sequence[sympy.Expr], coords: Sequence[sympy.Symbol], point: GenericPoint,
                               u: Sequence[Fraction], exact_memo: dict) -> List[Fraction]:
    """D exprs_i · u at ``point``, exactly (one forward pass)."""
    p = ForwardPass(point, coords, u, exact_memo)
    return [p.value(e).b for e in exprs]
