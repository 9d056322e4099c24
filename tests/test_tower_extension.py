"""Roots of non-residue constants (√3, √7, 5^(1/3)) in GF(p⁶) (kernel/extension.py), in the oracle
and in the certificate's Taylor series (kernel/series_ext.py): issue 19 item 1."""
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.checks.certificate import certify_flat_output
from flatcli.checks.derived import check
from flatcli.checks.options import CheckOptions
from flatcli.kernel.extension import DEGREE, ModPk, conjugate, constant_root, subfield_degree, to_subfield
from flatcli.kernel.generic import PRIME, GenericOracle, GenericPoint, NotExact
from flatcli.kernel.jets import ExplicitSystem, TotalDerivative, input_jet
from flatcli.kernel.modular import evaluate_ext
from flatcli.kernel.series_ext import ExtSeriesEval, model_degree
from flatcli.kernel.tower_roots import ORDER_FACTORS, residue_root
from flatcli.loader import load_model
from test_tower import exact_zero          # the oracle's zero test, asserting no numeric fallback

x, y, u = sp.symbols("x y u")
x1, x2, x3, x4 = sp.symbols("x1 x2 x3 x4")
R3, R7, C5 = sp.sqrt(3), sp.sqrt(7), sp.Integer(5) ** sp.Rational(1, 3)
RESIDUE = st.integers(min_value=0, max_value=PRIME - 1)
ELEMENT = st.lists(RESIDUE, min_size=DEGREE, max_size=DEGREE).map(ModPk)
PRIMES = st.sampled_from([p for p in sp.primerange(2, 200)])
NON_CUBES = st.sampled_from([p for p in sp.primerange(2, 200) if residue_root(p, 3) is None])
SMALL = st.integers(min_value=1, max_value=6)


@settings(max_examples=30, deadline=None)
@given(ELEMENT, ELEMENT, ELEMENT)
def test_gf_p6_is_a_field_and_frobenius_is_the_first_conjugation(a, b, c):
    """The field axioms, inverses, and a^p = σ_1(a) (τ^p = ζτ): X⁶ − 37 is irreducible, so
    GF(p)[τ] is the field of p⁶ elements whose Frobenius is σ_1."""
    assert (a * b) * c == a * (b * c) and a * (b + c) == a * b + a * c
    if a:
        assert a * a.inverse() == 1 and (b / a) * a == b
    assert a ** PRIME == ModPk(conjugate(a.c, 1, a.degree))


