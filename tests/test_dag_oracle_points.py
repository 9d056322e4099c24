"""The reduction oracle's three points in one walk (kernel/dag_oracle.py, evaluate_dag_mod3): the same
values as point by point, and where one point is singular the same matrices and skipped points as the
point-by-point loop (issue 15 item 1: only time may change)."""
import random

import sympy as sp

from flatcli.kernel.dag_oracle import DagOracle, IdMemo, evaluate_dag_mod, evaluate_dag_mod3
from flatcli.kernel.generic import GenericOracle, GenericPoint
from flatcli.kernel.restrict import Differ

a, b, c = sp.symbols("a b c")


def _dag(rng: random.Random, D: Differ, depth: int):
    """A random hash-consed DAG of sums, products, integer powers and sines over a, b, c."""
    if depth == 0:
        return rng.choice([a, b, c, sp.Integer(rng.randint(-3, 3)), sp.Rational(1, rng.randint(2, 5))])
    kids = [_dag(rng, D, depth - 1) for _ in range(rng.randint(2, 3))]
    kind = rng.randrange(4)
    if kind == 0:
        return D.add(kids)
    if kind == 1:
        return D.mul(kids)
    if kind == 2:
        return D.pow(D.add(kids + [sp.Integer(7)]), rng.choice([2, 3, -1]))
    return sp.sin(kids[0])


def test_three_points_at_once_are_the_three_points_one_by_one():
    rng = random.Random(5)
    D = Differ()
    for _ in range(40):
        e = _dag(rng, D, 4)
        pts = [GenericPoint(0, i) for i in range(3)]
        memos = [IdMemo() for _ in range(3)]
        try:
            single = [evaluate_dag_mod(e, p, IdMemo()) for p in pts]
        except Exception as exc:          # singular somewhere: the joint walk raises too
            try:
                evaluate_dag_mod3(e, pts, IdMemo(), memos)
            except type(exc):
                continue
            raise AssertionError("the joint walk did not raise where a point is singular")
        assert list(evaluate_dag_mod3(e, pts, IdMemo(), memos)) == single


def test_a_point_singular_for_a_matrix_is_skipped_as_point_by_point():
    at1 = GenericPoint(0, 1).value_mod(a)         # a's GF(p) value at the second point: 1/(a - at1) is singular there
    entries = [[1 / (a - at1), b], [a * b, c ** 2]]
    reference = GenericOracle(seed=0, points=3)
    plain = reference._eval_matrix_at_points(entries)
    dag = DagOracle(seed=0, points=3)
    got = dag._eval_matrix_at_points(entries)
    assert [m.rows for m in got] == [m.rows for m in plain]
    assert dag.skipped == reference.skipped == 1
    again = dag._eval_matrix_at_points([[a + b, c]])      # the next matrix: all three points in one walk
    assert [m.rows for m in again] == [m.rows for m in GenericOracle(seed=0, points=3)._eval_matrix_at_points(
        [[a + b, c]])]
