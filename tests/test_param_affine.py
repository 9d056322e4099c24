"""Flat outputs in another order, and systems with other assumptions on their states, share one
parameterization (flatcli/checks/param_affine.py, issue 15 item 1)."""
import sympy as sp

from flatcli.checks import param_affine as A
from flatcli.checks import param_values as V
from flatcli.checks import parameterization as P
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem

x, y, th, v, w = sp.symbols("x y theta v w")
CAR = ExplicitSystem((x, y, th), (v, w), (v * sp.cos(th), v * sp.sin(th), w))
xr, yr, thr = sp.symbols("x y theta", real=True)
REAL_CAR = ExplicitSystem((xr, yr, thr), (v, w), (v * sp.cos(thr), v * sp.sin(thr), w))
O = GenericOracle()


def _forget():
    V._FOUND.clear()
    V._SOLVED.clear()
    V._DISPLAYED.clear()


def test_the_representative_sorts_the_components_and_drops_the_assumptions():
    assert A.affine_form(CAR, [x, y]) is None                    # already its own representative
    form = A.affine_form(CAR, [y, x])
    assert form.z == (x, y) and form.order == (1, 0) and form.renames
    real = A.affine_form(REAL_CAR, [xr, yr])
    assert real.z == (x, y) and not real.renames and real.targets[x] == xr
    assert real.system.states == (x, y, th) and real.system.f == CAR.f
    assert A.affine_form(CAR, [x, x]) is None


def test_the_permuted_output_is_solved_once_and_renamed():
    _forget()
    direct = P.parameterize(CAR, [x, y], 2, O)
    calls = []
    solve = P.solve_parameterization
    P.solve_parameterization = lambda *a, **k: calls.append(a) or solve(*a, **k)
    try:
        swapped = P.parameterize(CAR, [y, x], 2, O)
        real = P.parameterize(REAL_CAR, [xr, yr], 2, O)
    finally:
        P.solve_parameterization = solve
    assert calls == []                                            # both through (x, y)'s solution
    assert swapped["flat_symbols"] == {"Y1": "y", "Y2": "x"}
    assert swapped["x"] == {"x": "Y2", "y": "Y1", "theta": "atan(Y1'/Y2')"}
    assert swapped["u"]["w"] == "(-Y1'*Y2'' + Y1''*Y2')/(Y1'**2 + Y2'**2)"
    assert real == direct


def test_the_shown_parameterization_does_not_depend_on_what_ran_before():
    _forget()
    first = P.parameterize(CAR, [y, x], 2, O)
    _forget()
    P.parameterize(CAR, [x, y], 2, O)
    assert P.parameterize(CAR, [y, x], 2, O) == first


def test_a_renamed_solution_is_still_checked_on_the_output():
    _forget()
    base = P._solved_shown(CAR, [x, y], 2, O, P.WORK_LIMIT)
    phi, flag = base["raw"]
    broken = {**base, "raw": ({**phi, w: sp.Symbol("Y1'")}, flag)}
    assert P._through(A.affine_form(CAR, [y, x]), broken, CAR, [y, x], O) is None

