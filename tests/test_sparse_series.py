"""The sparse Taylor mode and sparse echelon (kernel/sparse_series.py) agree with the dense
SeriesEval and dense ranks at the same points: same rows, same ranks (so the certificate is the
same whichever computes it)."""
import random

import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.kernel.generic import PRIME, GenericPoint, PointMatrix, rank_at
from flatcli.kernel.jets import ExplicitSystem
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
