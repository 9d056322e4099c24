"""Gauss–Jordan elimination over an exact field given by its elements (Q(λ), GF(p)(λ), …).

The elements need only ``!= 0``, ``/``, ``*`` and ``-``: the reduction test (Rathinam–Sluis 1995
§3) eliminates over the field of rational functions of the unknown constants λ, both for the
span of its condition polynomials and for the kernel of its first-integral ansatz.
"""
from __future__ import annotations

from typing import Callable, Dict, List, Optional, Sequence, Tuple


def subtract_scaled(row: Dict, f, other: Dict) -> None:
    """row -= f·other for sparse rows (dicts of their nonzero entries), in place; entries that become
    zero are removed."""
    for j, y in other.items():
        z = row.get(j, 0) - f * y
        if z:
            row[j] = z
        else:
            row.pop(j, None)


def reduced_row_echelon(rows: Sequence[Sequence], is_zero: Optional[Callable] = None,
                        magnitude: Optional[Callable] = None) -> Tuple[List[list], List[int]]:
    """(the reduced row echelon form, its pivot columns) by Gauss-Jordan; rows of zeros are dropped.

    Exact fields need nothing more.  Floating point (kernel/generic.py's numeric fallback) passes
    ``is_zero`` (its threshold) and ``magnitude`` (partial pivoting: the candidate of largest
    magnitude is the pivot)."""
    rows = [list(r) for r in rows]
    if not rows:
        return [], []
    nonzero = (lambda x: x != 0) if is_zero is None else (lambda x: not is_zero(x))
    pivots: List[int] = []
    r = 0
    for c in range(len(rows[0])):
        if r == len(rows):
            break
        cands = [i for i in range(r, len(rows)) if nonzero(rows[i][c])]
        if not cands:
            continue
        piv = cands[0] if magnitude is None else max(cands, key=lambda i: magnitude(rows[i][c]))
        rows[r], rows[piv] = rows[piv], rows[r]
        p = rows[r][c]
        rows[r] = [x / p for x in rows[r]]
        for i in range(len(rows)):
            if i != r and nonzero(rows[i][c]):
                f = rows[i][c]
                rows[i] = [a - f * b for a, b in zip(rows[i], rows[r])]
        pivots.append(c)
        r += 1
    return rows[:r], pivots
