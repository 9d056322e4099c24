"""Cauchy products of truncated series of dual numbers in GF(p) by Kronecker substitution (gmpy2).

A dual number is [value, g_1, ..., g_N] (value and exact gradient, :mod:`flatcli.kernel.series`,
:mod:`flatcli.kernel.ore_values`); a series is a list of them, the coefficients of t^0, t^1, ...
The t^k coefficient of a product is Σ_{i ≤ k} x_i ⊙ y_{k−i} with x ⊙ y = (x⁰y⁰, x⁰∇y + y⁰∇x).  With
the series packed into integers (slots of ``SLOT_BITS`` bits: the values one per slot, the gradients
coefficient after coefficient, N slots each), the values of the product are the slots of one
integer product and its gradients the slots of two (the values packed N slots apart, so that the
k-th block of the product holds Σ_{i ≤ k} x_i⁰ ∇y_{k−i}); each slot is then reduced mod p.  These
are the very sums of products of integers in [0, p) that the entry-by-entry loop forms, reduced
once, so every value, zero test and rank decided on them is unchanged.  A slot receives at most
2·T products below p² < 2^122: 144-bit slots are exact while T < 2^20 (:data:`MAX_TERMS`).

Without gmpy2 (a dependency of flatcli; its ``pack``/``unpack`` convert whole lists in C) the
callers keep their own loops (:func:`worth_packing` is False).
"""
from __future__ import annotations

from typing import List, Sequence

try:
    from gmpy2 import mpz, pack, unpack
except ImportError:             # pragma: no cover - gmpy2 is a dependency
    pack = None

SLOT_BITS = 144
MAX_TERMS = 1 << 20         # products summed into one slot (each below 2^122): exact below 2^143
MIN_TERMS = 3               # shorter series: the entry-by-entry loop is as fast


def worth_packing(T: int, n: int) -> bool:
    """Whether :func:`cauchy` is used for series of T terms with gradients of length n (it gives the
    numbers of the entry-by-entry loop)."""
    return pack is not None and MIN_TERMS <= T < MAX_TERMS and n > 0


def _slots(g, count: int) -> list:
    """The first ``count`` slots of the integer g (zeros past its top slot)."""
    out = unpack(g, SLOT_BITS) if g else []
    if len(out) < count:
        out.extend([0] * (count - len(out)))
    return out


def cauchy(a: Sequence[List[int]], b: Sequence[List[int]], T: int, n: int, p: int) -> List[List[int]]:
    """The first T coefficients Σ_{i ≤ k} a_i ⊙ b_{k−i} of the product of two series of dual numbers
    with gradients of length ``n`` (values and gradients in [0, p); ``a``, ``b`` at least T long)."""
    a, b = a[:T], b[:T]
    av = [x[0] for x in a]
    bv = [y[0] for y in b]
    values = _slots(pack(av, SLOT_BITS) * pack(bv, SLOT_BITS), T)
    ga = pack([g for x in a for g in x[1:]], SLOT_BITS)
    gb = pack([g for y in b for g in y[1:]], SLOT_BITS)
    stride = SLOT_BITS * n
    grads = mpz(0)
    for i in range(T):                      # Σ_i x_i⁰·∇y shifted i coefficients up, and the same for y
        if av[i]:
            grads += (gb * av[i]) << (stride * i)
        if bv[i]:
            grads += (ga * bv[i]) << (stride * i)
    gs = _slots(grads & ((mpz(1) << (stride * T)) - 1), T * n)
    return [[int(values[k] % p)] + [int(g % p) for g in gs[k * n:(k + 1) * n]] for k in range(T)]
