"""Ore polynomials over K[d/dt] (flatcli.kernel.ore) and the Smith (Jacobson) decomposition (flatcli.kernel.ore_smith)."""
import sympy as sp
import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem, TotalDerivative, implicit_to_explicit
from flatcli.kernel.ore import (Action, OreAlgebra, normalize, ops, right_product, right_product_inverse,
                                right_product_inverse_rows)
from flatcli.kernel.ore_smith import inverse, is_unimodular, smith
from flatcli.model import jet_symbol

x, th, u, v = sp.symbols("x theta u v")
SYS = ExplicitSystem((x, th), (u, v), (u * sp.cos(th), v))      # x' = u cos θ, θ' = v


def ring(seed=1):
    return OreAlgebra(TotalDerivative(SYS), GenericOracle(seed=seed))


R = ring()
D = R.D


def same(a, b):
    return (R.lift(a) - R.lift(b)).is_zero()


# ---------------------------------------------------------------------------
# the algebra


def test_commutation_rule():
    a = x * sp.sin(th)
    lhs = D * R.const(a)
    rhs = R.const(a) * D + R.const(R.derivation(a))
    assert same(lhs, rhs)
    assert lhs.degree() == 1 and lhs.coeffs[1] == a


def test_product_formula_eq21():
    # (a D^2)(b D) = a b D^3 + 2 a ḃ D^2 + a b̈ D
    a, b = x, sp.sin(th)
    P = R.monomial(a, 2) * R.monomial(b, 1)
    db, ddb = R.derivative(b), R.derivative(b, 2)
    assert same(P, R.poly([0, a * ddb, 2 * a * db, a * b]))


def test_product_is_composition_of_operators():
    A = R.poly([x, sp.cos(th), 1])
    B = R.poly([u, x ** 2])
    f = x * sp.sin(th) + u
    assert R.oracle.is_zero((A * B).apply(f) - A.apply(B.apply(f)))


def test_degree_decided_by_the_oracle():
    p = R.poly([x, sp.sin(th) ** 2 + sp.cos(th) ** 2 - 1])      # the D coefficient vanishes identically
    assert p.degree() == 0
    assert R.poly([0, 0]).is_zero()


def test_normalize_reduces_pythagoras_and_tan():
    e = (sp.sin(th) ** 2 + sp.cos(th) ** 2) * x / sp.cos(th) - sp.tan(th)
    n = normalize(e)
    assert not n.has(sp.tan)
    assert sp.count_ops(n) <= sp.count_ops(e)
    assert R.oracle.is_zero(n - e)


def test_division_both_sides():
    a = R.poly([x, u * sp.sin(th), x * u, 1])
    b = R.poly([sp.cos(th), x])
    q, r = R.divmod_left(a, b)
    assert r.degree() < b.degree() and same(a, b * q + r)
    q, r = R.divmod_right(a, b)
    assert r.degree() < b.degree() and same(a, q * b + r)
    with pytest.raises(ArithmeticError):
        R.divmod_left(a, R.zero)


# ---------------------------------------------------------------------------
# hypothesis: random polynomials and products of elementary unimodular matrices

COEFFS = [sp.Integer(1), sp.Integer(2), sp.Integer(-3), x, th, u, sp.sin(th), sp.cos(th), x * u, 1 / (1 + x ** 2),
          x - sp.sin(th)]
NONZERO = [sp.Integer(1), sp.Integer(-2), x ** 2 + 1, sp.cos(th) + 2, u ** 2 + 1]

coeff = st.sampled_from(COEFFS)
poly_st = st.lists(st.one_of(st.just(sp.Integer(0)), coeff), min_size=1, max_size=3).map(R.poly)
SETTINGS = settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(poly_st, poly_st, poly_st)
def test_associativity_and_distributivity(a, b, c):
    assert same((a * b) * c, a * (b * c))
    assert same(a * (b + c), a * b + a * c)


@SETTINGS
@given(poly_st, poly_st.filter(lambda p: not p.is_zero()))
def test_euclidean_division_property(a, b):
    q, r = R.divmod_left(a, b)
    assert r.degree() < b.degree() and same(a, b * q + r)
    q, r = R.divmod_right(a, b)
    assert r.degree() < b.degree() and same(a, q * b + r)


