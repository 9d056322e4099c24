"""The ruled test at random points of {F = 0} over GF(p) (flatcli/checks/ruled/modular.py)."""
import os

import pytest
import sympy

from flatcli.checks import ruled
from flatcli.checks.options import CheckOptions
from flatcli.checks.ruled.modular import (decide_in_field, field_roots, no_direction_over_closure,
                                          solve_in_field)
from flatcli.checks.ruled.manifold import ImplicitProblem
from flatcli.kernel.generic import PRIME, GenericOracle
from flatcli.kernel.jets import jet_orders
from flatcli.loader import load_model
from flatcli.rewrite import rewrite_model

MODELS = os.path.join(os.path.dirname(__file__), "..", "models")
OPTS = CheckOptions()
x, y, a1, a2 = sympy.symbols("x y a1 a2")


def test_field_roots_are_the_roots_in_gf_p():
    # -1 is not a square mod p (p = 3 mod 4): x**2 + 1 has no root in GF(p)
    poly = sympy.Poly((x - 3) * (x - 5) * (x**2 + 1) * (x - 3), x, modulus=PRIME)
    assert field_roots(poly) == [3, 5]
    assert field_roots(sympy.Poly(x**2 + 1, x, modulus=PRIME)) == []


def test_solve_in_field_finds_a_common_zero_or_none():
    sol = solve_in_field([x**2 + 3 * y - 7, x - y + 1], [x, y])
    assert sol is not None
    xv, yv = sol["x"], sol["y"]
    assert (xv * xv + 3 * yv - 7) % PRIME == 0 and (xv - yv + 1) % PRIME == 0
    assert solve_in_field([x**2 + 1, y], [x, y]) is None          # no point over GF(p)
    assert solve_in_field([x - 1, x - 2], [x, y]) is None          # inconsistent


def test_no_direction_over_the_closure():
    P = lambda e: sympy.Poly(e, a1, a2, modulus=PRIME)
    assert no_direction_over_closure([P(a1), P(a2)], [a1, a2])
    # a1**2 + a2**2 = 0 has the complex solutions a1 = ±i a2: not excluded by this route
    assert not no_direction_over_closure([P(a1**2 + a2**2)], [a1, a2])
    assert not no_direction_over_closure([P(a1 - 2 * a2)], [a1, a2])


def _problem(model):
    eqs = tuple(sympy.sympify(e) for e in model.implicit)
    return ImplicitProblem(tuple(model.variables), eqs, 1, jet_orders(tuple(model.variables), eqs))


def _pendulum(I2, n1, seed=None):
    model = load_model(os.path.join(MODELS, "r92_double_inverted_pendulum_sweep.yaml"))
    if seed is not None:
        model = rewrite_model(model, seed, True, False)
    point = dict(model.default_point())
    point.update({"I2": I2, "n1": n1})
    return model.substitute(point)


@pytest.mark.parametrize("I2,n1,verdict", [(3, 5, "not_flat"), (sympy.Rational(7, 5), 5, "inconclusive")])
def test_gf_p_route_agrees_with_the_exact_route_on_the_textbook_form(I2, n1, verdict):
    """Rouchon 1992 §3.3 (eq. (22)): the exact route's verdict, reached again at GF(p) points."""
    model = _pendulum(I2, n1)
    assert ruled.check(model, OPTS).verdict == verdict
    oracle = GenericOracle(seed=OPTS.seed, points=OPTS.points)
    res = decide_in_field(model, OPTS, oracle, _problem(model), {"form": "implicit"}, "forced")
    assert res.verdict == verdict, res.reason
    assert res.evidence["regular_points"] >= 3


@pytest.mark.parametrize("seed", [0, 1])
def test_rewritten_pendulum_is_decided_over_gf_p(seed):
    """The state-map rewrites have no rational points (cos of sums of coordinates; for seed 0 no
    affine coordinates either): the exact route stops, the GF(p) route decides as on the original.
    (The test itself first looks for a chart with exact points, checks/ruled/chart.py: for seed 0 it
    finds one and decides there; the GF(p) route is tested here without the chart.)"""
    import time
    from flatcli.checks.ruled.implicit import _check_implicit
    model = _pendulum(3, 5, seed=seed)
    assert ruled.check(model, OPTS).verdict == "not_flat"
    oracle = GenericOracle(seed=OPTS.seed, points=OPTS.points)
    res = _check_implicit(model, OPTS, oracle, time.monotonic() + 30)
    assert res.verdict == "not_flat", res.reason
    assert res.evidence["route"] == "GF(p) points of the manifold"
    assert res.evidence["exact_route"]            # why the exact route did not apply
    assert all(p["no_direction_over_closure"] for p in res.evidence["points"])
    assert res.assumptions["genericity"]["rule"].startswith("verdict confirmed at every regular random point")


def test_both_routes_refused_is_inconclusive_naming_both():
    """F with sin of a velocity and cos of a sum of coordinates: no exact point, and over GF(p) F is
    not rational in the derivatives (Theorem 5 needs the λ-expansion): inconclusive, both reasons."""
    from flatcli.model import Model, jet_symbol
    x1, x2, x3 = sympy.symbols("x1 x2 x3")
    eq = jet_symbol(x3, 1) - sympy.sin(jet_symbol(x1, 1)) * sympy.cos(x1 + x2 * x3) - jet_symbol(x2, 1) ** 2
    model = Model(name="t", path="t.yaml", sha256="", kind="implicit", variables=(x1, x2, x3), implicit=(eq,))
    res = ruled.check(model, OPTS)
    assert res.verdict == "inconclusive"
    assert "cannot be evaluated exactly" in res.reason and "over GF(p): F is not rational" in res.reason
