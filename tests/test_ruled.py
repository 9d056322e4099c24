"""Ruled-manifold test (Rouchon 1992 Theorems 5 and 6)."""
import glob
import json
import os
import time

import pytest
import sympy
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from flatcli.checks import ruled
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericPoint
from flatcli.model import Model, jet_symbol

ACCEPTANCE = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "acceptance")
FLAT_ACCEPTANCE = ["al08_car", "al08_car_implicit", "r92_kapitsa_averaged", "r92_ball_and_beam_averaged",
                   "r92_chained_3x2", "r92_driftless_4x2", "rs95_coupled_rigid_bodies",
                   "rs95_example4_explicit", "rs95_example4_implicit", "l11_pendulum", "r92_satellite"]

x1, x2, x3, u, u1, u2 = sympy.symbols("x1 x2 x3 u u1 u2")


def d(s, k=1):
    return jet_symbol(s, k)


def explicit(states, inputs, f, params=()):
    return Model(name="t", path="t.yaml", sha256="", kind="explicit", states=tuple(states),
                 inputs=tuple(inputs), equations=tuple(f), parameters=tuple(params))


def implicit(variables, eqs):
    return Model(name="t", path="t.yaml", sha256="", kind="implicit", variables=tuple(variables),
                 implicit=tuple(eqs))


OPTS = CheckOptions()


# ----------------------------------------------------------------------------
# acceptance models (../shared/acceptance)


def _load(name, **values):
    from flatcli.loader import load_model
    path = os.path.join(ACCEPTANCE, name + ".yaml")
    if not os.path.exists(path):
        pytest.skip("../shared/acceptance is not available")
    m = load_model(path)
    point = dict(m.default_point())
    point.update({k: sympy.Rational(v) for k, v in values.items()})
    return m.substitute(point)


def _acceptance_names():
    return sorted(os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(ACCEPTANCE, "*.yaml")))


@pytest.mark.parametrize("name", _acceptance_names())
def test_acceptance_expectation_and_time(name):
    m = _load(name)
    t0 = time.perf_counter()
    r = ruled.check(m, OPTS)
    seconds = time.perf_counter() - t0
    assert r.test == "ruled"
    want = (m.expect.tests or {}).get("ruled")
    if want:
        assert r.verdict in want, (r.verdict, r.reason)
    if m.expect.flat is True:
        assert r.verdict in ("inconclusive", "not_applicable"), r.reason
    assert r.verdict != "error"
    json.dumps(r.to_dict(), sort_keys=True)
    # speed is measured in benchmarks/bench_ruled.py, not asserted here


@pytest.mark.parametrize("name", FLAT_ACCEPTANCE)
def test_flat_models_never_not_flat(name):
    m = _load(name)
    for seed in (0, 7):
        r = ruled.check(m, CheckOptions(seed=seed))
        assert r.verdict in ("inconclusive", "not_applicable"), (seed, r.reason)


def test_double_pendulum_conditions_of_the_paper():
    """§3.3: not flat when I/n1 != I2/n2 and I1/n1 != I/n2; a ruling exists when one of them fails."""
    r = ruled.check(_load("r92_double_inverted_pendulum"), OPTS)
    assert r.verdict == "not_flat"
    assert r.theorem == ruled.THEOREM_5
    assert r.evidence["regular_points"] >= 3
    assert all(p["ruling"] is None for p in r.evidence["points"])
    assert all(p["conditions"] for p in r.evidence["points"])
    # I = 1, n1 = 5, n2 = 7 in the file
    fails_first = _load("r92_double_inverted_pendulum", I2="7/5")       # I/n1 = I2/n2
    fails_second = _load("r92_double_inverted_pendulum", I1="5/7")      # I1/n1 = I/n2
    for m, case in ((fails_first, "a_al1 = 0, a_al2 = 1"), (fails_second, "a_al1 = 1")):
        r = ruled.check(m, OPTS)
        assert r.verdict == "inconclusive", r.reason
        assert all(p["ruling"]["normalization"] == case for p in r.evidence["points"])


@pytest.mark.parametrize("I,I1,I2,n1,n2", [
    (1, 2, 3, 5, 7),       # both conditions hold (the file's values)
    (2, 3, 5, 1, 4),       # both hold
    (1, 4, 9, 2, 8),       # both hold
    (1, 1, 1, 1, 1),       # I/n1 = I2/n2 and I1/n1 = I/n2
    (3, 2, 6, 3, 6),       # I/n1 = I2/n2 = 1
    (1, 3, 5, 6, 2),       # I1/n1 = I/n2 = 1/2
])
def test_double_pendulum_sweep(I, I1, I2, n1, n2):
    from fractions import Fraction as Fr
    cond = Fr(I, n1) != Fr(I2, n2) and Fr(I1, n1) != Fr(I, n2)
    m = _load("r92_double_inverted_pendulum", I=I, I1=I1, I2=I2, n1=n1, n2=n2)
    r = ruled.check(m, OPTS)
    assert r.verdict == ("not_flat" if cond else "inconclusive"), (cond, r.reason)


def test_double_pendulum_symbolic_parameters_generic():
    from dataclasses import replace
    from flatcli.loader import load_model
    path = os.path.join(ACCEPTANCE, "r92_double_inverted_pendulum.yaml")
    if not os.path.exists(path):
        pytest.skip("../shared/acceptance is not available")
    m = load_model(path)
    m = replace(m, parameters=tuple(replace(p, value=None) for p in m.parameters))
    r = ruled.check(m, OPTS)
    assert r.verdict == "not_flat"
    assert r.assumptions["symbolic_parameters"] == ["I", "I1", "I2", "g", "n1", "n2"]