@st.composite
def unimodular(draw, n):
    """A product of elementary unimodular matrices (Lévine 2011, Appendix A) and its actions."""
    k = draw(st.integers(1, 4))
    acts = []
    for _ in range(k):
        kind = draw(st.sampled_from(["add", "add", "scale", "swap"] if n > 1 else ["scale"]))
        i = draw(st.integers(0, n - 1))
        j = draw(st.integers(0, n - 1).filter(lambda j: j != i)) if n > 1 else 0
        if kind == "add":
            acts.append(Action("add", i, j, draw(poly_st.filter(lambda p: p.degree() <= 1))))
        elif kind == "scale":
            acts.append(Action("scale", i, -1, R.const(draw(st.sampled_from(NONZERO)))))
        else:
            acts.append(Action("swap", i, j))
    return acts


@SETTINGS
@given(st.integers(1, 3).flatmap(lambda n: st.tuples(st.just(n), unimodular(n))))
def test_random_unimodular_matrices_decompose_to_identity(data):
    n, acts = data
    A = right_product(acts, n, R)
    dec = smith(A)
    assert dec.hyper_regular
    assert (dec.V() * A * dec.U()).is_identity()
    assert (dec.U() * dec.U_inv()).is_identity()
    assert (dec.V() * dec.V_inv()).is_identity()
    Ai = inverse(A)
    assert Ai is not None and (Ai * A).is_identity() and (A * Ai).is_identity()
    # the product of the inverse actions is the inverse
    assert (A * right_product_inverse(acts, n, R)).is_identity()


@SETTINGS
@given(unimodular(3), unimodular(2))
def test_random_rectangular_hyper_regular(right, left):
    # A = V0 (I, 0) U0 with V0, U0 unimodular is hyper-regular
    I20 = R.matrix([[1, 0, 0], [0, 1, 0]])
    A = right_product(left, 2, R) * I20 * right_product(right, 3, R)
    dec = smith(A)
    assert dec.hyper_regular and dec.rank == 2
    assert (dec.V() * A * dec.U()).equals(dec.form)
    assert dec.form.equals(I20)


@pytest.mark.slow
@SETTINGS
@given(unimodular(2), unimodular(2), st.sampled_from([D, D - 1, x * D ** 2 + u]))
def test_random_torsion_is_detected(left, right, delta):
    # V0 diag(1, δ) U0 with deg δ ≥ 1 is not unimodular, whatever the unimodular factors
    A = right_product(left, 2, R) * R.matrix([[1, 0], [0, delta]]) * right_product(right, 2, R)
    ok, dec = is_unimodular(A)
    assert not ok
    assert max(dec.torsion_degrees()) == delta.degree()
    assert (dec.V() * A * dec.U()).equals(dec.form)


def test_rows_of_the_inverse_only():
    acts = [Action("add", 1, 0, R.poly([x, 1])), Action("swap", 0, 2), Action("scale", 1, -1, R.const(u + 2)),
            Action("add", 2, 1, R.poly([sp.sin(th)]))]
    full = right_product_inverse(acts, 3, R)
    part = right_product_inverse_rows(acts, 3, R, [1, 2])
    assert part.equals(full.submatrix([1, 2], range(3)))


# ---------------------------------------------------------------------------
# the worked decompositions of Lévine 2011 §5


def car_ring():
    X, Y, TH = sp.symbols("x y theta")
    F = jet_symbol(X, 1) * sp.sin(TH) - jet_symbol(Y, 1) * sp.cos(TH)
    orc = GenericOracle(seed=0)
    system = implicit_to_explicit([X, Y, TH], [F], orc)
    Rc = OreAlgebra(TotalDerivative(system), orc)
    xd = TotalDerivative(system)(X)
    yd = TotalDerivative(system)(Y)
    E = xd * sp.cos(TH) + yd * sp.sin(TH)
    P = Rc.matrix([[Rc.poly([0, sp.sin(TH)]), Rc.poly([0, -sp.cos(TH)]), Rc.poly([E])]])
    return Rc, P, (X, Y, TH), E


def test_car_section_5_1():
    Rc, P, (X, Y, TH), E = car_ring()
    dec = smith(P)
    assert dec.hyper_regular
    Dc = Rc.D
    U_paper = Rc.matrix([[0, 0, 1], [0, 1, 0],
                         [1 / E, Rc.const(sp.cos(TH) / E) * Dc, Rc.const(-sp.sin(TH) / E) * Dc]])
    assert dec.U().equals(U_paper)
    assert (P * dec.U()).equals(Rc.matrix([[1, 0, 0]]))
    # Q0 = ((0, I2), (1, 0)) U^-1: the omega rows (last two rows of U^-1) are (dy, dx)
    Ui = dec.U_inv()
    assert Ui.submatrix([1, 2], range(3)).equals(Rc.matrix([[0, 1, 0], [1, 0, 0]]))
    assert Ui.submatrix([0], range(3)).equals(P)


