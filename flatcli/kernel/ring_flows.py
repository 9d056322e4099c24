"""Values and Jacobians of iterated brackets ad_A^k B at a point, by Taylor series along the flow of A.

The derived flags of Rathinam-Sluis 1995 (Def. 8) and the Goursat flags of Martin-Rouchon 1994
are spanned by iterated brackets Z_k = ad_A^k B = [A, [A, ..., [A, B]]] (the car with trailers:
A = the drive field, B = the steering field).  Multiplied out, Z_k swells geometrically with k
(about 4.5 times the terms per bracket for the car), and its Jacobian, needed for the next
bracket, swells with it.  The values at a point need none of that: along the integral curve x(t)
of A through the point, z_k(t) = Z_k(x(t)) satisfies d/dt z_k = DZ_k·A, hence

    z_(k+1)(t) = [A, Z_k](x(t)) = z_k'(t) − DA(x(t))·z_k(t),

so Z_k(p) = z_k(0) for every k from the truncated Taylor series of x(t), z_0 = B(x(t)) and
DA(x(t)) (forward mode in t).  Each coefficient carries its gradient with respect to the initial
point (forward mode in p), which gives the Jacobian DZ_k(p) as well.  The cost is polynomial:
O(K² · M · size of A, B, DA) for K brackets and M coordinates, against the geometric growth of
the multiplied-out brackets.

Exactness: the series live in the ring's generators (coordinates, sin/cos/exp atoms, ...), whose
derivative along the curve is the ring's own chain rule, d/dt gen_g = Σ_a (∂gen_g/∂coords[a])·A_a.
Every identity used (product rule, chain rule, z' = DZ·A) holds for the formal derivations of
the ring, so the values in GF(p) are exactly those of the multiplied-out elements at the point
(the values :meth:`~flatcli.kernel.ring.DiffRing.value_and_sparse_partials_mod` reads): the rank
decisions of the oracle do not change.  Elements with a denominator raise :class:`NoFlow` (the
caller multiplies out as before).
"""
from __future__ import annotations

from typing import Dict, List, Optional, Sequence, Tuple

from sympy.polys.rings import PolyElement

from .generic import PRIME, SingularPoint

Jacobian = Dict[int, Dict[int, int]]     # {coordinate a: {component c: ∂Z^c/∂coords[a]}} mod p


class NoFlow(Exception):
    """The fields are outside the series evaluator (a denominator): multiply out instead."""


def generators_of(p: PolyElement) -> set:
    """The indices of the generators occurring in the polynomial."""
    return {g for m in p.keys() for g, e in enumerate(m) if e}


class MonomialTrie:
    """Monomials of the generators as a trie of online products of series: node i is
    parent(i)·gen(i); coefficient k of every node is computed once the generators are known to
    order k (the Cauchy product needs nothing beyond)."""

    def __init__(self):
        self.parent: List[int] = []
        self.gen: List[int] = []
        self._index: Dict[Tuple[int, int], int] = {}

    def node(self, factors: Sequence[int]) -> int:
        """The node of the product of ``factors`` (sorted generator indices, repeated by exponent); −1 = 1."""
        cur = -1
        for g in factors:
            key = (cur, g)
            nxt = self._index.get(key)
            if nxt is None:
                nxt = len(self.parent)
                self._index[key] = nxt
                self.parent.append(cur)
                self.gen.append(g)
            cur = nxt
        return cur


def compile_poly(R, p, trie: MonomialTrie) -> List[Tuple[int, int]]:
    """[(coefficient mod p, node)] of a polynomial (NoFlow for a fraction)."""
    if not isinstance(p, PolyElement):
        raise NoFlow("an element with a denominator")
    out = []
    for monom, coeff in p.items():
        c = R.coeff_mod(coeff)
        if c:
            out.append((c, trie.node([g for g, e in enumerate(monom) for _ in range(e)])))
    return out


def dual_mul_acc(acc: list, x: list, y: list) -> None:
    """acc += x·y for dual numbers [value, gradient...] (no reduction)."""
    x0, y0 = x[0], y[0]
    acc[0] += x0 * y0
    if x0 and y0:
        acc[1:] = [a + x0 * b + y0 * c for a, b, c in zip(acc[1:], y[1:], x[1:])]
    elif x0:
        acc[1:] = [a + x0 * b for a, b in zip(acc[1:], y[1:])]
    elif y0:
        acc[1:] = [a + y0 * c for a, c in zip(acc[1:], x[1:])]


