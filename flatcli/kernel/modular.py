"""Exact evaluation in GF(PRIME) at a generic point (split from :mod:`flatcli.kernel.generic`).

Values and gradients of sympy expressions modulo the 61-bit prime of :mod:`flatcli.kernel.tower`, with
sin/cos/exp of rational multiples of the model's phase terms as roots of unity of the circle group and
of GF(p)^×, and the tower's atoms (log, atan, radicals).  The point is a
:class:`flatcli.kernel.generic.GenericPoint` (only its methods are used here).
"""
from __future__ import annotations

import functools
import math
from fractions import Fraction
from typing import TYPE_CHECKING, List, Optional, Sequence, Tuple

import sympy

from .tower import PRIME, NotExact, SingularPoint, atan_mod, log_mod, power_mod, split_log_terms

if TYPE_CHECKING:          # annotations only: generic imports this module
    from .generic import GenericPoint

HALF_PI_ROTATION = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}   # (cos, sin) of q·π/2, q mod 4
PHASE_DENOMINATOR = 720720   # lcm(1..16): exp(i·a·t), exp(a·t) are exact in GF(p) when a's denominator divides it

# ----------------------------------------------------------------------------
# exact evaluation in GF(PRIME)
#
# The same construction as over Q, reduced modulo a 61-bit prime: a random
# point of GF(p)^N is as good for Schwartz-Zippel as a random rational point,
# and the arithmetic has no coefficient growth (the rational values of large
# expressions have numerators of thousands of digits).  A rank over GF(p) at a
# random point equals the generic rank over Q except with probability
# ~ degree / p.


def _inv(v: int) -> int:
    if v % PRIME == 0:
        raise SingularPoint("division by zero")
    return pow(v, PRIME - 2, PRIME)


def _cmul_mod(a, b):
    return ((a[0] * b[0] - a[1] * b[1]) % PRIME, (a[0] * b[1] + a[1] * b[0]) % PRIME)


def cpow_mod(z, k):
    """z**k for z = (re, im) in GF(p)[i] by square-and-multiply (k < 0: powers of the conjugate,
    the inverse of a point of the unit circle).
    """
    if k < 0:
        z = (z[0], -z[1] % PRIME)
        k = -k
    out = (1, 0)
    while k:
        if k & 1:
            out = _cmul_mod(out, z)
        z = _cmul_mod(z, z)
        k >>= 1
    return out


def _admissible_factor(f: sympy.Expr) -> Optional[bool]:
    """True for a transcendental atom allowed in a phase term (sin/cos/tan/exp to the power 1:
    its own value at the point is exact and consistent, constants inside included), False for a
    power of a coordinate, None otherwise."""
    if f.is_Symbol or (f.is_Pow and f.args[0].is_Symbol and f.args[1].is_Rational and f.args[1] != 0):
        return False                # a (Laurent-Puiseux) monomial: distinct ones are independent modulo constants
    if isinstance(f, (sympy.sin, sympy.cos, sympy.tan, sympy.exp, sympy.log, sympy.atan)) and f.args[0].free_symbols:
        return True
    return None


