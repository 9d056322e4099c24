"""The differential ring of flatcli.kernel.ring against sympy (values at the oracle's points)."""
import sympy as sp

from flatcli.kernel.distributions import Manifold, derived_flag, distribution_flag, system_distribution, \
    system_manifold
from flatcli.kernel.generic import GenericOracle, GenericPoint, evaluate_exact
from flatcli.kernel.modular import evaluate_mod
from flatcli.kernel.jets import ExplicitSystem
from flatcli.kernel.ring import gradient, try_ring
from flatcli.kernel.ring_fields import RingField, lazy_bracket

x, y, a, b, u = sp.symbols("x y a b u", real=True)
k = sp.Symbol("k", positive=True)
EXPRS = [x ** 2 * sp.sin(a - b) + k * y, sp.cos(2 * a) * sp.exp(x) - y / 3,
         (x + sp.sin(b)) / (1 + y ** 2), sp.tan(a) * x, sp.sin(a + sp.pi / 2) * b]


def test_ring_derivative_agrees_with_sympy_diff_at_random_points():
    R = try_ring((x, y, a, b), EXPRS)
    assert R is not None
    for e in EXPRS:
        el = R.convert(e)
        for i, c in enumerate(R.coords):
            d = R.partial(el, i)
            for idx in range(3):
                pt = GenericPoint(0, idx)
                assert R.value_mod(d, pt) == evaluate_mod(sp.diff(e, c), pt)


def test_values_and_partials_in_one_pass_agree_with_symbolic_partials():
    R = try_ring((x, y, a, b), EXPRS)
    for e in EXPRS:
        el = R.convert(e)
        pt = GenericPoint(3, 1)
        v, grad = R.value_and_partials_mod(el, pt)
        assert v == evaluate_mod(e, pt)
        assert grad == [R.value_mod(R.partial(el, i), pt) for i in range(len(R.coords))]


def test_exact_rational_values_agree_with_evaluate_exact():
    R = try_ring((x, y, a, b), EXPRS)
    for e in EXPRS:
        pt = GenericPoint(1, 2)
        assert R.value_q(R.convert(e), pt) == evaluate_exact(e, pt)


def test_expressions_outside_the_ring_are_refused():
    assert try_ring((x,), [sp.log(sp.sin(x))]) is None                 # a log outside the tower
    assert try_ring((x,), [sp.cbrt(5) * x]) is not None                # 5 is not a cube mod p: GF(p⁶) (issue 19)
    assert try_ring((x,), [3 ** sp.Rational(1, 4) * x]) is not None    # 3 is not a square mod p: its 4th root in GF(p²)
    assert try_ring((x,), [5 ** sp.Rational(1, 27) * x]) is None       # 5 is not a cube: a 27th root needs GF(p^27), 27 ∤ p − 1
    assert try_ring((x,), [sp.cbrt(x)]) is not None                    # one cube root per factor (kernel/tower_roots.py)
    assert try_ring((x,), [sp.sin(x ** 2) / sp.sin(1 / x)]) is None    # an argument with a denominator
    assert try_ring((x,), [sp.sin(sp.asin(x) + x)]) is None            # an argument outside the ring
    assert try_ring((x,), [sp.sin(x / 2)]) is not None                 # a general atom (x/2 in QQ[x])


def test_known_bracket_of_the_unicycle_fields():
    # [g1, g2] with g1 = (cos a, sin a, 0), g2 = ∂a on (x, y, a): = (sin a, -cos a, 0)
    R = try_ring((x, y, a), [sp.cos(a), sp.sin(a)])
    g1 = RingField(R, [R.convert(sp.cos(a)), R.convert(sp.sin(a)), R.zero])
    g2 = RingField(R, [R.zero, R.zero, R.one])
    br = lazy_bracket(g1, g2)
    pt = GenericPoint(0, 0)
    lazy_values = br.values_mod(pt)      # from values and Jacobians of the parents
    assert [sp.simplify(c) for c in br] == [sp.sin(a), -sp.cos(a), 0]
    assert lazy_values == tuple(evaluate_mod(e, pt) for e in (sp.sin(a), -sp.cos(a), sp.Integer(0)))