def poly_coeff(terms, nodes, gser, k: int, width: int) -> list:
    """Coefficient k of Σ c · node (the nodes known to order k), reduced mod p."""
    acc = [0] * width
    for c, nd in terms:
        if nd < 0:
            if k == 0:
                acc[0] += c
            continue
        acc = [a + c * x for a, x in zip(acc, nodes[nd][k])]
    return [a % PRIME for a in acc]


def initial_series(R, rules, need: Sequence[int], S: Sequence[int], point, T: int, width: int) -> Dict[int, list]:
    """The series of the needed generators with their constant coefficients (value and gradient along
    the coordinates S at the point) and T − 1 zero coefficients to be filled."""
    vals = R.generator_values_mod(point)
    gser: Dict[int, list] = {}
    for g in need:
        c0 = [0] * width
        c0[0] = vals[g]
        for s, a in enumerate(S):
            for gg, mult in rules[a]:
                if gg == g:
                    c0[s + 1] = (c0[s + 1] + (1 if mult == 1 else R.value_mod(mult, point))) % PRIME
        gser[g] = [c0] + [[0] * width for _ in range(T - 1)]
    return gser


def node_products(trie: "MonomialTrie", nodes: List[list], gser: Dict[int, list], k: int, width: int) -> None:
    """Coefficient k of every product node of the trie (Cauchy product of its parent and generator)."""
    for i, (par, g) in enumerate(zip(trie.parent, trie.gen)):
        if par < 0:
            continue
        acc = [0] * width
        P, G = nodes[par], gser[g]
        for j in range(k + 1):
            dual_mul_acc(acc, P[j], G[k - j])
        nodes[i][k] = [a % PRIME for a in acc]