def test_second_order_example_needs_theorem_6():
    r = ruled.check(_load("r92_second_order_example"), OPTS)
    assert r.verdict == "not_flat"
    assert r.theorem == ruled.THEOREM_6
    assert r.evidence["order"] == 2
    assert "Theorem 6" in r.evidence["decided_by"]
    # its first-order form passes Theorem 5
    v1, v2 = sympy.symbols("v1 v2")
    first = implicit([x1, x2, v1, v2], [d(x1) - v1, d(x2) - v2, v1 ** 4 * d(v1) + v2 * d(v2)])
    r1 = ruled.check(first, OPTS)
    assert r1.verdict == "inconclusive"
    assert r1.theorem == ruled.THEOREM_5


def test_theorem_6_flat_second_order_system_passes():
    # x1'' = x2' (flat, y = x2): Theorem 6 needs a nonzero correction Q1 (a_x1 = 0, Q1_x1 = λ1·a_x2)
    r = ruled.check(implicit([x1, x2], [d(x1, 2) - d(x2)]), OPTS)
    assert r.verdict == "inconclusive"
    assert r.theorem == ruled.THEOREM_6
    assert r.evidence["first_order_form"]["verdict"] == "inconclusive"


def test_first_order_form_can_decide_where_theorem_6_does_not():
    # x1'' = x2'**2: Theorem 6 holds (a = (0, 1), Q1_x1 = 2 x2' λ1 + λ1²), but the first-order form
    # x1' = w, w' = x2'**2 is single-input and not affine in the derivatives: not ruled (Thm 5)
    r = ruled.check(implicit([x1, x2], [d(x1, 2) - d(x2) ** 2]), OPTS)
    assert r.verdict == "not_flat"
    assert r.theorem == ruled.THEOREM_5
    assert r.evidence["decided_by"] == "Theorem 5 (order 1) on the first-order form"
    assert r.evidence["theorem_6_on_order_2_form"]["verdict"] == "inconclusive"
    assert r.evidence["first_order_variables"] == {"x1_d1": "x1'"}


def test_mixed_orders_use_the_first_order_form():
    # ∂F/∂x^(2) has rank 1 < 2: Theorem 6 does not apply, Theorem 5 on the first-order form does
    r = ruled.check(implicit([x1, x2, x3], [d(x1, 2) - x2, d(x3) - x2 ** 2]), OPTS)
    assert r.verdict == "inconclusive"
    assert r.theorem == ruled.THEOREM_5
    r = ruled.check(implicit([x1, x2, x3], [d(x1, 2) - x2, d(x3) - d(x2) ** 2]), OPTS)
    assert r.verdict == "not_flat"


def test_levine_quadratic_implicit_and_explicit():
    r = ruled.check(implicit([x1, x2], [d(x2) - d(x1) ** 2 / 2]), OPTS)
    assert r.verdict == "not_flat"
    r = ruled.check(_load("l11_nonflat_quadratic"), OPTS)
    assert r.verdict == "not_flat"
    # the parametric second-order test decides first (single input: ν·f_uu ≠ 0 is definite)
    assert r.evidence["method"].startswith("second-order test")
    # the elimination route on its own: eq. (57), coefficient of λ is g2 - x1' g1, of λ² is -g1²/2
    r = ruled.check_explicit(_load("l11_nonflat_quadratic"), OPTS, second_order=False)
    assert r.verdict == "not_flat"
    assert r.evidence["form"].startswith("explicit, inputs eliminated")
    conds = r.evidence["points"][0]["conditions"]
    assert any("a_x1**2" in c for c in conds)


@pytest.mark.parametrize("name,verdict", [("l11_nonflat_quadratic", "not_flat"),
                                          ("r92_kapitsa_pendulum", "not_flat"),
                                          ("r92_kapitsa_averaged", "inconclusive"),
                                          ("al08_car", "inconclusive")])
def test_parametric_form_without_elimination(name, verdict):
    r = ruled.check_explicit(_load(name), OPTS, elimination=(), second_order=False)
    assert r.verdict == verdict, r.reason
    assert r.evidence["form"].startswith("explicit, parametric")
    assert "order 4" in r.evidence["expansion"]


def test_affine_models_report_directions():
    r = ruled.check(_load("r92_hilbert_monge"), OPTS)
    assert r.verdict == "inconclusive"
    assert len(r.evidence["ruling_directions"]) == 2
    r = ruled.check(_load("al08_car_implicit"), OPTS)
    assert r.verdict == "inconclusive"
    assert len(r.evidence["ruling_directions"]) == 2


def test_cusp_and_circle_not_flat():
    for f in [(u ** 2, u ** 3), (sympy.cos(u), sympy.sin(u)), (sympy.exp(u), u)]:
        r = ruled.check(explicit([x1, x2], [u], f), OPTS)
        assert r.verdict == "not_flat", (f, r.reason)


@pytest.mark.parametrize("h,verdict", [
    (u1 ** 2 + u2 ** 2, "not_flat"),      # elliptic paraboloid: only complex lines
    (u1 * u2, "inconclusive"),            # hyperbolic paraboloid: doubly ruled
    (u1 ** 2 - u2 ** 2, "inconclusive"),
    (u1 ** 3 + u2 ** 2, "not_flat"),
])
def test_quadric_images(h, verdict):
    m = explicit([x1, x2, x3], [u1, u2], [u1, u2, h])
    for elim in (("solve", "groebner"), ()):
        for second in (True, False):
            r = ruled.check_explicit(m, OPTS, elimination=elim, second_order=second)
            assert r.verdict == verdict, (elim, second, r.reason)


