"""Compound-angle charts for the reduction test (issue 20, invariance: DESIGN §2.6).

After a change of coordinates an angle of the model can be a compound expression A(x) of several
states (sin(2 z3/3 − 3 z4 + 4 cos(z1/3) − cos(2 z2)) in a rewritten coupled-rigid-bodies model), and
then no coordinate can be solved from a family's outputs in closed form: every state of the outputs
sits inside A. The test itself is coordinate-free (Rathinam–Sluis 1995 §3: the restriction to
{h = Y(t)} is a submanifold, Prop. 11; Theorem 9 is invariant under diffeomorphisms), so it may run in
any chart of the state space. When A is affine in one state x_k with a constant coefficient c ≠ 0,

    x_k ↦ a = A(x)      (inverse x_k = (a − A|_{x_k = 0}) / c, global),   ȧ = L_f A,

is a global diffeomorphism, and in the new chart the outputs are trigonometric in the single coordinate
a. Likewise the family's base point (an output's part free of the unknowns, e.g. the body's position
y = 3 z4/2 − 2 cos(z1/3)) becomes a coordinate b when it combines several states: the state solved from
{h = Y} is then b, which no trigonometric argument of the system contains (else λ would end up inside a
sine, and the conditions are no longer rational in λ). Along a state's chain of integrators (the
velocities of a second-order model) the derivatives L_f^j A replace the state's derivatives too
(:func:`chain_chart`). The family's case tree runs in that chart; its flat outputs are mapped back
(a ↦ A(x)) and certified again in the model's own coordinates.
"""
from __future__ import annotations

import functools

from dataclasses import dataclass, field, replace
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from ...kernel.jets import ExplicitSystem
from ...kernel.restrict import time_derivative
from ...model import Model, jet_symbol, split_jet
from ...result import canonical


@dataclass(frozen=True)
class AngleStep:
    """One coordinate replaced: ``state`` ↦ ``angle`` = ``form`` (``form`` in the previous chart)."""
    state: sympy.Symbol
    angle: sympy.Symbol
    form: sympy.Expr
    inverse: sympy.Expr          # the state in the new chart


@dataclass(frozen=True)
class AngleChart:
    """A chain of :class:`AngleStep` (each in the chart of the one before)."""
    steps: Tuple[AngleStep, ...]
    time_functions: Tuple[str, ...] = ()      # the variables of an implicit model (jets: x', x'', …)
    #: an explicit model's chain coordinates a_j = L_f^j A (each in the chart before its step), filled by
    #: :meth:`system`, for :meth:`to_model`
    chains: Dict[sympy.Symbol, sympy.Expr] = field(default_factory=dict, compare=False)

    def system(self, system: ExplicitSystem) -> ExplicitSystem:
        """``system`` in the new chart (:func:`chain_chart`)."""
        states, f = system.states, system.f
        for st in self.steps:
            states, f, chain = chain_chart(states, f, st)
            self.chains.update(chain)
        return ExplicitSystem(states, system.inputs, f, system.singular, system.origin)

    def to_chart(self, e: sympy.Expr) -> sympy.Expr:
        """A function of the model's states in the new chart."""
        e = sympy.sympify(e)
        for st in self.steps:
            e = e.xreplace({st.state: st.inverse})
        return e

    def to_model(self, e: sympy.Expr) -> sympy.Expr:
        """A function in the new chart as a function of the model's states (a ↦ A, last step first; a jet
        a^(k) of an implicit model's variable ↦ the k-th total derivative of A)."""
        e = sympy.sympify(e)
        for st in reversed(self.steps):
            back = _jets_of(st.angle, st.form, e, self.time_functions)
            back.update({a: form for a, form in self.chains.items() if a.name.startswith(st.angle.name + "_")})
            e = e.xreplace(back)
        return e

    def implicit_model(self, model: Model) -> Model:
        """An implicit model in the new chart: each replaced variable and its jets by the inverse and its
        total derivatives (Rathinam–Sluis's restriction is then computed from the equations as usual)."""
        variables, eqs = tuple(model.variables), tuple(model.implicit)
        for st in self.steps:
            names = [split_jet(v)[0] for v in variables] + [st.angle.name]
            rep: Dict[sympy.Symbol, sympy.Expr] = {}
            for e in eqs:
                rep.update(_jets_of(st.state, st.inverse, e, names))
            eqs = tuple(sympy.expand(e.xreplace(rep)) for e in eqs)
            variables = tuple(st.angle if v == st.state else v for v in variables)
        return replace(model, variables=variables, implicit=eqs, reduced=None,
                       candidates=tuple(chart_candidate(self, c) for c in model.candidates))

    def evidence(self) -> Dict[str, str]:
        """For the report: each new coordinate and the expression it stands for (in the model's states)."""
        return {str(st.angle): canonical(self.to_model(st.angle)) + f" (replaces {st.state})"
                for st in self.steps}


