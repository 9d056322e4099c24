"""Seeded rewriting of a model into an equivalent one (DESIGN §2.6 Invariance).

Flatness is invariant under invertible changes of state coordinates z = ψ(x) and under
static feedback u = α(x) + β(x) v with β(x) invertible: both are (static) Lie-Bäcklund
isomorphisms, which map flat outputs to flat outputs (Fliess, Lévine, Martin, Rouchon 1995,
Int. J. Control 61(6); 1999, IEEE TAC 44(5)).  :func:`rewrite_model` builds a random such transformation and
the transformed model, so that a check can be tested metamorphically: the verdict of the
original and of the rewritten model must agree, and never contradict each other.

The transformation (:func:`make_transformation`, deterministic for a seed: it only uses
``random.Random(seed)``):

* state map: in a random order τ of the states, w_k = x_τk + p_k(x_τ1, ..., x_τ(k-1)) with
  p_k a short sum of small-coefficient monomials and sin/cos terms (the nominal degree and
  the nesting of trigonometric functions of the inverse are bounded, so expressions stay
  readable), then z_σ(k) = c_k w_k for a random permutation σ and nonzero rationals c_k.
  The inverse is written out by triangular back-substitution:
  x_τk = w_k - p_k(x_τ1, ..., x_τ(k-1)).
* feedback: u = α(x) + β(x) v, β upper or lower triangular (chosen at random) with constant
  nonzero diagonal and polynomial/trigonometric entries off the diagonal, so det β is a
  nonzero constant and v = β(x)^{-1} (u - α(x)) exactly.

The rewritten equations are z' = [ψ'(x) f(x, α(x) + β(x) v)] at x = ψ^{-1}(z): explicit
expressions in z, v (and the model's parameters).  Candidate output families (reduction
test) and ``expect.flat_output`` are rewritten through x = ψ^{-1}(z), u = α + β v: a flat
output is a function on the jets, and the transformation maps flat outputs to flat outputs
(a flat output depending on x only stays one depending on z only).

An implicit model F(q, q', q'', ...) = 0 has no distinguished inputs, so only the state map
applies (a static feedback is a change of the explicit form's inputs): q = ψ^{-1}(z) and every
q^(k) = D^k ψ^{-1}(z), D the total derivative on the jets of z
(:meth:`Transformation.jet_pull_back`); a Lie-Bäcklund isomorphism again (the jets of q and of z
are functions of each other), so flat outputs map to flat outputs.

:func:`model_yaml` writes any model as a model file (format v1) that
:func:`flatcli.loader.load_model` reads back into the same model.  Pure sympy (and PyYAML
for the text): no printing, no global state.
"""
from __future__ import annotations

import hashlib
import os
import random
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Dict, List, Mapping, Optional, Sequence, Tuple

import sympy
import yaml

from .kernel.jets import jet_orders, total_derivative
from .model import Candidate, Expect, Location, Model, Parameter, jet_symbol
from .parser import RESERVED_NAMES, parse_expression

__all__ = ["Transformation", "make_transformation", "rewrite_model", "model_yaml",
           "explicit_model", "write_model"]

# small nonzero coefficients of the generated terms, and of scalings / diagonals
_COEFFS = (1, -1, 2, -2, sympy.Rational(1, 2), sympy.Rational(-1, 2), 3, sympy.Rational(-1, 3))
_SCALES = (1, -1, 2, -2, sympy.Rational(1, 2), sympy.Rational(-3, 2), 3, sympy.Rational(2, 3))
MAX_DEGREE = 3        # nominal polynomial degree of a generated term in the original states
MAX_TERMS = 2         # terms of one component of p, α, or one off-diagonal entry of β