def test_nonaffine_flat_multi_input_passes():
    # x3' = x1'^2 + x2 with x1' = u1, x2' = u2: flat with (x1, x3), F quadratic in x'
    m = explicit([x1, x2, x3], [u1, u2], [u1, u2, u1 ** 2 + x2])
    r = ruled.check(m, OPTS)
    assert r.verdict == "inconclusive"
    r = ruled.check_explicit(m, OPTS, elimination=(), second_order=False)
    assert r.verdict == "inconclusive"


def test_singular_points_are_skipped_and_counted():
    c = GenericPoint(0, 0).value(x1)
    c = sympy.Rational(c.numerator, c.denominator)
    r = ruled.check(implicit([x1, x2], [d(x2) - d(x1) ** 2 / (x1 - c)]), OPTS)
    assert r.verdict == "not_flat"
    assert r.evidence["skipped_points"] >= 1
    assert r.evidence["regular_points"] == 3
    assert [p["index"] for p in r.evidence["points"]][0] != 0


def test_at_least_three_points_even_if_fewer_requested():
    r = ruled.check(_load("r92_kapitsa_pendulum"), CheckOptions(points=1))
    assert r.verdict == "not_flat"
    assert r.evidence["regular_points"] == 3


def test_not_applicable_cases():
    # no derivative
    assert ruled.check(implicit([x1, x2], [x1 - x2]), OPTS).verdict == "not_applicable"
    # rank of dF/dx' drops (index > 1 style)
    r = ruled.check(implicit([x1, x2, x3], [d(x1) - x2, x1 - x3 ** 2]), OPTS)
    assert r.verdict == "not_applicable"
    # redundant inputs
    assert ruled.check(explicit([x1, x2], [u1, u2], [u1 + u2, x1]), OPTS).verdict == "not_applicable"
    # as many equations as variables
    assert ruled.check(implicit([x1], [d(x1) - x1]), OPTS).verdict == "not_applicable"


def test_deterministic_evidence():
    m = _load("r92_double_inverted_pendulum")
    a = json.dumps(ruled.check(m, OPTS).to_dict(), sort_keys=True)
    b = json.dumps(ruled.check(m, OPTS).to_dict(), sort_keys=True)
    assert a == b
    other = ruled.check(m, CheckOptions(seed=3))
    assert other.verdict == "not_flat"


def test_correction_degree_bounds():
    assert ruled.correction_monomials(1) == []
    assert ruled.correction_monomials(2) == [(1,), (2,)]
    m3 = ruled.correction_monomials(3)
    assert max(e[0] for e in m3) == 3 and max(e[1] for e in m3) == 2 and len(m3) == 4 * 3 - 1


def test_nonzero_direction_decision():
    a1, a2, q = sympy.symbols("a1 a2 q")
    P = lambda e: sympy.Poly(e, a1, a2, q, domain="QQ")
    assert ruled.nonzero_direction([P(a1 ** 2), P(a2 - 3 * a1)], [a1, a2]) is None
    res = ruled.nonzero_direction([P(a1 ** 2)], [a1, a2])
    assert res["normalization"] == "a1 = 0, a2 = 1"
    # a finite set of non-real directions is discarded (the lines of Thm 5 are real)
    assert ruled.nonzero_direction([P(a1 ** 2 + a2 ** 2)], [a1, a2]) is None
    assert ruled.nonzero_direction([P(a1 ** 2 - 2 * a2 ** 2)], [a1, a2]) is not None
    # positive-dimensional sets without a real point found are kept, but not as a (real) ruling
    a3 = sympy.Symbol("a3")
    res = ruled.nonzero_direction([sympy.Poly(a1 ** 2 + a2 ** 2 + a3 ** 2, a1, a2, a3)], [a1, a2, a3])
    assert res is not None and res["dimension"] == "positive-dimensional" and res["real"] == "not proved"
    # extra unknowns
    assert ruled.nonzero_direction([P(q * a1 - 1), P(a2)], [a1, a2], [q]) is not None
    assert ruled.nonzero_direction([P(q * a1 - 1), P(a1 * q ** 2), P(a2)], [a1, a2], [q]) is None


# ----------------------------------------------------------------------------
# property: a manifold ruled by construction is never declared non-flat