class IteratedBrackets:
    """The series program of ad_A^k B (module docstring), built once per (A, B) and run per point.

    ``A``, ``B``: the components (ring elements of ``R``); ``JA``: {(c, a): ∂A^c/∂coords[a]} (nonzero
    entries).  Raises NoFlow for elements with a denominator."""

    def __init__(self, R, A: Sequence, JA: Dict[Tuple[int, int], object], B: Sequence):
        self.R = R
        N = self.N = len(R.coords)
        rules = self.rules = R.chain_rules()
        moving = [a for a in range(N) if A[a]]
        trie = self.trie = MonomialTrie()
        self.comp_B = {c: compile_poly(R, B[c], trie) for c in range(N) if B[c]}
        self.comp_J = {ca: compile_poly(R, d, trie) for ca, d in JA.items() if d}
        # the generators whose series are needed, closed under the right-hand sides of their ODE
        need = set()
        for e in list(A) + list(B) + list(JA.values()):
            if e:
                if not isinstance(e, PolyElement):
                    raise NoFlow("an element with a denominator")
                need |= generators_of(e)
        rhs: Dict[int, object] = {}
        todo = sorted(need)
        while todo:
            g = todo.pop()
            acc = R.zero
            for a in moving:
                for gg, mult in rules[a]:
                    if gg == g:
                        acc = acc + (A[a] if mult == 1 else mult * A[a])
            rhs[g] = acc
            for h in sorted(generators_of(acc) - need):
                need.add(h)
                todo.append(h)
        self.need = sorted(need)
        self.comp_rhs = {g: compile_poly(R, e, trie) for g, e in sorted(rhs.items()) if e}
        # gradient directions: the coordinates along which some needed generator varies
        self.S = sorted({a for a in range(N) for g, _ in rules[a] if g in need})
        self.longest = 0            # the largest K run so far
        self.by_row: Dict[int, List[Tuple[int, int]]] = {}
        for (c, a) in self.comp_J:
            self.by_row.setdefault(c, []).append((a, (c, a)))

    def run(self, point, K: int, jacobians: bool = True) -> List[Tuple[tuple, Jacobian]]:
        """[(values of ad_A^k B at ``point`` mod p, its Jacobian by columns)] for k = 0..K.  Without
        ``jacobians`` no gradient is carried (the Jacobians returned are empty): values only, at a
        fraction of the cost."""
        self.longest = max(self.longest, K)
        if not jacobians:
            return [(vals, {}) for vals in self._values(point, K)]
        R, rules, trie = self.R, self.rules, self.trie
        S = self.S
        width = len(S) + 1
        T = K + 1
        gser = initial_series(R, rules, self.need, S, point, T, width)
        nodes: List[list] = [gser[g] if par < 0 else [None] * T for par, g in zip(trie.parent, trie.gen)]
        for k in range(T):
            node_products(trie, nodes, gser, k, width)
            if k + 1 < T:
                inv = pow(k + 1, PRIME - 2, PRIME)
                for g, terms in self.comp_rhs.items():
                    gser[g][k + 1] = [x * inv % PRIME for x in poly_coeff(terms, nodes, gser, k, width)]
        zs = {c: [poly_coeff(t, nodes, gser, k, width) for k in range(T)] for c, t in self.comp_B.items()}
        Js = {ca: [poly_coeff(t, nodes, gser, k, width) for k in range(T)] for ca, t in self.comp_J.items()}
        return bracket_recurrence(zs, Js, self.by_row, S, self.N, K, width)


    def _values(self, point, K: int) -> List[tuple]:
        """The values of ad_A^k B, k = 0..K, at the point: :meth:`run` with plain integers for
        coefficients (no gradient)."""
        R, trie = self.R, self.trie
        T = K + 1
        vals = R.generator_values_mod(point)
        gser = {g: [vals[g]] + [0] * (T - 1) for g in self.need}
        nodes: List[list] = [gser[g] if par < 0 else [0] * T for par, g in zip(trie.parent, trie.gen)]
        pairs = [(nodes[i], nodes[par], gser[g]) for i, (par, g) in enumerate(zip(trie.parent, trie.gen)) if par >= 0]

        def coeff(terms, k):
            return sum(c * (nodes[nd][k] if nd >= 0 else (k == 0)) for c, nd in terms) % PRIME

        for k in range(T):
            for out, P, G in pairs:
                out[k] = sum(P[j] * G[k - j] for j in range(k + 1)) % PRIME
            if k + 1 < T:
                inv = pow(k + 1, PRIME - 2, PRIME)
                for g, terms in self.comp_rhs.items():
                    gser[g][k + 1] = coeff(terms, k) * inv % PRIME
        zs = {c: [coeff(t, k) for k in range(T)] for c, t in self.comp_B.items()}
        Js = {ca: [coeff(t, k) for k in range(T)] for ca, t in self.comp_J.items()}
        out = []
        for k in range(K + 1):
            v = [0] * self.N
            for c, ser in zs.items():
                v[c] = ser[0]
            out.append(tuple(v))
            if k == K:
                break
            L = T - k - 1
            nz = {}
            for c in sorted(set(zs) | set(self.by_row)):
                zc = zs.get(c)
                ser = [(j + 1) * zc[j + 1] if zc is not None else 0 for j in range(L)]
                for a, ca in self.by_row.get(c, ()):
                    za = zs.get(a)
                    if za is not None:
                        Jser = Js[ca]
                        for j in range(L):
                            ser[j] -= sum(Jser[i] * za[j - i] for i in range(j + 1))
                ser = [x % PRIME for x in ser]
                if any(ser):
                    nz[c] = ser
            zs = nz
        return out


def _read(zs: Dict[int, list], S: Sequence[int], N: int) -> Tuple[tuple, Jacobian]:
    """(values, Jacobian columns) of a field from the constant coefficients of its series."""
    values = [0] * N
    jac: Jacobian = {}
    for c, ser in zs.items():
        v = ser[0]
        values[c] = v[0]
        for s, a in enumerate(S):
            if v[s + 1]:
                jac.setdefault(a, {})[c] = v[s + 1]
    return tuple(values), jac