@dataclass(frozen=True)
class Transformation:
    """z = ψ(x), x = ψ^{-1}(z), u = α(x) + β(x) v.

    ``psi`` and ``alpha``, ``beta`` are expressions in the original states ``states``;
    ``psi_inverse`` in the new states ``new_states``.  Without state map ψ is the identity
    (``new_states == states``); without feedback α = 0, β = 1 (``new_inputs == inputs``).
    """
    states: Tuple[sympy.Symbol, ...]
    inputs: Tuple[sympy.Symbol, ...]
    new_states: Tuple[sympy.Symbol, ...]
    new_inputs: Tuple[sympy.Symbol, ...]
    psi: Tuple[sympy.Expr, ...]
    psi_inverse: Tuple[sympy.Expr, ...]
    alpha: Tuple[sympy.Expr, ...]
    beta: sympy.ImmutableMatrix
    seed: int = 0

    @property
    def z_of_x(self) -> Dict[sympy.Symbol, sympy.Expr]:
        """The substitution z = ψ(x) (so ``psi_inverse`` after it gives back x)."""
        return dict(zip(self.new_states, self.psi))

    @property
    def to_old(self) -> Dict[sympy.Symbol, sympy.Expr]:
        """The substitution x = ψ^{-1}(z)."""
        return dict(zip(self.states, self.psi_inverse))

    def input_map(self) -> Dict[sympy.Symbol, sympy.Expr]:
        """u = α(x) + β(x) v, in the original states."""
        u = sympy.Matrix(self.alpha) + self.beta * sympy.Matrix(self.new_inputs)
        return dict(zip(self.inputs, list(u)))

    def inverse_feedback(self) -> Tuple[sympy.Expr, ...]:
        """v = β(x)^{-1} (u - α(x)) (exact: β is triangular with constant diagonal)."""
        inv = _triangular_inverse(sympy.Matrix(self.beta))
        return tuple(inv * (sympy.Matrix(self.inputs) - sympy.Matrix(self.alpha)))

    def pull_back(self, expr: sympy.Expr) -> sympy.Expr:
        """A function of (x, u) written in (z, v): h(ψ^{-1}(z), α + β v)."""
        expr = sympy.sympify(expr).xreplace(self.input_map())
        return _tidy(expr.xreplace(self.to_old))

    def jet_pull_back(self, order: int) -> Dict[sympy.Symbol, sympy.Expr]:
        """q^(k) = D^k ψ^{-1}(z) for every variable q and k ≤ ``order``: D = Σ_j Σ_l z_j^(l+1) ∂/∂z_j^(l),
        the total derivative on the jets of the new variables (an implicit model's state map)."""
        out: Dict[sympy.Symbol, sympy.Expr] = {}
        for q, expr in zip(self.states, self.psi_inverse):
            for k in range(order + 1):
                out[jet_symbol(q, k)] = expr
                expr = _tidy(total_derivative(expr, self.new_states, k))
        return out

    def vector_field(self, equations: Sequence[sympy.Expr]) -> Tuple[sympy.Expr, ...]:
        """z' = [ψ'(x) f(x, α(x) + β(x) v)] at x = ψ^{-1}(z)."""
        fu = sympy.Matrix([sympy.sympify(e).xreplace(self.input_map()) for e in equations])
        jac = sympy.Matrix(self.psi).jacobian(sympy.Matrix(self.states))
        pushed = jac * fu
        return tuple(_tidy(e.xreplace(self.to_old)) for e in pushed)


# -- random pieces --------------------------------------------------------------------

@dataclass
class _Shape:
    """Nominal polynomial degree and trigonometric nesting of x_j as a function of z."""
    degree: int = 1
    trig: int = 0


def _monomial(rng: random.Random, pool: Sequence[sympy.Symbol], shapes: Mapping, budget: int):
    """c * x_a [* x_b] within the degree budget (None if nothing fits)."""
    k = rng.choice((1, 1, 2))
    factors = [rng.choice(list(pool)) for _ in range(k)]
    degree = sum(shapes[f].degree for f in factors)
    trig = sum(shapes[f].trig for f in factors)
    if degree > budget or trig > 1:
        factors = factors[:1]
        degree, trig = shapes[factors[0]].degree, shapes[factors[0]].trig
        if degree > budget:
            return None
    term = rng.choice(_COEFFS) * sympy.Mul(*factors)
    return term, _Shape(degree, trig)


