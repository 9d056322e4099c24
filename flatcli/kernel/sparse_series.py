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
once) instead of one full elimination per order; :func:`sparse_nullspace_q` is the exact kernel
over Q of sparse rows (the annihilator of a flag level of hundreds of coordinate fields).
"""
from __future__ import annotations

from fractions import Fraction
from operator import mul
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..model import split_jet
from .field_echelon import subtract_scaled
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


def _accumulate(acc: Dict[int, int], c: int, grad: Dict[int, int]) -> None:
    """acc += c·grad in place, without reduction mod p (done once by :func:`_reduced`)."""
    for j, x in grad.items():
        acc[j] = acc.get(j, 0) + c * x


def _reduced(val: int, acc: Dict[int, int]) -> Dual:
    return val % PRIME, {j: r for j, r in ((j, x % PRIME) for j, x in acc.items()) if r}


def _convolution(a: Sequence[Dual], b: Sequence[Dual], lo: int, k: int) -> Dual:
    """Σ_{j=lo..k} a_j·b_(k−j) of dual numbers (Cauchy product of Taylor coefficients), summed in
    one accumulator: each term costs its gradients' sizes (no copy of the partial sum)."""
    val, acc = 0, {}
    na, nb = len(a), len(b)
    for j in range(lo, min(k, na - 1) + 1):
        if k - j >= nb:
            continue
        (x0, xg), (y0, yg) = a[j], b[k - j]
        if x0:
            val += x0 * y0
            _accumulate(acc, x0, yg)
        if y0:
            _accumulate(acc, y0, xg)
    return _reduced(val, acc)


def _is_zero(a: Dual) -> bool:
    return not a[0] and not a[1]


