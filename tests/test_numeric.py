"""The memoized floating-point evaluator of the numeric fallback (flatcli/kernel/numeric.py)."""
import mpmath
import pytest
import sympy
from hypothesis import given, settings, strategies as st

from flatcli.kernel.generic import GenericPoint, SingularPoint, evaluate_numeric
from flatcli.kernel.numeric import Unsupported, numeric_value

x, y, z = sympy.symbols("x y z")
ATOMS = [x, y, z, sympy.Rational(3, 7), sympy.pi, sympy.sqrt(2)]
UNARY = [sympy.sin, sympy.cos, sympy.exp, sympy.atan, lambda a: sympy.sqrt(1 + a ** 2),
         lambda a: sympy.log(2 + a ** 2), lambda a: a ** 3, lambda a: 1 / (3 + a ** 2)]


@st.composite
def expressions(draw, depth=3):
    if depth == 0 or draw(st.booleans()):
        return draw(st.sampled_from(ATOMS))
    kind = draw(st.sampled_from(["add", "mul", "unary"]))
    a = draw(expressions(depth - 1))
    if kind == "unary":
        return draw(st.sampled_from(UNARY))(a)
    b = draw(expressions(depth - 1))
    return a + b if kind == "add" else a * b


def values_at(point):
    return {s: mpmath.mpf(point.value(s).numerator) / point.value(s).denominator for s in (x, y, z)}


@settings(max_examples=60, deadline=None)
@given(expressions(), st.integers(0, 5))
def test_values_agree_with_evalf(expr, index):
    point = GenericPoint(3, index)
    subs = {s: sympy.Rational(point.value(s).numerator, point.value(s).denominator) for s in (x, y, z)}
    ref = sympy.N(expr.xreplace(subs), 60)
    with mpmath.workdps(180):
        got = numeric_value(expr, values_at(point), {})
    assert abs(complex(got) - complex(ref)) <= 1e-45 * max(1, abs(complex(ref)))


def test_an_identity_evaluates_to_exactly_zero_not_to_noise():
    # sin² + cos² − 1 and a nested radical identity: rounding noise would be ~1e-180
    exprs = [sympy.sin(x * y) ** 2 + sympy.cos(x * y) ** 2 - 1,
             sympy.sqrt(x ** 2 + 2 * x * y + y ** 2 + 1) ** 2 - (x + y) ** 2 - 1,
             (sympy.exp(x) + 1) * (sympy.exp(x) - 1) - sympy.exp(2 * x) + 1]
    point = GenericPoint(0, 1)
    for e in exprs:
        assert evaluate_numeric(e, point) == 0


def test_principal_branches_and_poles():
    with mpmath.workdps(60):
        v = numeric_value(sympy.sqrt(x), {x: mpmath.mpf(-4)}, {})
        assert v == mpmath.mpc(0, 2)
        v = numeric_value(sympy.log(x), {x: mpmath.mpf(-1)}, {})
        assert abs(v - mpmath.mpc(0, mpmath.pi)) < 1e-50
        with pytest.raises(ZeroDivisionError):
            numeric_value(1 / (x - 1), {x: mpmath.mpf(1)}, {})
        with pytest.raises(Unsupported):
            numeric_value(sympy.Min(x, y), {x: mpmath.mpf(1), y: mpmath.mpf(2)}, {})


def test_complex_results_and_unknown_nodes_at_a_point():
    point = GenericPoint(0, 2)
    with pytest.raises(SingularPoint):
        evaluate_numeric(sympy.sqrt(-1 - x ** 2), point)          # a complex value is not a real point
    # complex values on the way are allowed when the final value is real (an identity of algebraic
    # functions holds for every consistent choice of roots)
    v = evaluate_numeric(sympy.sqrt(-1 - x ** 2) ** 2 + 1 + x ** 2, point)
    assert v == 0
    # an unknown node kind is still evaluated (by evalf)
    ref = sympy.Min(x, y).xreplace({s: sympy.Rational(point.value(s).numerator, point.value(s).denominator)
                                    for s in (x, y)})
    with mpmath.workdps(60):
        assert abs(evaluate_numeric(sympy.Min(x, y), point) - mpmath.mpf(str(sympy.N(ref, 60)))) < 1e-50


def test_shared_subexpressions_are_evaluated_once():
    # a DAG of depth 40 whose tree has 2^40 leaves: evalf's tree walk could never finish
    e = x
    for _ in range(40):
        e = sympy.sin(e) + e * sympy.cos(e)
    memo = {}
    with mpmath.workdps(60):
        numeric_value(e, {x: mpmath.mpf(1) / 3}, memo)
    assert len(memo) < 400
