"""The generic oracle: exact random-point decisions (DESIGN §1)."""
from fractions import Fraction

import pytest

import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.kernel.generic import GenericOracle, GenericPoint, evaluate_exact, NotExact, SingularPoint

x, y, th, ph = sp.symbols("x y theta phi", real=True)
k = sp.Symbol("k", positive=True)


def test_trig_identities_are_exactly_zero():
    o = GenericOracle(seed=3)
    assert o.is_zero(sp.sin(th) ** 2 + sp.cos(th) ** 2 - 1)
    assert o.is_zero(sp.sin(2 * th) - 2 * sp.sin(th) * sp.cos(th))
    assert o.is_zero(sp.cos(th - ph) - sp.cos(th) * sp.cos(ph) - sp.sin(th) * sp.sin(ph))
    assert o.is_zero(sp.tan(th) - sp.sin(th) / sp.cos(th))
    assert o.is_zero(sp.exp(2 * x) - sp.exp(x) ** 2)
    assert not o.is_zero(sp.sin(th) - th)
    assert o.numeric_fallbacks == 0


def test_trig_values_lie_on_the_unit_circle():
    p = GenericPoint(0, 0)
    v = evaluate_exact(sp.cos(th) ** 2 + sp.sin(th) ** 2, p)
    assert v == 1 and isinstance(v, Fraction)


def test_numeric_fallback_is_consistent():
    o = GenericOracle(seed=1)
    w = sp.sin(x) ** 2          # an argument outside the exact phase class
    assert o.rank([[sp.sin(w), 1], [sp.sin(w) ** 2, sp.sin(w)]]) == 1
    assert o.is_zero(sp.sin(w) ** 2 + sp.cos(w) ** 2 - 1)
    assert not o.is_zero(sp.sin(w) - w)
    assert o.numeric_fallbacks > 0


@pytest.mark.parametrize("identity", [
    sp.sin(x * y) ** 2 + sp.cos(x * y) ** 2 - 1,
    sp.sin(x * y + x) - sp.sin(x * y) * sp.cos(x) - sp.cos(x * y) * sp.sin(x),
    sp.sin(3 * x / 2) - 2 * sp.sin(3 * x / 4) * sp.cos(3 * x / 4),
    sp.cos(x) - sp.cos(x / 2) ** 2 + sp.sin(x / 2) ** 2,
    sp.cos(x ** 2 / 3 - 2 * y) - sp.cos(x ** 2 / 3) * sp.cos(2 * y) - sp.sin(x ** 2 / 3) * sp.sin(2 * y),
    sp.exp(x * y / 3) ** 3 - sp.exp(x * y),
    sp.exp(x / 2) ** 2 - sp.exp(x),
    sp.diff(sp.sin(x ** 2 / 2 + sp.cos(y)), x) - x * sp.cos(x ** 2 / 2 + sp.cos(y)),
    sp.sin(x + 2 * sp.cos(3 * y / 2)) - sp.sin(x) * sp.cos(2 * sp.cos(3 * y / 2))
    - sp.cos(x) * sp.sin(2 * sp.cos(3 * y / 2)),
    sp.sin(x * y - 1) - sp.sin(x * y) * sp.cos(1) + sp.cos(x * y) * sp.sin(1),    # a rational constant
    sp.exp(x + sp.Rational(1, 2)) ** 2 - sp.exp(2 * x + 1),
    sp.cos(x + sp.pi / 2) + sp.sin(x),
])
def test_trigonometric_and_exponential_phases_are_exact_and_consistent(identity):
    # polynomial (and one-atom) arguments with rational coefficients are evaluated exactly in
    # GF(p) by their phase decomposition: identities hold, with no numeric fallback
    o = GenericOracle(seed=3)
    assert o.is_zero(identity)
    assert o.numeric_fallbacks == 0


def test_phases_do_not_invent_identities():
    o = GenericOracle(seed=3)
    assert not o.is_zero(sp.sin(x * y) - sp.sin(x) * sp.sin(y))
    assert not o.is_zero(sp.cos(x / 3) - sp.cos(x) / 3)
    assert not o.is_zero(sp.exp(x * y) - sp.exp(x) * sp.exp(y))
    assert o.rank([[sp.sin(x * y), sp.cos(x * y)], [sp.cos(x * y), -sp.sin(x * y)]]) == 2


