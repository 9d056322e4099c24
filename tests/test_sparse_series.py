"""The sparse Taylor mode and sparse echelon (kernel/sparse_series.py) agree with the dense
SeriesEval and dense ranks at the same points: same rows, same ranks (so the certificate is the
same whichever computes it)."""
import random

import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.kernel.generic import PRIME, GenericPoint, PointMatrix, rank_at
from flatcli.kernel.jets import ExplicitSystem
from flatcli.kernel.packed_echelon import packed_reduced_echelon_mod, sparse_reduced_echelon_mod
from flatcli.kernel.reduced_jets import DegeneratePoint, reduced_jet_rows
from flatcli.kernel.series import SeriesEval
from flatcli.kernel.sparse_series import SparseEchelon, SparseTaylor, sparse_row

X = sp.symbols("x1 x2 x3")
U = sp.symbols("u1 u2")


def _random_poly(rng, vars_, terms=3):
    e = sp.Integer(0)
    for _ in range(terms):
        mono = sp.Integer(rng.choice([1, -1, 2, 3])) / rng.choice([1, 2, 3])
        for v in vars_:
            mono *= v ** rng.choice([0, 0, 1, 2])
        e += mono
    return e


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10 ** 6))
def test_sparse_rows_equal_dense_rows(seed):
    rng = random.Random(seed)
    f = [_random_poly(rng, X + U) for _ in X]
    if rng.random() < 0.5:
        f[0] = f[0] / (1 + X[1] ** 2)          # a rational field: the inverse series
    system = ExplicitSystem(X, U, tuple(f), (), None)
    ys = [_random_poly(rng, X), X[0]]
    pt = GenericPoint(0, seed % 7)
    dense = SeriesEval(system, pt, 4, 6, unknown_constants=True).jet_rows(ys)
    sparse = SparseTaylor(system, pt, 4, 6).jet_rows(ys)
    assert [[sparse_row(r) for r in level] for level in dense] == sparse


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 10 ** 6), st.integers(1, 6), st.integers(1, 6))
def test_sparse_echelon_rank_is_the_dense_rank(seed, nrows, ncols):
    rng = random.Random(seed)
    rows = [[rng.choice([0, 0, 1, 2, PRIME - 1]) for _ in range(ncols)] for _ in range(nrows)]
    if nrows > 1:
        rows[-1] = [(a + 3 * b) % PRIME for a, b in zip(rows[0], rows[1])]   # a dependent row
    ech = SparseEchelon()
    added = [ech.add(sparse_row(r)) for r in rows]
    assert ech.rank == sum(added) == rank_at(PointMatrix(rows, True, PRIME))
    assert all(ech.in_span(sparse_row(r)) for r in rows)


@settings(max_examples=50, deadline=None)
@given(st.lists(st.lists(st.integers(-3, 3), min_size=3, max_size=3), min_size=1, max_size=4))
def test_field_echelon_is_the_reduced_row_echelon_form(rows):
    from fractions import Fraction
    from flatcli.kernel.field_echelon import reduced_row_echelon
    rref, pivots = reduced_row_echelon([[Fraction(x) for x in r] for r in rows])
    expect, epiv = sp.Matrix(rows).rref()
    assert list(pivots) == list(epiv)
    assert [[sp.Rational(x.numerator, x.denominator) for x in r] for r in rref] == \
        [list(expect.row(i)) for i in range(len(epiv))]


def _picard_reference(ev: SeriesEval) -> dict:
    """The plain Picard iteration (every step at the full order): the schedule before the growing one."""
    env, x0 = ev.initial_states()
    for _ in range(ev.T):
        memo: dict = {}
        new = {s_: ev.integ(ev.evaluate(f, env, memo), x0[s_]) for s_, f in zip(ev.system.states, ev.system.f)}
        env = {k: v for k, v in env.items() if k not in new}
        env.update(new)
    return env


@settings(max_examples=20, deadline=None)
@given(st.integers(0, 10 ** 6), st.integers(0, 6))
def test_growing_truncation_picard_is_the_full_picard(seed, order):
    """Each Picard step at the truncation it makes exact gives the same series (exact in GF(p)), with
    trig and rational right-hand sides, gradients or values only."""
    rng = random.Random(seed)
    f = [_random_poly(rng, X + U) for _ in X]
    f[1] = f[1] * sp.cos(X[0] - X[2]) + sp.sin(X[1])
    if rng.random() < 0.5:
        f[0] = f[0] / (2 + X[1] ** 2)
    system = ExplicitSystem(X, U, tuple(f), (), None)
    pt = GenericPoint(0, seed % 7)
    for gradients in (True, False):
        ev = SeriesEval(system, pt, order, order + 1, gradients=gradients)
        got = ev.trajectory()
        assert ev.T == order + 1
        assert got == _picard_reference(SeriesEval(system, pt, order, order + 1, gradients=gradients))


