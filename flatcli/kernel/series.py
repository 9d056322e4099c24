"""Exact Jacobians along generic trajectories: truncated Taylor series of dual numbers in GF(p).

Used by the flat-output certificate (DESIGN §2.5) and by the Smith test's
Frobenius columns.  At a generic point of the jet space (the oracle's points,
reduced mod PRIME) the values of y, ẏ, …, y^(K) and their gradients with
respect to the jet coordinates are the Taylor coefficients (times k!) of
y(x(t), u(t)) along the solution with x(0) = x0 and u(t) = Σ u^(j) t^j / j!;
x(t) comes from Picard iteration.  No symbolic derivative is ever built, so
the cost grows polynomially with K where sympy's derivatives swell.  The coefficient field enters
through a few hooks (``_start``, ``_dinv``, ``_dconv``, ``_gradient_rows``, ...):
:mod:`flatcli.kernel.series_ext` overrides them for GF(p^L) (roots of non-residue constants).
"""
from __future__ import annotations

from itertools import islice
from typing import Dict, List, Sequence, Tuple

import sympy

ZERO = sympy.Integer(0)

from ..model import split_jet
from .dual_pack import cauchy, worth_packing
from .online_series import online_trajectory
from .packed_series import PackedOps
from .generic import PRIME, NotExact, SingularPoint
from .modular import evaluate_mod
from .tower import abs_sign
from .jets import ExplicitSystem, input_jet

def plain_symbol(s: sympy.Symbol) -> sympy.Symbol:
    """The symbol of the same name without assumptions."""
    return sympy.Symbol(s.name)


def plain_system(system: ExplicitSystem) -> Tuple[ExplicitSystem, Dict[sympy.Symbol, sympy.Symbol]]:
    """The same system with assumption-free coordinate symbols (same names: same oracle values).

    sympy spends most of its time in assumption queries on ``real=True``
    symbols; coordinates never need assumptions (parameters keep theirs).
    """
    rep: Dict[sympy.Symbol, sympy.Symbol] = {}
    bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
    for s in list(system.states) + list(system.inputs):
        rep[s] = plain_symbol(s)
    for e in system.f:
        for s in e.free_symbols:
            b, k = split_jet(s)
            if b in bases and k >= bases[b]:
                rep[s] = plain_symbol(s)
    if all(a == b for a, b in rep.items()):
        return system, {}
    out = ExplicitSystem(tuple(rep[s] for s in system.states), tuple(rep[s] for s in system.inputs),
                         tuple(sympy.sympify(e).xreplace(rep) for e in system.f), system.singular, system.origin)
    return out, rep


def plain_map(exprs: Sequence[sympy.Expr], system: ExplicitSystem, rep: Dict) -> Dict:
    """``rep`` extended to the input jets of any order occurring in ``exprs``."""
    bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
    out = dict(rep)
    for e in exprs:
        for s in sympy.sympify(e).free_symbols:
            if s in out or not isinstance(s, sympy.Symbol):
                continue
            b, k = split_jet(s)
            if b in bases and k >= bases[b]:
                out[s] = plain_symbol(s)
    return out


# --- fast exact Jacobians: truncated Taylor series with gradients, in GF(p) --------------
#
# At a generic point of the jet space (the oracle's points, in GF(PRIME)) the
# values of y, ẏ, …, y^(K) and their gradients with respect to the jet
# coordinates are the Taylor coefficients (times k!) of y(x(t), u(t)) along the
# solution with x(0) = x0 and u(t) = Σ u^(j) t^j / j!.  x(t) is obtained by
# Picard iteration; every quantity is a truncated series whose coefficients are
# dual numbers (value, gradient).  This is the Jacobian of the certificate,
# computed without building the (huge) symbolic derivatives.


def _power(base, k: int, mul, one):
    """base**k (k ≥ 0) by square-and-multiply with the product ``mul`` and the unit ``one``."""
    out = one
    while k:
        if k & 1:
            out = mul(out, base)
        k >>= 1
        if k:
            base = mul(base, base)
    return out


class NoSeries(Exception):
    """The expression is outside what the series evaluator handles (fall back to sympy)."""


