"""GF(p) univariate polynomials (flatcli.kernel.unipoly) and the λ-sampling of the reduction test."""
from fractions import Fraction

import sympy
from hypothesis import given, settings
from hypothesis import strategies as st

from flatcli.checks.reduction.lam import lambda_components
from flatcli.checks.reduction.points import BatchPoint, LambdaBatch
from flatcli.kernel.dag_oracle import FixedPoint, IdMemo
from flatcli.kernel import unipoly as U
from flatcli.kernel.generic import rational_reconstruction
from flatcli.kernel.modular import evaluate_mod
from flatcli.kernel.restrict import Differ

P = U.PRIME
coeffs = st.lists(st.integers(-50, 50), min_size=1, max_size=7)


def _monic(a):
    a = U.trim(a)
    inv = pow(a[-1], P - 2, P)
    return [c * inv % P for c in a]


@settings(max_examples=40, deadline=None)
@given(coeffs, coeffs)
def test_rational_function_reconstruction_recovers_n_over_d(n, d):
    N, D = U.trim(n), U.trim(d)
    if not N or not D or U.degree(U.gcd(N, D)) > 0:
        return
    # unique when deg N < n/2 and deg D <= n/2 (the Euclidean algorithm stops at n/2)
    xs = [x for x in range(1, 60) if U.evaluate(D, x)][:2 * max(len(N), len(D)) + 1]
    ys = [U.evaluate(N, x) * pow(U.evaluate(D, x), P - 2, P) % P for x in xs]
    n2, d2 = U.rational_function_reconstruction(xs, ys)
    # same function, up to a common constant
    assert U.mul(n2, D) == U.mul(N, d2)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(-30, 30), min_size=1, max_size=5, unique=True))
def test_roots_of_a_product_of_linear_factors(rts):
    a = [1]
    for r in rts:
        a = U.mul(a, [-r % P, 1])
    assert U.roots(a) == sorted(r % P for r in rts)
    assert sorted(rational_reconstruction(r) for r in U.roots(a)) == sorted(rts)


def test_roots_outside_gf_p_are_undecided():
    assert U.roots(U.mul([1, 0, 1], [2, 1])) is None     # λ² + 1 is irreducible: p ≡ 3 mod 4


def test_lambda_components_from_gf_p_samples():
    D = Differ()
    lam, x, y, k = sympy.symbols("lam2 x y k2")
    fixed, fixed2 = {"k2": Fraction(1, 3)}, {"k2": Fraction(2, 7)}

    def fn_of(*exprs):
        return lambda sp: [sp.fe(e).numer for e in exprs]

    # common roots λ = 0 and λ = 3 of both entries; λ = -1/x is a root of one entry only
    e1 = (lam - 3) * lam * (x ** 2 + lam * y) / (1 + lam ** 2 * x)
    e2 = (lam - 3) * lam * (y + lam) + k * (lam - 3) ** 2 * x * lam
    assert lambda_components(fn_of(e1, e2), lam, fixed, fixed2, 0, D) == [0, 3]
    # no common root at all
    assert lambda_components(fn_of(e1 + 1, e2), lam, fixed, fixed2, 0, D) == []
    # a root that moves with the parameter (λ = k2) is left to the symbolic solver
    assert lambda_components(fn_of((lam - k) * (x + lam * y)), lam, fixed, fixed2, 0, D) is None


def test_batch_values_agree_with_one_value_at_a_time():
    # the batch evaluator against plain evaluate_mod at a point where lam has that value
    D = Differ()
    lam, x, y = sympy.symbols("lam2 x y")
    e = (lam ** 2 * sympy.sin(x) + y) / (lam - 3) + lam * sympy.cos(y) ** 2
    base = FixedPoint(11, 0)
    batch = LambdaBatch(base, lam, range(1, 8), IdMemo(), D)
    for j, xv in enumerate(batch.xs):
        if xv == 3:              # the pole: marked bad below, its value is not used
            continue
        one = FixedPoint(11, 0, fixed={"lam2": Fraction(xv)})
        assert BatchPoint(batch, j).fe(e).v == evaluate_mod(e, one)
    assert batch.bad == {2}