coef = st.integers(min_value=-3, max_value=3)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(c=st.lists(coef, min_size=6, max_size=6), b=st.lists(coef, min_size=2, max_size=2))
def test_ruled_by_construction_never_not_flat(c, b):
    """F(x, p) = H(x, p1 - k1(x)·p3, p2 - k2(x)·p3) contains the lines p + λ(k1, k2, 1)."""
    p1, p2, p3 = d(x1), d(x2), d(x3)
    k1 = b[0] + x2
    k2 = b[1] * x1 + 1
    q1, q2 = p1 - k1 * p3, p2 - k2 * p3
    H = c[0] * q1 ** 2 + c[1] * q1 * q2 + c[2] * q2 ** 3 + c[3] * x3 * q1 + c[4] * q2 + (c[5] or 1) * q1
    H2 = q2 + x1 * q1 ** 2
    m = implicit([x1, x2, x3], [sympy.expand(H), sympy.expand(H2)])
    r = ruled.check(m, OPTS)
    assert r.verdict in ("inconclusive", "not_applicable"), r.reason


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(c=st.lists(coef, min_size=4, max_size=4))
def test_explicit_ruled_by_construction_never_not_flat(c):
    """x3' = h(x, u1) + c·u2: the image is ruled in the direction (0, 1, c)."""
    h = c[0] * u1 ** 2 + c[1] * x3 * u1 ** 3 + sympy.sin(x1) * u1
    m = explicit([x1, x2, x3], [u1, u2], [u1, u2, h + (c[2] or 1) * u2 + c[3] * x2])
    for elim in (("solve", "groebner"), ()):
        for second in (True, False):
            r = ruled.check_explicit(m, OPTS, elimination=elim, second_order=second)
            assert r.verdict in ("inconclusive", "not_applicable"), r.reason


# ----------------------------------------------------------------------------
# the papers' worked computations, at the points the test reports


def _q(s):
    return sympy.Rational(s)


def _proportional(p, q, gens):
    """p = c·q for a nonzero rational constant c."""
    P, Q = sympy.Poly(p, *gens, domain="QQ"), sympy.Poly(q, *gens, domain="QQ")
    if P.is_zero or Q.is_zero:
        return False
    c = P.LC() / Q.LC()
    return (P - Q * c).is_zero


def test_levine_eq_57_conditions_at_every_point():
    """Lévine 2011 §5.4, eq. (57): (x2' + λg2) - (x1' + λg1)²/2 ≡ 0 gives the coefficient of λ,
    g2 - x1'·g1, and of λ², -g1²/2; g1 = 0 then g2 = 0: not ruled."""
    r = ruled.check(implicit([x1, x2], [d(x2) - d(x1) ** 2 / 2]), OPTS)
    assert r.verdict == "not_flat" and r.theorem == ruled.THEOREM_5
    assert r.evidence["expansion"].startswith("exact")
    g1, g2 = sympy.symbols("a_x1 a_x2")
    assert len(r.evidence["points"]) >= 3
    for pt in r.evidence["points"]:
        p1 = _q(pt["coordinates"]["x1'"])
        assert _q(pt["coordinates"]["x2'"]) == p1 ** 2 / 2          # a point of (56)
        conds = [sympy.sympify(c, locals={"a_x1": g1, "a_x2": g2}) for c in pt["conditions"]]
        assert len(conds) == 2
        assert _proportional(conds[0], g2 - p1 * g1, [g1, g2])
        assert _proportional(conds[1], -g1 ** 2 / 2, [g1, g2])
        assert pt["ruling"] is None


def test_rouchon_33_conditions_are_those_of_the_paper():
    """Rouchon 1992 §3.3: the second-order conditions a1(ax sin al1 + ay cos al1) = 0,
    a2(ax sin al2 + ay cos al2) = 0 and the first-order conditions
    -ax cos al1 + ay sin al1 = I1/n1 a1 + I/n1 cos(al1 - al2) a2 (and the same with 2) are in the
    ideal of the conditions computed at each point (I = 1, I1 = 2, I2 = 3, n1 = 5, n2 = 7)."""
    r = ruled.check(_load("r92_double_inverted_pendulum"), OPTS)
    assert r.verdict == "not_flat"
    names = ["a_al1", "a_al2", "a_x", "a_y", "a_p1", "a_p2"]
    A = sympy.symbols(names)
    a1, a2, ax, ay = A[:4]
    I, I1, I2, n1, n2 = 1, 2, 3, 5, 7
    for pt in r.evidence["points"]:
        c1, s1 = map(_q, pt["unit_circle"]["al1"])
        c2, s2 = map(_q, pt["unit_circle"]["al2"])
        c12 = c1 * c2 + s1 * s2
        paper = [a1 * (ax * s1 + ay * c1), a2 * (ax * s2 + ay * c2),
                 -ax * c1 + ay * s1 - sympy.Rational(I1, n1) * a1 - sympy.Rational(I, n1) * c12 * a2,
                 -ax * c2 + ay * s2 - sympy.Rational(I, n2) * c12 * a1 - sympy.Rational(I2, n2) * a2]
        ours = [sympy.sympify(c, locals=dict(zip(names, A))) for c in pt["conditions"]]
        G = sympy.groebner(ours, *A, order="grevlex", domain="QQ")
        assert all(G.reduce(sympy.expand(p))[1] == 0 for p in paper)
        # and the paper's conclusion a = 0 (only the zero direction, over C already)
        assert all(G.reduce(v ** 4)[1] == 0 for v in A) or G.exprs == [1]