class _Node:
    __slots__ = ("kind", "args", "data", "coefs", "const", "need", "pos", "step")

    def __init__(self, kind: str, args=(), data=None, const: bool = False):
        self.kind, self.args, self.data, self.const = kind, tuple(args), data, const
        self.coefs: List[Dual] = []
        self.need = -1          # the highest Taylor coefficient the outputs need (-1: none)
        self.pos = -1           # the place in the topological order (states: -1)
        self.step = None        # values only: k -> coefficient k (built on first use)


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
        self._pending: List[_Node] = []         # values only: nodes whose need was raised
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
        node.pos = len(self._order)
        self._order.append(node)
        return node

    def _op(self, kind, args, data=None) -> _Node:
        node = _Node(kind, args, data, const=all(a.const for a in args))
        node.pos = len(self._order)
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
            val, acc = 0, {}
            for a in node.args:
                x = self._coef(a, k)
                val += x[0]
                _accumulate(acc, 1, x[1])
            return _reduced(val, acc)
        if kind == "mul":
            a, b = node.args
            if a.const:
                return _dscale(self._coef(a, 0)[0], self._coef(b, k))
            if b.const:
                return _dscale(self._coef(b, 0)[0], self._coef(a, k))
            return _convolution(a.coefs, b.coefs, 0, k)
        if kind == "inv":
            (a,) = node.args
            a0 = self._coef(a, 0)
            r0 = (_inv(a0[0]), {})
            inv0 = (r0[0], _dscale(-r0[0] * r0[0], (0, a0[1]))[1])       # 1/(v + gε) = 1/v - g/v² ε
            if k == 0:
                return inv0
            return _dscale(-1, _dmul(_convolution(a.coefs, node.coefs, 1, k), inv0))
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
            if node.need >= k and len(node.coefs) == k:
                node.coefs.append(self._next(node, k))

    def _states_in(self, root: _Node) -> set:
        """The indices of the states occurring in a node's DAG."""
        out, seen, stack = set(), set(), [root]
        while stack:
            node = stack.pop()
            if id(node) in seen:
                continue
            seen.add(id(node))
            if node.kind == "state":
                out.add(node.data)
            stack.extend(node.args)
        return out

    def _set_needs(self, ys: Sequence[_Node]) -> None:
        """How far each node's series is needed for y, ..., y^(T-1): coefficient k of state i needs
        coefficient k − 1 of f_i, and an operation needs its arguments as far as itself.  A state
        at distance d from the outputs in the graph i → (states of f_i) is needed to T − 1 − d
        (a chain's x_i to T − i instead of T: half the work; the values are unchanged)."""
        top = self.T - 1
        dist: Dict[int, int] = {i: 0 for y in ys for i in self._states_in(y)}
        frontier = sorted(dist)
        while frontier:
            nxt = []
            for i in frontier:
                for j in sorted(self._states_in(self._f[i])):
                    if j not in dist:
                        dist[j] = dist[i] + 1
                        nxt.append(j)
            frontier = nxt
        for i, s in enumerate(self._states):
            s.need = top - dist[i] if i in dist else -1
        for y in ys:
            y.need = top if y.kind != "state" else y.need
        for i, f in enumerate(self._f):
            if f.kind != "state":
                f.need = max(f.need, self._states[i].need - 1)
        for node in reversed(self._order):
            for a in node.args:
                if a.kind != "state" and a.need < node.need:
                    a.need = node.need

    def jet_rows(self, outputs: Sequence[sympy.Expr]) -> List[List[Dict[int, int]]]:
        """rows[k][i] = gradient of y_i^(k) at the point (k = 0 .. order), sparse.  Each node's
        series is computed only as far as the outputs need it (:meth:`_set_needs`)."""
        ys = [self._compile(sympy.sympify(y)) for y in outputs]
        order = self._order
        self._set_needs(ys)
        for k in range(self.T):
            ik = _inv(k) if k else 0           # one inverse per order, shared by the states
            for i, s in enumerate(self._states):
                if s.need < k:
                    continue
                if k == 0:
                    s.coefs.append((self.pt.value_mod(self.system.states[i]) % PRIME, {i: 1}))
                else:
                    s.coefs.append(_dscale(ik, self._coef(self._f[i], k - 1)))
            self._advance(order, k)
        rows, fact = [], 1
        for k in range(self.T):
            rows.append([{c: g * fact % PRIME for c, g in self._coef(y, k)[1].items()} for y in ys])
            fact = fact * (k + 1) % PRIME
        return rows

    # -- values only -------------------------------------------------------------------
    def require(self, exprs: Sequence[sympy.Expr]) -> None:
        """Compile ``exprs`` (raises NoSeries when one is outside the evaluator)."""
        for e in exprs:
            self._compile(sympy.sympify(e))

    def value_node(self, e: sympy.Expr, c: Optional[sympy.Symbol] = None):
        """A handle on the value series of e, or of ∂e/∂c when c (a state or input jet) is given:
        ∂e/∂c is differentiated on the expression DAG (:meth:`_partial`), not by sympy.  Values
        only: do not mix with :meth:`jet_rows` on one instance."""
        node = self._compile(sympy.sympify(e))
        if c is not None:
            node = self._partial(node, c, {}) or self._leaf("const", 0, True)
        return node

    @staticmethod
    def is_constant(handle) -> bool:
        """Whether the handle's series is a constant (no Taylor coefficient beyond the 0th)."""
        return handle.const

    def value_series(self, handle, r: int) -> List[int]:
        """Taylor coefficients 0..r of the handle's value along the trajectory (Taylor mode as in
        :meth:`jet_rows`, Griewank–Walther §13.2, values only), computed on demand: a node, and the
        states and nodes it depends on, only as far as some demand so far needed them (the
        coefficient k of a state needs coefficient k − 1 of its right-hand side)."""
        if handle.const:
            if not handle.coefs:
                self._raise(handle, 0)
                self._compute()
            return [handle.coefs[0]] + [0] * r
        if handle.need < r:
            self._raise(handle, r)
            self._compute()
        return handle.coefs[:r + 1]

    def _raise(self, node: _Node, r: int) -> None:
        """Raise the needs of ``node`` to r and of what it depends on accordingly."""
        stack = [(node, r)]
        pending = self._pending
        while stack:
            nd, r = stack.pop()
            if nd.need >= r:
                continue
            nd.need = r
            pending.append(nd)
            if nd.kind == "state":
                if r >= 1:
                    stack.append((self._f[nd.data], r - 1))
            else:
                stack.extend((a, r) for a in nd.args)

    def _compute(self) -> None:
        """Compute every pending node to its need, in lockstep over the orders (states first, then
        the operations in topological order)."""
        todo = {id(n): n for n in self._pending if len(n.coefs) <= n.need}
        self._pending = []
        if not todo:
            return
        states = sorted((n for n in todo.values() if n.kind == "state"), key=lambda n: n.data)
        ops = sorted((n for n in todo.values() if n.kind != "state"), key=lambda n: n.pos)
        k = min(len(n.coefs) for n in todo.values())
        while states or ops:
            states = [n for n in states if n.need >= k]
            ops = [n for n in ops if n.need >= k]
            ik = _inv(k) if k else 0
            for n in states:
                if len(n.coefs) == k:
                    n.coefs.append(self.pt.value_mod(self.system.states[n.data]) % PRIME if k == 0
                                   else self._f[n.data].coefs[k - 1] * ik % PRIME)
            for n in ops:
                if len(n.coefs) == k:
                    if k == 0:
                        n.coefs.append(self._next_value(n, 0))
                    else:
                        if n.step is None:
                            n.step = self._value_step(n)
                        n.coefs.append(n.step(k))
            k += 1

    def _partial(self, node: _Node, c: sympy.Symbol, memo: Dict[int, Optional[_Node]]) -> Optional[_Node]:
        """The node of ∂node/∂c for a state or input-jet symbol c (None when it is 0): the sum and
        product rules and ∂(1/a) = −(1/a)²·∂a, on the DAG (shared subexpressions stay shared)."""
        key = id(node)
        if key in memo:
            return memo[key]
        kind, out = node.kind, None
        if kind == "state":
            out = self._leaf("const", 1, True) if self.system.states[node.data] == c else None
        elif kind == "input":
            out = self._leaf("const", 1, True) if node.data == c else None
        elif kind == "add":
            parts = [d for d in (self._partial(a, c, memo) for a in node.args) if d is not None]
            out = parts[0] if len(parts) == 1 else (self._op("add", parts) if parts else None)
        elif kind == "mul":
            a, b = node.args
            da, db = self._partial(a, c, memo), self._partial(b, c, memo)
            parts = ([self._times(da, b)] if da is not None else []) + \
                    ([self._times(a, db)] if db is not None else [])
            out = parts[0] if len(parts) == 1 else (self._op("add", parts) if parts else None)
        elif kind == "inv":
            da = self._partial(node.args[0], c, memo)
            if da is not None:
                sq = self._op("mul", (node, node))
                out = self._op("mul", (self._leaf("const", PRIME - 1, True), self._op("mul", (sq, da))))
        memo[key] = out
        return out

    def _times(self, a: _Node, b: _Node) -> _Node:
        """a·b, without the product node when a factor is the constant 1 (a partial derivative's
        product rule meets ∂x/∂x = 1 at every state)."""
        for x, y in ((a, b), (b, a)):
            if x.kind == "const" and x.data == 1:
                return y
        return self._op("mul", (a, b))

    def _value_step(self, node: _Node):
        """k -> coefficient k of a non-constant node (k ≥ 1, its arguments known to order k), as a
        closure over the coefficient lists (no dispatch on the node's kind at every order)."""
        kind, out = node.kind, node.coefs
        if node.const:
            return lambda k: 0
        if kind == "input":
            return lambda k: self._input_coef(node.data, k)[0]
        if kind == "add":
            lists = [a.coefs for a in node.args]
            return lambda k: sum(c[k] for c in lists) % PRIME
        if kind == "mul":
            a, b = node.args
            if a.const or b.const:
                c, series = (a.coefs[0], b.coefs) if a.const else (b.coefs[0], a.coefs)
                return lambda k: c * series[k] % PRIME
            x, y = a.coefs, b.coefs
            return lambda k: sum(map(mul, x[:k + 1], y[k::-1])) % PRIME
        if kind == "inv":
            x = node.args[0].coefs
            return lambda k: -out[0] * sum(map(mul, x[1:k + 1], out[k - 1::-1])) % PRIME
        return lambda k: self._next_value(node, k)

    def _next_value(self, node: _Node, k: int) -> int:
        """Coefficient k of a node's value series (its arguments known to order k)."""
        kind = node.kind
        if node.const:
            return self._const_value_only(node) if k == 0 else 0
        if kind == "input":
            return self._input_coef(node.data, k)[0]
        if kind == "add":
            return sum(a.coefs[k] for a in node.args) % PRIME
        if kind == "mul":
            a, b = node.args
            if a.const:
                return a.coefs[0] * b.coefs[k] % PRIME
            if b.const:
                return b.coefs[0] * a.coefs[k] % PRIME
            return sum(map(mul, a.coefs[:k + 1], b.coefs[k::-1])) % PRIME
        if kind == "inv":
            a, r = node.args[0].coefs, node.coefs
            if k == 0:
                return _inv(a[0])
            return -r[0] * sum(map(mul, a[1:k + 1], r[k - 1::-1])) % PRIME
        raise NoSeries(kind)

    def _const_value_only(self, node: _Node) -> int:
        if node.kind == "add":
            return sum(a.coefs[0] for a in node.args) % PRIME
        if node.kind == "mul":
            a, b = node.args
            return a.coefs[0] * b.coefs[0] % PRIME
        if node.kind == "inv":
            return _inv(node.args[0].coefs[0])
        return node.data


