"""The spans of dy, dẏ, …, dy^(k) at a generic point, by the reduced cotangent recursion.

The flat-output certificate (DESIGN §2.5; Fliess–Lévine–Martin–Rouchon 1995, Def. 1) needs, at a
point p of the jet space, the ranks of J_K = (dy, …, dy^(K)) and of J_K with dx, du appended.
Only the row spaces V_K(p) = span{dy_i^(k)(p) : k ≤ K} enter these ranks, not the rows.  The
forward Taylor mode (:class:`~flatcli.kernel.sparse_series.SparseTaylor`) computes the gradient of
every state's every Taylor coefficient: for a strict-feedback chain of n states the k-th
coefficient of x_i has about 2k gradient entries, so O(n⁴) work.  Here a basis of V_K is carried
instead, reduced so that it stays sparse.

**The recursion.**  Let L = Σ f_i ∂/∂x_i + Σ u^(j+1) ∂/∂u^(j) be the total derivative, γ(t) its
integral curve through p (x(t) the trajectory, u(t) = Σ u^(j) t^j/j!), and R the ring of power
series in t.  A 1-form ω = Σ a_c dc along γ has coefficients a_c ∈ R, and its Lie derivative is

    Lω = Σ_c (d a_c/dt) dc + Σ_c a_c d(Lc),   d(L x_i) = Σ_c' ∂f_i/∂c'(γ(t)) dc',   d(L u^(j)) = du^(j+1)

(L commutes with d, Cartan's formula on the jet space; dy^(k+1) = L dy^(k)).  Let
V_K = R-span{dy_i^(k) : k ≤ K}.  **Lemma.**  If Θ_K ⊂ V_K is a set of forms with
(i) V_K = R-span Θ_K and (ii) the values Θ_K(0) linearly independent, then
V_{K+1} = R-span(Θ_K ∪ {Lθ : θ ∈ Θ_K}); moreover dim V_K(p) = |Θ_K| and V_K(p) = span Θ_K(0).
*Proof.* dy_i^(K) = Σ a_θ θ gives dy_i^(K+1) = Σ (L a_θ) θ + a_θ Lθ; conversely θ = Σ b ω with
ω ∈ V_K gives Lθ = Σ (L b) ω + b Lω ∈ V_{K+1}.  The values at t = 0 span V_K(p) by (i), and are
independent by (ii).  ∎  Only the θ of level K give new candidates (Lθ ∈ V_K for θ ∈ V_(K−1)),
and R may be truncated: at level k everything holds mod t^(T−k), and a term t^a ψ adds nothing to
the values at t = 0 of its first a − 1 derivatives.  The candidates Lθ are reduced against the basis (subtracting R-multiples
of basis forms, which leaves R-spans unchanged); a candidate that reduces to zero lies in the span
(it adds nothing to the rank at p, as in the full Jacobian); one whose remainder has a coefficient
c with value ≠ 0 at t = 0 is divided by that unit (pivot c, coefficient 1) and joins the basis —
it is 0 at every earlier pivot, so (ii) holds.  A remainder that is ≠ 0 but vanishes at t = 0 can
only occur at a non-generic point (its coefficients are functions on the jet space evaluated along
γ: zero at a random point means zero); there :class:`DegeneratePoint` is raised and the caller uses
the forward Taylor mode at that point, so the ranks are always those of the Jacobian at p.

**Truncation and demand.**  A form of level k is needed to order T−1−k (its value at t = 0
after T−1−k more derivatives), so the series of ∂f_i/∂c it meets are needed to order T−2−k.  They
are computed on demand (:meth:`SparseTaylor.value_series`, values only, mod p = 2^61 − 1): a
coefficient of L θ that falls on a *pure* pivot c (its basis form is dc alone) would be removed by
the reduction without changing anything else, so it is never formed and its series never computed.
The right-hand sides that the forward mode evaluates are still evaluated at p, so that the same
points are singular.

For a chain, a strict-feedback chain or blocks of them the basis form of level k is
dx_(k+1) and every coefficient of L θ that is not constant falls on a pure pivot: O(n) work per
level, O(n²) in all, and no series of the trajectory beyond its value at p.
"""
from __future__ import annotations

from operator import mul
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..model import split_jet
from .generic import PRIME, SingularPoint
from .jets import ExplicitSystem
from .series import NoSeries
from .sparse_series import SparseTaylor

Series = List[int]                  # coefficients mod PRIME, no trailing zeros ([] is 0)
Form = Dict[int, Series]            # column -> coefficient series (nonzero)


class DegeneratePoint(Exception):
    """A reduced form vanishes at t = 0 without vanishing: the point is not generic for the
    recursion (the caller computes the Jacobian at this point by the forward mode)."""


def _inv(v: int) -> int:
    v %= PRIME
    if not v:
        raise SingularPoint("division by zero")
    return pow(v, PRIME - 2, PRIME)


def _trim(s: Series) -> Series:
    while s and not s[-1]:
        s.pop()
    return s