def test_rank_of_function_matrices():
    o = GenericOracle()
    assert o.rank([[x, y], [2 * x, 2 * y]]) == 1
    assert o.rank([[x, y], [y, x]]) == 2
    assert o.rank([[sp.cos(th), -sp.sin(th)], [sp.sin(th), sp.cos(th)]]) == 2


def test_positive_symbols_get_positive_values():
    p = GenericPoint(0, 5)
    assert p.value(k) > 0


def test_a_vanishing_denominator_is_a_singular_point():
    p = GenericPoint(0, 0)
    p._values["x"] = p._values["y"] = Fraction(3)
    with pytest.raises(SingularPoint):
        evaluate_exact(1 / (x - y), p)
    with pytest.raises(NotExact):
        evaluate_exact(sp.sqrt(2 + x ** 2), GenericPoint(0, 0))


def test_singular_points_are_skipped_and_counted():
    o = GenericOracle()
    point = o.point(0)
    bad = 1 / (x - point.value_mod(x))      # decisions are taken in GF(p)
    assert not o.is_zero(bad)
    assert o.skipped == 1


def test_values_do_not_depend_on_evaluation_order():
    a, b = GenericPoint(7, 2), GenericPoint(7, 2)
    assert (a.value(x), a.value(y)) == (b.value(x), b.value(y))[::1]
    c = GenericPoint(7, 2)
    c.value(y)
    assert c.value(x) == a.value(x)


def test_independent_rows_keeps_requested_rows_first():
    o = GenericOracle()
    rows = [[x, 0], [2 * x, 0], [0, y]]
    assert o.independent_rows(rows, keep=[1]) == [1, 2]


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(-5, 5), min_size=3, max_size=3), st.lists(st.integers(-5, 5), min_size=3, max_size=3))
def test_polynomial_identities(p, q):
    P = p[0] + p[1] * x + p[2] * x * sp.sin(th)
    Q = q[0] + q[1] * y + q[2] * sp.cos(th)
    o = GenericOracle(seed=11)
    assert o.is_zero(sp.expand(P * Q) - P * Q)
    if any(p) and any(q):
        assert not o.is_zero(P * Q)


def test_modular_and_rational_evaluation_agree():
    from flatcli.kernel.generic import PRIME, rational_reconstruction
    from flatcli.kernel.modular import evaluate_mod
    e = (x ** 2 + sp.Rational(3, 7) * y) / (1 + x * y) + sp.cos(th) ** 2 + sp.sin(th) ** 2
    p = GenericPoint(1, 1)
    v = evaluate_mod(e, p)
    assert 0 <= v < PRIME
    assert rational_reconstruction(3 * pow(7, PRIME - 2, PRIME) % PRIME) == Fraction(3, 7)
    assert evaluate_mod(sp.cos(th) ** 2 + sp.sin(th) ** 2 - 1, p) == 0


def test_numeric_rank_with_entries_of_very_different_magnitude():
    # exp with an irrational constant part is outside the exact evaluator; at a random point it is huge next to the
    # polynomial entries, which must not be taken for zero (rows/columns are equilibrated)
    a, b = sp.symbols("a b")
    big = sp.exp(1000 * (a ** 2 + b ** 2) + sp.sqrt(2))
    oracle = GenericOracle()
    assert oracle.rank([[big, 1], [1, 0]]) == 2
    assert oracle.rank([[big, a], [0, 1]]) == 2
    assert oracle.rank([[big, a], [2 * big, 2 * a]]) == 1
    assert oracle.rank([[big * a, 1, 0], [0, a, big], [big * a, 1 + a, big]]) == 2
    assert oracle.numeric_fallbacks > 0 and oracle.numeric_unstable == 0


