"""Truncated series of dual numbers in GF(p) with their gradients packed in one integer.

The value-based Smith decomposition (:mod:`flatcli.kernel.ore_values`, Lévine 2011 Appendix A and
eq. (21) on values) works on series [a_0, a_1, ...] (the Taylor coefficients of a function along a
generic trajectory) of dual numbers a_k = [value, g_1, ..., g_N] (value and exact gradient with
respect to the jet coordinates).  :class:`PSer` keeps the T values as a list of ints and the T·N
gradient entries packed, coefficient after coefficient, in the slots of one integer (slots of
``SLOT_BITS`` = 192 bits, each holding a residue in [0, p), p = 2^61 − 1), so that a sum, a
scaling, the Cauchy product (each value times the other series' packed gradients, shifted by its
order and summed) and d/dt are a few operations on big integers instead of loops over the T·N entries.  Every slot is
reduced mod p on the packed integer (2^61 ≡ 1: the 61-bit parts of a slot summed, then p subtracted
where reached), so the residues are the ones the entry-by-entry loops compute: every value, zero test
and rank decided on them is unchanged.  A slot receives at most 2·T products below p² < 2^122 before
a reduction: exact while T < 2^20.

With gmpy2 (a dependency of flatcli) the integers are ``mpz`` and packing is ``gmpy2.pack``; without
it, Python ints built from the slots' bytes (the same numbers, slower).
"""
from __future__ import annotations

from array import array
import sys
from typing import Dict, List, Sequence, Tuple

from .generic import PRIME

try:
    from gmpy2 import mpz, pack as _gmpy_pack
except ImportError:             # pragma: no cover - gmpy2 is a dependency
    mpz, _gmpy_pack = int, None

SLOT_BITS = 192
_WORDS = SLOT_BITS // 64
_LITTLE = sys.byteorder == "little"
assert PRIME == 2 ** 61 - 1, "the slot reduction is the one of p = 2^61 - 1"


def pack(values: Sequence[int]):
    """The integer whose 192-bit slots hold ``values`` (each in [0, 2^192): the masks of
    :func:`masks` have 70-bit slots)."""
    if _gmpy_pack is not None:
        return _gmpy_pack(list(values), SLOT_BITS) if values else mpz(0)
    # without gmpy2: each value as its slot's 24 little-endian bytes (linear in the count)
    return int.from_bytes(b"".join(int(v).to_bytes(8 * _WORDS, "little") for v in values), "little")


def unpack(g, count: int) -> List[int]:
    """The first ``count`` slots of a reduced packed integer (each below 2^64), as ints."""
    if count <= 0:
        return []
    words = array("Q", int(g).to_bytes(8 * _WORDS * count, "little") if _gmpy_pack is None
                  else g.to_bytes(8 * _WORDS * count, "little"))
    if not _LITTLE:             # pragma: no cover - big-endian machines
        words.byteswap()
    return words[::_WORDS].tolist()


_MASKS: Dict[int, Tuple] = {}


def masks(count: int) -> Tuple:
    """(bits [0, 61), [0, 70), [0, 10) of each slot, the slot ones, p in each slot, all the ``count``
    slots) for ``count`` slots (memoised)."""
    hit = _MASKS.get(count)
    if hit is None:
        if len(_MASKS) > 4096:
            _MASKS.clear()
        hit = _MASKS[count] = tuple(pack([v] * count) for v in
                                    (PRIME, (1 << 70) - 1, (1 << 10) - 1, 1, PRIME)) + \
            ((mpz(1) << (SLOT_BITS * count)) - 1,)
    return hit


def reduce_full(g, count: int):
    """The first ``count`` slots of g (each below 2^143) reduced mod p, packed."""
    m61, m70, m10, ones, _, full = masks(count)
    g &= full
    g = (g & m61) + ((g >> 61) & m61) + ((g >> 122) & m70)      # ≡ mod p, below 2^71 per slot
    g = (g & m61) + ((g >> 61) & m10)                           # below 2^61 + 2^10
    g += ones                                                   # v + 1 ≥ 2^61 exactly when v ≥ p
    return (g & m61) + ((g >> 61) & ones) - ones


def reduce_small(g, count: int):
    """The slots of g (``count`` slots, each below 2p) reduced mod p, packed."""
    m61, _, _, ones, _, _ = masks(count)
    g += ones
    return (g & m61) + ((g >> 61) & ones) - ones


class PSer:
    """A series of T dual numbers: ``v`` the T values, ``g`` the T·N gradient entries packed
    (coefficient k in slots k·N … k·N + N − 1), every entry a residue in [0, p).  Immutable by
    convention (the ring's operations return new ones).  ``len`` is T, the exact terms."""

    __slots__ = ("v", "g")

    def __init__(self, v: List[int], g):
        self.v = v
        self.g = g

    def __len__(self) -> int:
        return len(self.v)

    def __bool__(self) -> bool:
        return bool(self.v)


