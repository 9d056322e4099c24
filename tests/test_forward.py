"""Exact forward differentiation (flatcli/kernel/forward.py) against sympy's derivatives."""
from fractions import Fraction

import pytest
import sympy as sp

from flatcli.kernel.forward import directional_derivatives_at
from flatcli.kernel.generic import GenericPoint, SingularPoint, evaluate_exact

x, y, z, k = sp.symbols("x y z k")
EXPRS = [x ** 3 * y - z / (1 + x ** 2), sp.sin(x) * sp.cos(2 * y - z) ** 2, sp.exp(x - y) * z ** -2 + k * x,
         sp.tan(y) * x + sp.sin(sp.cos(z)) * 0 + y ** 5, (x * y + 1) ** -3]


@pytest.mark.parametrize("index", range(4))
def test_directional_derivatives_equal_the_symbolic_ones(index):
    pt = GenericPoint(3, index)
    u = [Fraction(2, 3), Fraction(-5), Fraction(1, 7)]
    got = directional_derivatives_at(EXPRS, (x, y, z), pt, u, {})
    want = [evaluate_exact(sum(ui * sp.diff(e, c) for ui, c in zip(u, (x, y, z))), pt) for e in EXPRS]
    assert got == want


def test_a_pole_at_the_point_is_singular():
    pt = GenericPoint(3, 0)
    e = 1 / (x - sp.Rational(pt.value(x).numerator, pt.value(x).denominator))
    with pytest.raises((SingularPoint, ZeroDivisionError)):
        directional_derivatives_at([e], (x,), pt, [Fraction(1)], {})
