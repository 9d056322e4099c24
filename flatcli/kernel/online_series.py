"""The generic trajectory of :class:`flatcli.kernel.series.SeriesEval` coefficient by coefficient.

Picard's iteration x ← x0 + ∫ f(x, u) (:meth:`SeriesEval._trajectory`) makes one more Taylor
coefficient exact per step and evaluates the whole of f at every step: T steps for T coefficients.
But the t^k coefficient of every subexpression of f only involves the coefficients of order ≤ k of
its arguments, and x_k = (f(x, u))_{k−1} / k, so the coefficients can be computed in the order
k = 0, 1, …, each node's from those already known (the "online" evaluation of power series):
every coefficient of every node once.  The numbers are the exact truncated Taylor coefficients,
the ones Picard's iteration ends with (its docstring), so the trajectory is the same series.

Dual numbers are (value, packed gradient block) pairs in GF(p) (:mod:`flatcli.kernel.packed_series`).
The nodes handled: rationals, coordinates (states, input jets, other symbols at their point
values), sums, products, integer powers (square-and-multiply, inverses), sin, cos, tan, exp; any
other node (log, atan, radicals, |·|, an unknown function) leaves the trajectory to Picard's
iteration (None).  Every condition that raises (a zero denominator at the point, a value outside
the tower) depends on the values at t = 0 only; they are met in the first pass (k = 0), node after
node in the order of :meth:`SeriesEval.evaluate`, so the same exception is raised first.
"""
from __future__ import annotations

from typing import Dict, List, Optional

import sympy

from .packed_series import PackedOps, masks, mpz, reduce_full, unpack

_SUPPORTED_FUNCS = (sympy.sin, sympy.cos, sympy.tan, sympy.exp)


def _supported(e: sympy.Expr, seen: set) -> bool:
    """Whether every node of ``e`` is one the online evaluation handles."""
    if e in seen:
        return True
    seen.add(e)
    if e.is_Rational or e.is_Symbol:
        return True
    if e.is_Add or e.is_Mul:
        return all(_supported(a, seen) for a in e.args)
    if e.is_Pow:
        b, x = e.args
        if x.is_Integer:
            return _supported(b, seen)
        return b == sympy.E and _supported(x, seen)
    if isinstance(e, _SUPPORTED_FUNCS):
        return _supported(e.args[0], seen)
    return False


