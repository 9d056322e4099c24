"""``sympy.factor`` of the parameterization's fractions, with the linear variables split off first.

The parameterization's expressions are rational in many jets, most of them of degree 1 (the
highest derivatives, the placeholders of solved quantities): :func:`flatcli.checks.param_solvers.circle_reduced`
factors their canceled fractions only to shape them (the report shows them), and sympy's
multivariate factorization (square-free part and Wang's EEZ algorithm, von zur Gathen & Gerhard
1999, §16) spent most of that step on polynomials that a degree argument already factors.

The argument (Gauss's lemma, von zur Gathen & Gerhard 1999, Cor. 6.10): in the UFD Z[x_1, ..., x_n],
a polynomial g = a·x_i + b of degree 1 in x_i (a, b free of x_i) is g = c·h with c = gcd(a, b)
its content in x_i and h primitive of degree 1 in x_i, hence irreducible; c is free of x_i and is
factored the same way, with one variable fewer.  Only a polynomial with no variable of degree 1 goes
to sympy's own ``dmp_zz_factor``.

Irreducible factors over Z are unique up to sign; sympy normalizes each to a positive leading
coefficient (lex order of its generators) and the content to the sign that makes the product
equal the polynomial, and sorts them (``_sort_factors``): :func:`factor` normalizes and sorts the
same way, so it returns exactly ``sympy.factor(e)`` — the same expression, not only an equal one
(tests/test_param_factor.py compares them on random inputs).  Inside :func:`linear_splitting`,
sympy's own factorizations (those of ``sympy.simplify`` for the displayed text) go through
:func:`zz_factor` as well.  Wang's algorithm draws its evaluation points from sympy's randomly
seeded generator, so its time varies from run to run (once minutes on a fraction that
:func:`zz_factor` splits in milliseconds); its result does not.

:func:`dict_comparisons` removes a cost that no result depends on: sympy's ``Factors(d)`` (of
``factor_terms``, ``gcd_terms``, ``cancel``, hence of every ``simplify``) starts with
``d in (None, S.One)``, and ``S.One == d`` for a Python dict ``d`` (or defaultdict) converts the dict to a sympy
``Dict`` of its items (sympify's converter, sorting them) only to answer False (a ``Dict`` is no
number: ``Rational.__eq__``).  About 20 % of the display ``simplify`` over models/.
"""
from __future__ import annotations

import contextlib
from collections import OrderedDict, defaultdict

import sympy
from sympy.core.evalf import pure_complex
from sympy.core.numbers import Integer
from sympy.core.mul import _keep_coeff
from sympy.polys.densearith import dmp_neg
from sympy.polys.densebasic import (dmp_convert, dmp_degree_list, dmp_exclude, dmp_from_dict,
                                    dmp_ground_LC, dmp_include, dmp_swap, dmp_terms_gcd, dmp_zero_p)
from sympy.polys.densetools import dmp_clear_denoms, dmp_ground_primitive
from sympy.polys.euclidtools import dmp_primitive
from sympy.polys import factortools
from sympy.polys.factortools import dmp_zz_factor, dup_zz_factor
from sympy.polys.polyerrors import DomainError, PolificationFailed
from sympy.polys.polytools import _poly_from_expr, _factors_product
from sympy.polys.polyoptions import build_options
from sympy.polys.polyutils import _sort_factors
from sympy.polys.rationaltools import together


def factor(e: sympy.Expr) -> sympy.Expr:
    """``sympy.factor(e)`` (the same expression) for a commutative expression ``e``, through
    :func:`zz_factor` in place of sympy's ``dmp_zz_factor`` (the path of sympy 1.14's
    ``_symbolic_factor``: ``together``, each factor of the product a polynomial, its factor list)."""
    e = sympy.sympify(e)
    if not isinstance(e, sympy.Expr) or hasattr(e, "_eval_factor") or not e.is_commutative:
        return sympy.factor(e)
    opt = build_options((), {})
    opt["fraction"] = True
    coeff, factors = _factor_list(together(e, fraction=True), opt)
    return _keep_coeff(coeff, _factors_product(factors))


def _factor_list(expr: sympy.Expr, opt):
    """sympy's ``_symbolic_factor_list(expr, opt, 'factor')`` with :func:`_poly_factor_list`."""
    coeff, factors = sympy.S.One, []
    args = [i._eval_factor() if hasattr(i, "_eval_factor") else i for i in sympy.Mul.make_args(expr)]
    for arg in args:
        if arg.is_Number or (isinstance(arg, sympy.Expr) and pure_complex(arg)):
            coeff *= arg
            continue
        elif arg.is_Pow and arg.base != sympy.S.Exp1:
            base, exp = arg.args
            if base.is_Number and exp.is_Number:
                coeff *= arg
                continue
            if base.is_Number:
                factors.append((base, exp))
                continue
        else:
            base, exp = arg, sympy.S.One
        try:
            poly, _ = _poly_from_expr(base, opt)
        except PolificationFailed as exc:
            factors.append((exc.expr, exp))
            continue
        _coeff, _factors = _poly_factor_list(poly)
        if _coeff is not sympy.S.One:
            if exp.is_Integer:
                coeff *= _coeff ** exp
            elif _coeff.is_positive:
                factors.append((_coeff, exp))
            else:
                _factors.append((_coeff, sympy.S.One))
        if exp is sympy.S.One:
            factors.extend(_factors)
        elif exp.is_integer:
            factors.extend([(f, k * exp) for f, k in _factors])
        else:
            other = []
            for f, k in _factors:
                if f.as_expr().is_positive:
                    factors.append((f, k * exp))
                else:
                    other.append((f, k))
            factors.append((_factors_product(other), exp))
    collected = defaultdict(int)
    for k, v in factors:
        collected[k] += v
    return coeff, list(collected.items())


