"""The derived test's x-flat output search (flatcli/checks/derived_xflat.py): the isotropic
directions of [g, ad_f g] mod G + ad_f G, the cluster of nearby points, and the outputs it finds,
in the textbook coordinates and after a random change of coordinates and feedback."""
from fractions import Fraction
from pathlib import Path

import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.checks.derived import check
from flatcli.checks.derived_xflat import NearbyPoint, hyperplane_basis, bracket_expressions, bracket_values, \
    isotropic_hyperplanes, split_quadratic_form
from flatcli.kernel.angle_charts import angle_coordinates, integer_angles
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericPoint, evaluate_exact
from flatcli.kernel.jets import ExplicitSystem
from flatcli.loader import load_model
from flatcli.rewrite import rewrite_model

MODELS = Path(__file__).resolve().parents[1] / "models"
x, xd, z, zd, th, thd, eps = sp.symbols("x xd z zd th thd eps", real=True)


def derived(model):
    return check(model.substitute(model.default_point()), CheckOptions())


def pvtol_fields():
    f = (xd, 0, zd, -1, thd, 0)
    g1 = (0, -sp.sin(th), 0, sp.cos(th), 0, 0)
    g2 = (0, eps * sp.cos(th), 0, eps * sp.sin(th), 0, 1)
    return (x, xd, z, zd, th, thd), f, (g1, g2)


def test_pvtol_isotropic_directions_are_thrust_and_torque():
    # Q(a g1 + b g2) = [g, ad_f g] mod G1 is proportional to a*b: the roots are g1 and g2
    coords, f, G = pvtol_fields()
    values = bracket_values(coords, bracket_expressions(coords, f, G), GenericPoint(5, 3))
    factors = isotropic_hyperplanes(values, 2)      # the linear factors a and b of Q
    assert sorted((a == 0, b == 0) for a, b in factors) == [(False, True), (True, False)]
    assert sorted(hyperplane_basis(l)[0] for l in factors) == [(0, 1), (1, 0)]


def test_crane_isotropic_direction_is_the_one_the_rope_does_not_see():
    R, Rd, g = sp.symbols("R Rd g", positive=True)
    coords = (x, xd, R, Rd, th, thd)
    f = (xd, 0, Rd, 0, thd, -(2 * Rd * thd + g * sp.sin(th)) / R)
    G = ((0, 1, 0, 0, 0, -sp.cos(th) / R), (0, 0, 0, 1, 0, 0))
    pt = GenericPoint(2, 7)
    factors = isotropic_hyperplanes(bracket_values(coords, bracket_expressions(coords, f, G), pt), 2)
    sin_th = pt.circle(th)[1]
    # Q ∝ a (a sin θ + b): the factors a and a sin θ + b, i.e. the directions g2 and g1 − sin θ g2
    assert sorted(a / b for a, b in factors if b != 0) == [sin_th]
    assert any(b == 0 for _a, b in factors)
    directions = [hyperplane_basis(l)[0] for l in factors]
    assert any(a != 0 and b / a == -sin_th for a, b in directions)


def test_bracket_values_equal_the_symbolic_brackets_at_the_point():
    # the forward second-order values against sympy's brackets, on the crane with a trigonometric drift
    R, Rd, g = sp.symbols("R Rd g", positive=True)
    coords = (x, xd, R, Rd, th, thd)
    f = (xd, sp.sin(th) * xd ** 2, Rd, R * sp.cos(th) ** 2, thd, -(2 * Rd * thd + g * sp.sin(th)) / R)
    G = ((0, 1, 0, 0, 0, -sp.cos(th) / R), (0, sp.exp(x), 0, 1, 0, thd * sp.sin(th)))

    def bracket(A, B):
        return tuple(sum(a * sp.diff(bc, c) - b * sp.diff(ac, c) for c, a, b in zip(coords, A, B))
                     for ac, bc in zip(A, B))
    pt = GenericPoint(2, 7)
    values = bracket_values(coords, bracket_expressions(coords, f, G), pt)
    W = [bracket(f, gi) for gi in G]
    expected = {"w1": W[0], "w2": W[1]}
    for i in range(2):
        for j in range(2):
            expected[f"b{i + 1}{j + 1}"] = bracket(G[i], W[j])
    for key, comps in expected.items():
        assert values[key] == tuple(evaluate_exact(c, pt) for c in comps), key


def test_ring_second_order_bracket_values_equal_the_expression_values_at_nearby_points():
    # kernel/ring_second.py (values, gradients and Hessians of the ring components, a fraction by the
    # quotient rule) gives the exact values of g_i, ad_f g_j and [g_i, ad_f g_j] that the forward pass
    # over the bracket expressions gives, at a base point and at a nearby point of the cluster
    from flatcli.kernel.distributions import Manifold, vector_fields
    from flatcli.kernel.ring_second import second_brackets_q
    R, Rd, g = sp.symbols("R Rd g", positive=True)
    coords = (x, xd, R, Rd, th, thd)
    f = (xd, sp.sin(th) * xd ** 2 / (2 + sp.cos(th)), Rd, R * sp.cos(th) ** 2, thd,
         -(2 * Rd * thd + g * sp.sin(th)) / R)
    G = ((0, 1, 0, 0, 0, -sp.cos(th) / R), (0, sp.exp(x), 0, 1 / (1 + R ** 2), 0, thd * sp.sin(2 * th)))
    fields = vector_fields(Manifold(coords), [f, *G])
    ring = fields[0].ring
    base = GenericPoint(2, 7)
    for pt in (base, NearbyPoint(2, 8, base=base)):
        expected = bracket_values(coords, bracket_expressions(coords, f, G), pt)
        got = second_brackets_q(ring, fields[0].elems, [F.elems for F in fields[1:]], pt)
        assert got == expected


