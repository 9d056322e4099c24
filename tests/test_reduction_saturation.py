"""The saturation proofs of the reduction's pre-checks (checks/reduction/saturation.py): the
Rabinowitsch unit-ideal test, the saturated basis the solver reads, the bounded Buchberger run
against sympy's Gröbner bases, and the bounds that leave a system to the caller's other route."""
import random

import sympy
from hypothesis import given, settings, strategies as st
from sympy import QQ
from sympy.polys.domains import GF
from sympy.polys.groebnertools import groebner
from sympy.polys.orderings import grevlex
from sympy.polys.rings import PolyRing

from flatcli.checks.reduction import saturation as S
from flatcli.checks.reduction.conditions import Solver

a, b, c = sympy.symbols("lam1 lam2 lam3")
GENS = (a, b, c)


def P(e):
    return sympy.Poly(e, *GENS, domain=QQ)


def solver_proves(ps):
    solver = Solver(GENS, frozenset(), frozenset(), frozenset(GENS))
    return min(p.total_degree() for p in ps) <= 2 and solver.components(ps, []) == ([], [])


def never(_ps):
    return False


def test_unit_ideal_off_the_excluded_factor():
    # lam3 (lam1 + 2) = 0 and lam3 != 0 force lam1 = -2; lam1 lam3 - 1 = 0 then gives lam3 = -1/2,
    # and lam3 + 1 = 0 contradicts it: no solution with lam3 != 0
    polys = [P(c * (a + 2)), P(a * c - 1), P(c + 1)]
    assert S.saturation_basis(polys, [c], GENS, never) == S.UNIT
    # the last two alone are solved by lam1 = lam3 = -1: no proof, and none predicted
    assert S.saturation_basis(polys[1:], [c], GENS, never) is None


def test_saturated_basis_is_what_the_solver_reads():
    # the 3D rigid body's case k1 = 0, k2 = k3 at fixed k3: every polynomial carries lam2^2 + lam3^2;
    # off lam2 = 0 and lam1 = -560/27 the saturation is <lam2^2 + lam3^2>, which has no real zero
    # with lam2 != 0 (a sum of squares, Solver.real_zero_polys)
    q = b ** 2 + c ** 2
    polys = [P(c * q), P(b * q), P((27 * a + 560) * q)]
    basis = S.saturation_basis(polys, [27 * a + 560, b], GENS, lambda ps: True)
    assert basis == [P(q)]
    assert S.saturation_basis(polys, [27 * a + 560, b], GENS, never) is None   # no proof predicted
    solver = Solver(GENS, frozenset(), frozenset(), frozenset(GENS))
    assert solver.components(basis, [27 * a + 560, b]) == ([], [])


def test_bounds_leave_the_system_to_the_caller():
    d = sympy.Symbol("lam4")
    e = sympy.Symbol("lam5")
    five = (a, b, c, d, e)
    assert S.saturation_basis([sympy.Poly(a * e - 1, *five, domain=QQ)], [], five, never) is None
    assert S.saturation_basis([P(a ** (S.MAX_SATURATION_DEGREE + 1) - 1)], [], GENS, never) is None
    assert S.saturation_basis([P(a - 1)], [sympy.sqrt(a)], GENS, never) is None      # not a polynomial
    assert S.saturation_basis([P(a - 1)], [sympy.Integer(0)], GENS, never) == S.UNIT   # "0 != 0"


def _random_system(rng, R, k):
    out = []
    for _ in range(k):
        p = R.zero
        for _t in range(rng.randint(1, 4)):
            mon = R.one
            for g in R.gens:
                mon = mon * g ** rng.randint(0, 2)
            p = p + R.domain(rng.randint(-5, 5)) * mon
        out.append(p)
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10 ** 6), st.integers(1, 4), st.booleans())
def test_bounded_groebner_is_the_reduced_basis(seed, k, modular):
    rng = random.Random(seed)
    R = PolyRing(GENS, GF(S.PRIME) if modular else QQ, grevlex)
    F = _random_system(rng, R, k)
    G = S.bounded_groebner(F, R)
    assert G is not None    # up to four polynomials of degree <= 6 in three variables: within the bounds
    expected = groebner([f for f in F if f], R) if any(F) else []
    assert sorted(G, key=str) == sorted(expected, key=str) or (G == [R.one] and expected == [R.one])


def test_block_order_eliminates_t():
    # <x - t^2, y - t^3> in the block order t > (x, y): the elimination ideal is <y^2 - x^3>
    t = sympy.Dummy("t")
    R = PolyRing((t, a, b), QQ, S._ELIMINATE_T)
    T, X, Y = R.gens
    G = S.bounded_groebner([X - T ** 2, Y - T ** 3], R)
    assert [h for h in G if not any(m[0] for m in h.keys())] == [(Y ** 2 - X ** 3).monic()]