def test_rouchon_theorem_6_example_at_the_reported_points():
    """Rouchon 1992 §3.4: for (x1')⁴x1'' + x2'x2'' = 0 the direction is a ∝ (x2', -(x1')⁴) (the
    λ2-coefficient ∂F/∂x''·a is among the conditions) and no (b1, b2, c1, c2) makes
    (x1' + λx2')⁴(x1'' + λb1 + λ²c1) + (x2' - λ(x1')⁴)(x2'' + λb2 + λ²c2) ≡ 0."""
    r = ruled.check(_load("r92_second_order_example"), OPTS)
    assert r.verdict == "not_flat" and r.evidence["order"] == 2
    lam = sympy.Symbol("lambda")
    b1, b2, c1, c2 = sympy.symbols("b1 b2 c1 c2")
    ax1, ax2 = sympy.symbols("a_x1 a_x2")
    for pt in r.evidence["points"]:
        v = {k: _q(s) for k, s in pt["coordinates"].items()}
        p1, p2, q1, q2 = v["x1'"], v["x2'"], v["x1''"], v["x2''"]
        assert p1 ** 4 * q1 + p2 * q2 == 0
        # conditions free of the corrections Q (their names are not sympy syntax)
        conds = [sympy.sympify(c, locals={"a_x1": ax1, "a_x2": ax2}) for c in pt["conditions"] if "Q" not in c]
        assert any(_proportional(c, p1 ** 4 * ax1 + p2 * ax2, [ax1, ax2]) for c in conds)
        ident = sympy.expand((p1 + lam * p2) ** 4 * (q1 + lam * b1 + lam ** 2 * c1)
                             + (p2 - lam * p1 ** 4) * (q2 + lam * b2 + lam ** 2 * c2))
        coeffs = sympy.Poly(ident, lam).all_coeffs()
        assert sympy.groebner([c for c in coeffs if c != 0], b1, b2, c1, c2, domain="QQ").exprs == [1]


def test_non_rational_dependence_is_expanded_to_a_stated_order():
    # x2' = sin(x1') (implicit; sin at rational points of the unit circle): the λ-expansion is a
    # Taylor series, truncated at ruled_max_order, and the evidence says so
    r = ruled.check(implicit([x1, x2], [d(x2) - sympy.sin(d(x1))]), OPTS)
    assert r.verdict == "not_flat", r.reason
    assert "truncated at order 4" in r.evidence["expansion"]
    r = ruled.check(implicit([x1, x2], [d(x2) - sympy.sin(d(x1))]), CheckOptions(ruled_max_order=2))
    assert "truncated at order 2" in r.evidence["expansion"]
    # a non-rational F that is ruled: x3' = exp(x1' - x2') contains the lines along (1, 1, 0)
    r = ruled.check(implicit([x1, x2, x3], [d(x3) - sympy.sin(x3) * sympy.exp(d(x1) - d(x2))]), OPTS)
    assert r.verdict == "inconclusive", r.reason


MODELS_DIR = os.path.join(os.path.dirname(__file__), "..", "models")


def test_bundled_flat_models_of_issue_5_are_not_rejected():
    """Rouchon 1992 §4: the averaged Kapitsa pendulum (24) (not control-affine) and ball and beam
    (28) are flat; PVTOL and the car are control-affine, hence trivially ruled (§3.2)."""
    from flatcli.loader import load_model
    root = MODELS_DIR
    for name, form in (("mi_kapitsa_averaged", "explicit, inputs eliminated"),
                       ("mi_ball_and_beam_averaged", "explicit, control-affine"),
                       ("mi_pvtol", "explicit, control-affine"),
                       ("mi_kinematic_car", "explicit, control-affine")):
        m = load_model(os.path.join(root, name + ".yaml"))
        r = ruled.check(m.substitute(m.default_point()), OPTS)
        assert r.verdict == "inconclusive", r.reason
        assert r.evidence["form"].startswith(form)
        assert r.evidence["ruling_directions"]


def test_symbolic_ruling_directions_of_a_non_affine_image():
    # x3' = x1'² - x2'²: two rulings through each point, a = (1, ±1, 2(x1' ∓ x2'))
    m = explicit([x1, x2, x3], [u1, u2], [u1, u2, u1 ** 2 - u2 ** 2])
    r = ruled.check(m, OPTS)
    assert r.verdict == "inconclusive"
    assert r.evidence["ruling_directions"] == [["1", "-1", "2*(x1' + x2')"], ["1", "1", "2*(x1' - x2')"]]
    assert "checked exactly at every random point" in r.evidence["ruling_directions_meaning"]
    # only directions that are exact at the points are shown: a = (1, ±1/sqrt(2), ...) is not
    r = ruled.check(explicit([x1, x2, x3], [u1, u2], [u1, u2, u1 ** 2 - 2 * u2 ** 2]), OPTS)
    assert r.verdict == "inconclusive" and "ruling_directions" not in r.evidence


def test_double_pendulum_ruling_where_the_first_condition_fails():
    # I/n1 = I2/n2 (I2 = 7/5): a = (0, 1, -cos(al2)/n2·..., ...) with a_al1 = 0 (Rouchon 1992 §3.3)
    r = ruled.check(_load("r92_double_inverted_pendulum", I2="7/5"), OPTS)
    assert r.verdict == "inconclusive"
    (a,) = r.evidence["ruling_directions"]
    assert a[:4] == ["0", "1", "-cos(al2)/5", "sin(al2)/5"]


def test_genericity_counts_in_the_assumptions():
    c = GenericPoint(0, 0).value(x1)
    c = sympy.Rational(c.numerator, c.denominator)
    r = ruled.check(implicit([x1, x2], [d(x2) - d(x1) ** 2 / (x1 - c)]), OPTS)
    g = r.assumptions["genericity"]
    assert r.evidence["regular_points"] == 3 and g["skipped_points"] == r.evidence["skipped_points"] >= 1


