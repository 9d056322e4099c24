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
from typing import TYPE_CHECKING, Dict, List, Optional, Sequence, Tuple

import sympy

from .extension import ModPk, constant_root
from .tower_ext import ext_atan_mod, ext_log_mod
from .tree_eval import TreeEvaluator
from .tower import (PRIME, NeedsExtension, NotExact, SingularPoint, abs_sign, atan_decomposition, atan_mod,
                    log_mod, log_parts, over_radicals, power_mod, radical_parts, root_mod, split_log_terms)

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


def cmul(a, b, mod: Optional[int] = None):
    """The product of complex numbers a = (re, im), b over Q, or in GF(p)[i] when ``mod`` is p."""
    re, im = a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0]
    return (re % mod, im % mod) if mod else (re, im)


def cpow(z, k: int, mod: Optional[int] = None):
    """z**k for a point z = (re, im) of the unit circle by square-and-multiply, over Q or in
    GF(p)[i] (``mod``); k < 0: powers of the conjugate, the inverse of a point of the circle."""
    if k < 0:
        z = (z[0], -z[1] % mod if mod else -z[1])
        k = -k
    out = (1, 0)
    while k:
        if k & 1:
            out = cmul(out, z, mod)
        z = cmul(z, z, mod)
        k >>= 1
    return out


def cpow_mod(z, k):
    """z**k in GF(p)[i] (:func:`cpow`)."""
    return cpow(z, k, PRIME)


def _admissible_factor(f: sympy.Expr, placeholders) -> Optional[bool]:
    """True for a transcendental atom allowed in a phase term (sin/cos/tan/exp to the power 1:
    its own value at the point is exact and consistent, constants inside included), False for a
    power of a coordinate or of a tower generator (a placeholder of :func:`canonical_phase`) and
    for a root of an integer (√3 in √3·x: the products Π p_i^(e_i), 0 ≤ e_i < 1, of distinct
    primes are Q-linearly independent, Besicovitch 1940, so √3·x and x are independent terms),
    None otherwise."""
    if f.is_Symbol or (f.is_Pow and f.args[0].is_Symbol and f.args[1].is_Rational and f.args[1] != 0):
        return False                # a (Laurent-Puiseux) monomial: distinct ones are independent modulo constants
    if f.is_Pow and f.args[0].is_Integer and f.args[1].is_Rational and not f.args[1].is_Integer:
        return False                # a radical coefficient of the term (its value is never read here)
    if isinstance(f, (sympy.sin, sympy.cos, sympy.tan, sympy.exp, sympy.log, sympy.atan)) and \
            f.args[0].free_symbols - placeholders.keys():
        return True                 # (log, atan: outside the tower, kept as atoms of their own)
    return None


def _placeholder(kind: str, item) -> sympy.Symbol:
    name = sympy.srepr(item) if isinstance(item, sympy.Basic) else repr(item)
    return sympy.Symbol(f"<{kind}:{name}>")


@functools.lru_cache(maxsize=4096)
def canonical_phase(arg: sympy.Expr):
    """(arg', {placeholder: kind}): arg with every log, atan and π replaced by the canonical
    generators of the tower (kernel/tower.py, kernel/tower_args.py) as placeholder symbols:
    log b = Σ c·log|f| + Σ c·log p + g, atan a = Σ n·arg g* + Σ f_p·Arg π_p + r·π.  Merged atoms
    (atan x and atan(1/x), log(x²) and log x) then give the same terms, so the phase terms of
    :func:`phase_terms` stay Q-linearly independent modulo constants."""
    kinds: Dict[sympy.Symbol, str] = {}

    def ph(kind, item):
        sym = _placeholder(kind, item)
        kinds[sym] = kind
        return sym

    subs = {}
    for a in arg.atoms(sympy.atan):
        try:
            phis, primes, r = atan_decomposition(a.args[0])
        except NotExact:
            continue
        subs[a] = (sum((n * ph("arg", g) for g, n in phis), sympy.Integer(0))
                   + sum((f * ph("garg", p) for p, f in primes), sympy.Integer(0)) + r * ph("pi", 0))
    for a in arg.atoms(sympy.log):
        if len(a.args) != 1:
            raise NotExact(f"{a}")
        total = sympy.Integer(0)
        try:
            parts = log_parts(a.args[0])
        except NotExact:
            continue
        for kind, obj, c in parts:
            total += c * (ph("log", obj) if kind == "log" else ph("logprime", obj) if kind == "prime" else obj)
        subs[a] = total
    out = arg.xreplace(subs) if subs else arg
    if out.has(sympy.pi):
        out = out.xreplace({sympy.pi: ph("pi", 0)})
    return out, kinds