class PackedOps:
    """The operations on :class:`PSer` of gradient length N in GF(p) (module docstring)."""

    def __init__(self, N: int):
        self.N = N
        self.p = PRIME
        self.stride = SLOT_BITS * N
        self._block = (mpz(1) << self.stride) - 1
        self._deriv_masks: Dict[int, list] = {}

    # -- conversions -------------------------------------------------------------------
    def from_list(self, s: Sequence[Sequence[int]]) -> PSer:
        """The packed form of a series given as a list of dual numbers [value, g_1, …, g_N]."""
        N = self.N
        if not N:
            return PSer([d[0] for d in s], 0)
        return PSer([d[0] for d in s], pack([x for d in s for x in d[1:]]))

    def to_list(self, a: PSer) -> List[List[int]]:
        """The series as a list of dual numbers."""
        N = self.N
        gs = unpack(a.g, len(a) * N) if a.g else [0] * (len(a) * N)
        return [[v] + gs[k * N:(k + 1) * N] for k, v in enumerate(a.v)]

    def gradient(self, a: PSer, k: int) -> List[int]:
        """The gradient of the coefficient t^k as a list."""
        if not a.g or not self.N:
            return [0] * self.N
        return unpack((a.g >> (self.stride * k)) & self._block, self.N)

    def gradient_zero(self, a: PSer, k: int) -> bool:
        """Whether the gradient of the coefficient t^k vanishes."""
        return not a.g or not ((a.g >> (self.stride * k)) & self._block)

    def truncated(self, a: PSer, T: int) -> PSer:
        """The first T coefficients."""
        if len(a) <= T:
            return a
        return PSer(a.v[:T], a.g & masks(T * self.N)[5] if a.g else a.g)

    def _grad_to(self, a: PSer, T: int):
        return a.g if len(a) <= T or not a.g else a.g & masks(T * self.N)[5]

    # -- arithmetic --------------------------------------------------------------------
    def const(self, v: int, length: int) -> PSer:
        """The series of the constant ``v`` (exact to any order: ``length`` ≥ 1 terms)."""
        if length <= 0:
            raise IndexError("a constant series has at least one term")
        return PSer([v % self.p] + [0] * (length - 1), mpz(0))

    def add(self, a: PSer, b: PSer, sign: int = 1) -> PSer:
        """a + sign·b (exact to the shorter length)."""
        p = self.p
        T = min(len(a), len(b))
        v = [(x + sign * y) % p for x, y in zip(a.v, b.v)]
        ga, gb = self._grad_to(a, T), self._grad_to(b, T)
        count = T * self.N
        if not gb:
            g = ga
        elif sign == 1:
            g = reduce_small(ga + gb, count) if ga else gb
        elif sign == -1:
            g = reduce_small(ga + (masks(count)[4] - gb), count)
        else:
            g = reduce_full(ga + (sign % p) * gb, count)
        return PSer(v, g)

    def scal(self, c: int, a: PSer) -> PSer:
        """c·a for an integer c."""
        p = self.p
        c %= p
        if c == 1:
            return a
        v = [c * x % p for x in a.v]
        g = reduce_full(a.g * c, len(a) * self.N) if a.g else a.g
        return PSer(v, g)

    def mul(self, a: PSer, b: PSer) -> PSer:
        """The first T = min(len a, len b) coefficients of the product (Cauchy product of dual numbers)."""
        p = self.p
        T = min(len(a), len(b))
        av, bv = a.v, b.v
        v = []
        for k in range(T):
            s = 0
            for i in range(k + 1):
                s += av[i] * bv[k - i]
            v.append(s % p)
        ga, gb = self._grad_to(a, T), self._grad_to(b, T)
        if not ga and not gb:
            return PSer(v, mpz(0))
        stride = self.stride
        acc = mpz(0)
        for i in range(T):                  # Σ_i a_i⁰·∇b shifted i coefficients up, and the same for b
            x, y = av[i], bv[i]
            if x and gb:
                acc += (gb * x) << (stride * i)
            if y and ga:
                acc += (ga * y) << (stride * i)
        return PSer(v, reduce_full(acc, T * self.N))

    def inv(self, a: PSer, iv: int) -> PSer:
        """1/a given iv = 1/a⁰ (the value of a_0 nonzero): b_0 = 1/a_0, b_k = −b_0·Σ_{j=1..k} a_j b_{k−j}."""
        p, N = self.p, self.N
        T = len(a)
        av = a.v
        bv = [iv]
        for k in range(1, T):
            s = 0
            for j in range(1, k + 1):
                s += av[j] * bv[k - j]
            bv.append(-iv * s % p)
        if not a.g or not N:
            return PSer(bv, mpz(0))
        stride, block = self.stride, self._block
        ga = [(a.g >> (stride * j)) & block for j in range(T)]
        pm = masks(N)[4]
        # gradient of b_0 = −iv²·∇a_0
        gb = [reduce_small(pm - reduce_full(ga[0] * (iv * iv % p), N), N) if ga[0] else mpz(0)]
        for k in range(1, T):
            # acc = Σ_{j=1..k} a_j ⊙ b_{k−j} (dual); b_k = −(b_0 ⊙ acc)
            accv = 0
            accg = mpz(0)
            for j in range(1, k + 1):
                x, y = av[j], bv[k - j]
                accv += x * y
                if x and gb[k - j]:
                    accg += gb[k - j] * x
                if y and ga[j]:
                    accg += ga[j] * y
            accv %= p
            t = mpz(0)
            if accg:
                t += reduce_full(accg, N) * iv
            if accv and gb[0]:
                t += gb[0] * accv
            gb.append(reduce_small(pm - reduce_full(t, N), N) if t else mpz(0))
        return PSer(bv, _join(gb, stride))

    def _deriv_mask_list(self, T: int) -> list:
        """For d/dt of a series of T terms: the masks, by bit b, of the coefficients j of a >> stride
        (the old t^(j+1)) whose multiplier j + 1 has bit b."""
        hit = self._deriv_masks.get(T)
        if hit is None:
            out = []
            b = 0
            while (1 << b) <= T - 1:
                sel = mpz(0)
                for j in range(T - 1):
                    if (j + 1) >> b & 1:
                        sel |= self._block << (self.stride * j)
                out.append((b, sel))
                b += 1
            hit = self._deriv_masks[T] = out
        return hit

    def deriv(self, a: PSer) -> PSer:
        """D a: coefficient k ← (k + 1)·a_(k+1) (one exact term fewer)."""
        p = self.p
        T = len(a)
        if T <= 1:
            return PSer([], mpz(0))
        v = [k * a.v[k] % p for k in range(1, T)]
        if not a.g:
            return PSer(v, a.g)
        g1 = a.g >> self.stride
        acc = mpz(0)
        for b, sel in self._deriv_mask_list(T):
            part = g1 & sel
            if part:
                acc += part << b
        return PSer(v, reduce_full(acc, (T - 1) * self.N))

    def sincos(self, g: PSer, s0: int, c0: int, inverses: Sequence[int]) -> Tuple[PSer, PSer]:
        """(sin g, cos g) given their values s0, c0 at t = 0 and inverses[k] = 1/k: S_0, C_0 with the
        gradients c0·∇g_0, −s0·∇g_0, then S_k = Σ_{j=1..k} (j/k) g_j ⊙ C_{k−j}, C_k = −Σ (j/k) g_j ⊙ S_{k−j}
        (S' = g'·C, C' = −g'·S: :meth:`flatcli.kernel.series.SeriesEval.sincos`, the same residues)."""
        p, N = self.p, self.N
        T = len(g)
        stride, block = self.stride, self._block
        gv = g.v
        gg = [(g.g >> (stride * j)) & block for j in range(T)] if g.g else [mpz(0)] * T
        Sv, Cv = [s0 % p], [c0 % p]
        Sg = [reduce_full(gg[0] * (c0 % p), N) if gg[0] else mpz(0)]
        Cg = [reduce_full(gg[0] * (-s0 % p), N) if gg[0] else mpz(0)]
        for k in range(1, T):
            ik = inverses[k]
            for out_v, out_g, other_v, other_g, sign in ((Sv, Sg, Cv, Cg, 1), (Cv, Cg, Sv, Sg, -1)):
                v = 0
                acc = mpz(0)
                for j in range(1, k + 1):
                    c = sign * j * ik % p
                    x0, y0 = c * gv[j] % p, c * other_v[k - j] % p      # c·(g_j ⊙ other_{k−j})
                    v += x0 * other_v[k - j]
                    if x0 and other_g[k - j]:
                        acc += other_g[k - j] * x0
                    if y0 and gg[j]:
                        acc += gg[j] * y0
                out_v.append(v % p)
                out_g.append(reduce_full(acc, N) if acc else mpz(0))
        return PSer(Sv, _join(Sg, stride)), PSer(Cv, _join(Cg, stride))


def _join(blocks: Sequence, stride: int):
    """The packed integer of coefficient blocks (block k at bit stride·k)."""
    g = mpz(0)
    for b in reversed(blocks):
        g = (g << stride) + b
    return g