def _trig(rng: random.Random, pool: Sequence[sympy.Symbol], shapes: Mapping):
    """c * sin(x_j) or c * cos(x_j), x_j trigonometry-free and of degree at most 2."""
    allowed = [s for s in pool if shapes[s].trig == 0 and shapes[s].degree <= 2]
    if not allowed:
        return None
    s = rng.choice(allowed)
    fn = rng.choice((sympy.sin, sympy.cos))
    return rng.choice(_COEFFS) * fn(s), _Shape(0, 1)


def _random_function(rng: random.Random, pool: Sequence[sympy.Symbol], shapes: Mapping,
                     max_terms: int = MAX_TERMS, allow_zero: bool = True):
    """A short sum of monomials and sin/cos terms in ``pool`` (and its nominal shape)."""
    if not pool:
        return sympy.Integer(0), _Shape(0, 0)
    count = rng.randint(0 if allow_zero else 1, max_terms)
    terms, degree, trig = [], 0, 0
    for _ in range(count):
        made = (_trig(rng, pool, shapes) if rng.random() < 0.35 else
                _monomial(rng, pool, shapes, MAX_DEGREE))
        if made is None:
            continue
        terms.append(made[0])
        degree, trig = max(degree, made[1].degree), max(trig, made[1].trig)
    return sympy.Add(*terms), _Shape(degree, trig)


def _fresh_names(base: str, count: int, taken: set) -> List[str]:
    """base1..baseN, with the base lengthened until no name clashes with ``taken``."""
    while True:
        names = [f"{base}{i + 1}" for i in range(count)]
        if not any(n in taken or n in RESERVED_NAMES for n in names):
            return names
        base += base[-1]


def _triangular_inverse(m: sympy.Matrix) -> sympy.Matrix:
    """Inverse of a triangular matrix with constant diagonal, by back-substitution."""
    n = m.rows
    upper = all(m[i, j] == 0 for i in range(n) for j in range(i))
    if not upper:
        return _triangular_inverse(m.T).T
    inv = sympy.zeros(n, n)
    for i in reversed(range(n)):
        inv[i, i] = 1 / m[i, i]
        for j in range(i + 1, n):
            inv[i, j] = _tidy(-sum((m[i, k] * inv[k, j] for k in range(i + 1, j + 1)),
                                   sympy.Integer(0)) / m[i, i])
    return inv


def _tidy(expr: sympy.Expr) -> sympy.Expr:
    """The shorter of ``expr`` and its expansion (deterministic, no simplify)."""
    expr = sympy.sympify(expr)
    expanded = sympy.expand(expr)
    return expanded if sympy.count_ops(expanded) < sympy.count_ops(expr) else expr


def _state_map(rng: random.Random, states: Sequence[sympy.Symbol], new: Sequence[sympy.Symbol]):
    """(ψ, ψ^{-1}): triangular map in a random order, permuted and scaled."""
    n = len(states)
    order = list(states)
    rng.shuffle(order)
    sigma = list(range(n))
    rng.shuffle(sigma)
    scales = [sympy.Rational(rng.choice(_SCALES)) for _ in range(n)]
    shapes: Dict[sympy.Symbol, _Shape] = {}
    psi: List[Optional[sympy.Expr]] = [None] * n
    old: Dict[sympy.Symbol, sympy.Expr] = {}     # x_τk in terms of z
    for k, x in enumerate(order):
        p, shape = _random_function(rng, order[:k], shapes)
        if rng.random() < 0.15:
            p += rng.choice(_COEFFS)                   # a translation now and then
        psi[sigma[k]] = scales[k] * (x + p)
        w = new[sigma[k]] / scales[k]
        old[x] = w - p.xreplace(old)
        shapes[x] = _Shape(max(1, shape.degree), shape.trig)
    return tuple(psi), tuple(old[x] for x in states)