def _jets_of(sym: sympy.Symbol, value: sympy.Expr, where: sympy.Expr, time_functions) -> Dict:
    """{sym^(k): d^k value/dt^k} for the jets of ``sym`` in ``where`` (k = 0 too)."""
    orders = sorted({split_jet(q)[1] for q in where.free_symbols if split_jet(q)[0] == sym.name})
    out, d, k = {}, value, 0
    for order in orders:
        while k < order:
            d, k = time_derivative(d, time_functions), k + 1
        out[jet_symbol(sym, order)] = d
    return out


def _lie(e: sympy.Expr, rhs: Dict[sympy.Symbol, sympy.Expr]) -> sympy.Expr:
    return sum((sympy.diff(e, s) * rhs[s] for s in sorted(e.free_symbols, key=str) if s in rhs), sympy.Integer(0))


@functools.lru_cache(maxsize=128)
def chain_chart(states, f, st: AngleStep):
    """The states, right-hand sides and {a_j: L_f^j A} with x_k ↦ a = A and, along x_k's chain of integrators
    (ẋ_k = x_k', ẋ_k' = x_k'', … while the rate is a state: the velocities of a second-order model),
    x_k^(j) ↦ a^(j) = L_f^j A, each affine in x_k^(j) with the coefficient c of x_k in A (checked; the
    chain stops where it is not). The rates are reduced by ``cancel`` (trigonometric functions as
    independent generators), so that what L_f^j A and the replaced coordinates contribute cancels:
    then a state solved from the outputs later appears in no trigonometric argument it did not have in
    the model's own chart.  Memoized (``states`` and ``f`` tuples): :func:`compound_angle_chart` reads the
    system in every prefix of its chart, which repeats the steps before the last (rewritten car with two
    trailers, seed 1: 35 calls -> 8, the reduction 10.8 -> 4.3 s)."""
    rhs = dict(zip(states, f))
    c = sympy.diff(st.form, st.state)
    chain, forms = [st.state], [st.form]
    while rhs.get(chain[-1]) in rhs and rhs[chain[-1]] not in chain:
        nxt, lf = rhs[chain[-1]], _lie(forms[-1], rhs)
        if sympy.expand(sympy.diff(lf, nxt) - c) != 0 or sympy.diff(lf, nxt, 2) != 0:
            break
        chain.append(nxt)
        forms.append(lf)
    new = [st.angle] + [sympy.Symbol(f"{st.angle.name}_{j}", real=True) for j in range(1, len(chain))]
    inverse: Dict[sympy.Symbol, sympy.Expr] = {}
    for x, a, form in zip(chain, new, forms):
        rest = sympy.expand(form - c * x).xreplace(inverse)
        inverse[x] = (a - rest) / c
    rate = {x: (new[j + 1] if j + 1 < len(chain) else _lie(forms[-1], rhs)) for j, x in enumerate(chain)}
    out_states, out_f = [], []
    for s, e in zip(states, f):
        e = rate.get(s, e)
        if e.has(*chain):
            e = sympy.cancel(e.xreplace(inverse))
        out_states.append(new[chain.index(s)] if s in chain else s)
        out_f.append(e)
    return tuple(out_states), tuple(out_f), dict(zip(new[1:], forms[1:]))


