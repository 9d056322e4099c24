"""The tower of elementary atoms (kernel/tower.py, issue 19): identities hold, independent atoms
stay independent, derivation rules, exact first integrals and certificates."""
from fractions import Fraction

import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.checks.derived import single_input_check
from flatcli.checks.options import CheckOptions
from flatcli.kernel.distributions import Manifold, vector_fields
from flatcli.kernel.generic import PRIME, GenericOracle, GenericPoint, ModP, NotExact, SingularPoint, evaluate_matrix
from flatcli.kernel.modular import evaluate_mod, value_gradient_mod
from flatcli.kernel.integrals import ansatz_first_integrals, dictionary
from flatcli.kernel.jets import TIME, ExplicitSystem
from flatcli.kernel.ring import try_ring
from flatcli.kernel.tower import atan_decomposition, log_parts, primitives_independent, root_mod
from flatcli.kernel.tower_args import reference_value

x, y, z, u = sp.symbols("x y z u")
SMALL = st.integers(min_value=1, max_value=6)
SIGNED = st.integers(min_value=-5, max_value=5).filter(lambda k: k != 0)


def values_at(expr, points=4):
    """GF(p) values at regular points (points where a radicand is not a square are skipped)."""
    out = []
    for i in range(40):
        try:
            out.append(evaluate_mod(expr, GenericPoint(3, i)))
        except SingularPoint:
            continue
        if len(out) == points:
            break
    assert out, f"no regular point for {expr}"
    return out


def exact_zero(expr) -> bool:
    o = GenericOracle(seed=3)
    zero = o.is_zero(expr)
    assert o.numeric_fallbacks == 0, expr
    return zero


# ---------------------------------------------------------------- identities hold


@settings(max_examples=25, deadline=None)
@given(SMALL, SIGNED)
def test_exp_of_integer_multiples_is_a_power(k, c):
    assert exact_zero(sp.exp(k * c * x) - sp.exp(c * x) ** k)
    assert not exact_zero(sp.exp(k * c * x) - sp.exp(c * x) ** (k + 1))


@settings(max_examples=25, deadline=None)
@given(SMALL, SMALL)
def test_exp_of_a_sum_is_a_product_and_exp_log_is_algebraic(a, b):
    assert exact_zero(sp.exp(a * x + b * y) - sp.exp(x) ** a * sp.exp(y) ** b)
    assert exact_zero(sp.exp(sp.Rational(1, 2) * sp.log(x) + y) - sp.sqrt(x) * sp.exp(y))
    assert exact_zero(sp.exp(a * sp.log(1 + y ** 2)) - (1 + y ** 2) ** a)


@settings(max_examples=25, deadline=None)
@given(SMALL, SMALL)
def test_square_roots_square_to_their_radicand(a, b):
    r = a * x ** 2 + b
    assert exact_zero(sp.sqrt(r) ** 2 - r)
    assert exact_zero(sp.sqrt(x) * sp.sqrt(y) - sp.sqrt(x * y))                     # principal branch
    xp, yp = sp.symbols("xp yp", positive=True)             # sqrt 3 is not in GF(p): numbers, at real points
    assert GenericOracle().is_zero(sp.sqrt(a * xp) * sp.sqrt(b * yp) - sp.sqrt(a * b * xp * yp))
    assert exact_zero(r ** sp.Rational(3, 2) - r * sp.sqrt(r))
    assert exact_zero(r ** sp.Rational(-1, 2) * sp.sqrt(r) - 1)


@settings(max_examples=25, deadline=None)
@given(SIGNED, SIGNED)
def test_log_of_products_and_powers(a, b):
    assert exact_zero(sp.log(x ** a * (1 + y ** 2) ** b) - a * sp.log(x) - b * sp.log(1 + y ** 2))
    assert exact_zero(sp.log(6 * x) - sp.log(2) - sp.log(3) - sp.log(x))
    assert exact_zero(sp.atan(-a * x) + sp.atan(a * x))


# ---------------------------------------------------------------- independent atoms stay independent