def test_gradient_of_a_log_is_taken_through_sympy_partials():
    R = try_ring((x, a), [sp.sin(a), x])
    grad = gradient(R, sp.log((1 - sp.cos(a)) / sp.sin(a)) + sp.log(x))
    pt = GenericPoint(0, 4)
    assert R.value_mod(grad[0], pt) == evaluate_mod(1 / x, pt)
    assert R.value_mod(grad[1], pt) == evaluate_mod(1 / sp.sin(a), pt)


def _sympy_fields(fields):
    return [tuple(f) for f in fields]


def test_derived_flag_in_the_ring_equals_the_sympy_flag():
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    system = ExplicitSystem((x1, x2, x3), (u,), (x2 + x1 ** 2, x3 + sp.sin(x1) * u, u ** 2 + x1))
    M = system_manifold(system)
    X0, V = system_distribution(system, M)
    assert isinstance(X0, RingField)
    ring_flag = derived_flag(M, X0, V, GenericOracle())
    sym_flag = derived_flag(M, tuple(X0), _sympy_fields(V), GenericOracle())
    assert ring_flag.dims() == sym_flag.dims() and ring_flag.involutive == sym_flag.involutive


def test_distribution_flag_of_the_car_with_one_trailer():
    th0, th1 = sp.symbols("th0 th1", real=True)
    X = Manifold((x, y, th0, th1))
    f1 = (sp.cos(th1) * sp.cos(th0 - th1), sp.sin(th1) * sp.cos(th0 - th1), 0, sp.sin(th0 - th1))
    f2 = (0, 0, 1, 0)
    R = try_ring(X.coords, f1)
    fields = [RingField(R, [R.convert(e) for e in f]) for f in (f1, f2)]
    ranks = [len(lv) for lv in distribution_flag(X, fields, GenericOracle())]
    sym = [len(lv) for lv in distribution_flag(X, [tuple(sp.sympify(e) for e in f) for f in (f1, f2)],
                                               GenericOracle())]
    assert ranks == sym == [2, 3, 4]


def test_lazy_combination_values_and_jacobian_equal_the_multiplied_out_field():
    from flatcli.kernel.ring_fields import lazy_combination
    R = try_ring((x, y, a), [sp.cos(a), sp.sin(a) * x, y ** 2])
    F = RingField(R, [R.convert(sp.cos(a)), R.convert(sp.sin(a) * x), R.zero])
    G = RingField(R, [R.zero, R.convert(y ** 2), R.one])
    c1, c2 = R.convert(x * y + 1), R.convert(-sp.sin(a))
    lazy = lazy_combination([(c1, F), (c2, G)])
    full = RingField(R, [c1 * f + c2 * g for f, g in zip(F.elems, G.elems)])
    pt = GenericPoint(2, 5)
    assert lazy.values_mod(pt) == full.values_mod(pt)
    assert lazy.jacobian_mod(pt) == full.jacobian_mod(pt)


def _gauss_jordan_mod(M, p):
    """Plain Gauss-Jordan over GF(p): the independent reference for the fast elimination."""
    rows = [[x % p for x in r] for r in M]
    pivots, r = [], 0
    for c in range(len(rows[0])):
        best = next((i for i in range(r, len(rows)) if rows[i][c]), None)
        if best is None:
            continue
        rows[r], rows[best] = rows[best], rows[r]
        inv = pow(rows[r][c], p - 2, p)
        rows[r] = [x * inv % p for x in rows[r]]
        for i in range(len(rows)):
            if i != r and rows[i][c]:
                f = rows[i][c]
                rows[i] = [(a - f * b) % p for a, b in zip(rows[i], rows[r])]
        pivots.append(c)
        r += 1
    return rows, pivots


def test_fast_reduced_echelon_equals_gauss_jordan():
    import random
    from flatcli.kernel.generic import PRIME, PointMatrix, rank_at, reduced_echelon_mod, row_echelon
    from flatcli.kernel.packed_echelon import packed_reduced_echelon_mod
    rng = random.Random(7)
    for shape in ((12, 10, 6), (9, 9, 9), (15, 11, 3), (4, 7, 2), (40, 37, 30)):
        nrows, ncols, rank = shape
        A = [[rng.randrange(PRIME) for _ in range(rank)] for _ in range(nrows)]
        B = [[rng.randrange(PRIME) for _ in range(ncols)] for _ in range(rank)]
        M = [[sum(a * b for a, b in zip(row, col)) % PRIME for col in zip(*B)] for row in A]
        ref, piv = _gauss_jordan_mod(M, PRIME)
        fast, fpiv = reduced_echelon_mod(M, ncols)
        assert len(piv) == rank and fpiv == piv and fast == ref[:len(piv)]
        assert packed_reduced_echelon_mod(M, ncols, PRIME) == (fast, fpiv)     # rows packed into integers
        rows, rpiv = row_echelon(PointMatrix(M, True, PRIME))     # zero rows kept at the bottom
        assert rpiv == piv and rows == ref and rank_at(PointMatrix(M, True, PRIME)) == rank