def bracket_recurrence(zs: Dict[int, list], Js: Dict[tuple, list], by_row: Dict[int, list], S: Sequence[int],
                        N: int, K: int, width: int) -> List[Tuple[tuple, Jacobian]]:
    """[(values, Jacobian)] of z_0 = B, …, z_K from the series of z_0 = B(x(t)) and DA(x(t)) (K + 1
    coefficients each, dual numbers of ``width``): z_(k+1) = z_k' − DA·z_k (module docstring)."""
    T = K + 1
    out = [_read(zs, S, N)]
    for k in range(1, K + 1):
        L = T - k                       # coefficients of z_k
        nz: Dict[int, list] = {}
        for c in sorted(set(zs) | set(by_row)):
            ser = []
            zc = zs.get(c)
            for j in range(L):
                acc = [(j + 1) * x for x in zc[j + 1]] if zc is not None else [0] * width
                for a, ca in by_row.get(c, ()):
                    za = zs.get(a)
                    if za is None:
                        continue
                    neg = [0] * width
                    Jser = Js[ca]
                    for i in range(j + 1):
                        dual_mul_acc(neg, Jser[i], za[j - i])
                    acc = [u - v for u, v in zip(acc, neg)]
                ser.append([u % PRIME for u in acc])
            if any(any(x) for x in ser):
                nz[c] = ser
        zs = nz
        out.append(_read(zs, S, N))
    return out


def parts(el) -> Tuple[PolyElement, Optional[PolyElement]]:
    """(numerator, denominator or None) of a ring element."""
    return (el, None) if isinstance(el, PolyElement) else (el.numer, el.denom)


def dual_quotient(num: list, den: Optional[list], q: list, k: int, width: int, inverses: Dict[tuple, int],
                   key: tuple) -> list:
    """Coefficient k of the series q = num/den (dual numbers; q known below k, den[0] invertible;
    ``den`` None: q = num): q_k = (num_k − Σ_(j=1..k) den_j q_(k−j)) / den_0 (the inverse of den_0
    kept in ``inverses`` under the denominator's ``key``)."""
    if den is None:
        return num
    acc = list(num)
    for j in range(1, k + 1):
        neg = [0] * width
        dual_mul_acc(neg, den[j], q[k - j])
        acc = [u - v for u, v in zip(acc, neg)]
    d0 = den[0]
    iv = inverses.get(key)
    if iv is None:
        if d0[0] % PRIME == 0:
            raise SingularPoint("a denominator vanishes along the flow's base point")
        iv = inverses[key] = pow(d0[0], PRIME - 2, PRIME)
    r0 = acc[0] * iv % PRIME
    return [r0] + [(acc[i] - r0 * d0[i]) * iv % PRIME for i in range(1, width)]


def generator_odes(R, rules, moving: Sequence[int], need: set, trie: MonomialTrie):
    """(rhs, need): the generators' ODE along the flow of A, gen_g' = Σ_a mult(a, g) · A_a over the
    moving coordinates a whose chain rule names g ({g: [(compiled multiplier or None for 1, a)]}), for
    the generators ``need`` closed under the multipliers' generators (sorted)."""
    rhs: Dict[int, List[Tuple[Optional[list], int]]] = {}
    todo = sorted(need)
    while todo:
        g = todo.pop()
        terms = []
        for a in moving:
            for gg, mult in rules[a]:
                if gg == g:
                    terms.append((None if mult == 1 else compile_poly(R, mult, trie), a))
                    if mult != 1:
                        for h in sorted(generators_of(mult) - need):
                            need.add(h)
                            todo.append(h)
        if terms:
            rhs[g] = terms
    return rhs, sorted(need)


