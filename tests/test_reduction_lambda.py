"""The λ samples of the reduction's conditions (checks/reduction/lam.py): the number of values a
reconstruction starts with is remembered per kind of condition, and never changes the answer."""
from fractions import Fraction

import sympy

from flatcli.checks.reduction.lam import FIRST_LAMBDA_VALUES, PointStore, lambda_components, lambda_gcd
from flatcli.kernel.restrict import Differ

lam, x, y, k = sympy.symbols("lam2 x y k2")


def _fn(*exprs):
    return lambda sp: [sp.fe(e).numer for e in exprs]


def test_remembered_number_of_values_gives_the_same_gcd():
    D = Differ()
    # deg N + deg D = 11 > FIRST_LAMBDA_VALUES - 1: the first reconstruction needs more values
    e = (lam - 2) * (lam + 5) * (x + lam ** 3 * y) ** 3 / (1 + lam ** 2 * x * y)
    plain = lambda_gcd(_fn(e), lam, {"k2": Fraction(1, 3)}, 0, D)
    store = PointStore()
    first = lambda_gcd(_fn(e), lam, {"k2": Fraction(1, 3)}, 0, D, store=store, kind="c")
    assert store.lambda_values["c"] > FIRST_LAMBDA_VALUES
    store.forget_batches()
    again = lambda_gcd(_fn(e), lam, {"k2": Fraction(1, 3)}, 0, D, store=store, kind="c")
    assert plain == first == again and len(plain) == 3          # the roots 2 and -5
    # a kind that needed more values before does not change a small condition's answer either
    store.lambda_values["small"] = 64
    assert lambda_components(_fn((lam - 3) * (x + lam * y)), lam, {}, None, 0, D, store=store, kind="small") == [3]
    assert lambda_components(_fn((lam - 3) * (x + lam * y)), lam, {}, None, 0, D) == [3]


def test_a_root_that_moves_with_the_parameters_is_rejected_without_a_second_parameter_point():
    """The roots are read at one random value of the other unknowns; a root λ = φ(k) there fails the
    check at random values of everything (None: the exact span decides), constant roots pass it."""
    D = Differ()
    fixed = {"k2": Fraction(1, 3)}
    assert lambda_components(_fn((lam - k) * (x + lam * y)), lam, fixed, None, 0, D) is None
    assert lambda_components(_fn((lam - k) * (lam + 1) * (x + lam * y), (lam + 1) * y), lam, fixed, None, 0, D) == [-1]
    assert lambda_components(_fn((lam - k) * (lam + 1) * x, (lam - k) * (lam + 1) * y), lam, fixed, None, 0, D) is None
    e1 = (lam - 3) * lam * (x ** 2 + lam * y) / (1 + lam ** 2 * x)
    e2 = (lam - 3) * lam * (y + lam) + k * (lam - 3) ** 2 * x * lam
    assert lambda_components(_fn(e1, e2), lam, fixed, None, 0, D) == [0, 3]


def test_specialized_points_read_the_values_at_fixed_parameters():
    """SpecializedPool: the points with every unknown symbolic, read with the parameters substituted,
    give the field elements (and so the span) of the points with the parameters fixed."""
    from flatcli.checks.reduction.lam import PointPool, SpecializedPool, sample_span
    lam1 = sympy.Symbol("lam1")
    fixed = {"k2": Fraction(2, 7)}
    e = (lam * x + k * y) ** 2 / (1 + lam1 * k * x) - lam1 * sympy.cos(y) / (k + lam * x ** 2)
    store = PointStore()
    full = PointPool((lam, lam1, k), 0, store=store)
    at_fixed = PointPool((lam, lam1), 0, fixed, store)
    spec = SpecializedPool(full, (lam, lam1), fixed)
    for i in range(3):
        assert spec.get(i).fe(e) == at_fixed.get(i).fe(e)
    fn = _fn(e, (lam - lam1) * x * e)
    got = sample_span(spec, fn)
    assert [p.as_expr() for p in got] == [p.as_expr() for p in sample_span(at_fixed, fn)]