def _subtract_mod(r: Dict[int, int], f: int, b: Dict[int, int]) -> None:
    """r −= f·b in place over GF(p) (zero entries removed)."""
    for j, y in b.items():
        z = (r.get(j, 0) - f * y) % PRIME
        if z:
            r[j] = z
        else:
            r.pop(j, None)


class SparseEchelon:
    """An echelon basis of sparse rows over GF(p): each basis row is normalized to 1 at its
    pivot, the smallest column of the row, and pivots are distinct.  A row is reduced by
    subtracting the basis row of its smallest column while that column is a pivot; it lies in
    the span iff it reduces to zero (distinct leading columns)."""

    def __init__(self):
        self.basis: Dict[int, Dict[int, int]] = {}

    @property
    def rank(self) -> int:
        """The number of basis rows."""
        return len(self.basis)

    def _reduce(self, row: Dict[int, int]) -> Optional[Tuple[int, Dict[int, int]]]:
        r = {c: x % PRIME for c, x in row.items() if x % PRIME}
        while r:
            c = min(r)
            b = self.basis.get(c)
            if b is None:
                return c, r
            _subtract_mod(r, r[c], b)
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
        """Whether the sparse row lies in the span of the basis."""
        return self._reduce(row) is None

    def reduced(self) -> Dict[int, Dict[int, int]]:
        """The reduced row echelon form of the basis, {pivot: row} (each row 0 at the other pivots):
        back substitution from the last pivot, the rows of larger pivots being reduced already."""
        out = {c: dict(b) for c, b in self.basis.items()}
        for piv in sorted(out, reverse=True):
            b = out[piv]
            for q in sorted(c for c in b if c != piv and c in out):
                f = b.get(q)
                if f:
                    _subtract_mod(b, f, out[q])
        return out

    def copy(self) -> "SparseEchelon":
        """A copy that can be extended independently (basis rows are shared, never mutated)."""
        out = SparseEchelon()
        out.basis = dict(self.basis)            # rows are never mutated once inserted
        return out