def test_explicit_points_on_the_elimination_singular_set_are_skipped():
    # x1' = u·(x2 - c), x2' = u²: u = x1'/(x2 - c); point 0 has x2 = c (pivot and denominator vanish)
    c = GenericPoint(0, 0).value(x2)
    c = sympy.Rational(c.numerator, c.denominator)
    m = explicit([x1, x2], [u], [u * (x2 - c), u ** 2])
    assert ruled.check(m, OPTS).verdict == "not_flat"          # second-order test: f_u = (x2 - c, 2u) ≠ 0
    r = ruled.check_explicit(m, OPTS, second_order=False)
    assert r.verdict == "not_flat", r.reason
    assert r.evidence["skipped_points"] >= 1 and r.evidence["points"][0]["index"] != 0
    assert r.assumptions["singular_set"]


def _bundled_ruled_expectations():
    from flatcli.loader import load_model
    from flatcli.runner import grid_points, point_values
    out = []
    for path in sorted(glob.glob(os.path.join(MODELS_DIR, "*.yaml"))):
        m = load_model(path)
        want = (m.expect.tests or {}).get("ruled")
        if not want:
            continue
        for point in grid_points(m):
            values = point_values(m, point)
            if all(values.get(k) == v for k, v in m.expect.when.items()):
                out.append(pytest.param(m.substitute(values), want, id=m.name + "".join(f"-{k}={v}" for k, v in point)))
    return out


@pytest.mark.parametrize("model,want", _bundled_ruled_expectations())
def test_bundled_ruled_expectations(model, want):
    """Every `ruled` expectation of models/ (second-order example, Kapitsa, Lévine's quadratic,
    double pendulum, Hilbert/Monge, averaged systems) holds, through the pipeline a report uses
    (a mechanics model's ruled test runs on its momenta form)."""
    from flatcli.checks import run_check
    r = run_check("ruled", model, OPTS)
    assert r.verdict in want, (r.verdict, r.reason)
    if r.verdict == "not_flat":
        assert r.theorem in (ruled.THEOREM_5, ruled.THEOREM_6) and r.evidence["regular_points"] >= 3


# ----------------------------------------------------------------------------
# real rulings, the second-order test and invariance (DESIGN §2.6)

from flatcli.rewrite import explicit_model, rewrite_model  # noqa: E402

R = sympy.Rational


def _core(name):
    """Velocity surfaces with no real line (not flat, Rouchon 1992 Thm 5 / Sluis 1993) and ruled
    ones (the test must never say not_flat)."""
    y1, y2, y3, y4 = sympy.symbols("y1 y2 y3 y4", real=True)
    w1, w2, w3 = sympy.symbols("w1 w2 w3", real=True)
    cores = {
        # no real line
        "paraboloid": ((y1, y2, y3), (w1, w2), (w1, w2, w1 ** 2 + w2 ** 2), False),
        "paraboloid_drift": ((y1, y2, y3), (w1, w2), (w1, w2, w1 ** 2 + w2 ** 2 + y1), False),
        "sphere_3": ((y1, y2, y3, y4), (w1, w2, w3), (w1, w2, w3, w1 ** 2 + w2 ** 2 + w3 ** 2), False),
        "sphere_3_drift": ((y1, y2, y3, y4), (w1, w2, w3), (w1, w2, w3, w1 ** 2 + w2 ** 2 + w3 ** 2 + y1), False),
        "exp_surface": ((y1, y2, y3), (w1, w2), (w1, w2, sympy.exp(w1) + w2 ** 2), False),
        "exp_surface_drift": ((y1, y2, y3), (w1, w2), (w1, w2, sympy.exp(w1) + w2 ** 2 + y2), False),
        # ruled (flat: (y1, y3) is a flat output of the first two)
        "nonaffine_flat": ((y1, y2, y3), (w1, w2), (w1, w2, w1 ** 2 + y2), True),
        "hyperbolic": ((y1, y2, y3), (w1, w2), (w1, w2, w1 * w2 + y1), True),
        "ruled_exp": ((y1, y2, y3), (w1, w2), (w1, w2, y3 * sympy.exp(w1 - w2)), None),
    }
    states, inputs, eqs, flat = cores[name]
    return explicit_model("core_" + name, states, inputs, eqs, flat=flat)


NOT_RULED = ["paraboloid", "paraboloid_drift", "sphere_3", "sphere_3_drift", "exp_surface", "exp_surface_drift"]
RULED = ["nonaffine_flat", "hyperbolic", "ruled_exp"]


def _timed(model, options=OPTS):
    t0 = time.perf_counter()
    r = ruled.check(model, options)
    return r, time.perf_counter() - t0


def _assert_second_order_not_flat(r):
    assert r.verdict == "not_flat", r.reason
    assert r.theorem == ruled.THEOREM_5
    assert r.evidence["method"].startswith("second-order test")
    assert "no real line lies in the velocity surface" in r.reason
    assert len(r.evidence["points"]) >= ruled.MIN_POINTS
    for p in r.evidence["points"]:
        assert p["combination"]["definite"] in ("positive", "negative")
        assert p["coordinates"] == dict(sorted(p["coordinates"].items()))


def test_textbook_three_input_sphere_is_not_flat():
    """x_i' = u_i, x4' = u1² + u2² + u3² + x1: a line needs a1² + a2² + a3² = 0, no real solution but 0.
    The old answer ("ruled: nonzero directions exist") came from complex directions."""
    m = _core("sphere_3_drift")
    r, _ = _timed(m)
    _assert_second_order_not_flat(r)
    form = r.evidence["points"][0]["combination"]["form"]
    assert form == [["2", "0", "0"], ["0", "2", "0"], ["0", "0", "2"]]        # ν = (0, 0, 0, 1)
    # the elimination route alone: complex directions are excluded by the per-point definite form
    r = ruled.check_explicit(m, OPTS, second_order=False)
    assert r.verdict == "not_flat", r.reason
    assert all(p["second_order"]["definite"] for p in r.evidence["points"])
    # the Taylor route alone has no second-order test: complex directions only, never "ruled"
    r = ruled.check_explicit(m, OPTS, elimination=(), second_order=False)
    assert r.verdict == "inconclusive"
    assert r.reason.startswith("directions exist over C; no real direction was found/proved")
    assert "ruled" not in r.reason