def test_car_section_5_2_second_decomposition():
    Rc, P, (X, Y, TH), E = car_ring()
    pre = [Action("scale", 0, -1, Rc.const(sp.cos(TH))), Action("add", 0, 1, Rc.const(sp.sin(TH)))]
    assert right_product(pre, 3, Rc).equals(Rc.matrix([[sp.cos(TH), 0, 0], [sp.sin(TH), 1, 0], [0, 0, 1]]))
    dec = smith(P, right_prefix=pre)
    assert dec.hyper_regular
    assert (P * dec.U()).equals(Rc.matrix([[1, 0, 0]]))
    U = dec.U()
    thd = TotalDerivative(Rc.derivation.system)(TH)
    # the last two columns of U are those of the paper (U-hat); the first is scaled by -1/θ'
    Uhat_paper = Rc.matrix([[Rc.const(-sp.cos(TH) ** 2 / thd) * Rc.D, E * sp.cos(TH) / thd],
                            [1 - Rc.const(sp.sin(TH) * sp.cos(TH) / thd) * Rc.D, E * sp.sin(TH) / thd],
                            [0, 1]])
    assert U.submatrix(range(3), [1, 2]).equals(Uhat_paper)
    Qt = right_product_inverse_rows(dec.right, 3, Rc, [1, 2])
    assert Qt.equals(Rc.matrix([[-sp.tan(TH), 1, 0], [0, 0, 1]]))       # ω = (dy - tanθ dx, dθ)


def pendulum_ring():
    X, Z, TH, a = sp.symbols("x z theta a")
    F = a * jet_symbol(TH, 2) + jet_symbol(X, 2) * sp.cos(TH) - (jet_symbol(Z, 2) + 1) * sp.sin(TH)
    orc = GenericOracle(seed=0)
    system = implicit_to_explicit([X, Z, TH], [F], orc)
    T = TotalDerivative(system)
    Rp = OreAlgebra(T, orc)
    b = T(T(X)) * sp.sin(TH) + (T(T(Z)) + 1) * sp.cos(TH)
    P = Rp.matrix([[Rp.poly([0, 0, sp.cos(TH)]), Rp.poly([0, 0, -sp.sin(TH)]), Rp.poly([-b, 0, a])]])
    return Rp, P, (X, Z, TH, a), T


def test_pendulum_section_5_3():
    Rp, P, (X, Z, TH, a), T = pendulum_ring()
    dec = smith(P)
    assert dec.hyper_regular
    assert (P * dec.U()).equals(Rp.matrix([[1, 0, 0]]))
    # the paper's right factors U0 U1 also give (1, 0, 0) with our product (eq. 21)
    b = T(T(X)) * sp.sin(TH) + (T(T(Z)) + 1) * sp.cos(TH)
    E = a * T(TH) ** 2 - b
    U0 = Rp.matrix([[-a * sp.cos(TH), 0, 1], [a * sp.sin(TH), 1, 0], [1, 0, 0]])
    U1 = Rp.matrix([[1 / E, Rp.monomial(sp.sin(TH) / E, 2), Rp.monomial(-sp.cos(TH) / E, 2)],
                    [0, 1, 0], [0, 0, 1]])
    assert (P * U0 * U1).equals(Rp.matrix([[1, 0, 0]]))
    # and the paper's left decomposition of U-hat
    Uhat = (U0 * U1).submatrix(range(3), [1, 2])
    L1 = Rp.matrix([[1, 0, 0], [0, 1, 0],
                    [Rp.monomial(-sp.sin(TH) / E, 2), Rp.monomial(sp.cos(TH) / E, 2), 1]])
    L0 = Rp.matrix([[0, 1, -a * sp.sin(TH)], [1, 0, a * sp.cos(TH)], [0, 0, 1]])
    assert (L1 * L0 * Uhat).equals(Rp.matrix([[1, 0], [0, 1], [0, 0]]))
    # our variational flat output: ω = Q̃0 dz is a degree-0 combination of (dx, dz, dθ)
    Qt = right_product_inverse_rows(dec.right, 3, Rp, [1, 2])
    assert Qt.degree() == 0


def test_not_hyper_regular_uncontrollable():
    # x3' = x3 in (D I - A, -B): the Smith form has the torsion factor D - 1
    A = R.matrix([[D, 0, 0, -1, 0], [0, D, 0, 0, -1], [0, 0, D - 1, 0, 0]])
    dec = smith(A)
    assert not dec.hyper_regular
    assert sorted(dec.torsion_degrees()) == [0, 0, 1]