class RationalIteratedBrackets:
    """:class:`IteratedBrackets` for fields whose components have denominators (a Lagrangian model's
    mass matrix inverse, a rewritten model's Jacobian determinant): every element N/D is the
    series quotient of the series of N and D along the flow, q_k = (N_k − Σ_(j≥1) D_j q_(k−j))/D_0
    (exact in GF(p) at points where D ≠ 0, else SingularPoint), and the Jacobian of A is
    ∂_a(N/D) = (∂_a N − (N/D) ∂_a D)/D from the polynomial partials of N and D, so no fraction is
    ever differentiated or cancelled symbolically.  The generators move by
    gen_g' = Σ_a mult(a, g)·A_a (the ring's chain rule, ``R.chain_rules()``).  Same interface and
    values as :class:`IteratedBrackets` (the identities are those of its module docstring)."""

    def __init__(self, R, A: Sequence, B: Sequence):
        self.R = R
        N = self.N = len(R.coords)
        rules = R.chain_rules()
        trie = self.trie = MonomialTrie()

        def rational(el):
            num, den = parts(el)
            return compile_poly(R, num, trie), (compile_poly(R, den, trie) if den is not None else None)
        moving = [a for a in range(N) if A[a]]
        self.comp_A = {a: rational(A[a]) for a in moving}
        self.comp_B = {c: rational(B[c]) for c in range(N) if B[c]}
        self.comp_J: Dict[Tuple[int, int], tuple] = {}
        need = set()
        for e in [A[a] for a in moving] + [e for e in B if e]:
            for p in parts(e):
                if p is not None:
                    need |= generators_of(p)
        for c in moving:
            num, den = parts(A[c])
            for a in R.coordinates_of(A[c]):
                dn = R.partial(num, a)
                dd = R.partial(den, a) if den is not None else R.zero
                if dn or dd:
                    self.comp_J[(c, a)] = (compile_poly(R, dn, trie), compile_poly(R, dd, trie))
                    need |= generators_of(dn) | generators_of(dd)
        self.rhs, self.need = generator_odes(R, rules, moving, need, trie)
        self.rules = rules
        self.S = sorted({a for a in range(N) for g, _ in rules[a] if g in need})
        self.longest = 0
        self.by_row: Dict[int, List[Tuple[int, int]]] = {}
        for (c, a) in self.comp_J:
            self.by_row.setdefault(c, []).append((a, (c, a)))

    def run(self, point, K: int, jacobians: bool = True) -> List[Tuple[tuple, Jacobian]]:
        """As :meth:`IteratedBrackets.run` (without ``jacobians``: dual numbers of width 1)."""
        self.longest = max(self.longest, K)
        R, trie = self.R, self.trie
        S = self.S if jacobians else []
        width = len(S) + 1
        T = K + 1
        gser = initial_series(R, self.rules, self.need, S, point, T, width)
        nodes: List[list] = [gser[g] if par < 0 else [None] * T for par, g in zip(trie.parent, trie.gen)]
        one = [[1] + [0] * (width - 1)] + [[0] * width for _ in range(T - 1)]

        def series_of(terms, k):
            return poly_coeff(terms, nodes, gser, k, width) if terms is not None else one[k]
        inverses: Dict[tuple, int] = {}
        qA: Dict[int, list] = {a: [] for a in self.comp_A}
        dA: Dict[int, list] = {a: [] for a in self.comp_A}
        mults: Dict[int, list] = {}
        for k in range(T):
            node_products(trie, nodes, gser, k, width)
            for a, (nt, dt) in self.comp_A.items():
                if dt is not None:
                    dA[a].append(series_of(dt, k))
                qA[a].append(dual_quotient(series_of(nt, k), dA[a] if dt is not None else None, qA[a], k, width,
                                            inverses, ("A", a)))
            if k + 1 < T:
                inv = pow(k + 1, PRIME - 2, PRIME)
                for g, terms in self.rhs.items():
                    acc = [0] * width
                    for mt, a in terms:
                        ms = mults.setdefault(id(mt), [])
                        while len(ms) <= k:
                            ms.append(series_of(mt, len(ms)))
                        for j in range(k + 1):
                            dual_mul_acc(acc, ms[j], qA[a][k - j])
                    gser[g][k + 1] = [x * inv % PRIME for x in acc]
        zs: Dict[int, list] = {}
        for c, (nt, dt) in self.comp_B.items():
            den = [series_of(dt, k) for k in range(T)] if dt is not None else None
            q: list = []
            for k in range(T):
                q.append(dual_quotient(series_of(nt, k), den, q, k, width, inverses, ("B", c)))
            zs[c] = q
        Js: Dict[tuple, list] = {}
        for (c, a), (dnt, ddt) in self.comp_J.items():
            # ∂_a A^c = (∂_a N − q ∂_a D)/D
            num = []
            dd = [poly_coeff(ddt, nodes, gser, j, width) for j in range(T)] if ddt else []
            for k in range(T):
                acc = list(poly_coeff(dnt, nodes, gser, k, width))
                for j in range(k + 1 if dd else 0):
                    neg = [0] * width
                    dual_mul_acc(neg, qA[c][k - j], dd[j])
                    acc = [u - v for u, v in zip(acc, neg)]
                num.append([u % PRIME for u in acc])
            q = []
            for k in range(T):
                q.append(dual_quotient(num[k], dA[c] if self.comp_A[c][1] is not None else None, q, k, width,
                                        inverses, ("A", c)))
            Js[(c, a)] = q
        return bracket_recurrence(zs, Js, self.by_row, S, self.N, K, width)

