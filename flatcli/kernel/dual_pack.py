"""Cauchy products of truncated series of dual numbers in GF(p) by Kronecker substitution (gmpy2).

A dual number is [value, g_1, ..., g_N] (value and exact gradient, :mod:`flatcli.kernel.series`,
:mod:`flatcli.kernel.ore_values`); a series is a list of them, the coefficients of t^0, t^1, ...
The t^k coefficient of a product is Σ_{i ≤ k} x_i ⊙ y_{k−i} with x ⊙ y = (x⁰y⁰, x⁰∇y + y⁰∇x).  With
the series packed into integers (slots of ``SLOT_BITS`` bits: the values one per slot, the gradients
coefficient after coefficient, N slots each), the values of the product are the slots of one
integer product, and its gradients the slots of Σ_i x_i⁰·(∇y packed) shifted i coefficients up, plus
the same with x and y exchanged.  Every slot is then reduced mod p = 2^61 − 1 on the packed integer
(2^61 ≡ 1: the 61-bit parts of a slot summed, twice, then p subtracted where reached) and read as
the low 64-bit word of its three.  These are the very sums of products of integers in [0, p) that
the entry-by-entry loop forms, reduced once, so every value, zero test and rank decided on them is
unchanged.  A slot receives at most 2·T products below p² < 2^122: 192-bit slots are exact while
T < 2^60 (:data:`MAX_TERMS`, far beyond any truncation).

Without gmpy2 (a dependency of flatcli; ``pack`` converts whole lists in C), on a big-endian machine
or for another modulus the callers keep their own loops (:func:`worth_packing` is False).
"""
from __future__ import annotations

from array import array
import sys
from typing import Dict, List, Sequence, Tuple

from .generic import PRIME

try:
    from gmpy2 import mpz, pack
except ImportError:             # pragma: no cover - gmpy2 is a dependency
    pack = None

SLOT_BITS = 192             # three 64-bit words per slot
MAX_TERMS = 1 << 20         # products summed into one slot (each below 2^122)
MIN_TERMS = 3               # shorter series: the entry-by-entry loop is as fast
_FAST = pack is not None and sys.byteorder == "little" and PRIME == 2 ** 61 - 1 and array("Q").itemsize == 8
_MASKS: Dict[int, Tuple] = {}


def worth_packing(T: int, n: int, p: int) -> bool:
    """Whether :func:`cauchy` is used for series of T terms with gradients of length n in GF(p) (it
    gives the numbers of the entry-by-entry loop)."""
    return _FAST and p == PRIME and MIN_TERMS <= T < MAX_TERMS and n > 0


def _masks(count: int) -> Tuple:
    """Per-slot masks of ``count`` slots: bits [0, 61), [0, 70), [0, 10) and the slot ones."""
    hit = _MASKS.get(count)
    if hit is None:
        if len(_MASKS) > 256:
            _MASKS.clear()
        hit = _MASKS[count] = tuple(pack([v] * count, SLOT_BITS) for v in
                                    (PRIME, (1 << 70) - 1, (1 << 10) - 1, 1))
    return hit


def reduced_slots(g, count: int) -> List[int]:
    """The first ``count`` slots of g (each below 2^143), each reduced mod p = 2^61 − 1, as ints."""
    m61, m70, m10, ones = _masks(count)
    g &= (mpz(1) << (SLOT_BITS * count)) - 1
    g = (g & m61) + ((g >> 61) & m61) + ((g >> 122) & m70)      # ≡ mod p, below 2^71 per slot
    g = (g & m61) + ((g >> 61) & m10)                           # below 2^61 + 2^10
    g += ones                                                   # v + 1 ≥ 2^61 exactly when v ≥ p
    g = (g & m61) + ((g >> 61) & ones) - ones                   # v − p there, else v
    words = array("Q", g.to_bytes(3 * 8 * count, "little"))
    return words[::3].tolist()


def cauchy(a: Sequence[List[int]], b: Sequence[List[int]], T: int, n: int) -> List[List[int]]:
    """The first T coefficients Σ_{i ≤ k} a_i ⊙ b_{k−i} of the product of two series of dual numbers
    with gradients of length ``n`` (values and gradients in [0, p), p = 2^61 − 1; ``a``, ``b`` at least
    T long)."""
    a, b = a[:T], b[:T]
    av = [x[0] for x in a]
    bv = [y[0] for y in b]
    values = reduced_slots(pack(av, SLOT_BITS) * pack(bv, SLOT_BITS), T)
    ga = pack([g for x in a for g in x[1:]], SLOT_BITS)
    gb = pack([g for y in b for g in y[1:]], SLOT_BITS)
    stride = SLOT_BITS * n
    grads = mpz(0)
    for i in range(T):                      # Σ_i x_i⁰·∇y shifted i coefficients up, and the same for y
        if av[i]:
            grads += (gb * av[i]) << (stride * i)
        if bv[i]:
            grads += (ga * bv[i]) << (stride * i)
    gs = reduced_slots(grads, T * n)
    return [[values[k]] + gs[k * n:(k + 1) * n] for k in range(T)]