def series_mul(a: Series, b: Series, n: int) -> Series:
    """a·b truncated to n coefficients (Cauchy product mod p)."""
    la, lb = len(a), len(b)
    if not la or not lb or n <= 0:
        return []
    if la == 1:
        c = a[0]
        return _trim([c * x % PRIME for x in b[:n]])
    if lb == 1:
        c = b[0]
        return _trim([c * x % PRIME for x in a[:n]])
    br = b[::-1]
    out = []
    for k in range(min(n, la + lb - 1)):
        lo, hi = max(0, k - lb + 1), min(k, la - 1)
        out.append(sum(map(mul, a[lo:hi + 1], br[lb - 1 - k + lo:lb - k + hi])) % PRIME)
    return _trim(out)


def series_inverse(a: Series, n: int) -> Series:
    """1/a to n coefficients (a[0] ≠ 0)."""
    r = [_inv(a[0])]
    if len(a) == 1:
        return r
    r0 = r[0]
    for k in range(1, n):
        hi = min(k, len(a) - 1)
        r.append(-r0 * sum(map(mul, a[1:hi + 1], r[k - hi:k][::-1])) % PRIME)
    return _trim(r)


def _add_into(form: Form, c: int, s: Series, sign: int = 1) -> None:
    """form[c] += sign·s (in place; a zero coefficient is removed)."""
    if not s:
        return
    old = form.get(c)
    if old is None:
        form[c] = s if sign == 1 else [-x % PRIME for x in s]
        return
    if len(old) < len(s):
        old.extend([0] * (len(s) - len(old)))
    if sign == 1:
        for k, x in enumerate(s):
            old[k] = (old[k] + x) % PRIME
    else:
        for k, x in enumerate(s):
            old[k] = (old[k] - x) % PRIME
    if not _trim(old):
        del form[c]


class JetPlan:
    """The symbolic part, computed once per system and outputs: the partial derivatives of the
    right-hand sides and of the outputs with respect to the jet coordinates they contain."""

    def __init__(self, system: ExplicitSystem, outputs: Sequence[sympy.Expr]):
        self.system = system
        self.outputs = [sympy.sympify(y) for y in outputs]
        self._bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
        self._states = set(system.states)
        self.rational: Optional[bool] = None    # False once the evaluator refused the expressions
        self.f_partials: List[List[Tuple[sympy.Symbol, sympy.Expr]]] = []
        self.y_partials: List[List[Tuple[sympy.Symbol, sympy.Expr]]] = []

    def prepare(self) -> None:
        """Differentiate (once; call after the expressions were found rational)."""
        if len(self.f_partials) != len(self.system.f):
            self.f_partials = [self._partials(sympy.sympify(f)) for f in self.system.f]
            self.y_partials = [self._partials(y) for y in self.outputs]

    def _coordinate(self, s: sympy.Symbol) -> bool:
        if s in self._states:
            return True
        base, k = split_jet(s)
        return base in self._bases and k >= self._bases[base]

    def _partials(self, e: sympy.Expr) -> List[Tuple[sympy.Symbol, sympy.Expr]]:
        """(c, e) for the jet coordinates c of e: ∂e/∂c is taken on the evaluator's DAG."""
        return [(s, e) for s in sorted((s for s in e.free_symbols if self._coordinate(s)),
                                       key=lambda s: s.name)]


def _distances(plan: JetPlan, index: Dict[sympy.Symbol, int], n_states: int, m: int, top: int) -> Dict[int, int]:
    """d(c) for the columns within ``top`` of the outputs: BFS in the graph x_i → (coordinates of
    f_i), u^(j) → u^(j+1) (the columns the forward mode reaches, see the module docstring)."""
    frontier = sorted({index[s] for ps in plan.y_partials for s, _ in ps if s in index})
    dist: Dict[int, int] = {c: 0 for c in frontier}
    d = 0
    while frontier and d < top:
        d += 1
        nxt = []
        for c in frontier:
            if c < n_states:
                succ = [index[s] for s, _ in plan.f_partials[c] if s in index]
            else:
                succ = [c + m] if c + m < len(index) else []
            for c2 in succ:
                if c2 not in dist:
                    dist[c2] = d
                    nxt.append(c2)
        frontier = sorted(nxt)
    return dist