def _feedback(rng: random.Random, states: Sequence[sympy.Symbol], m: int):
    """(α, β): drift and triangular β with constant nonzero diagonal."""
    shapes = {x: _Shape() for x in states}
    alpha = tuple(_random_function(rng, states, shapes)[0] for _ in range(m))
    upper = rng.random() < 0.5
    beta = sympy.zeros(m, m)
    for i in range(m):
        for j in range(m):
            if i == j:
                beta[i, j] = sympy.Rational(rng.choice(_SCALES))
            elif (j > i) == upper:
                beta[i, j] = _random_function(rng, states, shapes, max_terms=1)[0]
    return alpha, sympy.ImmutableMatrix(beta)


def make_transformation(model: Model, seed: int, state_map: bool = True,
                        feedback: bool = True) -> Transformation:
    """The random state map and feedback that :func:`rewrite_model` applies (same seed)."""
    if not model.is_explicit and not state_map:
        raise ValueError(f"{model.name}: an implicit model has no inputs to feed back; rewrite its variables")
    feedback = feedback and model.is_explicit
    rng = random.Random(seed)
    states, inputs = ((tuple(model.states), tuple(model.inputs)) if model.is_explicit
                      else (tuple(model.variables), ()))
    taken = _names_in_use(model)
    new_states, new_inputs = states, inputs
    psi, psi_inv = states, states
    if state_map:
        new_states = tuple(sympy.Symbol(n, real=True) for n in _fresh_names("z", len(states), taken))
        psi, psi_inv = _state_map(rng, states, new_states)
    alpha = tuple(sympy.Integer(0) for _ in inputs)
    beta = sympy.ImmutableMatrix(sympy.eye(len(inputs)))
    if feedback:
        new_inputs = tuple(sympy.Symbol(n, real=True)
                           for n in _fresh_names("v", len(inputs), taken | {s.name for s in new_states}))
        alpha, beta = _feedback(rng, states, len(inputs))
    return Transformation(states, inputs, new_states, new_inputs, tuple(psi), tuple(psi_inv),
                          alpha, beta, seed)


def _names_in_use(model: Model) -> set:
    names = {s.name for s in model.states + model.inputs + model.variables}
    names |= {p.name for p in model.parameters}
    names |= {u.name for c in model.candidates for u in c.unknowns}
    return names


# -- the rewritten model ---------------------------------------------------------------