_PACKED = object()      # the key, in an evaluation memo, of its packed series (SeriesEval._evaluate_packed)
_ENV = object()         # ... and, in that one, of the packed series of the environment's


TRAJECTORY_MEMO = 64
_TRAJECTORIES: Dict[tuple, tuple] = {}     # SeriesEval.trajectory: (system, point, series) by their ids


class SeriesEval:
    """``unknown_constants``: allow log(f), whose value at t = 0 (log f(0)) is not in GF(p), as a
    series with that one value unknown (``None``): its gradient df/f and its higher Taylor
    coefficients (∫ f'/f) are exact.  The unknown may only be added to, or scaled by a constant
    (y = A + c log f, the shape of the derived test's and the reduction test's outputs); any
    other use raises NoSeries.  For callers that read gradients only (:meth:`jet_rows`).

    ``gradients=False``: values only (the Taylor coefficients of the functions themselves, no
    dual part), for callers that read values only (the tangent ranks: the same numbers at a
    fraction of the cost)."""

    def __init__(self, system: ExplicitSystem, point, order: int, jet_depth: int,
                 unknown_constants: bool = False, gradients: bool = True):
        self.unknown_constants = unknown_constants
        self.gradients = gradients
        self.p = PRIME
        self.system = system
        self.pt = point
        self.T = order + 1                         # coefficients t^0 .. t^order
        self.coords: List[sympy.Symbol] = list(system.states)
        self.inputs = list(system.inputs)
        self.jet_depth = jet_depth
        for k in range(jet_depth + 1):
            self.coords += [input_jet(u, k) for u in self.inputs]
        self.index = {c: i for i, c in enumerate(self.coords)}
        self.N = len(self.coords) if gradients else 0        # length of the dual (gradient) part
        self._bases = {split_jet(u)[0]: (u, split_jet(u)[1]) for u in self.inputs}

    # -- dual numbers: [value, g_1, ..., g_N] --------------------------------
    def _zero(self):
        return [0] * (self.N + 1)

    def const(self, v: int):
        """The series of the constant ``v`` (zero gradient, zero higher Taylor coefficients)."""
        s = [self._zero() for _ in range(self.T)]
        s[0][0] = v % self.p
        return s

    def inv_int(self, v: int) -> int:
        """The inverse of ``v`` in GF(p) (SingularPoint for 0)."""
        v %= self.p
        if v == 0:
            raise SingularPoint("division by zero")
        return pow(v, self.p - 2, self.p)

    @staticmethod
    def _unknown(a) -> bool:
        return a[0][0] is None

    @staticmethod
    def _with_value(a, v):
        return [[v] + a[0][1:]] + a[1:]

    def add(self, a, b, sign=1):
        """a + sign·b, coefficientwise in GF(p) (an unknown constant stays unknown)."""
        p = self.p
        if self._unknown(a) or self._unknown(b):      # an unknown constant stays unknown
            return self._with_value(self.add(self._with_value(a, 0), self._with_value(b, 0), sign), None)
        return [[(x + sign * y) % p for x, y in zip(ca, cb)] for ca, cb in zip(a, b)]

    def scal(self, c: int, a):
        """c·a for an integer c (an unknown constant stays unknown)."""
        p = self.p
        if self._unknown(a):
            return self._with_value(self.scal(c, self._with_value(a, 0)), None)
        return [[c * x % p for x in ca] for ca in a]

    # -- hooks of the coefficient field (GF(p) here; GF(p^L) in kernel/series_ext.py) ------
    @staticmethod
    def _value(d):
        """The value (t = 0 part) of a dual number."""
        return d[0]

    def _start(self, v0, w, d, c: int = 1):
        """The dual number with value v0 and gradient c·w·(gradient of d): the start of the series of
        an atom whose derivative is w·d (exp, sin, cos, atan, log, radicals)."""
        p = self.p
        cw = c * w % p
        return [v0] + [cw * x % p for x in d[1:]]

    def _inverse_value(self, v):
        """1/v for a value v (SingularPoint for 0)."""
        return self.inv_int(v)

    def _dinv(self, a0):
        """1/a0 for a dual number: value 1/v, gradient −(gradient of a0)/v²."""
        iv = self._inverse_value(a0[0])
        return self._start(iv, iv * iv, a0, -1)

    def _constant_value(self, a):
        """The value of a series that is a constant (no gradient, no higher term), else None."""
        if a[0][0] is None or any(a[0][1:]) or any(any(c) for c in a[1:]):
            return None
        return a[0][0]

    def _dmul(self, x, y):
        p = self.p
        x0, y0 = x[0], y[0]
        out = [x0 * y0 % p]
        out.extend((x0 * b + y0 * a) % p for a, b in zip(x[1:], y[1:]))
        return out

    def _dconv(self, terms):
        """Σ c·(x ⊙ y) over ``terms`` = [(c, x, y)], ⊙ the product of dual numbers, reduced once at the end."""
        p = self.p
        v = 0
        g = [0] * self.N
        for c, x, y in terms:
            a0, b0 = c * x[0], c * y[0]
            v += a0 * y[0]
            if self.N:
                g = [u + a0 * yg + b0 * xg for u, xg, yg in zip(g, islice(x, 1, None), islice(y, 1, None))]
        return [v % p] + [u % p for u in g]

    def mul(self, a, b):
        """The product a·b of truncated series of dual numbers (Cauchy product; an unknown constant may
        only be scaled by a known constant, else NoSeries).
        """
        T = self.T
        if self._unknown(a) or self._unknown(b):
            a, b = (a, b) if self._unknown(a) else (b, a)
            c = self._constant_value(b)
            if c is None:
                raise NoSeries("an unknown constant (log) in a product")
            return self.scal(c, a)
        if type(self)._dconv is SeriesEval._dconv and worth_packing(T, self.N, self.p):
            return cauchy(a, b, T, self.N)          # GF(p): the same numbers, gradients packed
        na = [i for i in range(T) if any(a[i])]
        nb = {j for j in range(T) if any(b[j])}
        return [self._dconv([(1, a[i], b[k - i]) for i in na if i <= k and k - i in nb]) for k in range(T)]

    def inv(self, a):
        """The series 1/a (SingularPoint when a(0) = 0)."""
        p, T = self.p, self.T
        b0 = self._dinv(a[0])
        b = [b0]
        for k in range(1, T):
            acc = self._dconv([(1, a[j], b[k - j]) for j in range(1, k + 1)])
            b.append([(-x) % p for x in self._dmul(b0, acc)])
        return b

    def powi(self, a, k: int):
        """a**k for an integer k by square-and-multiply (k < 0: powers of 1/a)."""
        if k < 0:
            return self.powi(self.inv(a), -k)
        return _power(a, k, self.mul, self.const(1))

    def deriv(self, a):
        """Series of d/dt (coefficients shifted down, times k)."""
        p = self.p
        out = [[(k * x) % p for x in a[k]] for k in range(1, self.T)]
        out.append(self._zero())
        return out

    def integ(self, a, c0):
        """c0 + ∫_0^t a."""
        out = [c0]
        p = self.p
        for k, ik in enumerate(self._inverse_integers()[: self.T - 1], start=1):
            out.append([x * ik % p for x in a[k - 1]] if any(a[k - 1]) else self._zero())
        return out

    def _inverse_integers(self) -> List[int]:
        """1/1, 1/2, ..., 1/(T-1) in GF(p), computed once per evaluator (integ runs per state)."""
        inv = self.__dict__.get("_inv_ints")
        if inv is None:
            inv = [pow(k, self.p - 2, self.p) for k in range(1, self.T)]
            self.__dict__["_inv_ints"] = inv
        return inv

    def sincos(self, g, arg: sympy.Expr):
        """Series of (sin g, cos g); the value at t = 0 from the unit-circle point of the argument."""
        T = self.T
        c0v, s0v = self._circle(arg)
        if type(self) is SeriesEval and len(g) == T and worth_packing(T, self.N, self.p):
            return self._packed_sincos(g, s0v, c0v)
        S, C = [self._start(s0v, c0v, g[0])], [self._start(c0v, s0v, g[0], -1)]
        for k in range(1, T):
            ik = self.inv_int(k)
            S.append(self._dconv([(j * ik, g[j], C[k - j]) for j in range(1, k + 1)]))
            C.append(self._dconv([(-j * ik, g[j], S[k - j]) for j in range(1, k + 1)]))
        return S, C

    def _packed_sincos(self, g, s0v: int, c0v: int):
        """:meth:`sincos` in GF(p) on series with packed gradients (:meth:`PackedOps.sincos`: the same
        residues, the same lists)."""
        ops = self._ops()
        S, C = ops.sincos(ops.from_list(g), s0v, c0v, self._inverses_to(self.T))
        return ops.to_list(S), ops.to_list(C)

    def expo(self, g, arg: sympy.Expr):
        """The series of exp(arg), given the series ``g`` of arg."""
        return self._exp_series(g, self._exp0(arg))

    def _exp_series(self, g, e0v: int):
        """Series of E with E(0) = e0v and E' = g'·E (exp g, or b^r with g = r·log b)."""
        T = self.T
        E = [self._start(e0v, e0v, g[0])]
        for k in range(1, T):
            ik = self.inv_int(k)
            E.append(self._dconv([(j * ik, g[j], E[k - j]) for j in range(1, k + 1)]))
        return E

    def atan(self, a, arg: sympy.Expr):
        """Series of atan a: the value at t = 0 from the tower (kernel/tower.py), then ∫ a'/(1 + a²)."""
        w = self.inv(self.add(self.const(1), self.mul(a, a)))
        c0 = self._start(self._generic_value(sympy.atan(arg)), self._value(w[0]), a[0])
        return self.integ(self.mul(self.deriv(a), w), c0)

    def radical(self, b, base: sympy.Expr, x: sympy.Rational):
        """Series of b^x for a rational x: y(0) from the tower's radicals, y' = x·(b'/b)·y."""
        p = self.p
        r = int(x.p) * self.inv_int(int(x.q)) % p
        ib = self.inv(b)
        h = self.integ(self.scal(r, self.mul(self.deriv(b), ib)), self._start(0, self._value(ib[0]), b[0], r))
        return self._exp_series(h, self._generic_value(sympy.Pow(base, x)))

    def _circle(self, arg):
        """(cos, sin) of the argument at the point, from the exact phase evaluator of
        :mod:`flatcli.kernel.generic` (the same values every other decision at this point sees:
        integer combinations of coordinates, polynomial arguments, rational constants)."""
        return self._generic_value(sympy.cos(arg)), self._generic_value(sympy.sin(arg))

    def _generic_value(self, e):
        try:
            return evaluate_mod(e, self.pt) % self.p
        except NotExact as exc:
            raise NoSeries(str(exc)) from None

    def _exp0(self, arg):
        return self._generic_value(sympy.exp(arg))

    # -- coordinates ----------------------------------------------------------
    def input_series(self, sym):
        """The Taylor series of the input jet ``sym`` along the trajectory, from the evaluated higher
        jets of its input (NoSeries beyond the evaluated depth).
        """
        b, k = split_jet(sym)
        u, k0 = self._bases[b]
        r = k - k0
        s_ = [self._zero() for _ in range(self.T)]
        fact = 1
        for j in range(self.T):
            c = input_jet(u, r + j)
            idx = self.index.get(c)
            if idx is None:
                raise NoSeries("input jet beyond the evaluated depth")
            ij = self.inv_int(fact)
            s_[j][0] = self.pt.value_mod(c) * ij % self.p
            if self.gradients:
                s_[j][idx + 1] = ij
            fact *= (j + 1)
        return s_

    def is_input_jet(self, sym) -> bool:
        """Whether ``sym`` is a jet of an input at or above its base order."""
        b, k = split_jet(sym)
        hit = self._bases.get(b)
        return hit is not None and k >= hit[1]

    def log(self, f, arg: sympy.Expr):
        """Series of log f: the value at t = 0 from the tower (kernel/tower.py), or unknown (None)
        where the tower has no exact value; gradient df/f, then ∫ f'/f."""
        try:
            v0 = self._generic_value(sympy.log(arg))
        except NoSeries:
            if not self.unknown_constants:
                raise
            v0 = None
        c0 = self._start(v0, self._inverse_value(self._value(f[0])), f[0])
        return self.integ(self.mul(self.deriv(f), self.inv(f)), c0)

    def _known(self, v):
        if self._unknown(v):
            raise NoSeries("an unknown constant (log) inside a function")
        return v

    def evaluate(self, e: sympy.Expr, env: Dict, memo: Dict):
        """The series of ``e`` along the trajectory (values in ``env`` for symbols, memoized in ``memo``)."""
        hit = memo.get(e)
        if hit is not None:
            return hit
        if self._packable():
            ops = self._ops()
            packed = memo.get(_PACKED)
            if packed is None:
                packed = memo[_PACKED] = {_ENV: {}}
            v = memo[e] = ops.to_list(self._evaluate_packed(e, env, packed))
            return v
        if e.is_Rational:
            v = self.const(int(e.p) * self.inv_int(int(e.q)))
        elif e.is_Symbol:
            if e in env:
                v = env[e]
            elif self.is_input_jet(e):
                v = self.input_series(e)
                env[e] = v
            else:
                v = self.const(self.pt.value_mod(e))
        elif e.is_Add:
            v = None
            for a in e.args:
                w = self.evaluate(a, env, memo)
                v = w if v is None else self.add(v, w)
        elif e.is_Mul:
            v = None
            for a in e.args:
                w = self.evaluate(a, env, memo)
                v = w if v is None else self.mul(v, w)
        elif e.is_Pow:
            b, x = e.args
            if x.is_Integer:
                v = self.powi(self._known(self.evaluate(b, env, memo)), int(x))
            elif b == sympy.E:
                v = self.expo(self._known(self.evaluate(x, env, memo)), x)
            elif x.is_Rational:
                v = self.radical(self._known(self.evaluate(b, env, memo)), b, x)
            else:
                raise NoSeries(f"power {e}")
        elif isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
            S, C = self.sincos(self._known(self.evaluate(e.args[0], env, memo)), e.args[0])
            v = S if isinstance(e, sympy.sin) else C if isinstance(e, sympy.cos) else self.mul(S, self.inv(C))
        elif isinstance(e, sympy.exp):
            v = self.expo(self._known(self.evaluate(e.args[0], env, memo)), e.args[0])
        elif isinstance(e, sympy.log) and len(e.args) == 1:
            v = self.log(self._known(self.evaluate(e.args[0], env, memo)), e.args[0])
        elif isinstance(e, sympy.atan):
            v = self.atan(self._known(self.evaluate(e.args[0], env, memo)), e.args[0])
        elif isinstance(e, (sympy.Abs, sympy.sign)):    # |g| = σ·g, sign g = σ (kernel/tower.py: abs_sign)
            sigma = self.const(self._sign_at(e.args[0]))
            v = sigma if isinstance(e, sympy.sign) else self.mul(sigma, self.evaluate(e.args[0], env, memo))
        else:
            raise NoSeries(type(e).__name__)
        memo[e] = v
        return v

    def _sign_at(self, arg) -> int:
        """σ = sign of ``arg`` at the point, in GF(p) (kernel/tower.py: abs_sign; NoSeries where unknown)."""
        try:
            return abs_sign(arg) % self.p
        except NotExact as exc:
            raise NoSeries(str(exc)) from None

    # -- GF(p): the same series with packed gradients (kernel/packed_series.py) ----------------
    def _packable(self) -> bool:
        """Whether :meth:`evaluate` runs on packed series: GF(p) (this class, not a field extension),
        gradients, no unknown constant, and a truncation where packing pays."""
        return (type(self) is SeriesEval and self.gradients and not self.unknown_constants
                and worth_packing(self.T, self.N, self.p))

    def _ops(self) -> PackedOps:
        ops = self.__dict__.get("_packed")
        if ops is None or ops.N != self.N:
            ops = self.__dict__["_packed"] = PackedOps(self.N)
        return ops

    def _evaluate_packed(self, e: sympy.Expr, env: Dict, memo: Dict):
        """:meth:`evaluate` on :class:`flatcli.kernel.packed_series.PSer` (the same traversal, the same
        residues; ``memo`` of packed series, its ``_ENV`` entry the packed series of ``env``'s)."""
        hit = memo.get(e)
        if hit is not None:
            return hit
        ops = self._ops()
        T = self.T
        if e.is_Rational:
            v = ops.const(int(e.p) * self.inv_int(int(e.q)), T)
        elif e.is_Symbol:
            if e not in env and self.is_input_jet(e):
                env[e] = self.input_series(e)
            if e in env:
                known = memo[_ENV].get(e)
                if known is None or known[0] is not env[e]:
                    known = memo[_ENV][e] = (env[e], ops.from_list(env[e]))
                v = known[1]
            else:
                v = ops.const(self.pt.value_mod(e), T)
        elif e.is_Add or e.is_Mul:
            op = ops.add if e.is_Add else ops.mul
            v = None
            for a in e.args:
                w = self._evaluate_packed(a, env, memo)
                v = w if v is None else op(v, w)
        elif e.is_Pow:
            b, x = e.args
            if x.is_Integer:
                v = self._powi_packed(self._evaluate_packed(b, env, memo), int(x))
            elif b == sympy.E:
                v = ops.from_list(self.expo(ops.to_list(self._evaluate_packed(x, env, memo)), x))
            elif x.is_Rational:
                v = ops.from_list(self.radical(ops.to_list(self._evaluate_packed(b, env, memo)), b, x))
            else:
                raise NoSeries(f"power {e}")
        elif isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
            arg = e.args[0]
            g = self._evaluate_packed(arg, env, memo)
            c0v, s0v = self._circle(arg)
            S, C = ops.sincos(g, s0v, c0v, self._inverses_to(T))
            v = S if isinstance(e, sympy.sin) else C if isinstance(e, sympy.cos) else ops.mul(S, self._inv_packed(C))
        elif isinstance(e, sympy.exp):
            v = ops.from_list(self.expo(ops.to_list(self._evaluate_packed(e.args[0], env, memo)), e.args[0]))
        elif isinstance(e, sympy.log) and len(e.args) == 1:
            v = ops.from_list(self.log(ops.to_list(self._evaluate_packed(e.args[0], env, memo)), e.args[0]))
        elif isinstance(e, sympy.atan):
            v = ops.from_list(self.atan(ops.to_list(self._evaluate_packed(e.args[0], env, memo)), e.args[0]))
        elif isinstance(e, (sympy.Abs, sympy.sign)):
            sigma = ops.const(self._sign_at(e.args[0]), T)
            v = sigma if isinstance(e, sympy.sign) else ops.mul(sigma, self._evaluate_packed(e.args[0], env, memo))
        else:
            raise NoSeries(type(e).__name__)
        memo[e] = v
        return v

    def _inv_packed(self, a):
        """:meth:`inv` on a packed series (SingularPoint when a(0) = 0)."""
        return self._ops().inv(a, self._inverse_value(a.v[0]))

    def _powi_packed(self, a, k: int):
        """:meth:`powi` on a packed series (the same square-and-multiply)."""
        if k < 0:
            return self._powi_packed(self._inv_packed(a), -k)
        ops = self._ops()
        return _power(a, k, ops.mul, ops.const(1, self.T))

    def _inverses_to(self, T: int) -> List[int]:
        """[0, 1/1, …, 1/(T−1)] in GF(p)."""
        inv = self._inverse_integers()
        return [0] + (inv[:T - 1] if len(inv) >= T - 1 else [self.inv_int(k) for k in range(1, T)])

    def trajectory(self) -> Dict:
        """Series of the states along the generic solution (:meth:`_trajectory`), remembered for the
        same system and point objects, truncation and options (GF(p) only): the certificate of each
        candidate output of a search, the value-based decompositions and the tangent ranks at a point
        share one Picard iteration.  The same series (a function of those alone: the point's values
        and its tower, whose atoms were met at the first computation); a new dict each call (callers
        add input series to it).  A bounded memo (``TRAJECTORY_MEMO`` entries) holding its system and
        point, so that their ids stay theirs."""
        if type(self) is not SeriesEval:
            return self._trajectory()
        key = (id(self.system), id(self.pt), self.T, self.jet_depth, self.gradients, self.unknown_constants)
        hit = _TRAJECTORIES.get(key)
        if hit is None or hit[0] is not self.system or hit[1] is not self.pt:
            if len(_TRAJECTORIES) >= TRAJECTORY_MEMO:
                _TRAJECTORIES.clear()
            hit = _TRAJECTORIES[key] = (self.system, self.pt, self._trajectory())
        return dict(hit[2])

    def _trajectory(self) -> Dict:
        """Series of the states along the generic solution (Picard iteration x ← x0 + ∫ f(x, u)).

        Each step makes one more Taylor coefficient exact (the k-th coefficient of f(x, u) only
        involves those of order ≤ k of x): after the first step (at the full order, where every
        NoSeries / SingularPoint condition shows, as they depend on the values at t = 0 and the
        shape of f only) x is exact to order 1, and step i only needs the series to order i + 1,
        so it runs at that truncation.  The coefficients are the exact truncated Taylor
        coefficients, whatever the truncation schedule.  In GF(p) on packed series, the same
        coefficients are computed once each, order after order (:mod:`flatcli.kernel.online_series`),
        where f has only the nodes that evaluation handles.
        """
        if type(self) is SeriesEval and self.p == PRIME and self.T >= 3:     # GF(p); logs: None
            out = online_trajectory(self)
            if out is not None:
                return out
        env, x0 = self.initial_states()
        states = list(self.system.states)
        fs = [sympy.sympify(f) for f in self.system.f]
        full = self.T
        xs = self._picard_step(states, fs, env, x0)            # exact to order 1
        inputs = {k: v for k, v in env.items() if k not in x0}  # the input series (full order)
        try:
            for top in range(3, full + 1):                      # x exact to order top - 2 → top - 1
                self.T = top
                env = {k: v[:top] for k, v in inputs.items()}
                env.update((s_, xs[s_][:top - 1] + [self._zero()]) for s_ in states)
                xs = self._picard_step(states, fs, env, x0)
        finally:
            self.T = full
        out = dict(inputs)
        out.update(xs)
        return out

    def initial_states(self) -> Tuple[Dict, Dict]:
        """(env, x0): the states as constant series (Picard's starting point) and their values at
        t = 0 as dual numbers (gradient: the unit vector of the state)."""
        env: Dict = {}
        x0 = {}
        for i, s_ in enumerate(self.system.states):
            c = self._zero()
            c[0] = self.pt.value_mod(s_)
            if self.gradients:
                c[i + 1] = 1
            x0[s_] = c
            env[s_] = [c] + [self._zero() for _ in range(self.T - 1)]
        return env, x0

    def _picard_step(self, states, fs, env: Dict, x0: Dict) -> Dict:
        """x0 + ∫ f(x, u) for every state, at the current truncation ``self.T`` (``env`` gets the
        input series it needs)."""
        memo: Dict = {}
        return {s_: self.integ(self._known(self.evaluate(f, env, memo)), x0[s_]) for s_, f in zip(states, fs)}

    def jet_rows(self, outputs: Sequence[sympy.Expr]) -> List[List[List[int]]]:
        """rows[k][i] = gradient of y_i^(k) at the point (k = 0 .. order)."""
        env = self.trajectory()
        memo: Dict = {}
        series = [self.evaluate(sympy.sympify(y), dict(env), memo) for y in outputs]
        rows = []
        fact = 1
        for k in range(self.T):
            rows.append([r for ser in series for r in self._gradient_rows(ser[k], fact)])
            fact *= (k + 1)
        return rows

    def _gradient_rows(self, d, fact: int) -> List[List[int]]:
        """The rows that span (over GF(p)) the gradient of d times ``fact``: the gradient itself."""
        return [[g * fact % self.p for g in d[1:]]]

    def field_dual(self, d) -> list:
        """The dual number d as [value, ∂/∂z_1, ...] of elements of the coefficient field (ints of
        GF(p) here; GF(p^L) elements in kernel/series_ext.py), for GF(p) code that reads values."""
        return d


