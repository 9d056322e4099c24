"""checks/param_factor.factor is sympy.factor: the same expression (srepr), on random polynomials and
fractions with linear variables, repeated factors, contents, rational coefficients and non-polynomial
generators, and on none (sympy's own path)."""
import random

import pytest
import sympy

from flatcli.checks.param_factor import factor, zz_factor

x, y, z, w, a, b = sympy.symbols("x y z w a b")
t = sympy.Symbol("t", positive=True)
GENS = [x, y, z, w, a, b, sympy.sin(x), sympy.cos(y), sympy.sqrt(t)]


def _random_poly(rng: random.Random, n_terms: int, max_deg: int):
    gens = rng.sample(GENS, rng.randint(1, 4))
    terms = []
    for _ in range(n_terms):
        mono = sympy.Integer(rng.choice([-3, -2, -1, 1, 1, 2, 5])) / rng.choice([1, 1, 1, 2, 3])
        for g in gens:
            mono *= g ** rng.randint(0, max_deg)
        terms.append(mono)
    return sympy.Add(*terms)


def _random_expr(rng: random.Random):
    parts = [_random_poly(rng, rng.randint(1, 4), rng.choice([1, 1, 2, 3])) for _ in range(rng.randint(1, 4))]
    num = sympy.Mul(*[p ** rng.choice([1, 1, 2]) for p in parts])
    if rng.random() < 0.5:
        num = sympy.expand(num)
    if rng.random() < 0.4:
        den = sympy.expand(_random_poly(rng, rng.randint(1, 3), 2) * _random_poly(rng, 2, 1))
        return num / den if den != 0 else num
    return num


@pytest.mark.parametrize("seed", range(12))
def test_same_expression_as_sympy(seed):
    rng = random.Random(seed)
    for _ in range(10):
        e = _random_expr(rng)
        assert sympy.srepr(factor(e)) == sympy.srepr(sympy.factor(e)), e


@pytest.mark.parametrize("e", [
    sympy.Integer(0), sympy.Integer(6), sympy.Rational(-3, 4), x, -x, 2 * x - 2 * y,
    (x * y - y) * (x - 1) ** 2, sympy.expand((x * y + z) * (y * z - x) * (w * x + 1) ** 3),
    sympy.expand((x ** 2 + y ** 2) * (x ** 2 - y ** 2)), sympy.expand(-(a * x + b) * (a * y - b) * 6),
    sympy.expand((x + y) ** 2 * (x * z + 1)) / sympy.expand((y * w - 1) * (w + x)),
    sympy.expand((sympy.sin(x) * y - sympy.cos(y)) * (sympy.sin(x) + 1)),
    sympy.expand((sympy.sqrt(t) * x - 1) * (t * x + y)),
    sympy.expand(x ** 4 - y ** 4 + x * y * (x ** 2 - y ** 2)),
    (x + y) ** sympy.Rational(1, 2) * (x ** 2 - 1), sympy.atan2(x, y) * (x * y - x),
    sympy.Float(1.5) * x * y + 3 * x, sympy.I * x + x * y,
])
def test_special_cases(e):
    assert sympy.srepr(factor(e)) == sympy.srepr(sympy.factor(e))


def test_zz_factor_linear_split():
    from sympy.polys.domains import ZZ
    from sympy.polys.factortools import dmp_zz_factor
    from sympy import Poly
    p = Poly(sympy.expand(-4 * (x * y + 1) * (y ** 2 + z) ** 2 * (x * z - y)), x, y, z)
    rep = p.rep.to_list()
    assert zz_factor(rep, 2, ZZ) == dmp_zz_factor(rep, 2, ZZ)


def test_simplify_within_linear_splitting_is_simplify():
    from flatcli.checks.param_factor import linear_splitting
    th = sympy.Symbol("th")
    for e in [(x * y - y) / (x ** 2 - 1) + sympy.sin(th) ** 2 * x + sympy.cos(th) ** 2 * x,
              (x * sympy.sin(th) + y * sympy.cos(th)) ** 2 / (a * x + b * y) - sympy.sqrt(x ** 2 + 2 * x * y + y ** 2)]:
        with linear_splitting():
            inside = sympy.simplify(e)
        assert sympy.srepr(inside) == sympy.srepr(sympy.simplify(e))
    from sympy.polys import factortools
    assert factortools.dmp_zz_factor is not zz_factor


def test_dict_comparisons_answer_as_sympy():
    """Within dict_comparisons, an Integer compared with a dict (plain, defaultdict, OrderedDict) is
    False as outside, every other comparison is sympy's own, and simplify / factor_terms / cancel
    return the same expressions (srepr); Integer.__eq__ is restored on exit."""
    from collections import OrderedDict, defaultdict
    from sympy.core.numbers import Integer
    from flatcli.checks.param_factor import dict_comparisons
    saved = Integer.__eq__
    others = [{}, {x: 1}, defaultdict(int, {x: 2}), OrderedDict([(sympy.S.One, 1)]), 1, 1.0, sympy.S.One,
              sympy.Rational(1, 2), x, None, "1", (1,), sympy.nan]
    th = sympy.Symbol("th")
    exprs = [(x * y - y) / (x ** 2 - 1) + sympy.sin(th) ** 2 * x + sympy.cos(th) ** 2 * x,
             (2 * x * y + 2 * x) / (4 * x ** 2) + sympy.sqrt(x ** 2 * y ** 2 + 2 * x ** 2 * y + x ** 2)]
    outside = [[n == o for o in others] + [n != o for o in others] for n in (sympy.S.One, sympy.S.Zero, Integer(3))]
    results = [sympy.srepr(f(e)) for e in exprs for f in (sympy.simplify, sympy.factor_terms, sympy.cancel)]
    with dict_comparisons():
        assert Integer.__eq__ is not saved
        inside = [[n == o for o in others] + [n != o for o in others] for n in (sympy.S.One, sympy.S.Zero, Integer(3))]
        again = [sympy.srepr(f(e)) for e in exprs for f in (sympy.simplify, sympy.factor_terms, sympy.cancel)]
    assert inside == outside and again == results
    assert Integer.__eq__ is saved