@pytest.mark.parametrize("name", NOT_RULED)
@pytest.mark.parametrize("seed,kind", [(0, "both"), (1, "both"), (2, "both"), (0, "state"), (0, "feedback")])
def test_no_real_line_survives_coordinates_and_feedback(name, seed, kind):
    """Invariance: z = ψ(x), u = α(x) + β(x)v (flatcli.rewrite) keeps 'no real line' — and the test
    decides it, by the same theorem, within the time limit."""
    m = rewrite_model(_core(name), seed, state_map=kind != "feedback", feedback=kind != "state")
    r, seconds = _timed(m)
    _assert_second_order_not_flat(r)
    assert seconds < 10, seconds


def _by_hand(states, inputs, f, new_states, new_inputs, psi, psi_inverse, alpha, beta):
    """z' = ψ'(x) f(x, α(x) + β(x) v) at x = ψ^{-1}(z)."""
    J = sympy.Matrix(psi).jacobian(states)
    u_of_v = sympy.Matrix(alpha) + sympy.Matrix(beta) * sympy.Matrix(new_inputs)
    back = dict(zip(states, psi_inverse))
    field = J * sympy.Matrix([e.xreplace(dict(zip(inputs, u_of_v))) for e in f])
    eqs = [sympy.expand(e.xreplace(back)) for e in field]
    # ψ^{-1}(ψ(x)) = x (the inverse is exact)
    assert [sympy.simplify(e.xreplace(dict(zip(new_states, psi))) - s) for e, s in zip(psi_inverse, states)] \
        == [0] * len(states)
    return explicit(new_states, new_inputs, eqs)


@pytest.mark.parametrize("name", ["paraboloid_drift", "sphere_3", "exp_surface"])
def test_no_real_line_after_a_hand_written_trigonometric_rewrite(name):
    """A triangular trigonometric/polynomial state map with its explicit inverse, scaled and
    permuted, and a triangular feedback with constant diagonal and non-constant entries."""
    core = _core(name)
    xs, us, f = list(core.states), list(core.inputs), list(core.equations)
    n, m = len(xs), len(us)
    zs = sympy.symbols(f"z1:{n + 1}")
    vs = sympy.symbols(f"v1:{m + 1}")
    # w1 = x1, w2 = x2 + sin(x1), w3 = x3 + x1·x2 + cos(2 x1), w4 = x4 + x3²;  z = (2 w3, w1, -w2/3, w4)
    w = [xs[0], xs[1] + sympy.sin(xs[0]), xs[2] + xs[0] * xs[1] + sympy.cos(2 * xs[0])] + \
        ([xs[3] + xs[2] ** 2] if n == 4 else [])
    psi = [2 * w[2], w[0], -w[1] / 3] + w[3:]
    w_of_z = [zs[1], -3 * zs[2], zs[0] / 2] + list(zs[3:])
    x1_ = w_of_z[0]
    x2_ = w_of_z[1] - sympy.sin(x1_)
    x3_ = w_of_z[2] - x1_ * x2_ - sympy.cos(2 * x1_)
    inverse = [x1_, x2_, x3_] + ([w_of_z[3] - x3_ ** 2] if n == 4 else [])
    alpha = [xs[0] * xs[1], sympy.sin(xs[2]), xs[0] ** 2][:m]
    beta = [[3, 0, 0], [xs[0] ** 2 + 1, -2, 0], [sympy.cos(xs[1]), xs[2], R(1, 2)]]
    beta = [row[:m] for row in beta[:m]]
    model = _by_hand(xs, us, f, zs, vs, psi, inverse, alpha, beta)
    r, seconds = _timed(model)
    _assert_second_order_not_flat(r)
    assert seconds < 10


@pytest.mark.parametrize("name", RULED)
@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_ruled_surfaces_are_never_not_flat(name, seed):
    m = _core(name) if seed is None else rewrite_model(_core(name), seed)
    r, seconds = _timed(m)
    assert r.verdict in ("inconclusive", "not_applicable"), r.reason
    assert seconds < 10, seconds
    if seed is None and name != "ruled_exp":
        assert r.reason.startswith("the manifold is ruled: real nonzero directions"), r.reason
        assert all(p["ruling"]["real"] == "proved" for p in r.evidence["points"])


def _flat_explicit_models():
    from flatcli.loader import load_model
    from flatcli.runner import grid_points, point_values
    paths = sorted(glob.glob(os.path.join(MODELS_DIR, "*.yaml")))
    paths += [os.path.join(ACCEPTANCE, n + ".yaml") for n in FLAT_ACCEPTANCE]
    out = []
    for path in paths:
        if not os.path.exists(path):
            continue
        m = load_model(path)
        if not m.is_explicit or m.expect.flat is not True:
            continue
        point = next(iter(grid_points(m)))
        out.append(pytest.param(m.substitute(point_values(m, point)), id=m.name))
    return out