def rewrite_model(model: Model, seed: int, state_map: bool = True, feedback: bool = True) -> Model:
    """``model`` after the random state map and/or static feedback of ``seed``.

    Parameters, sweep, ``expect.flat``, ``expect.when`` and ``expect.tests`` are carried
    over unchanged: every test decides a coordinate-free property (Theorem 9 of
    Rathinam-Sluis and static feedback linearizability, the ruled-manifold condition,
    hyper-regularity, and the reduction test of a family rewritten with the model), so an
    expected verdict that changes after rewriting is a finding the rewritten model should
    report.  Candidate families and ``expect.flat_output`` are rewritten through
    x = ψ^{-1}(z), u = α + β v.  ``name`` gets ``.rw<seed>`` (``-state`` / ``-feedback``
    when only one part applies), ``path`` the same suffix before the extension, and
    ``sha256`` is that of :func:`model_yaml` of the result (what ``write_model`` writes).
    """
    if not (state_map or feedback):
        raise ValueError("nothing to rewrite: state_map and feedback are both off")
    t = make_transformation(model, seed, state_map, feedback)
    feedback = feedback and model.is_explicit       # an implicit model: the state map only
    suffix = f".rw{seed}" + ("" if state_map and feedback else "-state" if state_map else "-feedback")
    parts = [p for p, on in (("state map", state_map), ("static feedback", feedback)) if on]
    note = f"Rewritten by flatcli.rewrite (seed {seed}: random {' and '.join(parts)})."
    stem, ext = os.path.splitext(model.path)
    if model.is_explicit:
        pull_back = t.pull_back
    else:
        jets = t.jet_pull_back(_jet_order(model))
        pull_back = lambda expr: _tidy(sympy.sympify(expr).xreplace(jets))  # noqa: E731
    candidates = tuple(Candidate(c.name, tuple(pull_back(o) for o in c.outputs), c.unknowns, c.prolong)
                       for c in model.candidates)
    flat_output = model.expect.flat_output
    if flat_output is not None:
        flat_output = tuple(pull_back(o) for o in flat_output)
    if model.is_explicit:
        equations = dict(states=t.new_states, inputs=t.new_inputs, equations=t.vector_field(model.equations))
    else:
        equations = dict(variables=t.new_states, implicit=tuple(pull_back(e) for e in model.implicit))
    new = replace(
        model, name=model.name + suffix, path=stem + suffix + (ext or ".yaml"),
        description=(model.description + " " + note).strip(), **equations,
        candidates=candidates, expect=replace(model.expect, flat_output=flat_output),
        form="", reduced=None)     # written equations now: a mechanics model's forms stay with the original
    return _as_written(new)


def _jet_order(model: Model) -> int:
    """The highest derivative of a variable in an implicit model's equations, candidate families
    and expected flat output."""
    exprs = list(model.implicit) + [o for c in model.candidates for o in c.outputs]
    exprs += list(model.expect.flat_output or ())
    return max(jet_orders(model.variables, [sympy.sympify(e) for e in exprs]).values(), default=0)


def _as_written(model: Model) -> Model:
    """``model`` with every expression as the loader reads it back from :func:`model_yaml`
    (``str()`` then the whitelist parser: a ``ModelError`` here means the printed form is
    outside the expression language), and the ``sha256`` of that text."""
    table = {s.name: s for s in model.states + model.inputs + model.variables}
    table.update({p.name: p.symbol for p in model.parameters})
    where = Location(model.path, 1, 1)
    bases = {q.name for q in model.variables}

    def parse(exprs, extra=()):
        names = dict(table, **{u.name: u for u in extra})

        def once(e):
            return parse_expression(_expr(e), names, where, allow_derivatives=bool(bases), bases=bases or None,
                                    shift_columns=False)

        out = []
        for e in exprs:
            # printing and parsing again can regroup a product's sign (-(a + b)*c -> (-a - b)*c):
            # iterate to the printed form's fixed point, which is what a reader gets back
            a = once(e)
            for _ in range(4):
                b = once(a)
                if b == a:
                    break
                a = b
            out.append(a)
        return tuple(out)

    candidates = tuple(replace(c, outputs=parse(c.outputs, c.unknowns)) for c in model.candidates)
    expect = model.expect
    if expect.flat_output is not None:
        expect = replace(expect, flat_output=parse(expect.flat_output))
    model = replace(model, equations=parse(model.equations), implicit=parse(model.implicit),
                    candidates=candidates, expect=expect)
    return replace(model, sha256=hashlib.sha256(model_yaml(model).encode("utf-8")).hexdigest())