@settings(max_examples=25, deadline=None)
@given(SIGNED, SIGNED)
def test_independent_atoms_are_never_identified(a, b):
    assert not exact_zero(sp.log(x) - sp.Rational(a, abs(b)) * sp.log(y))
    assert not exact_zero(sp.log(1 + x ** 2) - a * sp.atan(x))
    assert not exact_zero(sp.sqrt(x) - sp.sqrt(y))
    assert not exact_zero(sp.sqrt(1 + x ** 2) - a * x - b)
    assert not exact_zero(sp.exp(x) - a * sp.exp(y))
    assert not exact_zero(sp.atan(x) - a * sp.atan(y) - b)


@settings(max_examples=8, deadline=None)
@given(SMALL, SMALL)
def test_dependent_atans_are_merged_into_independent_generators(a, b):
    """atan(p) and atan(1/p), atan p + atan y and atan((p + y)/(1 − p y)) are dependent: the tower
    writes them in the same canonical generators arg g (kernel/tower_args.py), which are
    independent (rank of their gradients), and the identities among them hold exactly."""
    p = a * x + b
    assert not primitives_independent(tuple(sorted([("atan", p), ("atan", 1 / p)], key=sp.srepr)))
    phis = {g for t in (p, 1 / p, (p + y) / (1 - p * y), y) for g, _ in atan_decomposition(t)[0]}
    assert primitives_independent(tuple(sorted((("arg", g) for g in phis), key=sp.srepr)))
    assert len(phis) == 2
    assert exact_zero(sp.diff(sp.atan(p) + sp.atan(1 / p), x))
    assert exact_zero(sp.atan(p) + sp.atan(y) - sp.atan((p + y) / (1 - p * y)) - sp.pi * _branch(p, y))
    assert not exact_zero(sp.atan(p) + sp.atan(1 / p) - sp.atan(y) - sp.atan(1 / y) - sp.pi / 2)


def _branch(p, y) -> int:
    """atan p + atan y − atan((p + y)/(1 − p y)) ∈ πZ at the reference point (kernel/tower_args.py)."""
    ref = {s: sp.Rational(reference_value(s).numerator, reference_value(s).denominator) for s in (x, y)}
    pv, yv = p.xreplace(ref), y.xreplace(ref)
    return round(float((sp.atan(pv) + sp.atan(yv) - sp.atan((pv + yv) / (1 - pv * yv))) / sp.pi))


@settings(max_examples=25, deadline=None)
@given(SMALL, SMALL, st.sampled_from(["atan", "log", "sqrt", "exp"]))
def test_identities_among_merged_atoms_vanish_at_every_point(a, b, kind):
    """An identity among dependent atoms is exactly 0 at every point where it is read (not only
    generically), and a perturbed one is non-zero at some point."""
    p = a * x + b
    identity, wrong = {
        "atan": (sp.atan(p) + sp.atan(1 / p) - sp.pi / 2, sp.atan(p) + sp.atan(1 / p) - sp.pi / 3),
        "log": (sp.log(p ** 2) - 2 * sp.log(p), sp.log(p ** 2) - sp.log(p)),
        "sqrt": (sp.sqrt(x) * sp.sqrt(x * y) - x * sp.sqrt(y), sp.sqrt(x) * sp.sqrt(x * y) - sp.sqrt(x) * y),
        "exp": (sp.exp(p) * sp.exp(2 * p) - sp.exp(3 * p), sp.exp(p) * sp.exp(2 * p) - sp.exp(2 * p)),
    }[kind]
    assert set(values_at(identity, 6)) == {0}
    assert any(values_at(wrong, 6))


def test_constants_of_the_tower_are_exact():
    """Machin's formula, atan(1/2) + atan(1/3) = π/4, π itself; a false one is not an identity."""
    assert exact_zero(4 * sp.atan(sp.Rational(1, 5)) - sp.atan(sp.Rational(1, 239)) - sp.pi / 4)
    assert exact_zero(sp.atan(sp.Rational(1, 2)) + sp.atan(sp.Rational(1, 3)) - sp.pi / 4)
    assert not exact_zero(sp.atan(sp.Rational(1, 2)) - sp.atan(sp.Rational(1, 3)))
    assert not exact_zero(sp.pi * x - 3 * x)
    assert exact_zero(sp.exp(sp.atan(x)) * sp.exp(sp.atan(1 / x)) - sp.exp(sp.pi / 2))