def test_rewritten_satellite_keeps_its_x_flat_output():
    # a state rewrite puts sin(z4/2 + cos(z5 - z6)) into the model; the search coordinates make that
    # argument a coordinate, and the dictionary's cos(z6), which has no generator in the fields' ring,
    # is left out instead of ending the search (it once stayed inconclusive)
    model = rewrite_model(load_model(str(MODELS / "mi_satellite.yaml")), 0, True, False)
    r = derived(model)
    assert r.verdict == "flat" and r.evidence["certificate"]["ok"]
    assert set(r.flat_output) == {"z3", "z4/2 + cos(z5 - z6)"}


small = st.fractions(min_value=-5, max_value=5, max_denominator=7)


def _form(l1, l2):
    """The symmetric matrix of the quadratic form l1(a) l2(a)."""
    m = len(l1)
    return [[(l1[i] * l2[j] + l1[j] * l2[i]) / 2 for j in range(m)] for i in range(m)]


def _same_line(l, r):
    return all(l[i] * r[j] == l[j] * r[i] for i in range(len(l)) for j in range(len(l)))


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 3).flatmap(lambda m: st.tuples(st.lists(small, min_size=m, max_size=m),
                                                      st.lists(small, min_size=m, max_size=m))))
def test_products_of_rational_linear_forms_split_back_into_their_factors(pair):
    l1, l2 = pair
    S = _form(l1, l2)
    if not any(x for row in S for x in row):
        return
    factors = split_quadratic_form(S)
    assert factors is not None and 1 <= len(factors) <= 2
    for l in (l1, l2):
        assert any(_same_line(l, f) for f in factors)
    # and the factors multiply back to the form, up to a constant
    prod = _form(factors[0], factors[-1])
    i, j = next((i, j) for i in range(len(S)) for j in range(len(S)) if S[i][j] != 0)
    c = S[i][j] / prod[i][j]
    assert all(S[a][b] == c * prod[a][b] for a in range(len(S)) for b in range(len(S)))


def test_forms_without_rational_linear_factors_are_not_split():
    F = Fraction
    assert split_quadratic_form([[F(1), F(0)], [F(0), F(-2)]]) is None     # a² − 2b²: roots ±√2
    assert split_quadratic_form([[F(1), F(0)], [F(0), F(1)]]) is None      # a² + b²: no real root
    eye = [[F(int(i == j)) for j in range(3)] for i in range(3)]
    assert split_quadratic_form(eye) is None                               # rank 3: irreducible


def test_nearby_points_are_close_deterministic_and_on_the_circle():
    base = GenericPoint(11, 500000)
    a, b = NearbyPoint(11, 500001, base=base), NearbyPoint(11, 500001, base=base)
    assert a.value(x) == b.value(x) and a.value(x) != base.value(x)
    assert abs(a.value(x) - base.value(x)) <= Fraction(1, 1000) * max(1, abs(base.value(x)))
    c, s = a.circle(th)
    assert c * c + s * s == 1
    c0, s0 = base.circle(th)
    assert abs(c - c0) < Fraction(1, 100) and abs(s - s0) < Fraction(1, 100)


def test_integer_angles_rescales_fractional_multiples_and_maps_back():
    q1, q2 = sp.symbols("q1 q2", real=True)
    u1, u2 = sp.symbols("u1 u2", real=True)
    system = ExplicitSystem((q1, q2), (u1, u2), (sp.sin(q1 / 2 - q2 / 3) + u1, q1 + u2))
    scaled, back = integer_angles(system)
    assert back == {q1: q1 / 2, q2: q2 / 3}
    # q1 = 2 q̂1, q2 = 3 q̂2: q̂1' = f1 / 2, and the trigonometric argument has integer coefficients
    assert sp.simplify(scaled.f[0] - (sp.sin(q1 - q2) + u1) / 2) == 0
    assert sp.simplify(scaled.f[1] - (2 * q1 + u2) / 3) == 0
    assert integer_angles(scaled)[1] == {}


