"""Sparse Taylor-mode jets and sparse echelon forms in GF(p), for systems with many states.

The flat-output certificate (DESIGN §2.5) needs the gradients of y, ẏ, …, y^(K) at a generic
point of the jet space.  :class:`~flatcli.kernel.series.SeriesEval` gets them by Picard
iteration on dense gradient vectors: T iterations of a T-term series with N-component
gradients for each of n states, O(n·T²·N) — about n⁴ for a chain of n integrators.  Here the
same Taylor coefficients are computed *once each*, in order (Taylor mode: x_i[k+1] =
f_i[k]/(k+1), and f_i[k] needs only coefficients ≤ k of its arguments; Griewank–Walther,
*Evaluating Derivatives*, 2nd ed. 2008, §13.2), with gradients as dicts of their nonzero
entries.  For a sparse system (chains, Brunovsky forms, block-triangular systems) a gradient
has a few entries, so a chain costs O(n·T) instead of O(n⁴).

The values are those of SeriesEval at the same point (``value_mod`` of the states and input
jets, u(t) = Σ u^(j) t^j / j!), so the ranks, and so the certificate, are the same.  Only
polynomial and rational expressions with rational coefficients are handled (other atoms raise
:class:`~flatcli.kernel.series.NoSeries`, and the caller uses SeriesEval).

:class:`SparseEchelon` keeps an echelon basis of sparse rows mod p, so that the ranks of the
growing Jacobians J_0 ⊂ J_1 ⊂ … of the certificate are found incrementally (each row reduced
once) instead of one full elimination per order.
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..model import split_jet
from .generic import PRIME, SingularPoint
from .jets import ExplicitSystem, input_jet
from .series import NoSeries

Dual = Tuple[int, Dict[int, int]]       # (value, gradient: column -> nonzero entry), mod PRIME
ZERO_DUAL: Dual = (0, {})


def _inv(v: int) -> int:
    v %= PRIME
    if not v:
        raise SingularPoint("division by zero")
    return pow(v, PRIME - 2, PRIME)


def _dadd(a: Dual, b: Dual) -> Dual:
    if not b[1]:
        return ((a[0] + b[0]) % PRIME, a[1])
    g = dict(a[1])
    for c, x in b[1].items():
        y = (g.get(c, 0) + x) % PRIME
        if y:
            g[c] = y
        else:
            g.pop(c, None)
    return ((a[0] + b[0]) % PRIME, g)


def _dscale(c: int, a: Dual) -> Dual:
    c %= PRIME
    if not c:
        return ZERO_DUAL
    return (a[0] * c % PRIME, {k: x * c % PRIME for k, x in a[1].items()})


def _dmul(a: Dual, b: Dual) -> Dual:
    """(a0 + a'ε)(b0 + b'ε) = a0 b0 + (a0 b' + b0 a')ε."""
    if not a[1]:
        return _dscale(a[0], b)
    if not b[1]:
        return _dscale(b[0], a)
    return _dadd(_dscale(a[0], b), (0, _dscale(b[0], (0, a[1]))[1]))


def _is_zero(a: Dual) -> bool:
    return not a[0] and not a[1]


class _Node:
    __slots__ = ("kind", "args", "data", "coefs", "const")

    def __init__(self, kind: str, args=(), data=None, const: bool = False):
        self.kind, self.args, self.data, self.const = kind, tuple(args), data, const
        self.coefs: List[Dual] = []


class SparseTaylor:
    """Gradients of output derivatives along the generic trajectory, sparse (see module doc).

    ``order``, ``jet_depth``, the coordinates and their order are those of SeriesEval, so that
    column c of a row is the same jet coordinate in both."""

    def __init__(self, system: ExplicitSystem, point, order: int, jet_depth: int):
        self.system, self.pt = system, point
        self.T = order + 1
        self.coords: List[sympy.Symbol] = list(system.states)
        for k in range(jet_depth + 1):
            self.coords += [input_jet(u, k) for u in system.inputs]
        self.index = {c: i for i, c in enumerate(self.coords)}
        self.N = len(self.coords)
        self._bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
        self._state_index = {s: i for i, s in enumerate(system.states)}
        self._memo: Dict[sympy.Expr, _Node] = {}
        self._order: List[_Node] = []          # topological order of the non-state nodes
        self._states = [_Node("state", data=i) for i in range(len(system.states))]
        self._f = [self._compile(sympy.sympify(e)) for e in system.f]

    # -- compilation of the expression DAG ---------------------------------------------
    def _compile(self, e: sympy.Expr) -> _Node:
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        node = self._build(e)
        self._memo[e] = node
        return node

    def _leaf(self, kind, data=None, const=False) -> _Node:
        node = _Node(kind, data=data, const=const)
        self._order.append(node)
        return node

    def _op(self, kind, args, data=None) -> _Node:
        node = _Node(kind, args, data, const=all(a.const for a in args))
        self._order.append(node)
        return node

    def _build(self, e: sympy.Expr) -> _Node:
        if e.is_Rational:
            return self._leaf("const", int(e.p) * _inv(int(e.q)) % PRIME, True)
        if e.is_Symbol:
            i = self._state_index.get(e)
            if i is not None:
                return self._states[i]
            base, k = split_jet(e)
            if base in self._bases and k >= self._bases[base]:
                return self._leaf("input", e)
            return self._leaf("const", self.pt.value_mod(e), True)
        if e.is_Add or e.is_Mul:
            kids = [self._compile(a) for a in e.args]
            if e.is_Add:
                return self._op("add", kids)
            node = kids[0]
            for k in kids[1:]:
                node = self._op("mul", (node, k))
            return node
        if e.is_Pow and e.args[1].is_Integer:
            b, x = self._compile(e.args[0]), int(e.args[1])
            if x < 0:
                b, x = self._op("inv", (b,)), -x
            return self._power(b, x)
        raise NoSeries(f"{type(e).__name__} in the sparse series")

    def _power(self, b: _Node, x: int) -> _Node:
        """b**x (x ≥ 0) by repeated squaring, as binary product nodes."""
        if x == 0:
            return self._leaf("const", 1, True)
        out = None
        while x:
            if x & 1:
                out = b if out is None else self._op("mul", (out, b))
            x >>= 1
            if x:
                b = self._op("mul", (b, b))
        return out

    # -- Taylor coefficients, in order -------------------------------------------------
    def _coef(self, node: _Node, k: int) -> Dual:
        c = node.coefs
        return c[k] if k < len(c) else ZERO_DUAL

    def _next(self, node: _Node, k: int) -> Dual:
        kind = node.kind
        if node.const:
            return self._const_value(node) if k == 0 else ZERO_DUAL
        if kind == "input":
            return self._input_coef(node.data, k)
        if kind == "add":
            out = ZERO_DUAL
            for a in node.args:
                out = _dadd(out, self._coef(a, k))
            return out
        if kind == "mul":
            a, b = node.args
            if a.const:
                return _dscale(self._coef(a, 0)[0], self._coef(b, k))
            if b.const:
                return _dscale(self._coef(b, 0)[0], self._coef(a, k))
            out = ZERO_DUAL
            for j in range(k + 1):
                x, y = self._coef(a, j), self._coef(b, k - j)
                if not _is_zero(x) and not _is_zero(y):
                    out = _dadd(out, _dmul(x, y))
            return out
        if kind == "inv":
            (a,) = node.args
            a0 = self._coef(a, 0)
            r0 = (_inv(a0[0]), {})
            inv0 = (r0[0], _dscale(-r0[0] * r0[0], (0, a0[1]))[1])       # 1/(v + gε) = 1/v - g/v² ε
            if k == 0:
                return inv0
            acc = ZERO_DUAL
            for j in range(1, k + 1):
                x, y = self._coef(a, j), self._coef(node, k - j)
                if not _is_zero(x) and not _is_zero(y):
                    acc = _dadd(acc, _dmul(x, y))
            return _dscale(-1, _dmul(acc, inv0))
        raise NoSeries(kind)

    def _const_value(self, node: _Node) -> Dual:
        """The value of a constant operation node (its arguments' coefficient 0)."""
        if node.kind == "add":
            return (sum(self._coef(a, 0)[0] for a in node.args) % PRIME, {})
        if node.kind == "mul":
            a, b = node.args
            return (self._coef(a, 0)[0] * self._coef(b, 0)[0] % PRIME, {})
        if node.kind == "inv":
            return (_inv(self._coef(node.args[0], 0)[0]), {})
        return (node.data, {})

    def _input_coef(self, sym: sympy.Symbol, k: int) -> Dual:
        """Coefficient k of u(t) = Σ u^(j) t^j / j!: (u^(k)/k!, e_{u^(k)}/k!)."""
        c = input_jet(sym, k)
        idx = self.index.get(c)
        if idx is None:
            raise NoSeries("input jet beyond the evaluated depth")
        fact = 1
        for j in range(2, k + 1):
            fact = fact * j % PRIME
        ik = _inv(fact)
        return (self.pt.value_mod(c) * ik % PRIME, {idx: ik})

    def _advance(self, nodes: Sequence[_Node], k: int) -> None:
        for node in nodes:
            if len(node.coefs) == k:
                node.coefs.append(self._next(node, k))

    def jet_rows(self, outputs: Sequence[sympy.Expr]) -> List[List[Dict[int, int]]]:
        """rows[k][i] = gradient of y_i^(k) at the point (k = 0 .. order), sparse."""
        ys = [self._compile(sympy.sympify(y)) for y in outputs]
        order = self._order
        for k in range(self.T):
            for i, s in enumerate(self._states):
                if k == 0:
                    s.coefs.append((self.pt.value_mod(self.system.states[i]) % PRIME, {i: 1}))
                else:
                    s.coefs.append(_dscale(_inv(k), self._coef(self._f[i], k - 1)))
            self._advance(order, k)
        rows, fact = [], 1
        for k in range(self.T):
            rows.append([{c: g * fact % PRIME for c, g in self._coef(y, k)[1].items()} for y in ys])
            fact = fact * (k + 1) % PRIME
        return rows


class SparseEchelon:
    """An echelon basis of sparse rows over GF(p): each basis row is normalized to 1 at its
    pivot, the smallest column of the row, and pivots are distinct.  A row is reduced by
    subtracting the basis row of its smallest column while that column is a pivot; it lies in
    the span iff it reduces to zero (distinct leading columns)."""

    def __init__(self):
        self.basis: Dict[int, Dict[int, int]] = {}

    @property
    def rank(self) -> int:
        return len(self.basis)

    def _reduce(self, row: Dict[int, int]) -> Optional[Tuple[int, Dict[int, int]]]:
        r = {c: x % PRIME for c, x in row.items() if x % PRIME}
        while r:
            c = min(r)
            b = self.basis.get(c)
            if b is None:
                return c, r
            f = r[c]
            for j, y in b.items():
                z = (r.get(j, 0) - f * y) % PRIME
                if z:
                    r[j] = z
                else:
                    r.pop(j, None)
        return None

    def add(self, row: Dict[int, int]) -> bool:
        """Insert the row; True iff it was independent of the basis."""
        red = self._reduce(row)
        if red is None:
            return False
        c, r = red
        iv = _inv(r[c])
        self.basis[c] = {j: x * iv % PRIME for j, x in r.items()}
        return True

    def in_span(self, row: Dict[int, int]) -> bool:
        return self._reduce(row) is None

    def copy(self) -> "SparseEchelon":
        out = SparseEchelon()
        out.basis = dict(self.basis)            # rows are never mutated once inserted
        return out


def sparse_row(dense: Sequence[int]) -> Dict[int, int]:
    return {c: x % PRIME for c, x in enumerate(dense) if x % PRIME}