def explicit_model(name: str, states: Sequence[sympy.Symbol], inputs: Sequence[sympy.Symbol],
                   equations: Sequence[sympy.Expr], *, flat: Optional[bool] = None,
                   flat_output: Optional[Sequence[sympy.Expr]] = None,
                   tests: Optional[Mapping[str, Sequence[str]]] = None,
                   description: str = "", source: str = "",
                   parameters: Sequence[Parameter] = (), candidates: Sequence[Candidate] = (),
                   path: Optional[str] = None) -> Model:
    """An explicit :class:`Model` built in code (``sha256`` of its :func:`model_yaml`)."""
    expect = Expect(flat=flat, flat_output=None if flat_output is None else tuple(flat_output),
                    tests={k: tuple(v) for k, v in (tests or {}).items()})
    model = Model(name=name, path=path or f"<core>/{name}.yaml", sha256="", kind="explicit",
                  description=description, source=source, states=tuple(states),
                  inputs=tuple(inputs), equations=tuple(sympy.sympify(e) for e in equations),
                  parameters=tuple(parameters), candidates=tuple(candidates), expect=expect)
    return _as_written(model)


# -- model files -----------------------------------------------------------------------

def _number(value) -> object:
    """A parameter value as a YAML int or float that the loader reads back exactly."""
    r = Fraction(int(sympy.Rational(value).p), int(sympy.Rational(value).q))
    if r.denominator == 1:
        return int(r)
    text = repr(float(r))
    if Fraction(text) != r:
        raise ValueError(f"the value {value} has no exact decimal form (model files hold decimals)")
    return float(text)


def _expr(e) -> str:
    return str(sympy.sympify(e))


class _Dumper(yaml.SafeDumper):
    """No anchors or aliases (the loader refuses them)."""

    def ignore_aliases(self, data):
        """Always True: every node is written out in full."""
        return True


def model_yaml(model: Model) -> str:
    """The model as a v1 model file (``str()`` of sympy: parsed back by the whitelist parser).

    The loader reads it back into the same model: same symbols and assumptions, same
    expressions (``str()`` then the parser; checked by the tests on rewritten models).
    """
    doc: Dict[str, object] = {"flatcli": 1, "name": model.name}
    if model.description:
        doc["description"] = model.description
    if model.source:
        doc["source"] = model.source
    if model.is_explicit:
        doc["states"] = [s.name for s in model.states]
        doc["inputs"] = [s.name for s in model.inputs]
    else:
        doc["variables"] = [q.name for q in model.variables]
    if model.parameters:
        doc["parameters"] = {p.name: _parameter(p) for p in model.parameters}
    if model.is_explicit:
        doc["equations"] = {s.name: _expr(e) for s, e in zip(model.states, model.equations)}
    else:
        doc["implicit"] = [_expr(e) for e in model.implicit]
    if model.candidates:
        doc["candidates"] = [_candidate(c) for c in model.candidates]
    if model.sweep:
        doc["sweep"] = {k: [_number(v) for v in values] for k, values in model.sweep}
    expect = _expect(model.expect)
    if expect:
        doc["expect"] = expect
    return yaml.dump(doc, Dumper=_Dumper, sort_keys=False, default_flow_style=False,
                     allow_unicode=False, width=1 << 30)


def _parameter(p: Parameter) -> object:
    entry: Dict[str, object] = {}
    if p.value is not None:
        entry["value"] = _number(p.value)
    if p.assume:
        entry["assume"] = list(p.assume)
    return entry or None


def _candidate(c: Candidate) -> Dict[str, object]:
    entry: Dict[str, object] = {"name": c.name, "outputs": [_expr(o) for o in c.outputs]}
    if c.unknowns:
        entry["unknowns"] = [u.name for u in c.unknowns]
    if c.prolong:
        entry["prolong"] = c.prolong
    return entry


def _expect(e: Expect) -> Dict[str, object]:
    out: Dict[str, object] = {}
    if e.flat is not None:
        out["flat"] = e.flat
    if e.flat_output is not None:
        out["flat_output"] = [_expr(o) for o in e.flat_output]
    if e.tests:
        out["tests"] = {k: list(v) for k, v in e.tests.items()}
    if e.when:
        out["when"] = {k: _number(v) for k, v in e.when.items()}
    return out


def write_model(model: Model, path: str) -> str:
    """Write :func:`model_yaml` of ``model`` to ``path``; returns the path."""
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(model_yaml(model))
    return path