def test_values_only_series_are_the_values_of_the_dual_series():
    """``gradients=False`` computes the value parts of the dual-number series, nothing else."""
    f = (X[1] * sp.cos(X[2]) + U[0], X[2] ** 2 / (1 + X[0] ** 2) + U[1], sp.sin(X[0]) * U[0])
    system = ExplicitSystem(X, U, f, (), None)
    pt = GenericPoint(0, 3)
    dual = SeriesEval(system, pt, 5, 5).trajectory()
    vals = SeriesEval(system, pt, 5, 5, gradients=False).trajectory()
    assert set(dual) == set(vals)
    assert all([c[0] for c in dual[k]] == [c[0] for c in vals[k]] and all(len(c) == 1 for c in vals[k])
               for k in dual)


def _level_ranks(levels):
    ech, out = SparseEchelon(), []
    for level in levels:
        for r in level:
            ech.add(r)
        out.append(ech.rank)
    return out


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 10 ** 6))
def test_reduced_rows_span_the_jacobians_of_the_forward_mode(seed):
    """span(rows[0..K]) of the reduced cotangent recursion is span(dy^(k)(p) : k <= K) for every K:
    the same ranks, and the union has the same rank (kernel/reduced_jets.py), with rational fields,
    parameters, input derivatives in the fields and outputs, and dependent outputs."""
    rng = random.Random(seed)
    xs, us = X[:rng.choice([2, 3])], U[:rng.choice([1, 2])]
    f = [_random_poly(rng, xs + us) for _ in xs]
    if rng.random() < 0.4:
        f[0] = f[0] / (1 + xs[1] ** 2)
    if rng.random() < 0.3:
        f[-1] += sp.Symbol("a") * sp.Symbol("u1'") * xs[0]      # a parameter, an input derivative
    system = ExplicitSystem(xs, us, tuple(f), (), None)
    ys = [_random_poly(rng, xs, 2) for _ in us]
    if rng.random() < 0.3:
        ys[0] += sp.Symbol("u1'") * xs[0]
    if len(us) == 2 and rng.random() < 0.2:
        ys[1] = 2 * ys[0]
    pt = GenericPoint(0, seed % 7)
    order = rng.choice([2, 4, 6])
    forward = SparseTaylor(system, pt, order, 9).jet_rows(ys)
    coords, reduced = reduced_jet_rows(system, ys, pt, order, 9)
    assert coords == SparseTaylor(system, pt, order, 9).coords and len(reduced) == order + 1
    both = [a + b for a, b in zip(forward, reduced)]
    assert _level_ranks(forward) == _level_ranks(reduced) == _level_ranks(both)


class _ChosenPoint:
    """A point with chosen coordinates (the rest 1): to reach a non-generic point on purpose."""

    def __init__(self, values):
        self.values = values

    def value_mod(self, sym):
        return self.values.get(sym.name, 1) % PRIME


def test_a_reduced_form_vanishing_at_the_point_is_reported_not_guessed():
    """x1' = x2 x3, x2' = u, x3' = 1 at x2 = x3 = 0: dẏ = x3 dx2 + x2 dx3 vanishes at the point but
    not along the trajectory, so the recursion stops (the certificate then takes the gradients of
    the forward mode there, whose rank at this point is lower than the generic one)."""
    x1, x2, x3 = X
    system = ExplicitSystem(X, U[:1], (x2 * x3, U[0], sp.Integer(1)), (), None)
    pt = _ChosenPoint({"x2": 0, "x3": 0})
    with pytest.raises(DegeneratePoint):
        reduced_jet_rows(system, [x1], pt, 4, 6)
    assert _level_ranks(SparseTaylor(system, pt, 4, 6).jet_rows([x1]))[1] == 1
    assert _level_ranks(reduced_jet_rows(system, [x1], GenericPoint(0, 1), 4, 6)[1])[1] == 2


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 10 ** 6), st.integers(1, 9), st.integers(1, 9))
def test_sparse_reduced_echelon_is_the_packed_one(seed, nrows, ncols):
    """The sparse reduced row echelon form (the first-integral ansatz of large sparse systems) is
    the unique one that the packed elimination computes, with dependent and zero rows."""
    rng = random.Random(seed)
    rows = [[rng.choice([0, 0, 0, 1, 2, PRIME - 1, rng.randrange(PRIME)]) for _ in range(ncols)]
            for _ in range(nrows)]
    if nrows > 2:
        rows[-1] = [(a + 5 * b) % PRIME for a, b in zip(rows[0], rows[1])]
    assert sparse_reduced_echelon_mod(rows, ncols) == packed_reduced_echelon_mod(rows, ncols, PRIME)