def _trig_arguments(exprs: Sequence[sympy.Expr]) -> List[sympy.Expr]:
    args = set()
    for e in exprs:
        for t in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            args.add(t.args[0])
    return sorted(args, key=sympy.default_sort_key)


def _is_trig(t) -> bool:
    return isinstance(t, (sympy.sin, sympy.cos, sympy.tan))


def _choice(arg: sympy.Expr, states: Sequence[sympy.Symbol], exprs: Sequence[sympy.Expr], angle: bool = True,
            among: Optional[Sequence[sympy.Symbol]] = None):
    """The state to replace by ``arg``: one in which ``arg`` is affine with a rational coefficient. For an
    angle, the one least used in ``exprs`` outside the trigonometric functions, then inside other ones;
    for a base point (``angle`` False) the one in the fewest trigonometric arguments first (ties: the
    states' order); only states of ``among`` when given."""
    free = arg.free_symbols
    if not free <= set(states) or len(free) < 2:
        return None                          # parameters/λ inside, or a function of one state already
    bare = [sympy.sympify(e).replace(_is_trig, lambda t: sympy.Integer(0)) for e in exprs]
    others = [a for a in _trig_arguments(exprs) if a != arg]
    best = None
    for k, s in enumerate(states):
        c = sympy.diff(arg, s) if s in free and (among is None or s in among) else sympy.Integer(0)
        if not (c.is_Rational and c != 0):
            continue
        outside = sum(1 for e in bare if e.has(s))
        inside = sum(1 for a in others if a.has(s))
        key = (outside, inside, k) if angle else (inside, outside, k)
        if best is None or key < best[0]:
            best = (key, s, c)
    return None if best is None else best[1:]


def _fresh(taken: set, k: int, like: sympy.Symbol, stem: str = "a") -> sympy.Symbol:
    name = f"{stem}{k}"
    while any(t == name or t.startswith(name + "'") for t in taken):
        name = "_" + name
    return sympy.Symbol(name, **like.assumptions0)


