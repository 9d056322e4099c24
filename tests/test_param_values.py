"""The parameterization's decisions by values (flatcli/checks/param_values.py, issue 15 item 1)."""
import sympy as sp

from flatcli.checks import param_values as V
from flatcli.checks import parameterization as P
from flatcli.checks.param_solvers import on_circle_zero
from flatcli.kernel.generic import GenericOracle

x, y, a = sp.symbols("x y a")


def test_nonzero_at_first_point_agrees_with_the_oracle():
    oracle = GenericOracle(seed=0, points=3)
    cases = [x + 1, x * y - 3, sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1, (x + y) ** 2 - x ** 2 - 2 * x * y - y ** 2,
             sp.Integer(0), sp.sqrt(x ** 2 + 1)]
    for e in cases:
        if V.nonzero_at_first_point(e, oracle):
            assert not oracle.is_zero(e)
    assert V.nonzero_at_first_point(x + 1, oracle)
    assert not V.nonzero_at_first_point(sp.sin(x) ** 2 + sp.cos(x) ** 2 - 1, oracle)
    assert not V.nonzero_at_first_point(1 / (x - x + 0 * y), oracle)      # zoo: no exact value, says nothing


def test_a_repeated_dependence_is_charged_as_the_first():
    oracle = GenericOracle(seed=0, points=3)
    work = P._Work(1000)
    e = a * sp.sin(x) - a * sp.cos(x) * sp.tan(x) + y
    first = P._depends(e, x, oracle, work)
    spent = work.spent
    again = P._depends(e, x, oracle, work)
    assert first is again is False
    assert work.spent == 2 * spent > 0
    assert P._depends(e, y, oracle, work)


def test_a_repeated_dependence_stops_at_the_same_bound():
    oracle = GenericOracle(seed=0, points=3)
    e = x * y
    work = P._Work(1)
    assert P._depends(e, x, oracle, work)
    try:
        P._depends(e, x, oracle, work)
    except P._OutOfBudget:
        pass
    else:
        raise AssertionError("the memo must charge the bound like the first decision")


def test_on_circle_zero_by_coefficients():
    oracle = GenericOracle(seed=0, points=3)
    S, C = sp.symbols("S C")
    A, B = x ** 2 + 1, x * y - 2
    assert on_circle_zero(A * S + B * C, S, C, A, B, oracle)              # a·(−b) + b·a = 0
    assert on_circle_zero((A * S + B * C) * (S ** 2 + y * C), S, C, A, B, oracle)
    assert not on_circle_zero(S, S, C, A, B, oracle)
    assert not on_circle_zero(S ** 2 + C ** 2, S, C, A, B, oracle)         # 1 on the circle


def test_remembered_returns_copies():
    calls = []

    def compute():
        calls.append(1)
        return {"found": True, "where": [["W1", "Y1"]]}

    key = ("test_remembered_returns_copies", id(calls))
    first = V.remembered(key, compute)
    first["where"].append(["W2", "Y2"])
    second = V.remembered(key, compute)
    assert second == {"found": True, "where": [["W1", "Y1"]]} and len(calls) == 1


def test_output_derivatives_computed_once_each():
    """OutputDerivatives gives D^k y, each order computed once whatever the order of the questions."""
    import sympy
    from flatcli.checks.param_values import OutputDerivatives
    x, v = sympy.symbols("x v")
    calls = []

    def D(e):
        calls.append(e)
        return sympy.diff(e, x) * v

    levels = OutputDerivatives(D, [x ** 3, x * v])
    assert levels[2] == [6 * x * v ** 2, 0]
    assert levels[0] == [x ** 3, x * v] and levels[1] == [3 * x ** 2 * v, v ** 2]
    assert len(calls) == 4
