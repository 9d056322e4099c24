"""Prolongations after a static feedback read off the equations: the velocities of m states as inputs.

A Cartan prolongation (inputs through integrators) keeps flat outputs, and a prolongation that is
static feedback linearizable proves flatness (Gardner-Shadwick 1992 on the prolongation;
Rathinam-Sluis 1995 §2, Def. 4 and 7).  Which inputs are prolonged is not invariant under static
feedback u = α(x) + β(x) v: prolonging v twice where the linearizable prolongation is that of u
= α(x) + β v fails whenever α(x) moves with the other input (the second derivative of u needs v̇ of
the other input too).  Nicolau-Respondek (SIAM J. Control Optim. 55(5), 2017) characterize the
systems linearizable by a one-fold prolongation of a suitably chosen control; twofold and longer
chains are not covered there.  This module offers one more family of candidate inputs, each a
legitimate invertible static feedback: for states i_1 < ... < i_m whose equations are affine in u
with det ∂f_I/∂u a nonzero function of the parameters only (so that the feedback is invertible
everywhere and B^(-1) brings no state-dependent denominator into the equations: a mass matrix
with a state-dependent determinant is left out, a bound of this family), the new inputs are
w_j = f_(i_j)(x, u), i.e. u = B(x)^(-1) (w - a(x)) for f_I = a(x) + B(x) u.  These inputs depend on the state coordinates only, not on how the inputs were written, so a
feedback rewrite of a system whose inputs are accelerations or velocities (u = ẋ_i) gets back the
inputs of its original (DESIGN §2.6).
"""
from __future__ import annotations

import itertools
from typing import Iterator, List, Optional, Sequence, Tuple

import sympy

from ..kernel.generic import GenericOracle, NotExact
from ..kernel.modular import value_gradient_mod
from ..kernel.jets import ExplicitSystem

VELOCITY_SUBSETS_UP_TO = 6      # subsets of input-dependent states tried (deterministic order; beyond: not tried)

PROLONGATION_AFTER_FEEDBACK = (
    "a Cartan prolongation of the system after the invertible static feedback w_j = f_(i_j)(x, u) (the "
    "velocities of m states as inputs) is static feedback linearizable (Gardner-Shadwick 1992), hence the "
    "system is flat (Rathinam-Sluis 1995 §2, Def. 4 and 7; static feedback preserves flatness)")


def velocity_input_systems(system: ExplicitSystem, oracle: GenericOracle
                           ) -> Iterator[Tuple[ExplicitSystem, List[sympy.Symbol], sympy.Expr]]:
    """(system with inputs w = f_I(x, u), the states I, det B) for each subset I of the input-dependent
    states (sorted, at most VELOCITY_SUBSETS_UP_TO) on which f is affine in u with det B ≠ 0 free of the
    states."""
    inputs = list(system.inputs)
    rhs = list(system.f)
    depends = [i for i, e in enumerate(rhs) if sympy.sympify(e).free_symbols & set(inputs)]
    for subset in itertools.islice(itertools.combinations(depends, system.m), VELOCITY_SUBSETS_UP_TO):
        if _scaled_inputs(system, subset):
            continue
        out = _velocity_system(system, subset, oracle)
        if out is not None:
            yield out


def _scaled_inputs(system: ExplicitSystem, subset: Sequence[int]) -> bool:
    """Whether f_(i_j) = c_j u_j with nonzero constants c_j, in the inputs' order (the velocities of the
    states I are the inputs already, as in a model written with velocity inputs): then w_j = c_j u_j, and
    the prolongation of w by counts (a_j) is that of u by the same counts with w^(k) = c_j u^(k), so every
    prolongation of the velocity-input form is one the search has tried on the system itself (the route
    runs only after that search failed): nothing new to try."""
    for i, u in zip(subset, system.inputs):
        c = sympy.sympify(system.f[i]) / u
        if c.free_symbols or c == 0 or not c.is_finite:
            return False
    return True


