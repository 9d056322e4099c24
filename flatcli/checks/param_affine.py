"""Flat outputs that differ by the order of their components share one parameterization (issue 15 item 1).

If y = P z for a permutation P, then y is a flat output exactly when z is, with the same order, and
a parameterization x = φ(Z, Ż, …) of z gives the one of y by renaming the flat coordinates,
Z = Pᵀ Y (Fliess, Lévine, Martin, Rouchon 1995, Def. 1: flat outputs are defined up to such
changes of coordinates; DESIGN §2.5).  The derived and the Smith tests of one model often certify
the same output in another order (a car with trailers (x, y) / (y, x), the ball and beam (r, θ) /
(θ, r)), and they convert the model with different assumptions on the states (the derived test's
are real, the Smith test's plain): both are solved once, as the representative of :func:`affine_form`:
the components sorted (operations, then text) in the system with plain states and inputs.  The
representative is computed from y alone, so the parameterization shown for y is a pure function
of y, whatever ran before in the process; the one obtained for y is checked by substitution on y
itself like any other (:mod:`flatcli.checks.parameterization`).

A general y = A z + b (A, b free of the states and inputs: the PVTOL's −ε sin θ + x,
2ε cos²(θ/2) + z of (ε cos θ + z, ε sin θ − x)) would be exact as well, but measured on models/,
the texts obtained through z were longer than the ones solved for y (the field-controlled DC
motor's input 336 → 1171 operations through the scale 1/(2c)): only the permutations are used.
A renamed text has as many operations (count_ops) as the one solved for y, on models/.
"""
from __future__ import annotations

import dataclasses
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..kernel.jets import ExplicitSystem
from ..model import jet_symbol, split_jet


@dataclasses.dataclass(frozen=True)
class AffineForm:
    """y_{order[j]} = z_j (the representative z of the outputs y), z and ``system`` written in states
    and inputs without assumptions (``targets``: each back to the system's own symbol)."""
    z: Tuple[sympy.Expr, ...]
    order: Tuple[int, ...]
    system: ExplicitSystem
    targets: Dict[sympy.Symbol, sympy.Symbol]

    @property
    def renames(self) -> bool:
        """Whether the flat coordinates are permuted (else only the states' assumptions differ)."""
        return self.order != tuple(range(len(self.order)))


def affine_form(system: ExplicitSystem, outputs: Sequence[sympy.Expr]) -> Optional[AffineForm]:
    """The representative of ``outputs`` (module docstring), or None when it is the outputs themselves
    or two components are equal (then the outputs are parameterized as they are)."""
    outputs = [sympy.sympify(y) for y in outputs]
    order = tuple(sorted(range(len(outputs)), key=lambda i: (sympy.count_ops(outputs[i]), str(outputs[i]), i)))
    plain, back = _plain(system)
    z = tuple(outputs[i].xreplace(back) for i in order)
    if (not back and list(z) == outputs) or len(set(z)) < len(z):
        return None
    return AffineForm(z, order, plain, {p: s for s, p in back.items()})


def _plain(system: ExplicitSystem):
    """(the system with its states and inputs as symbols without assumptions, the renaming)."""
    back = {s: sympy.Symbol(s.name) for s in list(system.states) + list(system.inputs) if s != sympy.Symbol(s.name)}
    if not back:
        return system, back
    return dataclasses.replace(system, states=tuple(s.xreplace(back) for s in system.states),
                               inputs=tuple(s.xreplace(back) for s in system.inputs),
                               f=tuple(sympy.sympify(e).xreplace(back) for e in system.f)), back


def jet_map(form: AffineForm, Zs: Sequence[sympy.Symbol], Ys: Sequence[sympy.Symbol],
            symbols) -> Dict[sympy.Symbol, sympy.Symbol]:
    """Z_j^(k) ↦ Y_{order[j]}^(k) for the flat jets among ``symbols``."""
    index = {Z.name: j for j, Z in enumerate(Zs)}
    out: Dict[sympy.Symbol, sympy.Symbol] = {}
    for s in symbols:
        base, k = split_jet(s)
        if base in index:
            out[s] = jet_symbol(Ys[form.order[index[base]]], k)
    return out


def mapped(exprs: List[sympy.Expr], form: AffineForm, Zs, Ys) -> List[sympy.Expr]:
    """``exprs`` in the flat jets of y (:func:`jet_map`; simultaneous renaming)."""
    symbols = set().union(*[e.free_symbols for e in exprs]) if exprs else set()
    m = jet_map(form, Zs, Ys, symbols)
    return [e.xreplace(m) for e in exprs] if any(k != v for k, v in m.items()) else list(exprs)