def compound_angle_chart(states: Sequence[sympy.Symbol], outputs: Sequence[sympy.Expr], unknowns: Sequence = (),
                         taken: Sequence[str] = (), implicit: bool = False,
                         system_exprs: Optional[Callable] = None) -> Optional[AngleChart]:
    """The chart in which every trigonometric argument of ``outputs`` that combines several of ``states``
    (an explicit model's states, an implicit model's variables) is a coordinate, and so is the family's
    base point, and so is every angle of the system (``system_exprs(steps, time_functions)``: its
    expressions in a chart) that holds a state solved from {h = Y} (module docstring); None when there
    is none (the textbook forms: nothing changes). ``taken``: names the new coordinates must avoid."""
    names = {str(s) for s in states} | set(taken)
    for e in outputs:
        names |= {str(s) for s in sympy.sympify(e).free_symbols}
    states = list(states)
    variables = tuple(str(s) for s in states)
    outs = [sympy.sympify(h) for h in outputs]
    steps: List[AngleStep] = []

    def add(form: sympy.Expr, s: sympy.Symbol, c: sympy.Expr, stem: str, k: int) -> None:
        new = _fresh(names, k, s, stem)
        names.add(new.name)
        inverse = sympy.expand((new - form.xreplace({s: sympy.Integer(0)})) / c)
        steps.append(AngleStep(s, new, form, inverse))
        outs[:] = [o.xreplace({s: inverse}) for o in outs]
        states[:] = [new if q == s else q for q in states]

    def time_functions() -> Tuple[str, ...]:
        return variables + tuple(st.angle.name for st in steps) if implicit else ()

    while True:
        found = next(((arg,) + ch for arg in _trig_arguments(outs)
                      for ch in [_choice(arg, states, outs)] if ch is not None), None)
        if found is None:
            break
        add(found[0], found[1], found[2], "a", len(steps) + 1)
    # the family's base point: an output's part free of the unknowns that combines several states
    # (y = 3 z4/2 - 2 cos(z1/3)) becomes a coordinate too, so the outputs read as in the textbook chart
    for k, o in enumerate(list(outs)):
        base = sympy.expand(o.xreplace({u: sympy.Integer(0) for u in unknowns}))
        choice = _choice(base, states, outs, angle=False) if not base.has(*(st.angle for st in steps)) else None
        if choice is not None:
            add(base, choice[0], choice[1], "b", k + 1)
    # an angle of the system that holds a state solved from {h = Y} (th1 = 2 x^2 - 3 z4/2) would put λ
    # inside a sine after the restriction: it becomes a coordinate in place of a state the outputs lack
    for k in range(len(states) if system_exprs is not None else 0):
        solved = _solved(outs, states)
        exprs = system_exprs(tuple(steps), time_functions())
        spare = [q for q in states if not any(o.has(q) for o in outs)]
        found = next(((arg,) + ch for arg in _trig_arguments(exprs) if arg.free_symbols & solved
                      for ch in [_choice(arg, states, exprs, among=spare)] if ch is not None), None)
        if found is None:
            break
        add(found[0], found[1], found[2], "c", k + 1)
    return AngleChart(tuple(steps), time_functions()) if steps else None


def _solved(outs: Sequence[sympy.Expr], states: Sequence[sympy.Symbol]) -> set:
    """The states of the outputs outside their trigonometric functions (those {h = Y} is solved for)."""
    bare = [o.replace(_is_trig, lambda t: sympy.Integer(0)) for o in outs]
    return {q for q in states if any(b.has(q) for b in bare)}


def chart_candidate(chart: AngleChart, cand):
    """The candidate family with its outputs in the chart."""
    return replace(cand, outputs=tuple(chart.to_chart(h) for h in cand.outputs))


def in_model_chart(chart: AngleChart, outputs: Sequence[sympy.Expr], original: ExplicitSystem, oracle,
                   options) -> Optional[Tuple[sympy.Expr, ...]]:
    """A flat output found in the chart, in the model's states, certified there again (Def. 1 in the
    model's own coordinates), or None when that certificate fails (it cannot for a diffeomorphism)."""
    from ..certificate import certify_flat_output
    mapped = tuple(chart.to_model(y) for y in outputs)
    order = max(options.certificate_max_order, original.n)
    return mapped if certify_flat_output(original, mapped, oracle, order).ok else None


def family_chart(model: Model, cand, original: ExplicitSystem, taken: Sequence[str], oracle):
    """(chart or None, the family in it, the explicit system in it) for one candidate family: an explicit
    model's states by :meth:`AngleChart.system`; an implicit model's variables before its explicit form,
    which then solves the equations in the new chart (a pivot constant there may not be in the model's)."""
    from ...kernel.jets import ConversionError, model_to_explicit
    if model.is_explicit:
        states = original.states
        exprs = lambda steps, tf: AngleChart(steps).system(original).f               # noqa: E731
    else:
        states = model.variables
        exprs = lambda steps, tf: AngleChart(steps, tf).implicit_model(model).implicit  # noqa: E731
    chart = compound_angle_chart(states, cand.outputs, cand.unknowns, taken, not model.is_explicit, exprs)
    if chart is None:
        return None, cand, original
    if model.is_explicit:
        return chart, chart_candidate(chart, cand), chart.system(original)
    try:
        return chart, chart_candidate(chart, cand), model_to_explicit(chart.implicit_model(model), oracle)
    except ConversionError:
        return None, cand, original
