"""Fields given implicitly (an implicit model's solved derivatives) along flows: values, Jacobians and
iterated brackets ad_A^k B at a point through the equations M h + r = 0.

The drift X0 of an implicit model F(q, q', q'') = 0 that is linear in the solved derivatives h
(kernel/jets.py :class:`~flatcli.kernel.jets.LinearImplicit`) has the components h = −M⁻¹r, a large
rational function of the entries of M and r after a change of coordinates (issue 15 item 3: 158 000
characters for a rewritten double pendulum, 12 s to convert into the ring, 50 s of series on its
600-term numerators).  Read through the equations, the values cost a k×k solve mod p per point, the
Jacobian one more (the implicit function theorem, ∂_a h = −M⁻¹(∂_a r + (∂_a M) h)), and the series
along the flow of X0 that give ad_X0^k ∂u (:mod:`flatcli.kernel.ring_flows`, after Rathinam-Sluis
1995 Def. 8) solve M(x(t)) h(t) = −r(x(t)) coefficient by coefficient.  The identities hold for the
formal derivations of the ring, so the values in GF(p) are those of the solved, multiplied-out
fields: the oracle's rank decisions do not change.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Dict, List, Optional, Sequence, Tuple

from sympy.polys.rings import PolyElement

from .field_echelon import reduced_row_echelon
from .generic import PRIME, SingularPoint, reduced_echelon_mod
from .ring import point_key
from .ring_flows import (Jacobian, MonomialTrie, NoFlow, bracket_recurrence, compile_poly, dual_mul_acc, dual_quotient,
                         generator_odes, generators_of, initial_series, node_products, parts, poly_coeff)


class LinearSlots:
    """The components h_j (at coordinates ``where[j]``) of a field that solve M h + r = 0, M a k×k
    matrix and r a k-vector of ring elements free of h: the solved highest derivatives of an implicit
    model F(q, q', q'') = 0 that is linear in them (kernel/jets.py, :class:`LinearImplicit`).

    Everything is read at points mod p through the equations: h = −M⁻¹r, and by the implicit
    function theorem ∂_a h = −M⁻¹(∂_a r + (∂_a M) h) (exact in GF(p) where det M ≠ 0, else
    SingularPoint).  The solved right-hand side is never multiplied out, so its size after a change
    of coordinates (a rational function of the entries of M and r) costs nothing."""

    def __init__(self, R, matrix: Sequence[Sequence], rest: Sequence, where: Sequence[int]):
        self.R, self.M, self.r, self.where = R, [list(row) for row in matrix], list(rest), list(where)
        self.k = len(self.r)

    def entries(self) -> list:
        """The ring elements of M and r."""
        return [e for row in self.M for e in row] + self.r

    def values_mod(self, point) -> List[int]:
        """h at the point in GF(p)."""
        R = self.R
        M = [[R.value_mod(e, point) if e else 0 for e in row] for row in self.M]
        rhs = [[-R.value_mod(e, point) % PRIME if e else 0] for e in self.r]
        return [col[0] for col in solve_mod(M, rhs)]

    def jacobian_mod(self, point) -> Tuple[List[int], Dict[int, Dict[int, int]]]:
        """(h, {a: {j: ∂h_j/∂coords[a]}}) at the point in GF(p), nonzero entries only."""
        R = self.R
        Mv = [[R.value_and_sparse_partials_mod(e, point) if e else (0, {}) for e in row] for row in self.M]
        rv = [R.value_and_sparse_partials_mod(e, point) if e else (0, {}) for e in self.r]
        M = [[v for v, _ in row] for row in Mv]
        h = [col[0] for col in solve_mod(M, [[-v % PRIME] for v, _ in rv])]
        coords = sorted({a for row in Mv for _, g in row for a in g} | {a for _, g in rv for a in g})
        rhs = []
        for i in range(self.k):
            row = []
            for a in coords:
                acc = rv[i][1].get(a, 0) + sum(Mv[i][l][1].get(a, 0) * h[l] for l in range(self.k))
                row.append(-acc % PRIME)
            rhs.append(row)
        sol = solve_mod(M, rhs) if coords else [[] for _ in range(self.k)]
        jac: Dict[int, Dict[int, int]] = {}
        for t, a in enumerate(coords):
            col = {j: sol[j][t] for j in range(self.k) if sol[j][t]}
            if col:
                jac[a] = col
        return h, jac

    def values_q(self, point) -> list:
        """h at the rational point, exactly (Fractions; NotExact as the ring's values)."""
        R = self.R
        M = [[R.value_q(e, point) if e else Fraction(0) for e in row] for row in self.M]
        return solve_q(M, [-R.value_q(e, point) if e else Fraction(0) for e in self.r])


def solve_mod(M: List[List[int]], rhs: List[List[int]]) -> List[List[int]]:
    """X with M X = rhs in GF(p) (M square; several right-hand columns); SingularPoint if det M = 0."""
    k = len(M)
    rows, pivots = reduced_echelon_mod([list(M[i]) + list(rhs[i]) for i in range(k)], k + len(rhs[0]) if rhs else k)
    if pivots[:k] != list(range(k)):
        raise SingularPoint("the coefficient matrix of the solved derivatives is singular at the point")
    return [row[k:] for row in rows[:k]]


def solve_q(M: List[List[Fraction]], rhs: List[Fraction]) -> List[Fraction]:
    """x with M x = rhs over Q (M square); SingularPoint if det M = 0."""
    k = len(M)
    rows, pivots = reduced_row_echelon([list(M[i]) + [rhs[i]] for i in range(k)])
    if pivots[:k] != list(range(k)):
        raise SingularPoint("the coefficient matrix of the solved derivatives is singular at the point")
    return [row[k] for row in rows[:k]]


def _dual_solve(inv0: List[List[int]], M0: List[List[list]], c: List[list], width: int) -> List[list]:
    """q with M0 q = c for dual numbers (value and first-order parts): q_0 = V⁻¹c_0 and
    q_s = V⁻¹(c_s − G_s q_0), V the values of M0 (``inv0`` = V⁻¹ mod p), G_s its parts."""
    k = len(c)
    q0 = [sum(inv0[i][l] * c[l][0] for l in range(k)) % PRIME for i in range(k)]
    out = [[q0[i]] + [0] * (width - 1) for i in range(k)]
    for s in range(1, width):
        d = [(c[i][s] - sum(M0[i][l][s] * q0[l] for l in range(k))) % PRIME for i in range(k)]
        if any(d):
            for i in range(k):
                out[i][s] = sum(inv0[i][l] * d[l] for l in range(k)) % PRIME
    return out


def _slot_series(M: List[List[list]], rhs_k, T: int, width: int, inv0, h: List[List[list]]) -> None:
    """Extend the series h_l (dual numbers) with M(t) h(t) = b(t) to T coefficients: coefficient k
    solves M_0 h_k = b_k − Σ_(j≥1) M_j h_(k−j); ``M[i][l]`` the series of the entries (None: zero),
    ``rhs_k(k)`` b_k."""
    k_ = len(M)
    M0 = [[M[i][l][0] if M[i][l] is not None else [0] * width for l in range(k_)] for i in range(k_)]
    for k in range(len(h[0]) if h else 0, T):
        b = rhs_k(k)
        for i in range(k_):
            acc = list(b[i])
            for l in range(k_):
                ser = M[i][l]
                if ser is None:
                    continue
                for j in range(1, k + 1):
                    neg = [0] * width
                    dual_mul_acc(neg, ser[j], h[l][k - j])
                    acc = [u - v for u, v in zip(acc, neg)]
            b[i] = acc
        for l, x in enumerate(_dual_solve(inv0, M0, b, width)):
            h[l].append(x)


class ImplicitIteratedBrackets:
    """:class:`RationalIteratedBrackets` where A or B has components given implicitly by
    :class:`LinearSlots` (M h + r = 0): along the flow of A the series of h solve
    M(x(t)) h(t) = −r(x(t)) coefficient by coefficient (:func:`_slot_series`), and the Jacobian of
    A's slots solves M ∂_a h = −(∂_a r + (∂_a M) h) in the same way; the other components are series
    quotients as in :class:`RationalIteratedBrackets`.  The identities are those of the module
    docstring (the implicit function theorem holds for the formal derivations too), so the values
    are those of the solved, multiplied-out fields at the point.  ``A``, ``B``: (components with
    None at the slots, LinearSlots or None); raises NoFlow when both have slots.  ``shared``: a dict
    kept with A, where the series of A's Jacobian at a point are kept for the other programs of A
    with a constant B (the input fields ∂u_j of a derived flag: one run of A's series serves all)."""

    def __init__(self, R, A: Tuple[Sequence, Optional[LinearSlots]], B: Tuple[Sequence, Optional[LinearSlots]],
                 shared: Optional[dict] = None):
        (Aex, self.slA), (Bex, self.slB) = A, B
        constant = self.slB is None and all(isinstance(e, PolyElement) and e.is_ground for e in Bex if e)
        self.shared = shared if constant else None
        self.constants = {c: R.coeff_mod(e.LC) for c, e in enumerate(Bex) if e} if constant else {}
        if self.slA is not None and self.slB is not None:
            raise NoFlow("both fields have implicit components")
        self.R = R
        N = self.N = len(R.coords)
        rules = self.rules = R.chain_rules()
        trie = self.trie = MonomialTrie()
        need: set = set()

        def comp(el):
            if el is None:
                return None
            for p in parts(el):
                if p is not None:
                    need.update(generators_of(p))
            num, den = parts(el)
            return compile_poly(R, num, trie), (compile_poly(R, den, trie) if den is not None else None)

        slot_A = set(self.slA.where) if self.slA is not None else set()
        self.moving = sorted({a for a in range(N) if Aex[a]} | slot_A)
        self.comp_A = {a: comp(Aex[a]) for a in self.moving if a not in slot_A}
        self.comp_B = {c: comp(Bex[c]) for c in range(N) if Bex[c]}
        self.comp_J: Dict[Tuple[int, int], tuple] = {}
        for c, el in ((c, Aex[c]) for c in self.comp_A):
            num, den = parts(el)
            for a in R.coordinates_of(el):
                dn = R.partial(num, a)
                dd = R.partial(den, a) if den is not None else R.zero
                if dn or dd:
                    self.comp_J[(c, a)] = (comp(dn)[0], comp(dd)[0] if dd else [])
        self.slots = self.slA if self.slA is not None else self.slB
        self.comp_M = self.comp_r = None
        self.comp_dM: Dict[int, list] = {}
        self.comp_dr: Dict[int, list] = {}
        if self.slots is not None:
            sl = self.slots
            self.comp_M = [[comp(e) if e else None for e in row] for row in sl.M]
            self.comp_r = [comp(e) if e else None for e in sl.r]
            if self.slA is not None:
                coords = sorted({a for e in sl.entries() if e for a in R.coordinates_of(e)})
                for a in coords:
                    self.comp_dM[a] = [[comp(R.partial(e, a)) if e else None for e in row] for row in sl.M]
                    self.comp_dr[a] = [comp(R.partial(e, a)) if e else None for e in sl.r]
        self.rhs, self.need = generator_odes(R, rules, self.moving, need, trie)
        self.S = sorted({a for a in range(N) for g, _ in rules[a] if g in self.need})
        self.longest = 0
        self._runs: Dict[tuple, "_FlowRun"] = {}      # per (point, with gradients): the series so far
        self.by_row: Dict[int, List[Tuple[int, int]]] = {}
        keys = list(self.comp_J) + [(c, a) for c in slot_A for a in self.comp_dM]
        for (c, a) in sorted(keys):
            self.by_row.setdefault(c, []).append((a, (c, a)))

    def run(self, point, K: int, jacobians: bool = True) -> List[Tuple[tuple, Jacobian]]:
        """As :meth:`IteratedBrackets.run`; the series at a point are kept and extended when a longer
        K is asked for (the flags ask for K = 2, 3, 4, ... in turn)."""
        self.longest = max(self.longest, K)
        S = self.S if jacobians else []
        width = len(S) + 1
        T = K + 1
        key = (point_key(point), jacobians)
        hit = self.shared.get(key) if self.shared is not None else None
        if hit is not None and hit[0] >= K:
            zs = {c: [[v] + [0] * (width - 1)] + [[0] * width for _ in range(T - 1)]
                  for c, v in self.constants.items() if v}
            return bracket_recurrence(zs, hit[1], self.by_row, S, self.N, K, width)
        st = self._runs.get(key)
        if st is None:
            st = self._runs[key] = _FlowRun(self, point, S)
        st.extend(T)
        zs: Dict[int, list] = {}
        for c, ct in self.comp_B.items():
            zs[c] = [st.quotient(("B", c), ct, k) for k in range(T)]
        if self.slB is not None:
            for l, c in enumerate(self.slB.where):
                zs[c] = st.h[l][:T]
        Js = self._jacobian_series(st, T)
        if self.shared is not None:
            self.shared[key] = (K, Js)
        return bracket_recurrence(zs, Js, self.by_row, S, self.N, K, width)

    def _jacobian_series(self, st: "_FlowRun", T: int) -> Dict[tuple, list]:
        """The series of ∂_a A^c along the flow (T coefficients): (∂_a N − q ∂_a D)/D for the explicit
        components, and for the slots the solution of M J_a = −(∂_a r + (∂_a M) h) (:func:`_slot_series`,
        kept in the run and extended)."""
        width = st.width
        Js: Dict[tuple, list] = {}
        for (c, a), (dnt, ddt) in self.comp_J.items():
            dd = [st.coeff(ddt, j) for j in range(T)] if ddt else []
            num = []
            for k in range(T):
                acc = list(st.coeff(dnt, k))
                for j in range(k + 1 if dd else 0):
                    neg = [0] * width
                    dual_mul_acc(neg, st.qA[c][k - j], dd[j])
                    acc = [u - v for u, v in zip(acc, neg)]
                num.append([u % PRIME for u in acc])
            den = st.series[("A", c)][1] if self.comp_A[c][1] is not None else None
            q: list = []
            for k in range(T):
                q.append(dual_quotient(num[k], den, q, k, width, st.inverses, ("A", c)))
            Js[(c, a)] = q
        if self.slA is None:
            return Js
        kk = self.slots.k
        h = st.h
        for a in sorted(self.comp_dM):
            dM = [[[st.quotient(("dM", a, i, l), ct, k) for k in range(T)] if ct is not None else None
                   for l, ct in enumerate(row)] for i, row in enumerate(self.comp_dM[a])]
            dr = [[st.quotient(("dr", a, i), ct, k) for k in range(T)] if ct is not None else None
                  for i, ct in enumerate(self.comp_dr[a])]

            def rhs_k(k, dM=dM, dr=dr):
                b = []
                for i in range(kk):
                    acc = [-x for x in dr[i][k]] if dr[i] is not None else [0] * width
                    for l in range(kk):
                        if dM[i][l] is None:
                            continue
                        neg = [0] * width
                        for j in range(k + 1):
                            dual_mul_acc(neg, dM[i][l][j], h[l][k - j])
                        acc = [u - v for u, v in zip(acc, neg)]
                    b.append(acc)
                return b
            J = st.J.setdefault(a, [[] for _ in range(kk)])
            _slot_series(st.Mser, rhs_k, T, width, st.inv0, J)
            for l, c in enumerate(self.slots.where):
                Js[(c, a)] = [[x % PRIME for x in coef] for coef in J[l][:T]]
        return Js


class _FlowRun:
    """The series of one :class:`ImplicitIteratedBrackets` at one point (gradients along ``S``):
    generators, monomials, quotients, the slots h, and the slots' Jacobian series J_a, computed to
    ``T`` coefficients and extended on demand (coefficient k needs only those below it)."""

    def __init__(self, prog: ImplicitIteratedBrackets, point, S: Sequence[int]):
        self.prog, self.point, self.S = prog, point, list(S)
        self.width = len(S) + 1
        self.T = 0
        self.gser = initial_series(prog.R, prog.rules, prog.need, S, point, 1, self.width)
        self.nodes: List[list] = [self.gser[g] if par < 0 else [] for par, g in zip(prog.trie.parent, prog.trie.gen)]
        self.one: List[list] = []
        self.inverses: Dict[tuple, int] = {}
        self.series: Dict[tuple, tuple] = {}        # per element: numerators, denominators, quotients
        self.qA: Dict[int, list] = {a: [] for a in prog.moving}
        self.mults: Dict[int, list] = {}
        self.inv0 = None
        self.J: Dict[int, List[list]] = {}
        kk = prog.slots.k if prog.slots is not None else 0
        self.h: List[list] = [[] for _ in range(kk)]
        if prog.slots is not None:
            self.Mser = [[[] if e is not None else None for e in row] for row in prog.comp_M]
            self.rser = [[] if e is not None else None for e in prog.comp_r]

    def coeff(self, terms, k: int) -> list:
        """Coefficient k of a compiled polynomial (None: the constant 1)."""
        if terms is None:
            return self.one[k]
        return poly_coeff(terms, self.nodes, self.gser, k, self.width)

    def quotient(self, key, ct, k: int) -> list:
        """Coefficient k of a compiled (num, den) element's series (computed in order, kept)."""
        num, den, q = self.series.setdefault(key, ([], [], []))
        while len(q) <= k:
            j = len(q)
            num.append(self.coeff(ct[0], j))
            if ct[1] is not None:
                den.append(self.coeff(ct[1], j))
            q.append(dual_quotient(num[j], den if ct[1] is not None else None, q, j, self.width, self.inverses, key))
        return q[k]

    def extend(self, T: int) -> None:
        """Compute every series to T coefficients."""
        prog, width = self.prog, self.width
        if T <= self.T:
            return
        for ser in self.gser.values():
            ser.extend([0] * width for _ in range(T - len(ser)))
        for par, nd in zip(prog.trie.parent, self.nodes):
            if par >= 0:
                nd.extend([None] * (T - len(nd)))
        while len(self.one) < T:
            self.one.append([int(not self.one)] + [0] * (width - 1))
        for k in range(self.T, T):
            if k > 0:
                self._generators(k)
            node_products(prog.trie, self.nodes, self.gser, k, width)
            for a, ct in prog.comp_A.items():
                self.qA[a].append(self.quotient(("A", a), ct, k))
            if prog.slots is not None:
                self._slot_step(k)
                if prog.slA is not None:
                    for l, a in enumerate(prog.slots.where):
                        self.qA[a].append(self.h[l][k])
        self.T = T

    def _generators(self, k: int) -> None:
        """Coefficient k of the generators: gen_g' = Σ_a mult · A_a from the coefficients below k."""
        width = self.width
        inv = pow(k, PRIME - 2, PRIME)
        for g, terms in self.prog.rhs.items():
            acc = [0] * width
            for mt, a in terms:
                ms = self.mults.setdefault(id(mt), [])
                while len(ms) < k:
                    ms.append(self.coeff(mt, len(ms)))
                for j in range(k):
                    dual_mul_acc(acc, ms[j], self.qA[a][k - 1 - j])
            self.gser[g][k] = [x * inv % PRIME for x in acc]

    def _slot_step(self, k: int) -> None:
        """Coefficient k of the series of M, r and h (M_0 h_k = −r_k − Σ_(j≥1) M_j h_(k−j))."""
        prog, width = self.prog, self.width
        kk = prog.slots.k
        Mser, rser, h = self.Mser, self.rser, self.h
        for i in range(kk):
            for l in range(kk):
                if Mser[i][l] is not None:
                    Mser[i][l].append(self.quotient(("M", i, l), prog.comp_M[i][l], k))
            if rser[i] is not None:
                rser[i].append(self.quotient(("r", i), prog.comp_r[i], k))
        if self.inv0 is None:
            V = [[Mser[i][l][0][0] if Mser[i][l] is not None else 0 for l in range(kk)] for i in range(kk)]
            self.inv0 = solve_mod(V, [[int(i == j) for j in range(kk)] for i in range(kk)])
        b = [[-x % PRIME for x in rser[i][k]] if rser[i] is not None else [0] * width for i in range(kk)]
        M0 = [[Mser[i][l][0] if Mser[i][l] is not None else [0] * width for l in range(kk)] for i in range(kk)]
        for i in range(kk):
            for l in range(kk):
                if Mser[i][l] is None:
                    continue
                for j in range(1, k + 1):
                    neg = [0] * width
                    dual_mul_acc(neg, Mser[i][l][j], h[l][k - j])
                    b[i] = [u - v for u, v in zip(b[i], neg)]
        for l, x in enumerate(_dual_solve(self.inv0, M0, b, width)):
            h[l].append(x)