# ---------------------------------------------------------------------------
# unimodularity with bounds, inverse from a given decomposition


def test_zero_row_or_column_is_not_unimodular_without_decomposition():
    M = R.matrix([[1, D], [0, 0]])
    assert is_unimodular(M) == (False, None)
    assert is_unimodular(R.matrix([[1, 0], [D, 0]])) == (False, None)


def test_inverse_reuses_the_decomposition():
    # M = [[1, x D], [0, 1]] (Lévine 2011 §5.2 shape): M⁻¹ = [[1, -x D], [0, 1]]
    M = R.matrix([[1, R.monomial(x, 1)], [0, 1]])
    ok, dec = is_unimodular(M)
    assert ok
    Mi = inverse(M, dec)
    assert Mi.equals(R.matrix([[1, R.monomial(-x, 1)], [0, 1]]))
    assert (M * Mi).is_identity()


def test_size_bound_raises_too_large():
    from flatcli.kernel.ore import TooLarge
    big = sum(sp.sin(k * th) * x ** k for k in range(1, 12))
    M = R.matrix([[R.poly([big, big]), D], [R.poly([1, big]), R.poly([big, 1])]])
    with pytest.raises(TooLarge):
        is_unimodular(M, max_ops=5)
    assert R.max_ops is None            # the ring's own bound is restored


def test_display_products_stop_before_a_product_predicted_too_large(monkeypatch):
    """right_product / right_product_inverse (report only) refuse a product whose predicted size is above
    the bound without computing it: the rewritten PVTOL used to spend most of its time expanding U."""
    from flatcli.kernel.ore import OrePoly, TooLarge, expansion_terms
    big = sum(sp.sin(k * th) * x ** k for k in range(1, 12))
    acts = [Action("add", 0, 1, R.poly([big, big])), Action("add", 1, 0, R.poly([big, 1]))]
    calls = []
    real = OrePoly.__mul__
    monkeypatch.setattr(OrePoly, "__mul__", lambda a, b: calls.append(1) or real(a, b))
    with pytest.raises(TooLarge):
        right_product(acts, 2, R, max_ops=20)
    with pytest.raises(TooLarge):
        right_product_inverse(acts, 2, R, max_ops=20)
    assert not calls
    assert right_product(acts[:1], 2, R).rows[1][0].coeffs[0] == big
    assert expansion_terms((x + th + 1) ** 3 * (u + v)) == 20 and expansion_terms(sp.sin(x + th)) == 1


def test_ops_is_sympy_count_ops():
    """The memoised count (per subexpression) is ``sympy.count_ops`` on every shape its walk
    distinguishes: negatives, fractions, 1/x, exp, sums with negative terms, functions, Max."""
    x, y, z = sp.symbols("x y z")
    exprs = [-x, -x - y, -x + y, x - y, x / y, -x / y, 2 * x / 3, -3 / (x + y), 1 / x, x ** -2, sp.exp(x),
             sp.exp(-x) * y, sp.E * x, sp.sin(x) ** 2 - sp.cos(y) / (1 + x), sp.Max(x, y, z) + 1,
             (x * y - 2 * z) / (x - 1) ** 2 - sp.tan(x * y), sp.sqrt(x + 1) - x ** sp.Rational(1, 3),
             sp.Rational(-1, 3) * x * y, -(x + y) * (y - z), sp.log(x) * sp.atan(y - x)]
    for e in exprs:
        assert ops(e) == sp.count_ops(e), e
    assert ops(x) == 0 and ops(sp.Rational(-1, 3)) == 0        # atoms: 0, as before