class _Online:
    """The nodes of f (post-order, memoised as in :meth:`SeriesEval.evaluate`) and their coefficients."""

    def __init__(self, ev, states, x0: Dict):
        self.ev = ev
        self.p = ev.p
        self.N = ev.N
        self.ops = PackedOps(ev.N)
        self.block = (mpz(1) << self.ops.stride) - 1
        self.nodes: List[list] = []          # [kind, args, coefficients: list of (v, g)]
        self.memo: Dict = {}
        self.f_nodes: List[int] = []
        self.state_nodes = {s: self._new("state", (i, self.ops.from_list([x0[s]]))) for i, s in enumerate(states)}
        self.inputs: Dict = {}               # input jet -> its list series (in the order met)

    def _new(self, kind: str, args) -> int:
        """A new node and its t^0 coefficient (where a zero denominator raises, in evaluation order)."""
        self.nodes.append([kind, args, []])
        idx = len(self.nodes) - 1
        self.coefficient(idx, 0)
        return idx

    def _mul_node(self, a: int, b: int) -> int:
        return self._new("mul", (a, b))

    def build(self, e: sympy.Expr) -> int:
        """The node of ``e`` (values at t = 0 computed here, in the order of ``evaluate``)."""
        hit = self.memo.get(e)
        if hit is not None:
            return hit
        ev = self.ev
        if e.is_Rational:
            n = self._const(int(e.p) * ev.inv_int(int(e.q)))
        elif e.is_Symbol:
            if e in self.state_nodes:
                n = self.state_nodes[e]
            elif ev.is_input_jet(e):
                if e not in self.inputs:
                    self.inputs[e] = ev.input_series(e)
                s = self.ops.from_list(self.inputs[e])
                n = self._new("input", (s,))
            else:
                n = self._const(ev.pt.value_mod(e))
        elif e.is_Add or e.is_Mul:
            kids = [self.build(a) for a in e.args]
            if e.is_Add:
                n = self._new("add", tuple(kids))
            else:
                n = kids[0]
                for k in kids[1:]:
                    n = self._mul_node(n, k)
        elif e.is_Pow and e.args[1].is_Integer:
            n = self._power(self.build(e.args[0]), int(e.args[1]))
        elif e.is_Pow or isinstance(e, sympy.exp):
            arg = e.args[1] if e.is_Pow else e.args[0]
            g = self.build(arg)
            n = self._new("exp", (g, ev._exp0(arg)))
        else:                                       # sin, cos, tan
            arg = e.args[0]
            g = self.build(arg)
            c0v, s0v = ev._circle(arg)
            sc = self._new("sincos", (g, s0v, c0v))
            S, C = self._new("pick", (sc, 0)), self._new("pick", (sc, 1))
            n = S if isinstance(e, sympy.sin) else C if isinstance(e, sympy.cos) else \
                self._mul_node(S, self._new("inv", (C,)))
        self.memo[e] = n
        return n

    def _const(self, v: int) -> int:
        return self._new("const", (v % self.p,))

    def _power(self, a: int, k: int) -> int:
        """a**k by the square-and-multiply of :meth:`SeriesEval.powi` (k < 0: of 1/a)."""
        if k < 0:
            return self._power(self._new("inv", (a,)), -k)
        out = self._const(1)
        base = a
        while k:
            if k & 1:
                out = self._mul_node(out, base)
            k >>= 1
            if k:
                base = self._mul_node(base, base)
        return out

    # -- the coefficient t^k of each node ------------------------------------------------
    def coefficient(self, idx: int, k: int) -> None:
        """Append the t^k coefficient of node ``idx`` (those of order < k, and of order k of its
        arguments, known)."""
        p, N = self.p, self.N
        kind, args, cs = self.nodes[idx]
        C = [self.nodes[a][2] for a in args] if kind in ("add", "mul", "inv") else None
        if kind == "const":
            out = (args[0], mpz(0)) if k == 0 else (0, mpz(0))
        elif kind == "input":
            s = args[0]
            out = (s.v[k], (s.g >> (self.ops.stride * k)) & self.block if s.g else mpz(0))
        elif kind == "state":
            if k == 0:
                out = (args[1].v[0], args[1].g)
            else:
                fv, fg = self.nodes[self.f_nodes[args[0]]][2][k - 1]
                ik = self.ev._inverse_integers()[k - 1]
                out = (fv * ik % p, reduce_full(fg * ik, N) if fg else mpz(0))
        elif kind == "add":
            v = sum(c[k][0] for c in C) % p
            g = mpz(0)
            for c in C:
                g += c[k][1]
            out = (v, reduce_full(g, N) if g else g)
        elif kind == "mul":
            a, b = C
            out = self._conv(((1, a[i], b[k - i]) for i in range(k + 1)))
        elif kind == "inv":
            a = C[0]
            if k == 0:
                iv = self.ev._inverse_value(a[0][0])
                out = (iv, self._neg(reduce_full(a[0][1] * (iv * iv % p), N)) if a[0][1] else mpz(0))
            else:
                av, ag = self._conv(((1, a[j], cs[k - j]) for j in range(1, k + 1)))
                b0v, b0g = cs[0]
                t = ag * b0v + (b0g * av if av and b0g else 0)
                out = (-b0v * av % p, self._neg(reduce_full(t, N)) if t else mpz(0))
        elif kind == "exp":
            g = self.nodes[args[0]][2]
            if k == 0:
                e0 = args[1]
                out = (e0, reduce_full(g[0][1] * e0, N) if g[0][1] else mpz(0))
            else:
                ik = self.ev.inv_int(k)
                out = self._conv(((j * ik, g[j], cs[k - j]) for j in range(1, k + 1)))
        elif kind == "sincos":
            g = self.nodes[args[0]][2]
            s0, c0 = args[1], args[2]
            if k == 0:
                S0 = (s0, reduce_full(g[0][1] * c0, N) if g[0][1] else mpz(0))
                C0 = (c0, reduce_full(g[0][1] * (-s0 % p), N) if g[0][1] else mpz(0))
                out = (S0, C0)
            else:
                ik = self.ev.inv_int(k)
                S = self._conv(((j * ik, g[j], cs[k - j][1]) for j in range(1, k + 1)))
                Cc = self._conv(((-j * ik, g[j], cs[k - j][0]) for j in range(1, k + 1)))
                out = (S, Cc)
        else:                                       # pick: one of a sincos pair
            out = self.nodes[args[0]][2][k][args[1]]
        cs.append(out)

    def _conv(self, terms):
        """Σ c·(x ⊙ y) over ``terms`` = [(c, x, y)] of dual numbers (value, packed block), reduced."""
        p = self.p
        v = 0
        g = mpz(0)
        for c, (xv, xg), (yv, yg) in terms:
            a0, b0 = c * xv % p, c * yv % p
            v += a0 * yv
            if a0 and yg:
                g += yg * a0
            if b0 and xg:
                g += xg * b0
        return v % p, reduce_full(g, self.N) if g else mpz(0)

    def _neg(self, g):
        """−g for a reduced block."""
        return reduce_full(masks(self.N)[4] - g, self.N) if g else g

    def series(self, idx: int) -> List[List[int]]:
        """The coefficients of node ``idx`` as a list series of dual numbers."""
        N = self.N
        return [[v] + (unpack(g, N) if g else [0] * N) for v, g in self.nodes[idx][2]]


def online_trajectory(ev) -> Optional[Dict]:
    """The dict :meth:`SeriesEval._trajectory` returns (the input series met, then the states'), computed
    coefficient by coefficient (module docstring); None when f has a node this evaluation does not
    handle (the caller runs Picard's iteration)."""
    fs = [sympy.sympify(f) for f in ev.system.f]
    seen: set = set()
    if not all(_supported(f, seen) for f in fs):
        return None
    states = list(ev.system.states)
    _, x0 = ev.initial_states()
    on = _Online(ev, states, x0)
    on.f_nodes = [on.build(f) for f in fs]
    T = ev.T
    for k in range(1, T):
        # the last coefficient is only needed for the states (x_k = f_(k−1)/k)
        for idx in (range(len(on.nodes)) if k < T - 1 else on.state_nodes.values()):
            on.coefficient(idx, k)
    out = dict(on.inputs)
    for s_, n in on.state_nodes.items():
        out[s_] = on.series(n)
    return out
