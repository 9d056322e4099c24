"""The memoized floating-point evaluator of the numeric fallback (flatcli/kernel/numeric.py)."""
import mpmath
import pytest
import sympy
from hypothesis import given, settings, strategies as st

from flatcli.kernel.generic import GenericPoint, SingularPoint, evaluate_numeric
from flatcli.kernel.numeric import Unsupported, numeric_value

x, y, z = sympy.symbols("x y z")
ATOMS = [x, y, z, sympy.Rational(3, 7), sympy.pi, sympy.sqrt(2)]
UNARY = [sympy.sin, sympy.cos, sympy.exp, lambda a: sympy.atan(sympy.sin(a)), lambda a: sympy.sqrt(1 + a ** 2),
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


# derandomized: a random draw such as sin(exp(exp(exp(pi)))) sends sympy's own 60-digit reference
# (argument reduction of a number near e^(e^23)) into a computation of hours (a full run hung there once)
@settings(max_examples=60, deadline=None, derandomize=True)
@given(expressions(), st.integers(0, 5))
def test_values_agree_with_evalf(expr, index):
    point = GenericPoint(3, index)
    subs = {s: sympy.Rational(point.value(s).numerator, point.value(s).denominator) for s in (x, y, z)}
    ref = sympy.N(expr.xreplace(subs), 60)
    with mpmath.workdps(180):
        got = numeric_value(expr, values_at(point), {})
    with mpmath.workdps(60):        # mpmath numbers: a double exponential overflows complex()
        want = mpmath.mpc(str(sympy.re(ref)), str(sympy.im(ref)))
        assert abs(got - want) <= 1e-45 * max(1, abs(want))


def test_an_identity_evaluates_to_exactly_zero_not_to_noise():
    # sin² + cos² − 1 and a nested radical identity: rounding noise would be ~1e-180
    exprs = [sympy.sin(x * y) ** 2 + sympy.cos(x * y) ** 2 - 1,
             sympy.sqrt(x ** 2 + 2 * x * y + y ** 2 + 1) ** 2 - (x + y) ** 2 - 1,
             (sympy.exp(x) + 1) * (sympy.exp(x) - 1) - sympy.exp(2 * x) + 1]
    point = GenericPoint(0, 1)
    for e in exprs:
        assert evaluate_numeric(e, point) == 0


def test_branches_and_poles():
    """The tower's convention (kernel/numeric_tower.py): √ of a negative factor is i·√|·|, log
    means log|·|; outside the tower (log(−1 + sin² x − 1)) the principal branch."""
    with mpmath.workdps(60):
        v = numeric_value(sympy.sqrt(x), {x: mpmath.mpf(-4)}, {})
        assert v == mpmath.mpc(0, 2)
        v = numeric_value(sympy.log(x), {x: mpmath.mpf(-1)}, {})
        assert v == 0
        v = numeric_value(sympy.log(sympy.sin(x) ** 2 - 2), {x: mpmath.mpf(0)}, {})
        assert abs(v - mpmath.log(2) - mpmath.mpc(0, mpmath.pi)) < 1e-50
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


NEGATIVE = {x: mpmath.mpf(-3) / 7, y: mpmath.mpf(-5) / 2, z: mpmath.mpf(2)}


@pytest.mark.parametrize("identity", [
    sympy.sqrt(x) * sympy.sqrt(y) - sympy.sqrt(x * y),
    sympy.atan(x) + sympy.atan(1 / x) - sympy.pi / 2,
    sympy.atan(x) + sympy.atan(y) - sympy.atan((x + y) / (1 - x * y)),
    sympy.Abs(sympy.Symbol("r", real=True)) - sympy.Symbol("r", real=True),
    sympy.sign(sympy.Symbol("r", real=True)) - 1,
    sympy.log(-x) - sympy.log(x), sympy.log(x ** 2) - 2 * sympy.log(x),
    x ** sympy.Rational(1, 3) + (-x) ** sympy.Rational(1, 3),
    sympy.Pow((x ** 2 * y) ** sympy.Rational(1, 6), 2, evaluate=False) - (x ** 2 * y) ** sympy.Rational(1, 3),
    sympy.Pow(y ** sympy.Rational(1, 6), 3, evaluate=False) - sympy.sqrt(y),
    sympy.Pow(y ** sympy.Rational(1, 6), 2, evaluate=False) - y ** sympy.Rational(1, 3),
    sympy.exp(sympy.log(x) / 3 + z) - x ** sympy.Rational(1, 3) * sympy.exp(z),
    sympy.sqrt(x * x) - x], ids=str)
def test_identities_of_the_tower_hold_off_the_reference_component(identity):
    """Issue 19 item 4: the numeric evaluator reads the atoms in the exact evaluators' convention
    (kernel/numeric_tower.py), so an identity of the tower is 0 at negative coordinates too (the
    reference point x* has positive ones), as it is at every GF(p) point."""
    r = sympy.Symbol("r", real=True)
    with mpmath.workdps(60):
        v = numeric_value(identity, {**NEGATIVE, r: mpmath.mpf(-2)}, {})
    assert abs(v) < 1e-40


def test_a_decision_does_not_depend_on_the_path():
    """|r|·r − r² and √(x²) − x: zero in GF(p) (σ = +1 on the reference component) and now also at
    the numeric points (a sin(sin² x) entry forces the numeric path for the whole matrix)."""
    from flatcli.kernel.generic import GenericOracle
    r = sympy.Symbol("r", real=True)
    for e in (sympy.Abs(r) * r - r ** 2, sympy.sqrt(x * x) - x, sympy.atan(1 / x) + sympy.atan(x) - sympy.pi / 2):
        exact, numeric = GenericOracle(seed=2), GenericOracle(seed=2)
        assert exact.rank([[e]]) == 0 and exact.numeric_fallbacks == 0
        assert numeric.rank([[e, sympy.sin(sympy.sin(x) ** 2) - sympy.sin(sympy.sin(x) ** 2)], [e, sympy.sin(sympy.sin(x) ** 2)]]) == 1
        assert numeric.numeric_fallbacks > 0