def _poly_factor_list(poly: sympy.Poly):
    """``poly.factor_list()``: sympy's for other domains than ZZ and QQ, else
    :func:`_dmp_factor_list` on its representation."""
    K = poly.rep.dom
    if not (K.is_ZZ or K.is_QQ) or not poly.rep.lev:
        return poly.factor_list()
    try:
        coeff, factors = _dmp_factor_list(poly.rep.to_list(), poly.rep.lev, K)
    except DomainError:
        return poly.factor_list()
    return K.to_sympy(coeff), [(poly.per(poly.rep.per(g)), k) for g, k in factors]


def _dmp_factor_list(f, u: int, K0):
    """sympy's ``dmp_factor_list`` over ZZ or QQ (u ≥ 1) with :func:`zz_factor`."""
    J, f = dmp_terms_gcd(f, u, K0)
    cont, f = dmp_ground_primitive(f, u, K0)
    if K0.is_Field:
        K = K0.get_ring()
        denom, f = dmp_clear_denoms(f, u, K0, K)
        f = dmp_convert(f, u, K0, K)
    else:
        K = K0
    levels, f, v = dmp_exclude(f, u, K)
    coeff, factors = zz_factor(f, v, K)
    factors = [(dmp_include(g, levels, v, K), k) for g, k in factors]
    if K0.is_Field:
        factors = [(dmp_convert(g, u, K, K0), k) for g, k in factors]
        coeff = K0.quo(K0.convert(coeff, K), denom)
    for i, j in enumerate(reversed(J)):
        if j:
            term = {(0,) * (u - i) + (1,) + (0,) * i: K0.one}
            factors.insert(0, (dmp_from_dict(term, u, K0), j))
    return coeff * cont, _sort_factors(factors)


def zz_factor(f, u: int, K):
    """``dmp_zz_factor(f, u, K)`` (content and sorted irreducible factors of f in Z[x_0..x_u]):
    a variable of degree 1 in the primitive part splits it into its content in that variable and
    an irreducible factor (module docstring); sympy factors what has no such variable."""
    if not u:
        return dup_zz_factor(f, K)
    if dmp_zero_p(f, u):
        return K.zero, []
    cont, g = dmp_ground_primitive(f, u, K)
    if dmp_ground_LC(g, u, K) < 0:
        cont, g = -cont, dmp_neg(g, u, K)
    degrees = dmp_degree_list(g, u)
    if all(d <= 0 for d in degrees):
        return cont, []
    linear = [i for i, d in enumerate(degrees) if d == 1]
    if not linear:
        return dmp_zz_factor(f, u, K)
    return cont, _sort_factors(_split_linear(g, linear[0], u, K))


def _split_linear(g, i: int, u: int, K):
    """The irreducible factors (positive leading coefficients) of g, ground-primitive with a positive
    leading coefficient and of degree 1 in x_i."""
    h = dmp_swap(g, 0, i, u, K) if i else g
    content, primitive = dmp_primitive(h, u, K)
    out = [(primitive, 1)]
    if any(d > 0 for d in dmp_degree_list(content, u - 1)):
        _, inner = zz_factor(content, u - 1, K)
        out.extend(([c], k) for c, k in inner)
    result = []
    for p, k in out:
        p = dmp_swap(p, 0, i, u, K) if i else p
        if dmp_ground_LC(p, u, K) < 0:
            p = dmp_neg(p, u, K)
        result.append((p, k))
    return result


@contextlib.contextmanager
def linear_splitting():
    """Within the block, sympy's ``factortools.dmp_zz_factor`` (through which every factorization over
    Z and Q goes: ``factor``, ``factor_list``, the ``factor`` steps of ``trigsimp``) is
    :func:`zz_factor`, which returns the same content and factors; restored on exit.  For
    ``sympy.simplify`` of the report's display forms (:func:`flatcli.checks.parameterization._simplified`)."""
    saved = factortools.dmp_zz_factor
    factortools.dmp_zz_factor = zz_factor
    try:
        yield
    finally:
        factortools.dmp_zz_factor = saved


_INTEGER_EQ = Integer.__eq__
_PLAIN_DICTS = (dict, defaultdict, OrderedDict)   # sympify: no converter of their own, dict's (to Dict)


def _integer_eq(self, other):
    """``Integer.__eq__`` with the answer for a Python dict given directly: False, as sympy's own
    (which first builds the sympy ``Dict`` of its items, never a number; ``Rational.__eq__``)."""
    if type(other) in _PLAIN_DICTS:
        return False
    return _INTEGER_EQ(self, other)


@contextlib.contextmanager
def dict_comparisons():
    """Within the block, an Integer compared with a Python dict is False at once (module docstring;
    the answer sympy gives, without converting the dict); restored on exit.  For the whole
    parameterization step (:func:`flatcli.checks.parameterization.with_parameterization`)."""
    saved = Integer.__eq__
    Integer.__eq__ = _integer_eq
    try:
        yield
    finally:
        Integer.__eq__ = saved