@functools.lru_cache(maxsize=4096)
def phase_terms(arg: sympy.Expr) -> Tuple[int, Tuple[Tuple[str, Optional[sympy.Symbol], int], ...]]:
    """arg = q·π/2 + Σ (k/PHASE_DENOMINATOR)·t with integers q, k, over terms t that are
    Q-linearly independent modulo constants, plus the constant term t = 1, as
    (q, ((name of t, t if a coordinate else None, k), ...)).

    Terms are monomials of the coordinates, or such a monomial times one sin/cos/tan/exp atom
    (sympy's expanded form), or 1.  Distinct non-constant such terms are Q-linearly independent
    modulo constants (distinct monomials; characters exp(i·g) with distinct g are linearly
    independent, and sin(g + c), sin(g), cos(g) are related only with the irrational
    coefficients cos c, sin c), so by Ax's theorem (1971, the functional Schanuel
    conjecture) the functions exp(i·t/D) are algebraically independent over the coordinates;
    exp(i/D) is transcendental (Lindemann-Weierstrass) and independent of them over Q(x).  Each
    may therefore take an independent random value: exp(i·arg) = i^q · Π exp(i·t/D)^k is exact
    in GF(p) (DESIGN §1: zero tests at random points of the function field).  NotExact
    otherwise (e.g. sin(x)² or products of two atoms inside an argument, whose relations the
    evaluator would not see; π/3).
    """
    quarter = 0
    out = []
    for term, coeff in sympy.expand(arg).as_coefficients_dict().items():
        if not coeff.is_Rational:
            raise NotExact(f"phase coefficient {coeff} in {arg}")
        if term == sympy.pi:
            q = coeff * 2
            if not q.is_Integer:
                raise NotExact(f"trigonometric constant {coeff}*pi in {arg}")
            quarter += int(q)
            continue
        if term.is_number and term != 1:
            raise NotExact(f"phase constant {term} in {arg}")
        k = _phase_exponent(coeff * PHASE_DENOMINATOR, arg)
        if term == 1:
            out.append(("1", None, k))
            continue
        kinds = [_admissible_factor(f) for f in sympy.Mul.make_args(term)]
        if None in kinds or sum(kinds) > 1:
            raise NotExact(f"phase term {term} in {arg}")
        out.append((sympy.srepr(term) if not term.is_Symbol else term.name, term if term.is_Symbol else None, k))
    return quarter, tuple(sorted(out, key=lambda t: t[0]))


#: order of the circle group {c² + s² = 1} over GF(p): p + 1 = 2^61, as p ≡ 3 (mod 4) (−1 is not a
#: square, so the circle is the norm-one subgroup of GF(p²)*, cyclic of order p + 1)
CIRCLE_ORDER = PRIME + 1


def _phase_exponent(k: sympy.Rational, arg) -> object:
    """k as the exponent of a phase root: an int, or a Fraction with an odd denominator.

    Rational multiples t/b of a term with b odd beyond the powers of two in PHASE_DENOMINATOR
    (a rewritten model's (2z/3 + 3)² brings 1/27) are exact too: on the circle group, of order
    2^61, raising to an odd power b is a bijection, so w^(a/b) = w^(a·b⁻¹ mod 2^61) is the unique
    b-th root of w^a, and every such value is a power of the same root w (the relations among
    the phases are kept).  exp needs gcd(b, p − 1) = 1 instead (:func:`_exp_power`)."""
    if k.is_Integer:
        return int(k)
    if int(k.q) % 2 == 0:
        raise NotExact(f"phase coefficient {k / PHASE_DENOMINATOR} in {arg}")
    return Fraction(int(k.p), int(k.q))


def _circle_power(k) -> int:
    """The exponent of :func:`_phase_exponent` as an integer on the circle group."""
    if isinstance(k, Fraction):
        return k.numerator * pow(k.denominator, -1, CIRCLE_ORDER) % CIRCLE_ORDER
    return k


def _exp_power(k, what) -> int:
    """The exponent on GF(p)* (order p − 1): a denominator prime to p − 1 is invertible there."""
    if isinstance(k, Fraction):
        if math.gcd(k.denominator, PRIME - 1) != 1:
            raise NotExact(f"exp({what}): a root of order {k.denominator} is not unique in GF(p)")
        return k.numerator * pow(k.denominator, -1, PRIME - 1) % (PRIME - 1)
    return k


def _unit_complex_mod(arg, point: GenericPoint):
    """exp(i·arg) in GF(p) (pairs (cos, sin)), by the phase decomposition of :func:`phase_terms`."""
    quarter, terms = phase_terms(arg)
    r = HALF_PI_ROTATION[quarter % 4]
    z = (r[0] % PRIME, r[1] % PRIME)
    for key, sym, k in terms:
        if sym is not None and k % PHASE_DENOMINATOR == 0:
            base, k = point.circle_mod(sym), k // PHASE_DENOMINATOR
        else:
            base = point.phase_root_mod(key, sym is not None)
        z = _cmul_mod(z, cpow_mod(base, _circle_power(k)))
    return z


