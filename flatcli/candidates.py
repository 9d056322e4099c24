"""Automatic candidate families for the reduction test (``flatcli check --auto-candidates``).

The flat outputs that made flatness famous are points of the bodies: the PVTOL's Huygens point
(x − ε sin θ, z + ε cos θ) (Martin, Devasia, Paden 1996), the load of a crane on its rope
(x + R sin θ, −R cos θ) (Fliess, Lévine, Martin, Rouchon 1995), the point of body 2 of the
planar coupled rigid bodies (Rathinam–Sluis 1995 §4.1, eq. (12)).  The reduction test
(Rathinam–Sluis 1995 §3) decides for a family h(x; λ) of p − 1 outputs which members λ extend to
a flat output, so offering it the families of body points finds these outputs without a user
guess:

* one output (two inputs): p + λ₁ cos θ + λ₂ sin θ for every position p and angle θ, and the
  point at a distance proportional to a length coordinate ℓ (a rope): p + λ₁ ℓ cos θ + λ₂ ℓ sin θ;
* two outputs (three inputs): the body point (p, q) + R(±θ)(λ₁, λ₂) for every pair of
  positions and every angle, both orientations of the angle.

An *angle* is a coordinate that occurs only inside sin, cos and tan; a *position* is one that
occurs outside them and is the second-order part of a mechanical pair (explicit: p' is a state;
implicit: p'' occurs).  Families are named ``auto_…`` and added after the model's own.  They are
candidates only: a verdict still comes from the test (flat with a certified output, Prop. 16
for a family with no flat member, or inconclusive).
"""
from __future__ import annotations

import itertools
from dataclasses import replace
from typing import List, Sequence, Set, Tuple

import sympy

from .model import Candidate, Model, jet_symbol, split_jet

TRIG = (sympy.sin, sympy.cos, sympy.tan)
AUTO_PREFIX = "auto_"       # names of the automatic families (a report lists the model's own first)


def _outside_trig(expr: sympy.Expr) -> Set[sympy.Symbol]:
    """Symbols of ``expr`` with an occurrence outside every sin/cos/tan."""
    if isinstance(expr, TRIG):
        return set()
    if expr.is_Symbol:
        return {expr}
    out: Set[sympy.Symbol] = set()
    for a in expr.args:
        out |= _outside_trig(a)
    return out


def _coordinates(model: Model) -> Tuple[List[sympy.Symbol], List[sympy.Symbol]]:
    """(angles, positions) of the model, in its own order."""
    exprs = list(model.equations) if model.is_explicit else list(model.implicit)
    base = list(model.states) if model.is_explicit else list(model.variables)
    free: Set[sympy.Symbol] = set().union(*(sympy.sympify(e).free_symbols for e in exprs)) if exprs else set()
    outside: Set[sympy.Symbol] = set().union(*(_outside_trig(sympy.sympify(e)) for e in exprs)) if exprs else set()
    angles = [s for s in base if s in free and s not in outside]
    if model.is_explicit:
        rhs = dict(zip(model.states, model.equations))
        states = set(model.states)
        positions = [s for s in base if s not in angles and rhs[s] in states and rhs[s] != s]
    else:
        positions = [s for s in base if s not in angles and jet_symbol(s, 2) in free]
    return angles, positions


def _fresh(model: Model, count: int) -> Tuple[sympy.Symbol, ...]:
    taken = {s.name for s in model.states + model.inputs + model.variables} | {p.name for p in model.parameters}
    taken |= {split_jet(s)[0] for e in list(model.equations) + list(model.implicit)
              for s in sympy.sympify(e).free_symbols}
    for c in model.candidates:
        taken |= {u.name for u in c.unknowns}
    out, i = [], 1
    while len(out) < count:
        name = f"lam{i}"
        if name not in taken:
            out.append(sympy.Symbol(name, real=True))
        i += 1
    return tuple(out)


def _inputs(model: Model) -> int:
    return len(model.inputs) if model.is_explicit else len(model.variables) - len(model.implicit)


def body_point_families(model: Model) -> Tuple[Candidate, ...]:
    """The automatic families of ``model`` (see the module doc); () when it has no angle, no
    position, or a number of inputs other than two or three."""
    angles, positions = _coordinates(model)
    outputs = _inputs(model) - 1
    if not angles or not positions or outputs not in (1, 2):
        return ()
    l1, l2 = _fresh(model, 2)
    fams: List[Candidate] = []
    if outputs == 1:
        for p, th in itertools.product(positions, angles):
            c, s = sympy.cos(th), sympy.sin(th)
            fams.append(Candidate(f"{AUTO_PREFIX}body_point_{p}_{th}", (p + l1 * c + l2 * s,), (l1, l2)))
            for ell in positions:
                if ell != p:
                    fams.append(Candidate(f"{AUTO_PREFIX}point_on_{ell}_from_{p}_{th}",
                                          (p + l1 * ell * c + l2 * ell * s,), (l1, l2)))
    else:
        for (p, q), th in itertools.product(itertools.permutations(positions, 2), angles):
            if positions.index(p) > positions.index(q):
                continue                # (p, q) and (q, p) differ only by the orientation, taken below
            c, s = sympy.cos(th), sympy.sin(th)
            for sign, tag in ((1, ""), (-1, "_mirrored")):
                fams.append(Candidate(f"{AUTO_PREFIX}body_point_{p}_{q}_{th}{tag}",
                                      (p + l1 * c + l2 * s, q + sign * (l1 * s - l2 * c)), (l1, l2)))
    return tuple(fams)


def with_auto_candidates(model: Model) -> Model:
    """``model`` with :func:`body_point_families` after its own candidate families."""
    fams = body_point_families(model)
    own = {c.name for c in model.candidates}
    fams = tuple(f for f in fams if f.name not in own)
    return replace(model, candidates=model.candidates + fams) if fams else model


def auto_candidate_names(models: Sequence[Model]) -> List[str]:
    return sorted(c.name for m in models for c in body_point_families(m))