def _velocity_system(system: ExplicitSystem, subset: Sequence[int], oracle: GenericOracle
                     ) -> Optional[Tuple[ExplicitSystem, List[sympy.Symbol], sympy.Expr]]:
    inputs = list(system.inputs)
    fI = [sympy.sympify(system.f[i]) for i in subset]
    B = sympy.Matrix([[sympy.diff(e, u) for u in inputs] for e in fI])
    if not oracle.all_zero([sympy.diff(b, u) for b in B for u in inputs]) or oracle.rank(B.tolist()) < len(inputs):
        return None
    det = _leibniz_det(B)
    # decided by values (∂det/∂x = 0 at random points), not by sympy's simplifying det: on a mass matrix
    # of a double pendulum that took minutes
    if not _free_of_states(det, system.states, oracle):
        return None          # B^(-1) would carry a state-dependent denominator into every equation (swell)
    zero = {u: 0 for u in inputs}
    a = sympy.Matrix([e.xreplace(zero) for e in fI])
    ws = [sympy.Symbol(f"w{j + 1}", real=True) for j in range(len(inputs))]
    if set(ws) & (set(system.states) | set().union(*(sympy.sympify(e).free_symbols for e in system.f))):
        return None                  # the names are taken: no fresh inputs
    try:
        sol = B.LUsolve(sympy.Matrix(ws) - a)
    except (ValueError, ZeroDivisionError):
        return None
    back = {u: sympy.cancel(s) for u, s in zip(inputs, sol)}     # B's determinant is free of the states
    f = []
    for i, e in enumerate(system.f):
        f.append(ws[subset.index(i)] if i in subset else sympy.sympify(e).xreplace(back))
    states = [system.states[i] for i in subset]
    new = ExplicitSystem(system.states, tuple(ws), tuple(f), system.singular, system.origin)
    return new, states, det


#: the atoms of an expression whose gradient :func:`_free_of_states` reads by forward mode: there the
#: oracle's points and what they record (skipped points; no tower atom is met) are those of the
#: derivative expressions
_FORWARD_ATOMS = (sympy.Symbol, sympy.Number, sympy.Add, sympy.Mul, sympy.sin, sympy.cos)


def _free_of_states(det: sympy.Expr, states: Sequence[sympy.Symbol], oracle: GenericOracle) -> bool:
    """Whether ∂det/∂x ≡ 0 for every state x, decided at the oracle's points: the gradient in GF(p) by
    forward mode over det's expression DAG (:func:`~flatcli.kernel.modular.value_gradient_mod`), the same
    exact values as the symbolic derivatives (which are not built: on a double pendulum's mass matrix
    they were most of this route's time).  Only for rational expressions in the symbols and sines and
    cosines (whose derivatives have the same atoms and denominators); otherwise the symbolic derivatives
    at the same points."""
    moving = [x for x in states if det.has(x)]
    if not moving:
        return True
    if all(isinstance(a, _FORWARD_ATOMS) or (a.is_Pow and a.exp.is_Integer) for a in sympy.preorder_traversal(det)):
        skipped = oracle.skipped
        try:
            grads = oracle.at_regular_points(lambda pt: value_gradient_mod(det, pt, moving)[1])
            return not any(any(g) for g in grads)
        except NotExact:
            oracle.skipped = skipped          # the points are visited again below
    return oracle.all_zero([sympy.diff(det, x) for x in moving])


def _leibniz_det(B: sympy.Matrix) -> sympy.Expr:
    """det B as the plain sum over permutations (m ≤ a few inputs), with no simplification."""
    m = B.rows
    terms = []
    for perm in itertools.permutations(range(m)):
        inversions = sum(1 for i in range(m) for j in range(i + 1, m) if perm[i] > perm[j])
        terms.append((-1) ** inversions * sympy.Mul(*[B[i, perm[i]] for i in range(m)]))
    return sympy.Add(*terms)