def _exp_value_mod(arg, point: GenericPoint) -> int:
    """exp(arg) in GF(p), by the decomposition of :func:`phase_terms` (e^c for a rational c is
    transcendental, Lindemann-Weierstrass: the term 1 gets its own random root; no π).  Terms
    c·log(b) are split off first: exp(c·log b) = b^c is an algebraic atom of the tower (Risch's
    structure theorem, kernel/tower.py), evaluated by :func:`flatcli.kernel.tower.power_mod`."""
    logs, rest = split_log_terms(arg)
    if arg.free_symbols:
        point.tower().note("exp", sympy.exp(arg))
    v = 1
    for b, c in logs:
        v = v * power_mod(b, c, lambda f: _ev_mod(f, point, {})) % PRIME
    quarter, terms = phase_terms(rest)
    if quarter:
        raise NotExact(f"exp({arg})")
    for key, sym, k in terms:
        if sym is not None and k % PHASE_DENOMINATOR == 0:
            e, k = point.exp_mod(sym), k // PHASE_DENOMINATOR
        else:
            e = point.exp_root_mod(key, sym is not None)
        k = _exp_power(k, arg)
        v = v * (pow(e, k, PRIME) if k >= 0 else pow(_inv(e), -k, PRIME)) % PRIME
    return v


def evaluate_mod(expr: sympy.Expr, point: GenericPoint, _memo: Optional[dict] = None) -> int:
    """Value of ``expr`` in GF(PRIME) at ``point`` (raises NotExact / SingularPoint)."""
    memo = {} if _memo is None else _memo
    return _ev_mod(sympy.sympify(expr), point, memo)


def _ev_mod(e, point, memo):
    hit = memo.get(e)
    if hit is not None:
        return hit
    if e.is_Rational:
        v = int(e.p) % PRIME * _inv(int(e.q)) % PRIME
    elif e.is_Symbol:
        v = point.value_mod(e)
    elif e.is_Add:
        v = 0
        for a in e.args:
            v += _ev_mod(a, point, memo)
        v %= PRIME
    elif e.is_Mul:
        v = 1
        for a in e.args:
            v = v * _ev_mod(a, point, memo) % PRIME
    elif e.is_Pow:
        b, x = e.args
        if x.is_Integer:
            bv = _ev_mod(b, point, memo)
            k = int(x)
            v = pow(bv, k, PRIME) if k >= 0 else pow(_inv(bv), -k, PRIME)
        elif b == sympy.E:
            v = _exp_value_mod(x, point)
        elif x.is_Rational:         # a radical of the tower (kernel/tower.py)
            v = power_mod(b, x, lambda f: _ev_mod(f, point, memo))
            point.tower().note("root", b ** sympy.Rational(1, x.q))
        else:
            raise NotExact(f"power {e}")
    elif isinstance(e, sympy.log) and len(e.args) == 1:
        v = log_mod(e.args[0], point.tower(), lambda g: _ev_mod(g, point, memo))
    elif isinstance(e, sympy.atan):
        v = atan_mod(e.args[0], point.tower())
    elif isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
        c, s_ = _unit_complex_mod(e.args[0], point)
        if isinstance(e, sympy.sin):
            v = s_
        elif isinstance(e, sympy.cos):
            v = c
        else:
            v = s_ * _inv(c) % PRIME
    elif isinstance(e, sympy.exp):
        v = _exp_value_mod(e.args[0], point)
    elif isinstance(e, (sympy.sinh, sympy.cosh, sympy.tanh)):
        ep = _exp_value_mod(e.args[0], point)
        em = _inv(ep)
        if isinstance(e, sympy.sinh):
            v = (ep - em) * _inv(2) % PRIME
        elif isinstance(e, sympy.cosh):
            v = (ep + em) * _inv(2) % PRIME
        else:
            v = (ep - em) * _inv(ep + em) % PRIME
    elif e.is_Float:
        fr = Fraction(str(e))
        v = fr.numerator % PRIME * _inv(fr.denominator) % PRIME
    else:
        raise NotExact(f"{type(e).__name__}")
    memo[e] = v
    return v