class ReducedJets:
    """Rows spanning V_0(p) ⊂ V_1(p) ⊂ … (see the module docstring), level by level.

    ``order``, ``jet_depth`` and the coordinates are those of SparseTaylor (and so of SeriesEval):
    rows[k] holds |Θ_k \\ Θ_(k−1)| rows, and span(rows[0..K]) = span(dy_i^(k)(p) : k ≤ K)."""

    def __init__(self, plan: JetPlan, point, order: int, jet_depth: int):
        self.plan = plan
        try:
            self.ev = SparseTaylor(plan.system, point, order, jet_depth)
            self.ev.require(plan.outputs)
        except NoSeries:
            plan.rational = False       # an atom outside the evaluator: at every point
            raise
        plan.rational = True
        plan.prepare()
        self.coords = self.ev.coords
        self.T = order + 1
        self.n = len(plan.system.states)
        self.m = len(plan.system.inputs)
        self._index = self.ev.index
        self._rows: Dict[int, List[Tuple[int, Series]]] = {}

    def _prepare(self) -> List[Form]:
        """The output forms dy_i (level 0) and, per state column, the handles of ∂f_i/∂c; the
        right-hand sides the forward mode would evaluate are evaluated at p (order 0), so that a
        singular point is met here too."""
        plan, T, index, ev = self.plan, self.T, self._index, self.ev
        dist = _distances(plan, index, self.n, self.m, T - 1)
        for y in plan.outputs:
            ev.value_series(ev.value_node(y), 0)
        for c in sorted(dist):
            if c < self.n and T - 2 - dist[c] >= 0:
                ev.value_series(ev.value_node(plan.system.f[c]), 0)
        forms: List[Form] = []
        for y, ps in zip(plan.outputs, plan.y_partials):
            form: Form = {}
            for s, _ in ps:
                if s not in index:
                    raise NoSeries("input jet beyond the evaluated depth")
                vals = _trim([v % PRIME for v in ev.value_series(ev.value_node(y, s), T - 1)])
                if vals:
                    form[index[s]] = vals
            forms.append(form)
        self._m_rows: Dict[int, List[Tuple[int, object]]] = {}
        return forms

    def _m_row(self, c: int) -> List[Tuple[int, object]]:
        """[(c', handle of ∂f_c/∂c')] for a state column c (built on first use)."""
        row = self._m_rows.get(c)
        if row is None:
            row = []
            for s, e in self.plan.f_partials[c]:
                if s not in self._index:
                    raise NoSeries("input jet beyond the evaluated depth")
                row.append((self._index[s], self.ev.value_node(e, s)))
            self._m_rows[c] = row
        return row

    def _lie(self, form: Form, n: int, pure: set) -> Form:
        """L(form) to n coefficients (module docstring: derivative of the coefficients + d(Lc)),
        without its coefficients at the pure pivots (columns c whose basis form is dc alone: the
        reduction would remove them and change nothing else), so that their series are never
        computed (for a strict-feedback chain: none but constants)."""
        out: Form = {}
        N, ev = len(self.coords), self.ev
        for c in sorted(form):
            s = form[c]
            if c not in pure:
                _add_into(out, c, _trim([k * s[k] % PRIME for k in range(1, min(len(s), n + 1))]))
            if c < self.n:
                for c2, h in self._m_row(c):
                    if c2 in pure:
                        continue
                    ms = _trim([v % PRIME for v in ev.value_series(h, 0 if ev.is_constant(h) else n - 1)])
                    _add_into(out, c2, series_mul(s, ms, n))
            elif c + self.m < N:
                if c + self.m not in pure:
                    _add_into(out, c + self.m, s[:n])
            else:
                raise NoSeries("input jet beyond the evaluated depth")
        return out

    @staticmethod
    def _reduce(form: Form, basis: List[Tuple[int, Form]], pos: Dict[int, int], n: int) -> None:
        """Subtract R-multiples of basis forms, earliest pivot first, until no pivot column is
        left in ``form`` (a basis form is 0 at every earlier pivot: no pivot comes back)."""
        while True:
            hits = [pos[c] for c in form if c in pos]
            if not hits:
                return
            p, theta = basis[min(hits)]
            coef = form.pop(p)
            for c in sorted(theta):
                if c != p:
                    _add_into(form, c, series_mul(coef, theta[c], n), -1)

    def level_rows(self) -> List[List[Dict[int, int]]]:
        """rows[k] = the values at p of the new basis forms of level k, k = 0 .. T−1."""
        cands = self._prepare()
        basis: List[Tuple[int, Form]] = []
        pos: Dict[int, int] = {}
        pure: set = set()
        out: List[List[Dict[int, int]]] = []
        for k in range(self.T):
            n = self.T - k
            level: List[Form] = []
            for phi in cands:
                self._reduce(phi, basis, pos, n)
                if not phi:
                    continue
                live = [c for c, s in phi.items() if s[0]]
                if not live:
                    raise DegeneratePoint(f"a reduced form of level {k} vanishes at the point")
                p = max(live)
                inv = series_inverse(phi[p], n)
                theta = {c: (series_mul(s, inv, n) if c != p else [1]) for c, s in phi.items()}
                theta = {c: s for c, s in theta.items() if s}
                pos[p] = len(basis)
                basis.append((p, theta))
                if len(theta) == 1:
                    pure.add(p)
                level.append(theta)
            out.append([{c: s[0] for c, s in sorted(t.items()) if s[0]} for t in level])
            if k + 1 < self.T:
                cands = [self._lie(t, n - 1, pure) for t in level]
        return out


def reduced_jet_rows(system: ExplicitSystem, outputs: Sequence[sympy.Expr], point, order: int,
                     jet_depth: int, plan: Optional[JetPlan] = None):
    """(coordinates, rows) with span(rows[0..K]) = span(dy_i^(k)(p) : k ≤ K) for K ≤ order, the
    coordinates those of SparseTaylor(system, point, order, jet_depth)."""
    ev = ReducedJets(plan or JetPlan(system, outputs), point, order, jet_depth)
    return ev.coords, ev.level_rows()