def test_bracket_values_at_points_agree_with_symbolic_brackets():
    # Frobenius by values and first derivatives at the points (no symbolic bracket) must give the
    # ranks of the symbolic brackets, on fields with nonlinear phases (a rewritten system's kind)
    from flatcli.kernel.distributions import Manifold, bracket_ranks_at_points
    a, b, c = sp.symbols("a b c", real=True)
    M = Manifold((a, b, c))
    one, zero = sp.Integer(1), sp.Integer(0)
    cases = [
        ([(one, zero, b), (zero, one, zero)], (2, 3)),                              # contact: not involutive
        ([(sp.cos(a * b / 2), zero, zero), (zero, sp.exp(a ** 2), zero)], (2, 2)),  # span{∂a, ∂b}
        ([(one, sp.sin(3 * c / 2), zero), (zero, a * b, one / (1 + b ** 2))], None),
    ]
    o = GenericOracle(seed=2)
    for fields, expected in cases:
        got = bracket_ranks_at_points(M, fields, o)
        brackets = [M.bracket(fields[0], fields[1])]
        symbolic = (o.rank([list(f) for f in fields]), o.rank([list(f) for f in fields + brackets]))
        assert got == symbolic
        if expected is not None:
            assert got == expected


def test_phases_with_odd_denominators_are_exact_and_consistent():
    """A rewritten model's (2z/3 + 3)**2 inside a sine brings z/27: on the circle group (order
    2^61) odd roots are unique, so sin(z/27) is exact and consistent with sin(z/9) and sin(z)
    (triple-angle formula); exp(z/27) needs a root of order 3 in GF(p)* and stays NotExact."""
    import sympy as sp
    from flatcli.kernel.generic import PRIME, GenericPoint, NotExact
    from flatcli.kernel.modular import evaluate_mod
    z, w = sp.symbols("z w")
    for idx in range(3):
        pt = GenericPoint(5, idx)
        c27, c9 = evaluate_mod(sp.cos(z / 27), pt), evaluate_mod(sp.cos(z / 9), pt)
        assert (4 * c27 ** 3 - 3 * c27 - c9) % PRIME == 0
        assert evaluate_mod(sp.sin(4 * z / 27 + w) ** 2 + sp.cos(4 * z / 27 + w) ** 2 - 1, pt) == 0
        assert evaluate_mod(sp.exp(z / 7) ** 7 - sp.exp(z), pt) == 0
        try:
            evaluate_mod(sp.exp(z / 27), pt)
        except NotExact:
            pass
        else:
            raise AssertionError("exp(z/27) has no unique value in GF(p)")


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(min_value=-4, max_value=4), min_size=4, max_size=4),
       st.sampled_from([sp.tan, sp.sinh, sp.cosh, sp.tanh, sp.exp, sp.cos]))
def test_the_rational_and_the_modular_walks_agree(c, f):
    """One walk (kernel/tree_eval.py) in two fields: the GF(p) value at the reduction of a point
    is the reduction of the rational value there, for sums, products, powers and atoms."""
    from flatcli.kernel.generic import reduce_fraction
    from flatcli.kernel.modular import evaluate_mod
    e = c[0] * x ** 3 / (1 + y ** 2) + c[1] * f(th) * x + c[2] * sp.Rational(1, 3) * (x - y) ** -2 + c[3] * f(x) ** 2
    for i in range(4):
        p = GenericPoint(2, i)
        try:
            q = evaluate_exact(e, p)
        except SingularPoint:
            continue
        assert evaluate_mod(e, p.reduced()) == reduce_fraction(q)


def test_numeric_echelon_keeps_zero_rows_at_the_bottom():
    from flatcli.kernel.generic import PointMatrix, row_echelon
    import mpmath
    rows = [[mpmath.mpf(1), mpmath.mpf(2)], [mpmath.mpf(2), mpmath.mpf(4) + mpmath.mpf(10) ** -50]]
    red, piv = row_echelon(PointMatrix(rows, False))
    assert piv == [0] and len(red) == 2 and red[1] == [0, 0]
    red, piv = row_echelon(PointMatrix([[Fraction(0), Fraction(3)], [Fraction(2), Fraction(1)]], True))
    assert piv == [0, 1] and red == [[1, 0], [0, 1]]