@settings(max_examples=30, deadline=None)
@given(PRIMES)
def test_constant_roots_are_consistent_over_the_divisors_of_6(c):
    """ρ(c, q)^q = c, ρ(c, 6)^(6/q) = ρ(c, q), and ρ(c, q) is GF(p)'s root where c is a q-th power
    residue (property (C) of kernel/tower_roots.py, kernel/extension.py's docstring)."""
    for q in (2, 3, 6):
        r = constant_root(c, q)
        assert r ** q == c and constant_root(c, 6) ** (6 // q) == r
        if residue_root(c, q) is not None:
            assert r == residue_root(c, q)
    assert subfield_degree([constant_root(c, 2)]) in (1, 2)
    assert subfield_degree([constant_root(c, 3)]) in (1, 3)


ORDERS = st.integers(min_value=1, max_value=60)


@settings(max_examples=40, deadline=None)
@given(PRIMES, ORDERS)
def test_constant_roots_of_every_order_are_consistent(c, q):
    """ρ(c, q)^q = c for every order q with an exact root (3^(1/4), 7^(1/8) in GF(p²), 5^(1/9) in
    GF(p⁹), 3^(1/5) in GF(p⁵)), ρ(c, q)^(q/d) = ρ(c, d) for every divisor d (property (C), the
    docstring of kernel/extension.py), GF(p)'s root where c is a q-th power residue, and the field
    of the root the smallest one: its degree divides p − 1 and no proper subfield holds it."""
    try:
        r = constant_root(c, q)
    except NotExact:
        assert any(q % ell ** (k + 1) == 0 for ell, k in ORDER_FACTORS.items())   # a degree beyond p − 1
        return
    assert r ** q == c and (PRIME - 1) % r.degree == 0
    for d in sp.divisors(q):
        assert r ** (q // d) == constant_root(c, d)
    if residue_root(c, q) is not None:
        assert r == residue_root(c, q) and r.degree == 1
    assert r.degree == 1 or r ** (q // 1) == c and ModPk(to_subfield(r, r.degree)) == r


def test_roots_of_orders_not_dividing_6_are_exact():
    """3^(1/4), 7^(1/8) lie in GF(p²) (the Sylow 2-subgroup of GF(p²)^× has order 2^62), 5^(1/9) in
    GF(p⁹), 3^(1/5) in GF(p⁵), 7^(1/12) in GF(p⁶) (3^(1/12) in GF(p²): 3 is a cube); a 27th root of the non-cube 5 would need
    GF(p^27) (27 ∤ p − 1): NotExact."""
    assert [constant_root(c, q).degree for c, q in ((3, 4), (7, 8), (5, 9), (3, 5), (7, 12), (3, 12))] == [2, 2, 9, 5, 6, 2]
    assert constant_root(3, 4) ** 2 == constant_root(3, 2) and constant_root(3, 12) ** 3 == constant_root(3, 4)
    with pytest.raises(NotExact):
        constant_root(5, 27)
    assert model_degree([5 ** sp.Rational(1, 27) * x]) is None
    assert (model_degree([R3 * x]), model_degree([C5 * x]), model_degree([R3 * C5 * x]), model_degree([x])) == (2, 3, 6, 1)
    assert (model_degree([3 ** sp.Rational(1, 4) * x]), model_degree([3 ** sp.Rational(1, 4) * C5 * x])) == (2, 6)
    assert model_degree([5 ** sp.Rational(2, 9) * x, 3 ** sp.Rational(1, 5)]) == 45


def test_modular_exponents_other_than_fermat_raise():
    """GF(p) code run on values of GF(p^K) (issue 19 item 4): x % p and pow(x, p − 2, p) = 1/x are
    the same there, plain powers too; an exponent that is an identity of GF(p) only (Euler's
    criterion (p−1)/2, an exponent reduced mod p − 1) and another modulus raise instead of
    giving a wrong value."""
    r = constant_root(3, 2)
    assert r % PRIME is r and pow(r, PRIME - 2, PRIME) * r == 1 and pow(r, 5, PRIME) == r ** 5
    with pytest.raises(TypeError):
        pow(r, (PRIME - 1) // 2, PRIME)
    with pytest.raises(TypeError):
        pow(r, PRIME - 1, PRIME)
    with pytest.raises(TypeError):
        pow(r, 2, 7)
    with pytest.raises(TypeError):
        r % 7
    with pytest.raises(ValueError):
        ModPk((1, 2, 3, 4))              # 4 ∤ p − 1: X⁴ − g is reducible (p ≡ 3 mod 4)


@settings(max_examples=20, deadline=None)
@given(NON_CUBES, SMALL, SMALL)
def test_cube_roots_of_non_cubes_are_exact(c, a, b):
    """c^(1/3) for a prime c that is not a cube mod p is read in GF(p⁶): identities of Q(c^(1/3))
    are 0 at every point, exactly, and perturbed ones are not (no numeric fallback)."""
    r = sp.Integer(c) ** sp.Rational(1, 3)
    ident = (r * x + a) ** 3 - sp.expand((r * x + a) ** 3)
    assert exact_zero(ident) and not exact_zero(ident + r - b)
    assert exact_zero(sp.diff(sp.atan(r * x + a), x) - r / (1 + (r * x + a) ** 2))
    mixed = (R3 * r * x + b) ** 2 - sp.expand((R3 * r * x + b) ** 2)
    assert exact_zero(mixed) and not exact_zero(mixed + R3 * x - r * x)
    assert not exact_zero(r - b)


def test_oracle_ranks_with_cube_roots():
    """Ranks over Q(5^(1/3))(x): a matrix singular only because of the relation (5^(1/3))³ = 5."""
    o = GenericOracle(seed=0)
    assert o.rank([[C5 * x, 5 * y], [y, C5 ** 2 * y ** 2 / x]]) == 1
    assert o.rank([[C5 * x, 5 * y], [y, C5 * y ** 2 / x]]) == 2
    assert o.numeric_fallbacks == 0


SYSTEM = ExplicitSystem((x1, x2, x3), (u,), (x2 + R3 * x1 * sp.exp(-x1), x3 + C5 * sp.atan(x2) + R7 * x1 * x2, u + x1 * x3))


def test_extension_series_gradients_are_the_symbolic_ones():
    """The rows of ExtSeriesEval (component l of coordinate c in column c·L + l, first of the L
    rows of each output) are the gradients of y^(k) computed by sympy and read in GF(p⁶)."""
    L = model_degree(list(SYSTEM.f))
    assert L == 6
    pt = GenericPoint(0, 1)
    order, depth = 4, 5
    ev = ExtSeriesEval(SYSTEM, pt, order, depth, L)
    rows = ev.jet_rows([x1])
    D = TotalDerivative(SYSTEM)
    yk = x1
    for k in range(order + 1):
        first = rows[k][0]
        for col, c in enumerate(ev.coords):
            want = to_subfield(evaluate_ext(sp.diff(yk, c), pt), L)
            assert tuple(first[col * L:(col + 1) * L]) == want, (k, c)
        assert len(rows[k]) == L
        yk = D(yk)
    assert input_jet(u, 0) in ev.coords


@pytest.mark.parametrize("f, outputs, degree", [
    ((x2 + R3 * x1, x3 + R7 * x1 * x2 + sp.atan(x1), u + sp.exp(x2)), [x1], 2),
    ((x2 + C5 * x1, x3 + R3 * C5 * x2 ** 2 + sp.sqrt(1 + x1 ** 2), u + sp.cos(x3)), [x1], 6),
    ((x2 + R3 * x3 ** 2, x3 + x1, u), [x1], 2),
])
def test_extension_series_certificate_agrees_with_the_symbolic_one(f, outputs, degree):
    """The certificate in GF(p^L) gives the symbolic Jacobian's outcome (ok, order, reason) with
    the same K + 1 margin and points, without sympy derivatives."""
    system = ExplicitSystem((x1, x2, x3), (u,), f)
    series = certify_flat_output(system, outputs, GenericOracle(seed=0), method="series")
    symbolic = certify_flat_output(system, outputs, GenericOracle(seed=0), method="symbolic")
    assert (series.ok, series.order, series.reason) == (symbolic.ok, symbolic.order, symbolic.reason)
    if series.ok:
        assert series.details["method"] == f"taylor series in GF((2^61-1)^{degree})"
        assert series.details["rank_next_order"] == symbolic.details["rank_next_order"]


def write_model(folder, name: str, eqs: dict) -> str:
    """A single-input model file (format v1) with states x1.. and the equations ``eqs``."""
    path = folder / f"{name}.yaml"
    states = ", ".join(eqs)
    path.write_text(f"flatcli: 1\nname: {name}\nstates: [{states}]\ninputs: [u]\nequations:\n"
                    + "".join(f"  {k}: {v}\n" for k, v in eqs.items()))
    return str(path)


def _strict_feedback(coupled: bool, folder) -> str:
    eqs = {"x1": "x2 + sqrt(3)*x1*exp(-x1)", "x2": "x3 + 5**(1/3)*atan(x2) + 2*cos(x1)",
           "x3": "x4 + sqrt(7)*x2*x3" + (" + x5**2" if coupled else ""), "x4": "x5 + exp(x3) + 5**(2/3)*x4",
           "x5": "x6 - atan(x4) + sqrt(3)*(1 + x1**2)**(1/3)", "x6": "u + x2*x4"}
    return write_model(folder, "ext_sf", eqs)


@pytest.mark.parametrize("coupled", [False, True])
def test_strict_feedback_with_non_residue_constants_is_decided_exactly(coupled, tmp_path):
    """Issue 19's acceptance line 2 with √3, √7, 5^(1/3) terms: the strict-feedback system is flat
    with the certified output x1 (series in GF(p⁶)), the coupled one not flat; no numeric fallback."""
    result = check(load_model(_strict_feedback(coupled, tmp_path)), CheckOptions()).to_dict()
    assert result["assumptions"]["genericity"]["numeric_fallbacks"] == 0
    if coupled:
        assert result["verdict"] == "not_flat"
    else:
        assert result["verdict"] == "flat" and result["flat_output"] == ["x1"]
        assert result["evidence"]["certificate"]["method"] == "taylor series in GF((2^61-1)^6)"


NON_SQUARES = st.sampled_from([p for p in sp.primerange(2, 200) if residue_root(p, 2) is None])


@settings(max_examples=10, deadline=None)
@given(NON_SQUARES, NON_CUBES, SMALL)
def test_chains_with_non_residue_constants_are_certified_at_order_n(c, d, a):
    """x1' = x2 + a√c·x1, x2' = x3 + d^(1/3)·atan x1, x3' = u: the output x1 of the chain is flat
    with K = n = 3 (x2, x3 and u are solved from x1, ..., x1^(3)), x2 is not (x1 is lost: the
    order bound is reached), whatever the non-residue constants."""
    rc, rd = sp.sqrt(c), sp.Integer(d) ** sp.Rational(1, 3)
    system = ExplicitSystem((x1, x2, x3), (u,), (x2 + a * rc * x1, x3 + rd * sp.atan(x1), u))
    ok = certify_flat_output(system, [x1], GenericOracle(seed=1), method="series")
    assert ok.ok and ok.order == 3 and ok.details["method"] == "taylor series in GF((2^61-1)^6)"
    bad = certify_flat_output(system, [x2], GenericOracle(seed=1), method="series", max_order=4)
    assert not bad.ok and bad.bound == "certificate_max_order"


@settings(max_examples=15, deadline=None)
@given(NON_SQUARES, SMALL, SMALL)
def test_trigonometric_and_exponential_phases_with_radical_coefficients_are_exact(c, a, b):
    """sin, cos, exp of √c·x (modular.phase_terms: √c·x and x are Q-linearly independent terms, so
    exp(i√c·x) is a random circle point of its own): angle addition, the chain rule (a derivative
    in GF(p⁶)) and exp((a + √c)x) = exp(ax)·exp(√c·x) hold exactly; sin(√c·x) is not sin(x)."""
    r = sp.sqrt(c)
    assert exact_zero(sp.sin(r * x + a * x) - sp.sin(r * x) * sp.cos(a * x) - sp.cos(r * x) * sp.sin(a * x))
    assert exact_zero(sp.diff(sp.cos(r * x) * sp.exp(b * r * y), x) + r * sp.sin(r * x) * sp.exp(b * r * y))
    assert exact_zero(sp.exp((a + r) * x) - sp.exp(a * x) * sp.exp(r * x))
    assert not exact_zero(sp.sin(r * x) - sp.sin(x)) and not exact_zero(sp.exp(r * x) - sp.exp(x) ** b)
    assert not exact_zero(sp.cos(r * x) ** 2 + sp.sin(r * x) ** 2 - 1 + r * x)