@pytest.mark.parametrize("model", _flat_explicit_models())
def test_rewritten_flat_models_are_never_not_flat(model):
    """Unicycle, car, PVTOL, the averaged Kapitsa pendulum, ... (models/ and the acceptance suite)
    after a change of coordinates and feedback: never not_flat, within the time limit."""
    for seed in (0, 1):
        r, seconds = _timed(rewrite_model(model, seed))
        assert r.verdict in ("inconclusive", "not_applicable"), (seed, r.reason)
        assert seconds < 10, (seed, seconds)


def test_generic_points_are_not_real_points_for_signs():
    """x3' = u1² - (exp(x1) - 1 - x1)·u2² is a hyperbolic paraboloid (or a parabolic cylinder) at every
    real point: ruled.  At a generic point exp(x1) is independent of x1, and where its value is below
    1 + x1 the surface looks elliptic: the old test said not_flat at seed 48 (Sturm count at such a
    point).  Real-number conclusions are now drawn at real points only."""
    m = explicit([x1, x2, x3], [u1, u2], [u1, u2, u1 ** 2 - (sympy.exp(x1) - 1 - x1) * u2 ** 2])
    for seed in (0, 48):
        r = ruled.check(m, CheckOptions(seed=seed))
        assert r.verdict == "inconclusive", (seed, r.reason)
    assert not ruled.check_explicit(m, CheckOptions(seed=48), second_order=False).verdict == "not_flat"


def test_definiteness_at_sampled_parameter_values_is_not_generic():
    """x3' = u1² + k u2²: no real line for k > 0, ruled for k < 0.  With k symbolic nothing real may be
    concluded from a random value of k; with k given, the verdict follows its sign."""
    k = sympy.Symbol("k")
    from flatcli.model import Parameter
    f = [u1, u2, u1 ** 2 + k * u2 ** 2]
    m = explicit([x1, x2, x3], [u1, u2], f, params=(Parameter("k", k, None),))
    r = ruled.check(m, OPTS)
    assert r.verdict == "inconclusive", r.reason
    assert r.evidence["attempts"][0]["outcome"].startswith("not attempted: f depends on the symbolic parameters k")
    assert ruled.check(explicit([x1, x2, x3], [u1, u2], [e.subs(k, 5) for e in f]), OPTS).verdict == "not_flat"
    assert ruled.check(explicit([x1, x2, x3], [u1, u2], [e.subs(k, -5) for e in f]), OPTS).verdict == "inconclusive"


def test_single_input_symbolic_parameters_still_decided_by_the_second_order_test():
    # one input: the 1×1 form ν·f_uu ≠ 0 at a random point is nonzero generically (Kapitsa, g and l symbolic)
    from flatcli.loader import load_model
    m = load_model(os.path.join(MODELS_DIR, "si_kapitsa_pendulum.yaml"))
    assert m.symbolic_parameters()
    r = ruled.check(m, OPTS)
    assert r.verdict == "not_flat" and r.evidence["method"].startswith("second-order test")


def test_real_directions_are_demanded():
    a1, a2, a3 = sympy.symbols("a1 a2 a3")
    P = lambda e: sympy.Poly(e, a1, a2, a3, domain="QQ")
    # a real ruling: a witness is given
    res = ruled.nonzero_direction([P(a1 ** 2 - 2 * a2 ** 2)], [a1, a2, a3])
    assert res["real"] == "proved" and res["real_witness"]
    # only complex directions (a positive-dimensional set without real points): "not proved", never a ruling
    res = ruled.nonzero_direction([P(a1 ** 2 + a2 ** 2 + a3 ** 2)], [a1, a2, a3])
    assert res["real"] == "not proved"
    # at a point that is not a real point, a finite set is not excluded by a Sturm count
    assert ruled.nonzero_direction([P(a1 ** 2 + a2 ** 2)], [a1, a2]) is None
    res = ruled.nonzero_direction([P(a1 ** 2 + a2 ** 2)], [a1, a2], real_point=False)
    assert res is not None and res["real"] == "not proved"
    # linear conditions: a rational solution is exhibited
    res = ruled.nonzero_direction([P(a1 - 2 * a2 + a3)], [a1, a2, a3])
    assert res["real"] == "proved"


def test_real_solution_witnesses():
    a, b, c = sympy.symbols("a b c")
    assert ruled.real_solution([a ** 2 + b ** 2 + 1], [a, b]) is None
    w = ruled.real_solution([a ** 2 - 2, b - a], [a, b])
    assert "root of" in w["a"] or "root of" in w["b"]
    w = ruled.real_solution([a * b - 1, c ** 2 - b], [a, b, c])           # positive-dimensional
    assert w is not None


def test_a_route_out_of_time_is_named():
    from flatcli.checks.ruled import budget
    with pytest.raises(budget.OutOfTime, match="slow route"):
        budget.run_before(time.monotonic() + 0.3, "slow route", time.sleep, 5)
    assert budget.run_before(time.monotonic() + 5, "quick", sum, [1, 2]) == 3
    with pytest.raises(ZeroDivisionError):
        budget.run_before(time.monotonic() + 5, "raises", lambda: 1 / 0)
    # a ruled, non-affine model with the budget already used up: inconclusive, and the reason says why
    m = _core("hyperbolic")
    r = ruled.check_explicit(m, OPTS, deadline=time.monotonic())
    assert r.verdict == "inconclusive"
    assert "time budget" in r.reason and "inputs eliminated" in r.reason