def value_gradient_mod(expr: sympy.Expr, point: GenericPoint, coords: Sequence[sympy.Symbol],
                       memo: Optional[dict] = None) -> Tuple[int, List[int]]:
    """(value, gradient with respect to ``coords``) of ``expr`` in GF(PRIME) at ``point``, by
    forward-mode differentiation over the expression DAG (memoized per point): the first
    derivatives a Lie bracket needs, [X, Y](p) = JY(p)·X(p) − JX(p)·Y(p), without building
    the bracket's symbolic components (DESIGN §2.6: evaluate at points, no expression swell).
    Raises NotExact outside polynomial/rational expressions in the coordinates and sin, cos,
    exp of arguments in the exact phase class; SingularPoint at a vanishing denominator."""
    memo = {} if memo is None else memo
    index = {c: i for i, c in enumerate(coords)}
    values: dict = {}
    return _vg_mod(sympy.sympify(expr), point, index, memo, values)


def _vg_mod(e, point, index, memo, values):
    hit = memo.get(e)
    if hit is not None:
        return hit
    n = len(index)
    zero = [0] * n
    if e.is_number:
        out = (_ev_mod(e, point, values), zero)
    elif e.is_Symbol:
        g = list(zero)
        if e in index:                  # a parameter has a zero gradient
            g[index[e]] = 1
        out = (point.value_mod(e), g)
    elif e.is_Add:
        v, g = 0, list(zero)
        for a in e.args:
            av, ag = _vg_mod(a, point, index, memo, values)
            v += av
            g = [(x + y) for x, y in zip(g, ag)]
        out = (v % PRIME, [x % PRIME for x in g])
    elif e.is_Mul:
        v, g = 1, list(zero)
        for a in e.args:
            av, ag = _vg_mod(a, point, index, memo, values)
            g = [(x * av + v * y) % PRIME for x, y in zip(g, ag)]
            v = v * av % PRIME
        out = (v, g)
    elif e.is_Pow and e.args[1].is_Integer:
        b, k = e.args[0], int(e.args[1])
        bv, bg = _vg_mod(b, point, index, memo, values)
        if bv % PRIME == 0 and k < 0:
            raise SingularPoint(f"division by zero in {e}")
        v = pow(bv, k, PRIME) if k >= 0 else pow(_inv(bv), -k, PRIME)
        dv = k * (pow(bv, k - 1, PRIME) if k >= 1 else pow(_inv(bv), 1 - k, PRIME)) % PRIME
        out = (v, [dv * x % PRIME for x in bg])
    elif isinstance(e, (sympy.sin, sympy.cos, sympy.exp)) or (e.is_Pow and e.args[0] == sympy.E):
        arg = e.exp if e.is_Pow else e.args[0]
        _, ag = _vg_mod(arg, point, index, memo, values)
        v = _ev_mod(e, point, values)
        if isinstance(e, sympy.sin):
            dv = _ev_mod(sympy.cos(arg), point, values)
        elif isinstance(e, sympy.cos):
            dv = -_ev_mod(sympy.sin(arg), point, values) % PRIME
        else:
            dv = v
        out = (v, [dv * x % PRIME for x in ag])
    elif e.is_Pow and e.args[1].is_Rational:
        b, x = e.args
        bv, bg = _vg_mod(b, point, index, memo, values)
        v = _ev_mod(e, point, values)
        dv = v * int(x.p) % PRIME * _inv(int(x.q) * bv) % PRIME        # d b^x = x b^x db / b
        out = (v, [dv * y % PRIME for y in bg])
    elif isinstance(e, (sympy.log, sympy.atan)) and len(e.args) == 1:
        a = e.args[0]
        av, ag = _vg_mod(a, point, index, memo, values)
        v = _ev_mod(e, point, values)
        dv = _inv(av) if isinstance(e, sympy.log) else _inv(1 + av * av)
        out = (v, [dv * y % PRIME for y in ag])
    else:
        raise NotExact(f"no exact derivative for {type(e).__name__}")
    memo[e] = out
    return out