def sparse_row(dense: Sequence[int]) -> Dict[int, int]:
    """The dense row as {column: nonzero value mod PRIME}."""
    return {c: x % PRIME for c, x in enumerate(dense) if x % PRIME}


def sparse_nullspace_q(rows: Sequence[Dict[int, Fraction]], ncols: int) -> List[List[Fraction]]:
    """The right kernel of exact rational sparse rows ({column: nonzero value}), as
    :func:`~flatcli.kernel.generic.nullspace_at` returns it: one vector per free column f of the
    reduced row echelon form R (ascending), with v_f = 1, v_p = −R[p][f] at the pivot columns and
    0 elsewhere.  The reduced echelon form is unique, so the vectors are those of the dense
    Gauss-Jordan; here each row is reduced once against an echelon basis keyed by pivot (the
    smallest column), then the basis is back-substituted from the last pivot: work proportional to
    the nonzero entries (a level of coordinate fields: linear), not ncols³."""
    basis: Dict[int, Dict[int, Fraction]] = {}
    for row in rows:
        r = {c: x for c, x in row.items() if x}
        while r:
            c = min(r)
            b = basis.get(c)
            if b is None:
                f = r[c]
                basis[c] = {j: x / f for j, x in r.items()}
                break
            subtract_scaled(r, r[c], b)
    pivots = sorted(basis)
    for p in reversed(pivots):          # rows of larger pivots are reduced already
        b = basis[p]
        for q in sorted(c for c in b if c != p and c in basis):
            f = b.get(q)
            if f:
                subtract_scaled(b, f, basis[q])
    pivset = set(pivots)
    out = []
    for f in (c for c in range(ncols) if c not in pivset):
        v = [Fraction(0)] * ncols
        v[f] = Fraction(1)
        for p in pivots:
            x = basis[p].get(f)
            if x:
                v[p] = -x
        out.append(v)
    return out