@functools.lru_cache(maxsize=4096)
def phase_terms(arg: sympy.Expr, exp: bool = False) -> Tuple[int, Tuple[Tuple[str, Optional[sympy.Symbol], int], ...]]:
    """arg = q·π/2 + Σ (k/PHASE_DENOMINATOR)·t with integers q, k, over terms t that are
    Q-linearly independent modulo constants, plus the constant term t = 1, as
    (q, ((name of t, t if a coordinate else None, k), ...)).

    Terms are monomials of the coordinates and of the tower's generators (:func:`canonical_phase`:
    log|f|, arg g, and the constants log p, Arg π_p, π), or such a monomial times one
    sin/cos/tan/exp atom (sympy's expanded form), or 1.  Distinct non-constant such terms are
    Q-linearly independent modulo constants (distinct monomials; characters exp(i·g) with
    distinct g are linearly independent, and sin(g + c), sin(g), cos(g) are related only with the
    irrational coefficients cos c, sin c), so by Ax's theorem (1971, the functional Schanuel
    conjecture) the functions exp(i·t/D) are algebraically independent over the coordinates;
    exp(i/D) is transcendental (Lindemann-Weierstrass) and independent of them over Q(x).  Each
    may therefore take an independent random value: exp(i·arg) = i^q · Π exp(i·t/D)^k is exact
    in GF(p) (DESIGN §1: zero tests at random points of the function field).

    Two terms are algebraic, not transcendental: exp(i·c·arg g) = (g/|g|)^c and exp(i·c·Arg π_p)
    (a constant times arg or Arg alone), so a trigonometric phase (``exp`` False) with such a
    term is NotExact (cos(2·atan x) = (1 − x²)/(1 + x²)); with ``exp`` True they are random roots
    (exp(c·arg g) is transcendental: Risch's structure theorem, kernel/tower.py), π is then a term
    of its own (e^π, Gelfond 1934) and q = 0, while c·log|f| and c·log p alone (algebraic under
    exp: f^c, p^c, split off by the caller) are NotExact.  NotExact otherwise (e.g. sin(x)² or
    products of two atoms inside an argument, whose relations the evaluator would not see; π/3
    in a trigonometric phase)."""
    canon, kinds = canonical_phase(arg)
    quarter = 0
    out = []
    for term, coeff in sympy.expand(canon).as_coefficients_dict().items():
        if not coeff.is_Rational:
            raise NotExact(f"phase coefficient {coeff} in {arg}")
        alone = kinds.get(term)
        if alone == "pi" and not exp:
            q = coeff * 2
            if not q.is_Integer:
                raise NotExact(f"trigonometric constant {coeff}*pi in {arg}")
            quarter += int(q)
            continue
        if alone in (("arg", "garg") if not exp else ("log", "logprime")):
            raise NotExact(f"phase term {coeff}*{term} in {arg}: algebraic, not a random root")
        if term.is_number and term != 1:
            raise NotExact(f"phase constant {term} in {arg}")
        k = _phase_exponent(coeff * PHASE_DENOMINATOR, arg)
        if term == 1:
            out.append(("1", None, k))
            continue
        factors = [_admissible_factor(f, kinds) for f in sympy.Mul.make_args(term)]
        if None in factors or sum(factors) > 1:
            raise NotExact(f"phase term {term} in {arg}")
        coordinate = term.is_Symbol and term not in kinds
        out.append((term.name if coordinate else sympy.srepr(term), term if coordinate else None, k))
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
        z = cmul(z, cpow_mod(base, _circle_power(k)), PRIME)
    return z


