"""Differential forms on the jet space of an explicit system, with d/dt (Lévine 2011 §4.1-4.2).

A p-form is a dict: sorted coordinate tuple -> coefficient; zero tests by the generic oracle.
"""
from __future__ import annotations
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from ...kernel.generic import GenericOracle
from ...kernel.jets import ExplicitSystem
from ...kernel.ore_diff import jet_derivative
from ...kernel.ore import normalize
from ...model import split_jet


ZERO = sympy.Integer(0)


ONE = sympy.Integer(1)


Form = Dict[Tuple[sympy.Symbol, ...], sympy.Expr]     # p-form: sorted coordinate tuple -> coefficient


def _sign_sort(idx: Sequence[sympy.Symbol]) -> Tuple[int, Tuple[sympy.Symbol, ...]]:
    """Sort coordinates by name; return the sign of the permutation (0 if repeated)."""
    items = list(idx)
    sign = 1
    for i in range(len(items)):
        for j in range(len(items) - 1 - i):
            a, b = items[j], items[j + 1]
            if a == b:
                return 0, ()
            if a.name > b.name:
                items[j], items[j + 1] = b, a
                sign = -sign
    if len(set(items)) != len(items):
        return 0, ()
    return sign, tuple(items)


class JetForms:
    """Exterior algebra on the jet space of an explicit system, with d/dt.

    ``is_coord(s)``: whether a symbol is a jet coordinate (states, input jets);
    ``level(s)``: its jet order (used to order pivots: highest first).
    """

    def __init__(self, system: ExplicitSystem, oracle: GenericOracle,
                 simplify: Callable[[sympy.Expr], sympy.Expr] = normalize):
        self.system = system
        self.D = jet_derivative(system)     # jets.TotalDerivative's expression, by one walk per partial
        self.oracle = oracle
        self.simp = simplify
        self._states = set(system.states)
        self._inputs = {split_jet(u)[0]: (u, split_jet(u)[1]) for u in system.inputs}
        self._dD: Dict[sympy.Symbol, Dict] = {}
        self._dt_cache: Dict[sympy.Expr, sympy.Expr] = {}
        self.checkpoint: Optional[Callable[[], None]] = None    # called before a new total derivative

    # -- coordinates --------------------------------------------------------
    def is_coord(self, s: sympy.Symbol) -> bool:
        """Whether ``s`` is a jet coordinate: a state or an input jet at or above its base order."""
        if s in self._states:
            return True
        base, k = split_jet(s)
        hit = self._inputs.get(base)
        return hit is not None and k >= hit[1]

    def level(self, s: sympy.Symbol) -> int:
        """Jet order of a coordinate: explicit models x → 0, u^(k) → k+1; implicit ones the number of primes."""
        if self.system.origin == "explicit":
            if s in self._states:
                return 0
            base, k = split_jet(s)
            return k - self._inputs[base][1] + 1
        return split_jet(s)[1]

    def coords(self, expr) -> List[sympy.Symbol]:
        """The jet coordinates ``expr`` depends on, sorted by name."""
        return sorted((s for s in sympy.sympify(expr).free_symbols if isinstance(s, sympy.Symbol)
                       and self.is_coord(s)), key=lambda s: s.name)

    def dt(self, expr) -> sympy.Expr:
        """The total time derivative of ``expr`` along the system (simplified, memoized)."""
        expr = sympy.sympify(expr)
        if expr.is_number:
            return ZERO
        hit = self._dt_cache.get(expr)
        if hit is None:
            if self.checkpoint is not None:
                self.checkpoint()
            hit = self.simp(self.D(expr))
            self._dt_cache[expr] = hit
        return hit

    def dt_k(self, expr, k: int) -> sympy.Expr:
        """The k-th total time derivative of ``expr``."""
        for _ in range(k):
            expr = self.dt(expr)
        return sympy.sympify(expr)

    # -- forms ---------------------------------------------------------------
    def d(self, f) -> Form:
        """Differential of a function (a 1-form)."""
        f = sympy.sympify(f)
        out: Form = {}
        for c in self.coords(f):
            a = self.simp(sympy.diff(f, c))
            if a != 0:
                out[(c,)] = a
        return out

    @staticmethod
    def one_form(coeffs: Dict[sympy.Symbol, sympy.Expr]) -> Form:
        """The 1-form Σ a_c dc from its coefficients (zeros dropped)."""
        return {(c,): a for c, a in coeffs.items() if a != 0}

    def add(self, *forms: Form, coeffs: Optional[Sequence] = None) -> Form:
        """Σ c_i·form_i (coefficients 1 by default), simplified, zeros dropped."""
        out: Dict[Tuple, sympy.Expr] = {}
        for i, f in enumerate(forms):
            c = ONE if coeffs is None else sympy.sympify(coeffs[i])
            if c == 0:
                continue
            for k, v in f.items():
                out[k] = out.get(k, ZERO) + c * v
        return {k: self.simp(v) for k, v in out.items() if v != 0}

    def scale(self, c, f: Form) -> Form:
        """c·f, simplified."""
        c = sympy.sympify(c)
        if c == 0:
            return {}
        return {k: self.simp(c * v) for k, v in f.items()}

    def wedge(self, a: Form, b: Form) -> Form:
        """a ∧ b (indices sorted with their sign, repeated indices dropped), simplified."""
        out: Dict[Tuple, sympy.Expr] = {}
        for I, x in a.items():
            for J, y in b.items():
                s, K = _sign_sort(I + J)
                if s == 0:
                    continue
                out[K] = out.get(K, ZERO) + s * x * y
        return {k: self.simp(v) for k, v in out.items() if v != 0}

    def dform(self, a: Form, simplify: bool = True) -> Form:
        """Exterior derivative (``simplify=False``: raw coefficients, for the oracle only)."""
        out: Dict[Tuple, sympy.Expr] = {}
        for I, x in a.items():
            for c in self.coords(x):
                s, K = _sign_sort((c,) + I)
                if s == 0:
                    continue
                out[K] = out.get(K, ZERO) + s * sympy.diff(x, c)
        if not simplify:
            return {k: v for k, v in out.items() if v != 0}
        return {k: self.simp(v) for k, v in out.items() if v != 0}

    def _d_of_dt_coord(self, c: sympy.Symbol) -> Form:
        hit = self._dD.get(c)
        if hit is None:
            hit = self.d(self.dt(c))
            self._dD[c] = hit
        return hit

    def lie(self, a: Form) -> Form:
        """Lie derivative along d/dt (d/dt commutes with d)."""
        terms: List[Form] = []
        for I, x in a.items():
            dx = self.dt(x)
            if dx != 0:
                terms.append({I: dx})
            for k in range(len(I)):
                w: Form = {(): x}
                for idx, c in enumerate(I):
                    w = self.wedge(w, self._d_of_dt_coord(c) if idx == k else {(c,): ONE})
                terms.append(w)
        return self.add(*terms)

    def lie_k(self, a: Form, k: int) -> Form:
        """The k-th Lie derivative of ``a`` along d/dt."""
        for _ in range(k):
            a = self.lie(a)
        return a

    def is_zero(self, a: Form) -> bool:
        """Whether every coefficient of ``a`` vanishes (generic oracle)."""
        return self.oracle.all_zero(list(a.values()))

    def clean(self, a: Form) -> Form:
        """``a`` without the coefficients that vanish (generic oracle)."""
        return {k: v for k, v in a.items() if not (v == 0 or self.oracle.is_zero(v))}

    def support(self, forms: Sequence[Form]) -> List[sympy.Symbol]:
        """Coordinates that occur in the forms (as differentials or in coefficients)."""
        s = set()
        for f in forms:
            for I, x in f.items():
                s.update(I)
                s.update(self.coords(x))
        return sorted(s, key=lambda c: c.name)

    def as_expr(self, a: Form) -> sympy.Expr:
        """Display: Σ a_I d(z_I) with d(z) a placeholder symbol (wedges as products of ordered names)."""
        out = ZERO
        for I, x in sorted(a.items(), key=lambda kv: [c.name for c in kv[0]]):
            out += x * sympy.Symbol("^".join("d" + c.name for c in I) if I else "1")
        return out
