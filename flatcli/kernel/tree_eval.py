"""One walk over a sympy expression for the exact evaluators at a point (DESIGN §1).

The value of an expression at a generic point is computed bottom-up over its DAG, memoized per
point: the skeleton (numbers, symbols, sums, products, integer powers) is the same in every exact
field; the field gives its leaf values (:meth:`TreeEvaluator.rational`, :meth:`TreeEvaluator.symbol`),
its modulus (None over Q, p for GF(p): sums and products are reduced once per node), its
division, and exp, the unit circle (cos, sin), radicals and any further atoms (the hooks under
:meth:`TreeEvaluator.atom`); sin/cos/tan, sinh/cosh/tanh and floats follow from them.  The evaluators over Q
(:class:`flatcli.kernel.generic.QEvaluator`) and over GF(p)
(:class:`flatcli.kernel.modular.ModEvaluator`) are its two subclasses.
"""
from __future__ import annotations

from fractions import Fraction
from math import prod
from typing import Optional

import sympy

from .tower import NotExact, SingularPoint


class TreeEvaluator:
    """Memoized value of sympy expressions at ``point`` in one exact field (see the module docstring).

    ``memo`` maps sub-expressions to their values; it may be shared by several calls at the same
    point (the entries of one matrix)."""
    __slots__ = ("point", "memo")
    modulus: Optional[int] = None

    def __init__(self, point, memo: dict):
        self.point = point
        self.memo = memo

    def value(self, e):
        """The value of the sympy expression ``e`` (NotExact / SingularPoint from the field)."""
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        if e.is_Rational:
            v = self.fraction(int(e.p), int(e.q))
        elif e.is_Symbol:
            v = self.symbol(e)
        elif e.is_Add:
            v = sum(map(self.value, e.args))
            if self.modulus:
                v %= self.modulus
        elif e.is_Mul:
            v = prod(map(self.value, e.args))
            if self.modulus:
                v %= self.modulus
        elif e.is_Pow and e.args[1].is_Integer:
            bv = self.value(e.args[0])
            k = int(e.args[1])
            if k < 0 and bv == 0:
                raise SingularPoint(f"division by zero in {e}")
            v = pow(bv, k, self.modulus) if self.modulus else bv ** k
        else:
            v = self.atom(e)
        self.memo[e] = v
        return v

    def atom(self, e):
        """Every other node: rational powers (radicals), exp, sin/cos/tan, sinh/cosh/tanh and
        floats through the field's hooks; the rest (:meth:`other`) is the field's own."""
        if e.is_Pow:
            b, x = e.args
            if b == sympy.E:
                return self.exp_value(x)
            if not x.is_Rational:
                raise NotExact(f"power {e}")
            return self.root(b, x)
        if isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
            c, s_ = self.unit(e.args[0])
            if isinstance(e, sympy.sin):
                return s_
            return c if isinstance(e, sympy.cos) else self.div(s_, c)
        if isinstance(e, sympy.exp):
            return self.exp_value(e.args[0])
        if isinstance(e, (sympy.sinh, sympy.cosh, sympy.tanh)):
            ep = self.exp_value(e.args[0])
            em = self.div(1, ep)
            if isinstance(e, sympy.sinh):
                return self.div(ep - em, 2)
            return self.div(ep + em, 2) if isinstance(e, sympy.cosh) else self.div(ep - em, ep + em)
        if e.is_Float:
            fr = Fraction(str(e))
            return self.fraction(fr.numerator, fr.denominator)
        return self.other(e)

    # ---- the field's hooks

    def fraction(self, p: int, q: int):
        """The field's element p/q (SingularPoint when it has none)."""
        raise NotImplementedError

    def symbol(self, e):
        """The point's value of a symbol."""
        raise NotImplementedError

    def div(self, a, b):
        """a / b in the field (SingularPoint for b = 0: a pole, e.g. of tan)."""
        raise NotImplementedError

    def exp_value(self, arg):
        """exp(arg) at the point."""
        raise NotImplementedError

    def unit(self, arg):
        """(cos arg, sin arg) at the point."""
        raise NotImplementedError

    def root(self, b, x):
        """b**x for a non-integer rational x."""
        raise NotImplementedError

    def other(self, e):
        """A node no hook above covers (NotExact unless the field knows it)."""
        raise NotExact(f"{type(e).__name__}")