def _exp_value_mod(arg, point: GenericPoint) -> int:
    """exp(arg) in GF(p), by the decomposition of :func:`phase_terms` (e^c for a rational c is
    transcendental, Lindemann-Weierstrass: the term 1 gets its own random root; no π).  Terms
    c·log(b) are split off first: exp(c·log b) = b^c is an algebraic atom of the tower (Risch's
    structure theorem, kernel/tower.py), evaluated by :func:`flatcli.kernel.tower.power_mod`."""
    logs, rest = split_log_terms(arg)
    if arg.free_symbols:
        point.tower().note("exp", arg)
    v = 1
    for b, c in logs:
        v = v * power_mod(b, c, ModEvaluator(point, {}).value) % PRIME
    _, terms = phase_terms(rest, exp=True)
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
    return ModEvaluator(point, memo).value(sympy.sympify(expr))


class ModEvaluator(TreeEvaluator):
    """The walk of :class:`flatcli.kernel.tree_eval.TreeEvaluator` in GF(PRIME): coordinates by
    ``point.value_mod``, the transcendental atoms by the phase decomposition and the tower."""
    __slots__ = ()
    modulus = PRIME

    def fraction(self, p: int, q: int):
        """p/q mod PRIME (SingularPoint when PRIME divides q)."""
        return p % PRIME * _inv(q) % PRIME

    def symbol(self, e):
        """The point's GF(p) value of a coordinate or parameter."""
        return self.point.value_mod(e)

    def div(self, a, b):
        """a / b in GF(p)."""
        return a * _inv(b) % PRIME

    def exp_value(self, arg):
        """exp(arg) by the phase decomposition (:func:`_exp_value_mod`)."""
        return _exp_value_mod(arg, self.point)

    def unit(self, arg):
        """(cos, sin) of arg in GF(p) by the phase decomposition (:func:`_unit_complex_mod`)."""
        return _unit_complex_mod(arg, self.point)

    def root(self, b, x):
        """A radical of the tower (kernel/tower.py)."""
        v = power_mod(b, x, self.value)
        self.point.tower().note("root", (b, int(x.q)))
        return v

    def other(self, e):
        """log and atan (the tower's primitives) and π (its constant)."""
        if isinstance(e, sympy.log) and len(e.args) == 1:
            if over_radicals(e.args[0]):    # log(x + √3): a primitive over E (kernel/tower_ext.py)
                return ext_log_mod(e.args[0], self.point.tower(), self.value)
            return log_mod(e.args[0], self.point.tower(), self.value)
        if isinstance(e, sympy.atan):
            if over_radicals(e.args[0]):
                return ext_atan_mod(e.args[0], self.point.tower())
            return atan_mod(e.args[0], self.point.tower())
        if e is sympy.pi:               # a constant of the tower (kernel/tower_args.py)
            return self.point.tower().pi()
        if isinstance(e, sympy.Abs):    # |g| = σ·g, sign g = σ on the reference component (kernel/tower.py)
            return abs_sign(e.args[0]) * self.value(e.args[0]) % PRIME
        if isinstance(e, sympy.sign):
            return abs_sign(e.args[0]) % PRIME
        raise NotExact(f"{type(e).__name__}")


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
        out = (ModEvaluator(point, values).value(e), zero)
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
        v = ModEvaluator(point, values).value(e)
        if isinstance(e, sympy.sin):
            dv = ModEvaluator(point, values).value(sympy.cos(arg))
        elif isinstance(e, sympy.cos):
            dv = -ModEvaluator(point, values).value(sympy.sin(arg)) % PRIME
        else:
            dv = v
        out = (v, [dv * x % PRIME for x in ag])
    elif e.is_Pow and e.args[1].is_Rational:
        b, x = e.args
        bv, bg = _vg_mod(b, point, index, memo, values)
        v = ModEvaluator(point, values).value(e)
        dv = v * int(x.p) % PRIME * _inv(int(x.q) * bv) % PRIME        # d b^x = x b^x db / b
        out = (v, [dv * y % PRIME for y in bg])
    elif isinstance(e, (sympy.Abs, sympy.sign)):
        sigma = abs_sign(e.args[0])
        if isinstance(e, sympy.sign):
            out = (sigma % PRIME, zero)
        else:
            av, ag = _vg_mod(e.args[0], point, index, memo, values)
            out = (sigma * av % PRIME, [sigma * y % PRIME for y in ag])
    elif isinstance(e, (sympy.log, sympy.atan)) and len(e.args) == 1:
        a = e.args[0]
        av, ag = _vg_mod(a, point, index, memo, values)
        v = ModEvaluator(point, values).value(e)
        dv = _inv(av) if isinstance(e, sympy.log) else _inv(1 + av * av)
        out = (v, [dv * y % PRIME for y in ag])
    else:
        raise NotExact(f"no exact derivative for {type(e).__name__}")
    memo[e] = out
    return out


