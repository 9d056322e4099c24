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



def test_only_the_last_bracket_can_leave_the_flag():
    """Theorem 9's involutivity check builds [W_(k-1), W_k] only: by the Jacobi identity
    [W_i, W_k] = [X, [W_i, W_(k-1)]] + [W_(k-1), W_(i+1)] (W_(k) = [X, W_(k-1)]), so every other
    [W_i, W_k] lies in V^(k) once V^(k-1) is involutive.  The identity at points, and on a flat
    chain (every V^(k) involutive) the brackets that are no longer built are in V^(k)."""
    from flatcli.kernel.generic import GenericOracle
    D = Differ()
    z = sp.Symbol("z")
    coords = (x, y, z, v)
    # strict-feedback form x' = f1(x, y), y' = f2(x, y, z), z' = v (flat: every V^(k) involutive)
    X = (sp.Integer(1), y ** 3 + lam * sp.sin(x) + Y1, z * (1 + x ** 2 + y ** 2) + Y0, v, sp.Integer(0))
    W = (sp.Integer(0), sp.Integer(0), sp.Integer(0), sp.Integer(0), sp.Integer(1))
    Ws = [W]
    for _ in range(3):
        Ws.append(_bracket(D, coords, TF, X, Ws[-1]))

    def br(A, B):
        return _bracket_lie(D, coords, TF, A, B)
    for i, k in ((0, 2), (0, 3), (1, 3)):
        lhs = br(Ws[i], Ws[k])
        rhs = tuple(D.add([a, b]) for a, b in zip(_bracket(D, coords, TF, X, br(Ws[i], Ws[k - 1])),
                                                   br(Ws[k - 1], Ws[i + 1])))
        for index in range(3):
            assert _values(lhs, index) == _values(rhs, index)
    oracle = GenericOracle(seed=3)
    rows = [list(f[1:]) for f in Ws]
    assert oracle.rank(rows) == 4
    for k in range(1, 4):
        for i in range(k):
            assert oracle.rank(rows[:k + 1] + [list(br(Ws[i], Ws[k])[1:])]) == k + 1


def test_xreplace_with_unevaluated_powers_has_the_same_values():
    """Differ.xreplace(..., evaluate_powers=False) keeps a power with an integer exponent unevaluated
    (sympy's Pow would distribute it over a product or pull a sign out of a sum): the same values."""
    D = Differ()
    e = D.add([D.pow(D.add([x * lam, -y, v]), -2), D.pow(D.mul([lam, x, sp.sin(y)]), 3), sp.exp(x + lam)])
    for rep in ({lam: sp.Integer(-1)}, {lam: 2 * y}, {x: sp.Integer(0)}):
        a, b = D.xreplace(e, rep), D.xreplace(e, rep, evaluate_powers=False)
        for index in range(3):
            assert _values([a], index) == _values([b], index)
    b = D.xreplace(D.pow(D.mul([lam, x]), -1), {lam: sp.Integer(-2)}, evaluate_powers=False)
    assert b.is_Pow and b.args[0].is_Mul
