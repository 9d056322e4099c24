"""Scanning expressions for the generators of the differential ring of :mod:`flatcli.kernel.ring`
(DESIGN §1): the coordinates under sin, cos and exp, the integer combinations of coordinates
under sin/cos (angle generators of their own), and the general atoms sin g, cos g, exp h of
other arguments.  Their chain rules make the ring a differential ring for the derived flags of
Rathinam-Sluis 1995 (Def. 8).
"""
from __future__ import annotations

import functools
from typing import Iterable, List, Optional, Tuple

import sympy

from .generic import NotExact
from .modular import phase_terms


class NotInRing(Exception):
    """The expression is not in the differential ring (use sympy)."""


def integer_linear(arg: sympy.Expr):
    """(constant, [(symbol, k)]) for arg = constant + Σ k q with integer k, else None."""
    const = sympy.Integer(0)
    terms = []
    for term, coeff in arg.as_coefficients_dict().items():
        if term == 1:
            const = coeff
        elif isinstance(term, sympy.Symbol) and coeff.is_Integer:
            terms.append((term, int(coeff)))
        elif term.is_number and not term.free_symbols:
            const = const + coeff * term
        else:
            return None
    return const, terms


def angle_key(terms) -> Tuple[tuple, int]:
    """(normalized Σ k q as a sorted tuple with first k > 0, sign) for a multi-term angle."""
    key = tuple(sorted(terms, key=lambda t: t[0].name))
    if key and key[0][1] < 0:
        return tuple((q, -k) for q, k in key), -1
    return key, 1


@functools.lru_cache(maxsize=8192)
def _atoms_by_kind(e: sympy.Expr) -> Tuple[frozenset, tuple, tuple, tuple]:
    """(free symbols, sin/cos/tan atoms, exp atoms, Pow atoms) of one expression, from one traversal
    (the rings of a check's prolongations and rewrites meet the same equations again: scanned once)."""
    found = e.atoms(sympy.sin, sympy.cos, sympy.tan, sympy.exp, sympy.Pow)
    key = sympy.default_sort_key
    return (frozenset(e.free_symbols),
            tuple(sorted((a for a in found if isinstance(a, (sympy.sin, sympy.cos, sympy.tan))), key=key)),
            tuple(sorted((a for a in found if isinstance(a, sympy.exp)), key=key)),
            tuple(sorted((a for a in found if isinstance(a, sympy.Pow)), key=key)))


def scan_generators(exprs: Iterable[sympy.Expr], angles: Optional[set] = None):
    """Symbols, the coordinates under sin/cos/tan and under exp (and, into ``angles``, the
    normalized integer combinations of several coordinates under sin/cos)."""
    symbols, trig, exps = set(), set(), set()
    for e in exprs:
        free, trig_atoms, exp_atoms, pow_atoms = _atoms_by_kind(sympy.sympify(e))
        symbols |= free
        for a in trig_atoms:
            trig |= a.args[0].free_symbols
            lin = integer_linear(a.args[0]) if angles is not None else None
            if lin is not None and (len(lin[1]) > 1 or (len(lin[1]) == 1 and abs(lin[1][0][1]) != 1)):
                angles.add(angle_key(lin[1])[0])
        for a in exp_atoms:
            exps |= a.args[0].free_symbols
        for a in pow_atoms:
            if a.args[0] == sympy.E:
                exps |= a.args[1].free_symbols
    return symbols, trig, exps


def general_atoms(exprs: Iterable[sympy.Expr]) -> Tuple[List[sympy.Expr], List[sympy.Expr]]:
    """Arguments g of sin/cos/tan (sign-normalized) and of exp that are not integer combinations of
    coordinates (e.g. the polynomials a change of coordinates puts there), or, under exp, have a
    negative coefficient, sorted canonically."""
    trig, exps = set(), set()
    for e in exprs:
        _, trig_atoms, exp_atoms, _ = _atoms_by_kind(sympy.sympify(e))
        for a in trig_atoms:
            arg = a.args[0]
            lin = integer_linear(arg)
            if lin is None or not (lin[0] / (sympy.pi / 2)).is_Integer:
                trig.add(-arg if arg.could_extract_minus_sign() else arg)
        for a in exp_atoms:
            lin = integer_linear(a.args[0])
            # exp(−q) as a generator of its own (∂ exp(−q) = −exp(−q)): a polynomial, not 1/E_q
            if lin is None or lin[0] != 0 or any(k < 0 for _, k in lin[1]):
                exps.add(a.args[0])
    for arg, under_exp in [(a, False) for a in trig] + [(a, True) for a in exps]:
        try:
            phase_terms(arg, under_exp)     # their values come from the exact phase evaluator
        except NotExact as exc:
            raise NotInRing(str(exc)) from None
    return sorted(trig, key=sympy.srepr), sorted(exps, key=sympy.srepr)