def test_cancel_is_sympy_cancel():
    """``ore_cancel.cancel`` (the reduction in Q[generators], without sympy's rewriting passes)
    returns the very expression ``sympy.cancel`` returns: signs of denominators, rational contents,
    functions of sums, nested sums of fractions (their denominators brought to the lcm), and the
    shapes it leaves to sympy (exp(2x) = exp(x)**2 and exp(-x) = 1/exp(x) to sympy, radicals,
    floats, I)."""
    from flatcli.kernel.ore_cancel import cancel
    y, z, M, m, l = sp.symbols("y z M m l")
    s, c = sp.sin(th), sp.cos(th)
    E = l * y ** 2 - (x + 1) * s
    exprs = [x / 2 + 1, (x ** 2 - 1) / (x - 1), s / (2 * c) + x * s ** 2 / (s * y), (x * y + x) / (x * z),
             -x / (-y + 1), 3 * x / (6 * y), (x + 1) ** 3 / (2 * x + 2) - y / 3,
             -2 * l * m * v * s / (M - m * c ** 2 + m), -1 / (M - m * c ** 2 + m),
             4 * m * (2 * u - m * sp.sin(2 * th) + 2 * l * m * v ** 2 * s) * s * c / (2 * M + 2 * m * s ** 2) ** 2,
             -(-u * sp.exp(x) - 2 * x - 1) * sp.exp(-x), sp.sin(x * y + x * z) / x + sp.sin(x * (y + z)),
             sp.exp(2 * x) / sp.exp(x) + y, sp.pi * x / (sp.pi * x + x),
             sp.sqrt(x + 1) / (x + 1), sp.Float(0.5) * x / (x + x * y), (sp.I * x + y) / (x - sp.I * y),
             sp.cos(th - x) / (sp.sin(x - th) * y + y), (u - v) / (v - u) + sp.Rational(2, 3),
             ((s / E + c / E ** 2) / E + x / E ** 3) * E ** 2 - s / E ** 2 + 1 / (E * (x + 1)) - y / (x + 1)]
    for e in exprs:
        assert cancel(e) == sp.cancel(e), e


def test_diff_is_sympy_diff():
    """``ore_diff.diff`` (each node by its class's rule, each subexpression once) is the very
    expression ``sympy.diff`` returns: sums, Leibniz products, powers with symbolic and rational
    exponents, the chain rule of functions of several arguments (atan2), zero arguments skipped,
    and the classes it leaves to sympy (Abs, sign); jet_derivative is TotalDerivative."""
    from flatcli.kernel.ore_diff import diff, jet_derivative
    y, z = sp.symbols("y z")
    shared = sp.sin(x * th) / (1 + u ** 2)
    exprs = [x * sp.sin(th) * u ** 2, 2 * (x + 1) * th, shared * shared.diff(x) + sp.cos(shared),
             x ** th, sp.sqrt(x ** 2 + th) / (x - 1), sp.atan2(x * u, th - x), sp.exp(-x * th) * sp.log(x),
             sp.Abs(x - th) * sp.sign(x), sp.tan(th) ** 3 - y * z, (x + th) ** sp.Rational(2, 3) * z, x, y,
             sp.Function('f')(x * th, u) + sp.Piecewise((x, th > 0), (u, True))]
    for e in exprs:
        for s in (x, th, u):
            assert diff(e, s) == sp.diff(e, s), (e, s)
    D, J = TotalDerivative(SYS), jet_derivative(SYS)
    v1 = jet_symbol(v, 1)
    for e in exprs + [x * v1 + sp.cos(th * v)]:
        assert J(e) == D(e), e


def test_pythagoras_in_the_ring_is_the_expand_reduction():
    """``ore_cancel.pythagoras_reduced`` (sin(a)^k rewritten on exponent vectors in Q[generators]) returns
    the very expression of ``ore._reduce_pythagoras`` (repeated ``expand``) for each angle in turn:
    several angles, odd and even powers, rational coefficients, parameters; it declines (None) what
    ``expand`` would rewrite otherwise (a generator holding sin(a), an unexpanded argument, exp, floats)."""
    from flatcli.kernel.ore import _reduce_pythagoras
    from flatcli.kernel.ore_cancel import pythagoras_reduced
    y, m, l = sp.symbols("y m l")
    a, b = th, th - x
    sa, ca, sb = sp.sin(a), sp.cos(a), sp.sin(b)
    polys = [sa ** 2, sa ** 3 * ca - y, 2 * m * l * sa ** 4 * sb ** 2 + ca ** 2 * sb ** 3 / 3 - sa * sb,
             (sa ** 2 + sb ** 2) ** 3 - u * v, sa ** 5 * sp.sin(y) ** 2 + 1, x * y - sa * ca, sp.Rational(1, 2) * sa ** 2]
    for e in polys:
        e = sp.expand(e)
        want = e
        for g in (a, b):
            want = _reduce_pythagoras(want, sp.sin(g), sp.cos(g))
        assert pythagoras_reduced(e, [a, b]) == want, e
    for e in [sp.cos(sa) * sa ** 2, sp.sin(y * (x + 1)) * sa ** 2, sp.exp(x) * sa ** 2, sp.Float(0.5) * sa ** 2]:
        assert pythagoras_reduced(e, [a]) is None, e
    assert pythagoras_reduced(sp.expand(sa ** 2 * sp.sin(x - th) ** 2), [x - th]) is None     # -sin(θ - x)