def test_circle_reduction_keeps_values_and_lowers_cosine_degree():
    R = try_ring((a, b), [sp.cos(a), sp.sin(b)])
    assert R.reduce_circle(R.convert((sp.cos(a) ** 2 + sp.sin(a) ** 2) ** 3 * sp.sin(b))) == R.convert(sp.sin(b))
    el = R.convert((sp.cos(a) ** 5 * sp.sin(b) + sp.cos(a) ** 2 * sp.cos(b) ** 3 - 3) * (sp.cos(a) ** 2 + 1))
    red = R.reduce_circle(el)
    ci = [R._cos[a], R._cos[b]]
    assert red is el or (all(m[c] <= 1 for m in red.keys() for c in ci) and len(red) < len(el))
    for idx in range(3):
        pt = GenericPoint(0, idx)
        assert R.value_mod(red, pt) == R.value_mod(el, pt)
        assert R.value_q(red, pt) == R.value_q(el, pt)


def test_involutivity_and_kernel_of_a_differential_agree_with_the_sympy_path():
    from flatcli.kernel.distributions import fields_rank_generic, is_involutive, kernel_of_differential
    X = Manifold((x, y, a))
    comps = [(sp.cos(a), sp.sin(a), 0), (0, 0, 1)]
    R = try_ring(X.coords, [sp.cos(a), sp.sin(a)])
    ring_fields = [RingField(R, [R.convert(e) for e in c]) for c in comps]
    sym_fields = [tuple(sp.sympify(e) for e in c) for c in comps]
    O = GenericOracle()
    assert not is_involutive(X, ring_fields, O) and not is_involutive(X, sym_fields, O)
    # span{g1, g2} ∩ ker d(x): one field, a multiple of cos(a)·∂a − ... with zero x-component
    for fields in (ring_fields, sym_fields):
        sub = kernel_of_differential(X, fields, x, O)
        assert len(sub) == 1 and O.is_zero(sub[0][0]) and fields_rank_generic(O, sub) == 1
        assert is_involutive(X, sub, O)


def test_applied_rows_product_rule_and_logs_agree_with_sympy_derivatives():
    from flatcli.kernel.ring_fields import applied_rows
    X = Manifold((x, y, a))
    comps = [(sp.cos(a - b) * x, sp.sin(a), y), (0, x ** 2, 1)]
    R = try_ring(X.coords, [e for c in comps for e in c])
    fields = [RingField(R, [R.convert(e) for e in c]) for c in comps]
    funcs = [x * sp.cos(a), sp.sin(a) ** 2, y * x, sp.log(x), sp.log(x) + y, sp.cos(a - b) * y]
    rows = applied_rows(fields, funcs)(GenericPoint(0, 3))
    pt = GenericPoint(0, 3)
    for row, comp in zip(rows, comps):
        expect = [evaluate_mod(sum(c * sp.diff(g, v) for c, v in zip(comp, X.coords)), pt) for g in funcs]
        assert row == expect


def test_real_log_form_flips_arguments_negative_everywhere():
    from flatcli.kernel.generic import GenericOracle
    from flatcli.kernel.integrals import real_log_form
    th, x = sp.symbols("th x")
    h = x + (sp.log(sp.sin(th) - 1) - sp.log(sp.sin(th) + 1)) / 2
    out = real_log_form(h, GenericOracle())
    assert out == x + (sp.log(1 - sp.sin(th)) - sp.log(sp.sin(th) + 1)) / 2
    assert sp.simplify(sp.diff(out - h, th)) == 0          # same differential
    assert real_log_form(sp.log(x ** 2 + 1), GenericOracle()) == sp.log(x ** 2 + 1)


