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
  positions and every angle, both orientations of the angle;
* two outputs (three inputs), two angles (a, b) that are a chart of the sphere of rope
  directions: the point on a rope of length ℓ hanging from (p, q), the horizontal part (u, v)
  of the rope direction n(a, b) scaled, rotated and in both orientations,
  (p + ℓ(λ₁u − λ₂v), q ± ℓ(λ₂u + λ₁v)) — the load of the 3D crane (Fliess, Lévine, Martin,
  Rouchon 1995, Int. J. Control 61(6); Lévine 2009, the 3D crane) for spherical angles, n = (sin a cos b, sin a sin b, −cos a).

An *angle* is a coordinate that occurs only inside sin, cos and tan; a *position* is one that
occurs outside them and is the second-order part of a mechanical pair (explicit: p' is a state;
implicit: p'' occurs).  The convention of two angles is detected, not guessed from names: a
point mass on a rope moves on the sphere of directions, so the part of its angle equations
quadratic in the angle velocities is the geodesic spray of the round metric pulled back by the
chart, a_k'' = −Γᵏᵢⱼ(a) a_i' a_j' + … (the Euler–Lagrange equations of T = ℓ²|n'|²/2, for any
force without velocity-quadratic terms), and a rope length ℓ enters them through the Coriolis
term −2 ℓ' a_k'/ℓ; both are checked exactly at random points (:func:`sphere_charts`,
:func:`rope_lengths`), for the spherical chart (either angle the polar one) and the chart of two
successive rotations n = (sin a, cos a sin b, −cos a cos b) (either order).  A chart is fixed by
its metric only up to the isometries that keep the vertical: the scaled rotation (λ₁, λ₂) and the
two orientations cover them.  Without a rope-length coordinate the rope has a fixed length (ℓ = 1,
absorbed by λ).  Angles of a detected chart are not offered as planar angles.  Families are named ``auto_…`` and added after the model's own.  They are
candidates only: a verdict still comes from the test (flat with a certified output, Prop. 16
for a family with no flat member, or inconclusive).
"""
from __future__ import annotations

import itertools
from dataclasses import replace
from typing import List, Sequence, Set, Tuple

import sympy

from .kernel.generic import GenericOracle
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


def _chart_table(a: sympy.Symbol, b: sympy.Symbol) -> List[Tuple[str, Tuple[sympy.Expr, ...]]]:
    """The rope directions n(a, b) tried: spherical (a the angle from the vertical, b its
    azimuth) and two successive rotations (about one horizontal axis by b, then by a)."""
    sa, ca, sb, cb = sympy.sin(a), sympy.cos(a), sympy.sin(b), sympy.cos(b)
    return [("spherical", (sa * cb, sa * sb, -ca)), ("rotations", (sa, ca * sb, -ca * cb))]


def _christoffel(n: Sequence[sympy.Expr], q: Sequence[sympy.Symbol]):
    """Γᵏᵢⱼ of the metric G = Jᵀ J pulled back by the unit vector field n(q) (J = ∂n/∂q)."""
    J = sympy.Matrix([[sympy.diff(c, x) for x in q] for c in n])
    G = (J.T * J).applyfunc(sympy.trigsimp)
    Gi = G.inv()
    dG = [[[sympy.diff(G[i, j], x) for x in q] for j in range(2)] for i in range(2)]
    return [[[sum(Gi[k, m] * (dG[m][j][i] + dG[m][i][j] - dG[i][j][m]) for m in range(2)) / 2
              for j in range(2)] for i in range(2)] for k in range(2)]


def _velocity_equations(model: Model, coords: Sequence[sympy.Symbol]):
    """(velocities, accelerations) of ``coords`` in an explicit model (q' = v, v' = F), or None."""
    rhs = dict(zip(model.states, model.equations))
    vel = [rhs.get(c) for c in coords]
    if not all(v in rhs for v in vel):
        return None
    return vel, [rhs[v] for v in vel]


def sphere_charts(model: Model, angles: Sequence[sympy.Symbol], oracle: GenericOracle):
    """The (a, b, kind, n) for which the angle equations carry the geodesic spray of the chart n:
    ∂²F_k/∂v_i∂v_j = −2Γᵏᵢⱼ at generic points (the Euler–Lagrange equations of a point on the
    sphere, T = ℓ²|∂n/∂q q'|²/2, are a'' = −Γ(a')² + terms without the angle-velocity squares)."""
    if not model.is_explicit:
        return []
    out = []
    for a, b in itertools.permutations(angles, 2):
        ve = _velocity_equations(model, (a, b))
        if ve is None:
            continue
        v, F = ve
        for kind, n in _chart_table(a, b):
            gam = _christoffel(n, (a, b))
            if all(oracle.is_zero(sympy.diff(F[k], v[i], v[j]) + 2 * gam[k][i][j])
                   for k in range(2) for i in range(2) for j in range(i, 2)):
                out.append((a, b, kind, n))
    return out


def rope_lengths(model: Model, positions, a: sympy.Symbol, b: sympy.Symbol, oracle: GenericOracle):
    """Positions ℓ that enter the angle equations as a rope length, through the Coriolis term of
    T = ℓ²|n'|²/2: ∂²F_k/∂ℓ'∂v_j = −2δ_kj/ℓ."""
    ve = _velocity_equations(model, (a, b))
    out = []
    for ell in positions:
        le = _velocity_equations(model, (ell,))
        if ve is None or le is None:
            continue
        (v, F), lv = ve, le[0][0]
        if all(oracle.is_zero(sympy.diff(F[k], lv, v[j]) + (2 * sympy.Integer(k == j)) / ell)
               for k in range(2) for j in range(2)):
            out.append(ell)
    return out


def rope_point_families(model: Model, angles, positions, lams) -> Tuple[List[Candidate], Set[sympy.Symbol]]:
    """The rope-point families of the three-input case (see the module doc) and the angles they use."""
    oracle = GenericOracle(seed=0)
    l1, l2 = lams
    fams: List[Candidate] = []
    used: Set[sympy.Symbol] = set()
    for a, b, kind, n in sphere_charts(model, angles, oracle):
        used |= {a, b}
        ropes = rope_lengths(model, positions, a, b, oracle)
        hang = [p for p in positions if p not in ropes]
        u, v = n[0], n[1]
        for ell in ropes or [sympy.Integer(1)]:
            on = f"_on_{ell}" if ropes else ""
            for p, q in itertools.combinations(hang, 2):
                for sign, tag in ((1, ""), (-1, "_mirrored")):
                    fams.append(Candidate(f"{AUTO_PREFIX}rope_point_{p}_{q}{on}_{kind}_{a}_{b}{tag}",
                                          (p + ell * (l1 * u - l2 * v), q + sign * ell * (l2 * u + l1 * v)),
                                          (l1, l2)))
    return fams, used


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
        return tuple(fams)
    fams, used = rope_point_families(model, angles, positions, (l1, l2))
    planar = [th for th in angles if th not in used]
    for (p, q), th in itertools.product(itertools.combinations(positions, 2), planar):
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
    """The names of the automatic candidate families of the models, sorted."""
    return sorted(c.name for m in models for c in body_point_families(m))