def test_cosine_of_an_atan_is_algebraic_and_never_a_random_circle_point():
    """cos(2 atan x) = (1 − x²)/(1 + x²): exp(i·c·arg g) is algebraic, so it is not given an
    independent circle point (numbers decide it, correctly)."""
    o = GenericOracle(seed=1)
    assert o.is_zero(sp.cos(2 * sp.atan(x)) * (1 + x ** 2) - (1 - x ** 2))
    assert o.numeric_fallbacks > 0


def test_identity_of_dependent_atans_is_decided_exactly():
    o = GenericOracle(seed=1)
    pos = sp.Symbol("w", positive=True)
    assert o.is_zero(sp.atan(pos) + sp.atan(1 / pos) - sp.pi / 2)
    assert not o.is_zero(sp.atan(pos) + sp.atan(1 / pos) - sp.pi / 4)
    assert o.numeric_fallbacks == 0


def test_log_normalization():
    assert log_parts(x ** 2 * (1 + y) / 4) == (("log", x, 2), ("log", y + 1, 1), ("prime", 2, -2))
    assert log_parts(sp.exp(y) * x) == (("log", x, 1), ("value", y, 1))
    with pytest.raises(NotExact):
        log_parts(1 + sp.sin(x))


# ---------------------------------------------------------------- roots in GF(p)