def test_sin_cos_exp_of_polynomial_arguments_are_generators_with_their_chain_rule():
    # what a change of coordinates produces: sin(3y/2), cos(x**2 - y + cos(3y/2)/3), exp(x*y)
    from flatcli.kernel.generic import GenericOracle, GenericPoint
    from flatcli.kernel.modular import evaluate_mod
    e = sp.sin(3 * y / 2) * sp.cos(x ** 2 - y + sp.cos(3 * y / 2) / 3) + sp.exp(x * y) * x
    R = try_ring((x, y), [e])
    assert R is not None
    el = R.convert(e)
    for idx in range(3):
        pt = GenericPoint(5, idx)
        v, grads = R.value_and_partials_mod(el, pt)
        assert v == evaluate_mod(e, pt)
        assert grads == [evaluate_mod(sp.diff(e, c), pt) for c in (x, y)]
        for a, c in enumerate((x, y)):
            assert R.value_mod(R.partial(el, a), pt) == evaluate_mod(sp.diff(e, c), pt)
    assert GenericOracle().is_zero(R.to_expr(el) - e)


def test_iterated_brackets_by_flow_series_equal_the_multiplied_out_brackets():
    # ad_A^k B of the car with 3 trailers (A = drive, B = steering, lazy, both orientations): the
    # values and Jacobians read from the Taylor series along the flow of A (kernel/ring_flows.py)
    # are those of the multiplied-out elements at the point
    from flatcli.kernel.ring_fields import bracket_chain
    th = sp.symbols("th0:4", real=True)
    v, w = sp.symbols("v w", real=True)
    f = [v * sp.cos(th[0]), v * sp.sin(th[0]), w]
    vel = v
    for i in range(1, 4):
        f.append(vel * sp.sin(th[i - 1] - th[i]))
        vel = vel * sp.cos(th[i - 1] - th[i])
    s = ExplicitSystem((x, y) + th, (v, w), tuple(f))
    X0, V = system_distribution(s, system_manifold(s))
    A, Z = lazy_bracket(X0, V[0]), lazy_bracket(X0, V[1])
    chain = []
    for k in range(5):
        Z = lazy_bracket(A, Z) if k % 2 == 0 else lazy_bracket(Z, A)
        chain.append(Z)
    assert bracket_chain(chain[-1])[2:] == (5, 1) and bracket_chain(chain[1])[2:] == (2, -1)
    _assert_lazy_equals_multiplied_out(chain)
    assert any(any(col) for col in chain[-1].jacobian_mod(GenericPoint(4, 0)).values())


def test_iterated_brackets_with_denominators_by_series_quotients_equal_the_multiplied_out_brackets():
    # ad_A^k B for fields with denominators (a mass-matrix inverse, exp and sin atoms): the series
    # quotients of kernel/ring_flows.py (RationalIteratedBrackets) give the values and Jacobians of
    # the multiplied-out fractions; a single bracket [X0, g] is a chain of length 1 there
    from flatcli.kernel.ring_fields import bracket_chain
    th, w = sp.symbols("th w", real=True)
    u1, u2 = sp.symbols("u1 u2", real=True)
    f = [w, (u1 + sp.sin(th) * y) / (2 + sp.cos(th) ** 2), x * u2 / (1 + x ** 2 + y ** 2),
         sp.exp(x) * u1 / (3 + y)]
    s = ExplicitSystem((x, y, th, w), (u1, u2), tuple(f))
    X0, V = system_distribution(s, system_manifold(s))
    for base in V:
        Z, chain = base, []
        for k in range(3):
            Z = lazy_bracket(X0, Z) if k % 2 == 0 else lazy_bracket(Z, X0)
            chain.append(Z)
        assert [bracket_chain(c)[2:] for c in chain] == [(1, 1), (2, -1), (3, -1)]
        _assert_lazy_equals_multiplied_out(chain)


def _assert_lazy_equals_multiplied_out(chain):
    """Values and Jacobians of lazy brackets (read from the flow series) equal those of the
    multiplied-out fields, at two points."""
    for idx in range(2):
        pt = GenericPoint(4, idx)
        for Z in chain:
            jac, vals = Z.jacobian_mod(pt), Z.values_mod(pt)
            full = RingField(Z.ring, Z.elems)
            assert vals == full.values_mod(pt) and jac == full.jacobian_mod(pt)