@pytest.mark.parametrize("name, output, hyperplanes", [
    ("mi_pvtol", {"eps*cos(th) + z", "eps*sin(th) - x"}, 2),
    ("mi_crane_2d", {"R*cos(th)", "R*sin(th) + x"}, 2),
    ("mi_satellite", {"ph", "ps"}, 2),
    # three inputs: Q factors into a linear form times another; its kernel plane is K
    ("mi_crane_3d", {"R*cos(th)", "R*sin(ph)*sin(th) + y", "R*sin(th)*cos(ph) + x"}, 1),
])
def test_textbook_x_flat_outputs_are_found_and_certified(name, output, hyperplanes):
    r = derived(load_model(str(MODELS / f"{name}.yaml")))
    assert r.verdict == "flat"
    assert set(r.flat_output) == output
    assert r.evidence["certificate"]["ok"]
    assert r.evidence["xflat_search"] == {"certified": True, "directions": hyperplanes}


@pytest.mark.parametrize("name, seed, kind", [
    ("mi_pvtol", 1, (True, True)),          # the torque direction mixed into both new inputs by the feedback
    ("mi_pvtol", 1, (True, False)),
    ("reduction_crane", 0, (True, True)),   # sin(z5/2): the search runs in integer-angle coordinates
])
def test_rewritten_models_keep_their_x_flat_output(name, seed, kind):
    model = rewrite_model(load_model(str(MODELS / f"{name}.yaml")), seed, *kind)
    r = derived(model)
    assert r.verdict == "flat" and r.flat_output
    assert r.evidence["certificate"]["ok"]


def test_outside_the_scope_nothing_is_searched():
    # 4 states: G + ad_f G is the whole tangent space, Q has no room; the test keeps its own verdict
    r = check(load_model(str(MODELS / "mi_chained_4.yaml")), CheckOptions())
    assert "xflat_search" not in r.evidence


@pytest.mark.slow
def test_no_rational_direction_is_named_and_stays_inconclusive():
    # the double inverted pendulum (acceleration inputs): no rational isotropic direction at the base point
    r = derived(load_model(str(MODELS / "mech_double_inverted_pendulum.yaml")))
    assert r.verdict == "inconclusive"
    assert r.evidence["xflat_search"]["directions"] == 0
    assert "no rational isotropic direction" in r.evidence["xflat_search"]["reason"]


def test_angle_coordinates_make_every_trigonometric_argument_a_coordinate():
    # sin(q2 - q1**2) and cos(q3 + sin(q2 - q1**2) - 1): q2 -> q2 - q1**2, then q3 -> q3 + sin(q2) - 1
    q1, q2, q3, u1, u2 = sp.symbols("q1 q2 q3 u1 u2", real=True)
    f = (u1, sp.sin(q2 - q1 ** 2) + u2, sp.cos(q3 + sp.sin(q2 - q1 ** 2) - 1))
    system = ExplicitSystem((q1, q2, q3), (u1, u2), f)
    new, back = angle_coordinates(system)
    for e in new.f:
        for t in e.atoms(sp.sin, sp.cos):
            assert t.args[0] in (q1, q2, q3)
    assert back[q2] in (q2 - q1 ** 2, q1 ** 2 - q2)          # sympy may write the argument either way
    assert q3 in back and back[q3].has(sp.sin(q1 ** 2 - q2))
    # the new system is the old one pushed forward: d/dt of back[q] along f is new.f[q] at back
    rhs = dict(zip(system.states, system.f))
    for q, e in zip(new.states, new.f):
        lhs = sum(sp.diff(back.get(q, q), x) * rhs[x] for x in system.states)
        assert sp.simplify(lhs - e.xreplace({s: back.get(s, s) for s in new.states})) == 0


@pytest.mark.parametrize("core, seed, kind", [
    ("heldout_pvtol_third", 14, (True, False)),   # sin(z5**2/18 - z6) inside another sine
    ("heldout_ducted_fan", 13, (True, True)),     # sin(z4 - 1): an angle with an offset
])
def test_rewrites_with_nested_or_shifted_angles(core, seed, kind):
    import sys
    sys.path.insert(0, str(MODELS.parent / "benchmarks"))
    from heldout_cores import CORES
    r = check(rewrite_model(CORES[core](), seed, *kind), CheckOptions())
    assert r.verdict == "flat" and r.evidence["certificate"]["ok"]


def test_denominator_factors_are_the_radius_and_the_sine():
    from flatcli.checks.derived_xflat import denominator_factors
    r, th, z = sp.symbols("r th z")
    exprs = [sp.sin(th) / (r * sp.sin(th) ** 2), z / (2 * (sp.cos(z) - r)), r + th]
    assert denominator_factors(exprs, {r, th, z}) == sorted([r, sp.sin(th), sp.cos(z) - r], key=sp.default_sort_key)


@pytest.mark.slow
@pytest.mark.parametrize("seed, kind", [(1, (True, False)), (0, (True, False))])
def test_rewritten_3d_crane_keeps_its_load_position(seed, kind):
    """The load position r n(θ, φ) after a change of coordinates: the radius and sin θ are factors of the
    denominators (r = cos(2 z7/3) − z2, or z8), found by their dictionary and certified (5-10 CPU s)."""
    model = rewrite_model(load_model(str(MODELS / "mi_crane_3d.yaml")), seed, *kind)
    r = derived(model)
    assert r.verdict == "flat" and len(r.flat_output) == 3
    assert r.evidence["certificate"]["ok"]
