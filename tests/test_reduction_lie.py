"""Differ.lie (forward-mode Lie derivative of a DAG along a field) against the coordinate-wise
form X^t·∂t e + Σ X^c ∂e/∂c, and the involutivity brackets of Theorem 9 built with it."""
import sympy as sp

from flatcli.checks.reduction.flag import _apply, _bracket, _bracket_lie
from flatcli.kernel.dag_oracle import FixedPoint, IdMemo, evaluate_dag_mod
from flatcli.kernel.jets import TIME
from flatcli.kernel.restrict import Differ

x, y, v, lam = sp.symbols("x y v lam")
Y0, Y1, Y2 = sp.symbols("Y Y' Y''")
COORDS = (x, y, v)
TF = ("Y",)


def _values(exprs, index):
    point, memo = FixedPoint(7, index), IdMemo()
    return [evaluate_dag_mod(sp.sympify(e), point, memo) for e in exprs]


def test_lie_equals_coordinatewise_form():
    D = Differ()
    e = D.mul([sp.sin(x * y), D.pow(D.add([x, lam * v, Y1]), -2), sp.exp(TIME * y), sp.tan(v) + sp.log(x)])
    field = (sp.Integer(1), y * lam + Y0, sp.cos(x), x * v / (1 + Y1))
    a = D.lie(e, field, COORDS, TF)
    b = _apply(D, COORDS, TF, field, e)
    for index in range(3):
        assert _values([a], index) == _values([b], index)
    # a field without t-component ignores the jets; a zero field gives 0
    f0 = (sp.Integer(0), sp.Integer(0), sp.Integer(0), sp.Integer(1))
    assert _values([D.lie(e, f0, COORDS, TF)], 0) == _values([D.diff(e, v)], 0)
    assert D.lie(e, (0, 0, 0, 0), COORDS, TF) == 0


def test_bracket_lie_equals_bracket():
    D = Differ()
    X = (sp.Integer(1), y * Y1 + lam, x ** 2 * v, sp.Integer(0))
    W = (sp.Integer(0), sp.Integer(0), sp.sin(v) * lam, sp.Integer(1))
    W1 = _bracket(D, COORDS, TF, X, W)
    for A, B in ((W, W1), (X, W1), (W1, X)):
        p, q = _bracket_lie(D, COORDS, TF, A, B), _bracket(D, COORDS, TF, A, B)
        for index in range(3):
            assert _values(p, index) == _values(q, index)