@settings(max_examples=50, deadline=None)
@given(st.integers(min_value=1, max_value=PRIME - 1))
def test_roots_are_consistent(a):
    s = a * a % PRIME
    r2, r4 = root_mod(s, 2), root_mod(s, 4)
    assert r2 * r2 % PRIME == s and pow(r4, 4, PRIME) == s and r4 * r4 % PRIME == r2
    assert pow(root_mod(a, 17), 17, PRIME) == a
    with pytest.raises(SingularPoint):
        root_mod(-s % PRIME, 2)          # p ≡ 3 mod 4: −s is not a square
    c = pow(a, 3, PRIME)                 # 3 | p − 1: one of three cube roots, the same at every call
    r3, r6 = root_mod(c, 3), root_mod(c * c % PRIME, 6) if pow(c, (PRIME - 1) // 2, PRIME) == 1 else None
    assert pow(r3, 3, PRIME) == c and root_mod(-c % PRIME, 3) == -r3 % PRIME
    assert root_mod(pow(c, 2, PRIME), 6) ** 2 % PRIME == root_mod(c * c % PRIME, 3)
    if r6 is not None:
        assert r6 ** 2 % PRIME == root_mod(c * c % PRIME, 3)


@settings(max_examples=60, deadline=None)
@given(st.integers(min_value=1, max_value=PRIME - 1), st.sampled_from([3, 5, 6, 9, 10, 15, 18, 25, 30, 1321]))
def test_roots_of_every_order_are_consistent_over_the_divisors(a, q):
    """kernel/tower_roots.py, property (C): root(a, q)^(q/q') = root(a, q') for every q' | q, and a
    root exists exactly for a q-th power residue."""
    from math import gcd
    from flatcli.kernel.tower_roots import ORDER_FACTORS, PRIMITIVE_ROOT, residue_root
    assert sp.factorint(PRIME - 1) == ORDER_FACTORS and sp.primitive_root(PRIME) == PRIMITIVE_ROOT
    r = residue_root(a, q)
    assert (r is not None) == (pow(a, (PRIME - 1) // gcd(q, PRIME - 1), PRIME) == 1)
    a = pow(a, q, PRIME)
    r = residue_root(a, q)
    assert pow(r, q, PRIME) == a
    assert all(pow(r, q // d, PRIME) == residue_root(a, d) for d in range(1, q + 1) if q % d == 0)


@settings(max_examples=20, deadline=None)
@given(SMALL, SMALL)
def test_cube_roots_of_non_constant_radicands_are_exact(a, b):
    """(a x² + b)^(1/3): one cube root per factor, the same in every expression (the 1/3 and 2/3
    powers, the 1/6 power squared), so identities hold and a perturbed one does not."""
    r = x ** 2 + a * x + b            # (a constant factor such as 5, not a cube mod p, is item 1's case)
    c = r ** sp.Rational(1, 3)
    assert exact_zero(c ** 3 - r)
    assert exact_zero(c * r ** sp.Rational(2, 3) - r)
    assert exact_zero((x ** 2 * y) ** sp.Rational(1, 3) - x ** sp.Rational(2, 3) * y ** sp.Rational(1, 3))
    assert exact_zero(sp.diff(c, x) - (2 * x + a) * c / (3 * r))
    assert exact_zero(sp.sqrt(x) ** sp.Rational(2, 3) - x ** sp.Rational(1, 3))
    assert not exact_zero(c - (y ** 2 + a * y + b) ** sp.Rational(1, 3))
    assert not exact_zero(c ** 2 - r)
    assert set(values_at(c ** 3 - r, 4)) == {0} and set(values_at(c * (-r) ** sp.Rational(1, 3) + r ** sp.Rational(2, 3), 4)) == {0}


# ---------------------------------------------------------------- derivation rules


RULES = [sp.log(1 + x ** 2 * y), sp.atan(x * y - 1), sp.sqrt(1 + x ** 2), (x + y ** 2) ** sp.Rational(-3, 2),
         sp.exp(x * sp.atan(y)), sp.log(x) * sp.exp(-y), x * sp.sqrt(y) + sp.atan(x) ** 2,
         (1 + x ** 2 * y) ** sp.Rational(1, 3), x * (x - y) ** sp.Rational(-2, 5), sp.exp(2 * sp.atan(x)) * y,
         sp.exp(sp.atan(x * y) / 3 - y), sp.exp(sp.pi * x) + sp.pi * y]


def agree_at_regular_points(got, want):
    """got(pt) == want(pt) at every regular point of the first 12 (at least 3 of them)."""
    seen = 0
    for i in range(12):
        pt = GenericPoint(5, i)
        try:
            g, w = got(pt), want(pt)
        except SingularPoint:
            continue
        assert g == w
        seen += 1
    assert seen >= 3


@pytest.mark.parametrize("e", RULES, ids=str)
def test_forward_gradients_follow_the_derivation_rules(e):
    agree_at_regular_points(lambda pt: value_gradient_mod(e, pt, [x, y]),
                            lambda pt: (evaluate_mod(e, pt), [evaluate_mod(sp.diff(e, c), pt) for c in (x, y)]))


@pytest.mark.parametrize("e", RULES, ids=str)
def test_ring_generators_follow_the_derivation_rules(e):
    R = try_ring((x, y), [e])
    assert R is not None
    el = R.convert(e)
    agree_at_regular_points(lambda pt: [R.value_mod(R.partial(el, a), pt) for a in range(2)],
                            lambda pt: [evaluate_mod(sp.diff(e, c), pt) for c in (x, y)])


@pytest.mark.parametrize("e", RULES + [sp.atan((x + y) / (1 - x * y)) * x, sp.atan(1 / x) + y * sp.atan(x),
                                       sp.atan(x / 2) ** 2], ids=str)
def test_second_derivatives_in_the_ring_follow_the_derivation_rules(e):
    """∂J = −2(N·∂N + D·∂D)·J² for J = 1/(N² + D²) of atan(N/D): iterated brackets need it."""
    R = try_ring((x, y), [e])
    assert R is not None
    el = R.convert(e)
    pairs = ((0, 0), (0, 1), (1, 1))
    agree_at_regular_points(lambda pt: [R.value_mod(R.partial(R.partial(el, a), b), pt) for a, b in pairs],
                            lambda pt: [evaluate_mod(sp.diff(e, (x, y)[a], (x, y)[b]), pt) for a, b in pairs])


def test_rational_point_values_fall_back_to_its_reduction():
    """Over Q a log has no value; the matrix is then read at the reduction of the same rational
    point, so that its entries combine with rational values of the other entries."""
    pt = GenericPoint(0, 1)
    m = evaluate_matrix([[x, sp.log(1 + x ** 2)]], pt)
    assert m.exact and isinstance(m.rows[0][1], ModP)
    assert m.rows[0][0] == pt.value(x) and m.rows[0][0] - pt.value(x) == 0
    assert ModP(3) / 6 == Fraction(1, 2) and (ModP(3) / 6).numerator == 1


# ---------------------------------------------------------------- first integrals and certificates


def test_first_integrals_in_the_tower_are_found_exactly():
    M = Manifold((TIME, x, y, z))
    o = GenericOracle(seed=0)
    fields = vector_fields(M, [[0, 1, -y, 0]])              # x1 + log x2
    basis = dictionary([x, y], [sp.log(y)], 1)
    assert sp.expand(ansatz_first_integrals(M.apply, fields, basis, o)[0] - (x + sp.log(y))) == 0
    fields = vector_fields(M, [[0, 1, 0, z]])               # x3 exp(−x1), and x2
    basis = dictionary([x, z], [z * sp.exp(x)], 2)
    found = ansatz_first_integrals(M.apply, fields, basis, o)
    assert any(sp.simplify(h - z * sp.exp(-x)) == 0 for h in found)
    assert o.numeric_fallbacks == 0


def test_strict_feedback_system_with_elementary_atoms_is_certified_exactly():
    x1, x2, x3, x4 = sp.symbols("x1:5")
    f = (x2 + sp.atan(x1), x3 + sp.log(1 + x2 ** 2) - x1 * sp.exp(-x2), x4 + sp.sqrt(1 + x3 ** 2), u + x1 * x4)
    system = ExplicitSystem((x1, x2, x3, x4), (u,), f)
    opt = CheckOptions()
    o = opt.oracle()
    r = single_input_check(system, o, opt)
    assert r.verdict == "flat" and r.flat_output == ["x1"]
    assert r.evidence["certificate"]["ok"]
    assert o.numeric_fallbacks == 0
    tower = {a["atom"]: a["rule"] for a in r.assumptions["genericity"]["tower"]}
    assert tower["atan(x1)"] == "d atan(a) = da / (1 + a^2)" and "sqrt(x3**2 + 1)" in tower


def test_absolute_values_are_signed_factors_on_the_reference_component():
    """√(x²) = |x| = σ·x and sign x = σ with σ the sign at the reference point (positive
    coordinates): the same value in GF(p), over Q, in the ring and in the series of the
    certificate, so sqrt(x)·sqrt(x·x) (the loader's sqrt(x)·|x|) is exact."""
    xr = sp.Symbol("xr", real=True)
    assert exact_zero(sp.sqrt(x) * sp.sqrt(x * x) - x * sp.sqrt(x))
    assert exact_zero(sp.sqrt(xr) * sp.sqrt(xr * xr) - xr * sp.sqrt(xr))      # sympy writes Abs(xr)
    assert exact_zero(sp.diff(sp.Abs(xr) * xr, xr) - 2 * xr)
    assert not exact_zero(sp.Abs(xr) + xr)
    R = try_ring((xr, y), [sp.Abs(xr) * y + sp.sign(xr)])
    assert R is not None and R.value_mod(R.convert(sp.Abs(xr) * y), GenericPoint(0, 0)) == \
        evaluate_mod(xr * y, GenericPoint(0, 0))


# ---------------------------------------------------------------- constants outside GF(p): GF(p²) (issue 19 item 1)


NON_SQUARES = st.sampled_from([3, 6, 7, 11, 12, 15, 17, 27])


@settings(max_examples=20, deadline=None)
@given(NON_SQUARES, SMALL, SMALL)
def test_square_roots_of_non_square_constants_are_exact_in_gf_p6(c, a, b):
    """√c for a non-square c mod p ((3/p) = −1: p ≡ 1 mod 3, p ≡ 3 mod 4) is read in GF(p⁶): the
    identities of Q(√c) hold, exactly, and a perturbed one does not."""
    r = sp.sqrt(c)
    assert pow(c, (PRIME - 1) // 2, PRIME) != 1
    ident = (r * x + a) ** 2 - c * x ** 2 - 2 * a * r * x - a ** 2
    assert exact_zero(ident)
    assert not exact_zero(ident + r - 1) and not exact_zero(r * x - b * x)
    assert exact_zero((r * sp.sqrt(x) + b) ** 2 - c * x - b ** 2 - 2 * b * sp.sqrt(c * x))
    assert exact_zero(sp.diff(sp.atan(r * x + a), x) - r / (1 + (r * x + a) ** 2))
    assert not exact_zero(sp.sqrt(x + a) - r)


def test_gf_p6_values_and_ranks():
    """ModPk is a field (inverse, powers), the matrices with √3 have their rank over Q(√3)(x), GF(p)
    does not take √3 (NeedsExtension: the caller reads GF(p⁶)), and the ring reads it in GF(p⁶)."""
    from flatcli.kernel.extension import ModPk
    from flatcli.kernel.modular import evaluate_ext
    from flatcli.kernel.tower import NeedsExtension
    z = ModPk((5, 7, 0, 2, 0, 0))
    assert z * z.inverse() == 1 and z ** -3 * z ** 3 == 1 and (z / 3) * 3 == z and z - z == 0
    assert ModPk((0, 1, 0, 0, 0, 0)) ** 6 == 37 and ModPk((0, 1)) ** 2 == 37
    r3 = sp.sqrt(3)
    pt = GenericPoint(0, 0)
    assert evaluate_ext(r3, pt) ** 2 == 3 and evaluate_ext(r3 * sp.sqrt(7) - sp.sqrt(21), pt) == 0
    with pytest.raises(NeedsExtension):
        evaluate_mod(r3 * x, pt)
    R = try_ring((x,), [r3 * x])            # the ring's values of √3 are in GF(p⁶), ρ² = 3 at the point
    assert R.value_mod(R.convert(r3 * x) ** 2 - 3 * R.convert(x) ** 2, pt) == 0
    assert R.value_mod(R.convert(r3 * x), pt) == evaluate_ext(r3 * x, pt) != 0
    o = GenericOracle(seed=0)
    assert o.rank([[r3 * x, 3 * y], [y, r3 * y ** 2 / x]]) == 1
    assert o.rank([[r3 * x, 3 * y], [y, r3 * y / x]]) == 2
    assert o.numeric_fallbacks == 0


@settings(max_examples=20, deadline=None)
@given(SMALL, SMALL, st.sampled_from(["atan", "log", "sqrt", "abs", "cbrt"]))
def test_identities_hold_on_the_numeric_path_too(a, b, kind):
    """Issue 19 item 4: the numeric evaluator reads the atoms in the exact evaluators' convention
    (kernel/numeric_tower.py), so an identity of the tower is 0 at every real point of the oracle,
    negative coordinates included, and a perturbed one is not."""
    from flatcli.kernel.generic import evaluate_numeric
    from flatcli.kernel.tower import abs_sign           # the sign on the reference component
    p = a * x - b
    r = sp.Symbol("r", real=True)
    identity, wrong = {
        "atan": (sp.atan(p) + sp.atan(1 / p) - abs_sign(p) * sp.pi / 2, sp.atan(p) - sp.atan(1 / p) - sp.pi / 2),
        "log": (sp.log(p ** 2) - 2 * sp.log(-p), sp.log(p ** 2) - sp.log(p)),
        "sqrt": (sp.sqrt(p) * sp.sqrt(p * y) - p * sp.sqrt(y), sp.sqrt(p) * sp.sqrt(p * y) + p * sp.sqrt(y)),
        "abs": (sp.Abs(a * r) - a * r, sp.Abs(a * r) + a * r),
        "cbrt": (p ** sp.Rational(1, 3) + (-p) ** sp.Rational(1, 3), p ** sp.Rational(1, 3) - (-p) ** sp.Rational(1, 3)),
    }[kind]
    seen = []
    for i in range(8):
        try:
            seen.append((evaluate_numeric(identity, GenericPoint(7, i)), evaluate_numeric(wrong, GenericPoint(7, i))))
        except SingularPoint:
            continue
    assert len(seen) >= 2
    assert all(v == 0 for v, _ in seen) and any(w != 0 for _, w in seen)
