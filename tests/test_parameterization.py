"""x = φ(y, ...), u = ψ(y, ...) of certified flat outputs (issue 3 item 3), checked by substitution."""
import sympy as sp

from flatcli.checks import parameterization as P
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem
from flatcli.model import jet_symbol
from flatcli.result import CheckResult

x, y, th, v, w = sp.symbols("x y theta v w")
CAR = ExplicitSystem((x, y, th), (v, w), (v * sp.cos(th), v * sp.sin(th), w))
O = GenericOracle()


def test_car_position_gives_the_heading_from_the_velocity_direction():
    p = P.parameterize(CAR, [x, y], 2, O)
    assert p["found"]
    assert p["flat_symbols"] == {"Y1": "x", "Y2": "y"}
    assert p["x"] == {"x": "Y1", "y": "Y2", "theta": "atan(Y2'/Y1')"}
    assert p["u"]["w"] == "(Y1'*Y2'' - Y1''*Y2')/(Y1'**2 + Y2'**2)"


def test_second_flat_output_of_the_car():
    p = P.parameterize(CAR, [y - x * sp.tan(th), th], 2, O)
    assert p["found"]
    assert p["x"]["theta"] == "Y2" and p["u"]["w"] == "Y2'"
    assert p["x"]["x"] == "-Y1'*cos(Y2)**2/Y2'"        # x = −ẏ1 cos²θ / θ̇ (Lévine 2011 §5.2)


def test_names_of_the_flat_output_avoid_the_system_symbols():
    Y1 = sp.Symbol("Y1")
    s = ExplicitSystem((Y1, th), (v, w), (v, w))
    names = P._flat_symbols(s, [Y1, th], 2)
    assert all(n.name != "Y1" and not n.name.startswith("Y") for n in names)


def test_a_wrong_solution_fails_the_substitution_check():
    Y1, Y2 = sp.symbols("Y1 Y2")
    d = lambda s, k: jet_symbol(s, k)  # noqa: E731
    right = {x: Y1, y: Y2, th: sp.atan(d(Y2, 1) / d(Y1, 1)),
             v: d(Y1, 1) * sp.sqrt(1 + d(Y2, 1) ** 2 / d(Y1, 1) ** 2),     # the sign of ẋ matters
             w: (d(Y1, 1) * d(Y2, 2) - d(Y1, 2) * d(Y2, 1)) / (d(Y1, 1) ** 2 + d(Y2, 1) ** 2)}
    oracle = GenericOracle(points=3)
    assert P._check(CAR, [x, y], [Y1, Y2], right, 2, oracle)["ok"]
    wrong = dict(right)
    wrong[w] = d(Y2, 2)
    assert not P._check(CAR, [x, y], [Y1, Y2], wrong, 2, oracle)["ok"]


def test_unsolvable_is_reported_not_guessed():
    # one input, flat output x1 of a chain whose last equation sympy cannot invert for u
    x1, x2, u = sp.symbols("x1 x2 u")
    s = ExplicitSystem((x1, x2), (u,), (x2, u + sp.sin(u) * sp.exp(u)))
    p = P.parameterize(s, [x1], 2, O)
    assert p["found"] is False and "u" in p["reason"]


def test_attached_to_flat_results_only():
    from flatcli.loader import load_model
    import os
    here = os.path.join(os.path.dirname(__file__), "data", "chain3.yaml")
    model = load_model(here)
    res = CheckResult("derived", "inconclusive")
    P.attach_parameterization(model, res, CheckOptions())
    assert "parameterization" not in res.evidence
    res = CheckResult("derived", "flat", flat_output=["x1"])
    P.attach_parameterization(model, res, CheckOptions())
    assert res.evidence["parameterization"]["found"] is True
