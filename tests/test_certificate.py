"""Flat-output certificate (DESIGN §2.5)."""
import pytest
import sympy as sp

from flatcli.checks.certificate import certify_flat_output
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem

x, y, th, u, phi = sp.symbols("x y theta u phi", real=True)
CAR = ExplicitSystem((x, y, th), (u, phi), (u * sp.cos(th), u * sp.sin(th), u * sp.tan(phi)))
O = GenericOracle(seed=5)


def test_car_position_is_a_flat_output():
    c = certify_flat_output(CAR, [x, y], O)
    assert c.ok and c.order == 2


def test_car_x_theta_is_rejected():
    c = certify_flat_output(CAR, [x, th], O)
    assert not c.ok


def test_car_alternative_flat_output_of_levine_5_2():
    c = certify_flat_output(CAR, [y - x * sp.tan(th), th], O)
    assert c.ok


def test_dependent_outputs_are_rejected():
    c = certify_flat_output(CAR, [x, 2 * x], O)
    assert not c.ok and "dependent" in c.reason


def test_wrong_number_of_outputs():
    assert not certify_flat_output(CAR, [x], O).ok


def test_single_input_chain():
    x1, x2, x3, v = sp.symbols("x1 x2 x3 v", real=True)
    s = ExplicitSystem((x1, x2, x3), (v,), (x2 + x1 ** 2, x3, v))
    assert certify_flat_output(s, [x1], O).ok
    assert not certify_flat_output(s, [x2], O).ok


def test_additive_log_is_certified_by_the_series_like_by_sympy():
    # log entering additively: only its gradient matters, so the series certificate handles
    # it (it fell back to sympy before) and must agree with the symbolic one
    flat = [[x, y + sp.log(1 + x ** 2)], [x + sp.log(2 + sp.cos(y)), 3 * sp.log(1 + y ** 2) - y]]
    other = [[x + sp.log(1 + th ** 2), y], [x + sp.log(1 + x ** 2), x]]
    for out in flat + other:
        s = certify_flat_output(CAR, out, O, 3, method="series")
        c = certify_flat_output(CAR, out, O, 3, method="symbolic")     # sympy: slow beyond order 3
        assert (s.ok, s.order) == (c.ok, c.order) == ((out in flat), 2 if out in flat else None), out
        if s.ok:
            assert s.details["method"].startswith("taylor series"), s.details


def test_series_refuses_an_unknown_log_outside_a_sum_or_a_constant_multiple():
    from flatcli.kernel.series import NoSeries, SeriesEval
    ev = SeriesEval(CAR, O.point(0), 2, 3, unknown_constants=True)
    env = ev.trajectory()
    ev.evaluate(x + 2 * sp.log(2 + sp.sin(th)), dict(env), {})        # additive, scaled: fine
    for e in (x * sp.log(2 + sp.sin(th)), sp.sin(sp.log(2 + sp.sin(th))), sp.log(2 + sp.sin(th)) ** 2):
        with pytest.raises(NoSeries):
            ev.evaluate(e, dict(env), {})
    with pytest.raises(NoSeries):      # callers that read values do not allow the unknown
        SeriesEval(CAR, O.point(0), 2, 3).evaluate(sp.log(2 + sp.sin(th)), dict(env), {})
    # a log in the tower (kernel/tower.py: log|f| of a polynomial) has an exact value: no unknown
    SeriesEval(CAR, O.point(0), 2, 3).evaluate(x * sp.log(1 + th ** 2), dict(env), {})
