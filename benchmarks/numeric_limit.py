"""The numeric limit of the derived benchmarks: the brackets of a flag evaluated at one point in
floating point by forward differentiation (issue 15 item 2).

The flags of the benchmark families are spanned by iterated brackets Z_k = ad_A^k B (the car
with trailers: A = the drive field ∂f/∂v, B = the steering field ∂f/∂w; a chain x' = f(x, u):
A = f, B = ∂u).  Their values at a point p, k = 0..K, by forward (Taylor) mode: the truncated
Taylor series of the integral curve x(t) of A through p (each coefficient from the lower ones,
O(K²) per operation), z_0 = B(x(t)), and z_(k+1) = z_k' − DA(x(t))·z_k, Z_k(p) = z_k(0).  Plain
floats, values only, one point, no rank decision: the least work that computes the same
brackets, the reference flatcli's time is compared with (flatcli computes them exactly in GF(p),
with their Jacobians, at the oracle's three points, and decides every rank).
"""
from __future__ import annotations

import math
import time
from typing import Dict, List, Sequence, Tuple

import sympy


class _Program:
    """Sympy expressions as a list of series operations (a DAG, common subexpressions once)."""

    def __init__(self, variables: Sequence[sympy.Symbol]):
        self.ops: List[tuple] = []
        self.index: Dict[sympy.Expr, int] = {}
        self.var = {v: self._op(("var", i)) for i, v in enumerate(variables)}

    def _op(self, op: tuple) -> int:
        self.ops.append(op)
        return len(self.ops) - 1

    def node(self, e: sympy.Expr) -> int:
        e = sympy.sympify(e)
        hit = self.index.get(e)
        if hit is not None:
            return hit
        if e in self.var:
            out = self.var[e]
        elif e.is_Number:
            out = self._op(("const", float(e)))
        elif e.is_Add or e.is_Mul:
            args = [self.node(a) for a in e.args]
            out = args[0]
            for a in args[1:]:
                out = self._op(("add" if e.is_Add else "mul", out, a))
        elif e.is_Pow and e.args[1].is_Integer and int(e.args[1]) > 0:
            b = self.node(e.args[0])
            out = b
            for _ in range(int(e.args[1]) - 1):
                out = self._op(("mul", out, b))
        elif isinstance(e, (sympy.sin, sympy.cos)):
            pair = self._op(("sincos", self.node(e.args[0])))
            out = self._op(("pick", pair, 0 if isinstance(e, sympy.sin) else 1))
        else:
            raise ValueError(f"no series rule for {e}")
        self.index[e] = out
        return out


def _coefficient(ops, ser, i: int, k: int):
    """Coefficient k of operation i, its operands known to order k (Taylor-mode recurrences)."""
    op = ops[i]
    kind = op[0]
    if kind == "const":
        return op[1] if k == 0 else 0.0
    if kind == "add":
        return ser[op[1]][k] + ser[op[2]][k]
    if kind == "mul":
        a, b = ser[op[1]], ser[op[2]]
        return sum(a[j] * b[k - j] for j in range(k + 1))
    if kind == "sincos":
        u = ser[op[1]]
        s, c = ser[i]
        if k == 0:
            return (math.sin(u[0]), math.cos(u[0]))
        sk = sum(j * u[j] * c[k - j] for j in range(1, k + 1)) / k
        ck = -sum(j * u[j] * s[k - j] for j in range(1, k + 1)) / k
        return (sk, ck)
    return ser[op[1]][op[2]][k]            # pick: sin or cos of a pair computed before it


def iterated_brackets_numeric(variables: Sequence[sympy.Symbol], A: Sequence[sympy.Expr],
                              B: Sequence[sympy.Expr], point: Sequence[float], K: int) -> List[List[float]]:
    """[Z_k(point) for k = 0..K], Z_k = ad_A^k B, in floating point (module docstring)."""
    n = len(variables)
    prog = _Program(variables)
    a_nodes = [prog.node(e) for e in A]
    b_nodes = [prog.node(e) for e in B]
    jac = {(c, j): prog.node(d) for c, e in enumerate(A) for j, v in enumerate(variables)
           for d in [sympy.diff(e, v)] if d != 0}
    T = K + 1
    ops = prog.ops
    ser: List[object] = [None] * len(ops)
    for i, op in enumerate(ops):
        ser[i] = ([0.0] * T, [0.0] * T) if op[0] == "sincos" else [0.0] * T
    x = [ser[prog.var[v]] for v in variables]
    for i, v in enumerate(point):
        x[i][0] = float(v)
    for k in range(T):
        for i, op in enumerate(ops):      # operands come before their operations
            if op[0] == "var":
                continue
            val = _coefficient(ops, ser, i, k)
            if op[0] == "sincos":
                ser[i][0][k], ser[i][1][k] = val
            else:
                ser[i][k] = val
        if k + 1 < T:
            for j in range(n):
                x[j][k + 1] = ser[a_nodes[j]][k] / (k + 1)
    z = [list(ser[b]) for b in b_nodes]
    out = [[s[0] for s in z]]
    for k in range(1, K + 1):
        L = T - k
        nz = []
        for c in range(n):
            row = [(j + 1) * z[c][j + 1] for j in range(L)]
            for (cc, a), nd in jac.items():
                if cc == c:
                    J = ser[nd]
                    for j in range(L):
                        row[j] -= sum(J[i] * z[a][j - i] for i in range(j + 1))
            nz.append(row)
        z = nz
        out.append([s[0] for s in z])
    return out


def timed_limit(variables, A, B, point, K: int) -> Tuple[float, List[List[float]]]:
    """(seconds, the values) of :func:`iterated_brackets_numeric`."""
    t = time.perf_counter()
    out = iterated_brackets_numeric(variables, A, B, point, K)
    return time.perf_counter() - t, out
