"""Reduced row echelon form over GF(p) with rows packed into single integers.

The first-integral ansatz (:mod:`flatcli.kernel.integrals`) solves a dense square system over
GF(p) of a few hundred columns (the degree-2 dictionary of the car with n trailers has
O(n²) functions), so Gauss-Jordan costs O(n⁶) element operations.  Here a row is one Python
integer whose fixed-width slots hold its entries: a row operation r_i ← r_i + (p − f)·r_piv is
one multiplication and one addition of integers, done by the interpreter's big-integer loops
instead of one bytecode loop per entry.  The slots are reduced mod p only when a row becomes a
pivot row (or at the end): they are wide enough for every entry to absorb all the operations
(each adds less than p² to a nonnegative slot), so no carry crosses a slot.  The result is the
unique reduced row echelon form, identical to
:func:`flatcli.kernel.generic.reduced_echelon_mod`.
"""
from __future__ import annotations

from typing import List, Sequence, Tuple

from .generic import PRIME
from .sparse_series import SparseEchelon


def _layout(p: int, nrows: int, ncols: int) -> int:
    """Slot width in bytes: room for p + (operations)·(p − 1)² without carry."""
    bits = 2 * p.bit_length() + (2 * (nrows + ncols) + 4).bit_length() + 1
    return (bits + 7) // 8


def _pack(vals: Sequence[int], width: int) -> int:
    return int.from_bytes(b"".join(v.to_bytes(width, "little") for v in vals), "little")


def _unpack(x: int, n: int, width: int) -> List[int]:
    b = x.to_bytes(n * width, "little")
    return [int.from_bytes(b[i * width:(i + 1) * width], "little") for i in range(n)]


def packed_reduced_echelon_mod(rows_in: Sequence[Sequence[int]], ncols: int,
                               p: int) -> Tuple[List[List[int]], List[int]]:
    """(the nonzero rows of the reduced row echelon form over GF(p), the pivot columns), as
    :func:`flatcli.kernel.generic.reduced_echelon_mod` returns them.

    Forward elimination keeps each remaining row shifted so that its lowest slot is the current
    column (read with one mask; the slot of a column once passed is ≡ 0 and dropped); back
    substitution works on the free columns only (a pivot row's entries in the later pivot
    columns do not change while the later rows, already reduced, are subtracted)."""
    if not rows_in or not ncols:
        return [], []
    width = _layout(p, len(rows_in), ncols)
    W = 8 * width
    mask = (1 << W) - 1
    rows = [_pack([x % p for x in r], width) for r in rows_in]
    pivots: List[int] = []
    echelon: List[List[int]] = []       # normalized pivot rows, columns from their pivot on
    r = 0
    for c in range(ncols):
        if r == len(rows):
            break
        best = next((i for i in range(r, len(rows)) if (rows[i] & mask) % p), None)
        if best is None:
            for i in range(r, len(rows)):
                rows[i] >>= W
            continue
        rows[r], rows[best] = rows[best], rows[r]
        vals = _unpack(rows[r], ncols - c, width)
        inv = pow(vals[0] % p, p - 2, p)
        vals = [v * inv % p for v in vals]
        P = _pack(vals, width)
        for i in range(r + 1, len(rows)):
            f = (rows[i] & mask) % p
            rows[i] = ((rows[i] + (p - f) * P) if f else rows[i]) >> W
        pivots.append(c)
        echelon.append(vals)
        r += 1
    rank = len(pivots)
    pivset = set(pivots)
    free = [c for c in range(ncols) if c not in pivset]
    packed_free: List[int] = [0] * rank
    out: List[List[int]] = [[]] * rank
    for i in range(rank - 1, -1, -1):
        vals, c0 = echelon[i], pivots[i]
        x = _pack([vals[f - c0] if f > c0 else 0 for f in free], width)
        for k in range(i + 1, rank):
            g = vals[pivots[k] - c0]
            if g:
                x += (p - g) * packed_free[k]
        red = [v % p for v in _unpack(x, len(free), width)] if free else []
        packed_free[i] = _pack(red, width) if free else 0
        row = [0] * ncols
        row[c0] = 1
        for f, v in zip(free, red):
            row[f] = v
        out[i] = row
    return out, pivots



def sparse_reduced_echelon_mod(rows_in: Sequence[Sequence[int]], ncols: int) -> Tuple[List[List[int]], List[int]]:
    """The reduced row echelon form over GF(PRIME) of sparse rows (the first-integral ansatz of a
    system of hundreds of states on a dictionary of its coordinates: a row per coordinate field,
    one or two entries), from an echelon basis keyed by leading columns (:class:`SparseEchelon`,
    each row reduced once) back-substituted from the last pivot.  Every echelon form of the rows has
    the pivot columns of the reduced one, and the reduced form is unique, so this is the result of
    :func:`packed_reduced_echelon_mod`; the work follows the nonzero entries."""
    ech = SparseEchelon()
    for row in rows_in:
        ech.add({c: x for c, x in enumerate(row) if x % PRIME})
    red = ech.reduced()
    pivots = sorted(red)
    out = []
    for piv in pivots:
        row = [0] * ncols
        for j, x in red[piv].items():
            row[j] = x
        out.append(row)
    return out, pivots


def rref_mod(rows_in: Sequence[Sequence[int]], ncols: int, p: int) -> Tuple[List[List[int]], List[int]]:
    """The reduced row echelon form over GF(p): :func:`sparse_reduced_echelon_mod` for p = PRIME
    when at most one entry in 20 is nonzero (rows of coordinate fields), else
    :func:`packed_reduced_echelon_mod` (the reduced form is unique: only the time differs)."""
    if p == PRIME and ncols >= 64:
        nnz = sum(1 for r in rows_in for x in r if x % p)
        if 20 * nnz <= len(rows_in) * ncols:
            return sparse_reduced_echelon_mod(rows_in, ncols)
    return packed_reduced_echelon_mod(rows_in, ncols, p)