# ----------------------------------------------------------------------------
# GF(p^K) for roots of constants that are not residues mod p (issue 19 item 1, 2)
#
# √3 and 5^(1/3) have no image in GF(p) (3 is not a square, 5 not a cube mod p); they have one in
# GF(p^K) = GF(p)[τ_K], τ_K^K = 37, K | p − 1 (kernel/extension.py: the consistent roots, the
# proof).  A ring homomorphism Q(c_1^(1/q_1), …)(x, tower) → GF(p^K) that is the evaluation of kernel/tower.py on
# every other generator is a valid embedding for zero tests and ranks (Schwartz-Zippel holds over
# any field); only the matrices of models with such a constant are read here (the GF(p) evaluators
# raise NeedsExtension first), so the hot evaluators are unchanged.


def evaluate_ext(expr: sympy.Expr, point: GenericPoint, memo: Optional[dict] = None) -> ModPk:
    """Value of ``expr`` in GF(p^K) at ``point``: the GF(p) value of every atom, and the roots of
    constants that are not residues by kernel/extension.py (raises NotExact / SingularPoint)."""
    return ExtEvaluator(point, {} if memo is None else memo).value(sympy.sympify(expr))


def evaluate_field(expr: sympy.Expr, point: GenericPoint, memo: Optional[dict] = None):
    """The value in GF(p) (an int) where the expression has one, else in GF(p^K) (a ModPk; an int
    when the value lies in GF(p)): √3·x at a point."""
    try:
        return evaluate_mod(expr, point, memo)
    except NeedsExtension:
        v = evaluate_ext(expr, point)
        return v.c[0] if v.in_base else v


class ExtEvaluator(TreeEvaluator):
    """The walk of :class:`flatcli.kernel.tree_eval.TreeEvaluator` in GF(p^K) (see above): every atom
    but a constant radical by the GF(p) evaluator of the same point."""
    __slots__ = ()

    def _mod(self, e) -> ModPk:
        return ModPk((ModEvaluator(self.point, {}).value(e),))

    def fraction(self, p: int, q: int):
        """p/q in GF(p)."""
        return ModPk((p * _inv(q),))

    def symbol(self, e):
        """The point's GF(p) value of a coordinate or parameter."""
        return ModPk((self.point.value_mod(e),))

    def div(self, a, b):
        """a / b in GF(p^K)."""
        return ModPk.lift(a) / b

    def exp_value(self, arg):
        """exp(arg): its GF(p) value (:func:`_exp_value_mod`)."""
        return ModPk((_exp_value_mod(arg, self.point),))

    def unit(self, arg):
        """(cos, sin) of arg: their GF(p) values."""
        c, s_ = _unit_complex_mod(arg, self.point)
        return ModPk((c,)), ModPk((s_,))

    def root(self, b, x):
        """b**x over the factors of kernel/tower.py; the root of a constant that is not a residue
        by kernel/extension.py (:func:`~flatcli.kernel.extension.constant_root`)."""
        v = ModPk((1,))
        for part in radical_parts(b, sympy.Rational(x), extension=True):
            if part[0] is None:
                v = v * (-1) ** part[2]
                continue
            kind, f, whole, q, r = part
            a = self.value(f)
            if not a.in_base:
                raise NotExact(f"a factor of {b} with a value outside GF(p)")
            if not a:
                if whole < 0:
                    raise SingularPoint(f"division by zero in {b}**{x}")
                return ModPk()
            v = v * a ** whole
            if r:
                v = v * (ModPk((root_mod(a.c[0], q),)) if kind == "f" else constant_root(int(f), q)) ** r
        self.point.tower().note("root", (b, int(x.q)))
        return v

    def other(self, e):
        """log, atan, π, Abs, sign: their GF(p) values (the tower's generators and conventions)."""
        if isinstance(e, sympy.Abs):
            return abs_sign(e.args[0]) * self.value(e.args[0])
        return self._mod(e)
