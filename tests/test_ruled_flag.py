"""The ruled test on the reduced system of a control-affine model (flatcli.checks.ruled.flag):
Rouchon 1992 Thm 5 on the first integrals of the involutive input distribution (§3.3's momenta
reduction without coordinates), and its invariance under the rewrites of flatcli.rewrite."""
import time

import pytest
import sympy

from flatcli.checks import run_check
from flatcli.checks.options import CheckOptions
from flatcli.checks.ruled.flag import NotReducible, bracket, reduced_forms
from flatcli.loader import load_model
from flatcli.model import Model
from flatcli.rewrite import rewrite_model

x1, x2, x3, x4, u, u1, u2 = sympy.symbols("x1 x2 x3 x4 u u1 u2")
OPTS = CheckOptions()
VARIANTS = [(0, True, True), (0, True, False), (0, False, True), (1, True, True), (1, True, False), (1, False, True)]


def explicit(states, inputs, f):
    return Model(name="t", path="t.yaml", sha256="", kind="explicit", states=tuple(states),
                 inputs=tuple(inputs), equations=tuple(f))


def forms(states, f0, fields):
    return reduced_forms(states, f0, fields, OPTS.oracle(), 0, 3, time.monotonic() + 30)


def test_bracket_is_the_lie_bracket():
    # [∂/∂x3, (x2 + x3², x3, 0)] = (2 x3, 1, 0); [x2 ∂1, x1 ∂2] = x2 ∂2 - x1 ∂1
    assert bracket([0, 0, 1], [x2 + x3 ** 2, x3, 0], [x1, x2, x3]) == [2 * x3, 1, 0]
    assert bracket([x2, 0], [0, x1], [x1, x2]) == [-x1, x2]


def test_single_input_not_linearizable_is_not_ruled_after_reduction():
    # x1' = x2 + x3², x2' = x3, x3' = u: span{g, [g, f0]} is not involutive ([g, [g, f0]] = 2∂1),
    # so the reduced system y = (x1, x2), y' = (x2 + w², w) is not ruled (its velocity set is a parabola)
    out = forms([x1, x2, x3], [x2 + x3 ** 2, x3, 0], [[0, 0, 1]])
    assert [p["index"] for p in out.certified] == [0, 1, 2] and out.levels == [
        {"distribution_rank": 1, "reduced_inputs": 1, "reduced_states": 2}]
    res = run_check("ruled", explicit([x1, x2, x3], [u], [x2 + x3 ** 2, x3, u]), OPTS)
    assert res.verdict == "not_flat" and "reduced system" in res.reason
    assert res.evidence["levels"][0]["reduced_states"] == 2


def test_flat_affine_systems_are_not_decided_by_the_reduction():
    # a chain (flat): every level affine until the reduced system has no equation
    with pytest.raises(NotReducible, match="no equation"):
        forms([x1, x2, x3], [x2, x3, 0], [[0, 0, 1]])
    # feedback linearizable (flat): x1' = x2 + x2², x2' = x3, x3' = u
    res = run_check("ruled", explicit([x1, x2, x3], [u], [x2 + x2 ** 2, x3, u]), OPTS)
    assert res.verdict == "inconclusive" and "affine in the inputs" in res.reason
    # driftless (f0 = 0): the reduced system has no input
    with pytest.raises(NotReducible, match="no input"):
        forms([x1, x2, x3], [0, 0, 0], [[1, 0, 0], [0, 1, 0]])
    # a non-involutive input distribution: no reduction
    with pytest.raises(NotReducible, match="not involutive"):
        forms([x1, x2, x3], [x3, 0, 0], [[1, 0, x2], [0, 1, 0]])


def test_second_level_of_the_flag():
    # x1' = x2 + x3², x2' = x3, x3' = x4, x4' = u: level 1 is affine (D1 = span{∂4, ∂3}), the level-2
    # reduced system y = (x1, x2), y' = (x2 + w², w) is not ruled
    out = forms([x1, x2, x3, x4], [x2 + x3 ** 2, x3, x4, 0], [[0, 0, 0, 1]])
    assert len(out.levels) == 2 and len(out.certified) == 3
    assert out.levels[1] == {"distribution_rank": 2, "reduced_inputs": 1, "reduced_states": 2}


@pytest.mark.parametrize("name", ["mech_cart_pole", "si_cart_pole"])
def test_cart_pole_rewrites_keep_not_flat(name):
    """DESIGN §2.6: a change of state coordinates or a static feedback keeps the verdict (the
    rewritten cart-pole is control-affine; its reduced system is not ruled)."""
    model = load_model(f"models/{name}.yaml")
    for seed, state, feedback in VARIANTS:
        res = run_check("ruled", rewrite_model(model, seed, state, feedback), OPTS)
        assert res.verdict == "not_flat", (seed, state, feedback, res.reason)
        assert res.evidence["method"].startswith("reduced system") and res.evidence["regular_points"] >= 3


@pytest.mark.parametrize("name", ["si_strict_feedback_chain", "si_flexible_joint", "mi_unicycle", "mi_pvtol"])
def test_flat_model_rewrites_stay_inconclusive(name):
    model = load_model(f"models/{name}.yaml")
    assert model.expect.flat is True
    for seed, state, feedback in VARIANTS[:3]:
        res = run_check("ruled", rewrite_model(model, seed, state, feedback), OPTS)
        assert res.verdict == "inconclusive", (seed, state, feedback, res.reason)


def test_reduced_route_is_deterministic():
    model = rewrite_model(load_model("models/mech_cart_pole.yaml"), 0, True, True)
    a, b = run_check("ruled", model, OPTS), run_check("ruled", model, OPTS)
    assert a.to_dict() == b.to_dict()


# -- implicit models: the chart of flatcli.checks.ruled.chart ----------------------------------

y1, y2, y3 = sympy.symbols("y1 y2 y3")


def implicit(variables, eqs):
    return Model(name="t", path="t.yaml", sha256="", kind="implicit", variables=tuple(variables),
                 implicit=tuple(eqs))


def test_implicit_chart_makes_the_arguments_integer_linear():
    from flatcli.checks.ruled.chart import implicit_chart, needs_chart
    from flatcli.model import jet_symbol
    eq = jet_symbol(y3, 2) - sympy.sin(y1 / 3 - y2 ** 2 / 2) * jet_symbol(y1, 2)
    assert needs_chart([y1, y2, y3], [eq])
    eqs, back = implicit_chart([y1, y2, y3], [eq])
    assert not needs_chart([y1, y2, y3], eqs)
    assert back == {y1: y1 / 3 - y2 ** 2 / 2}
    # y1 = 3 (ŷ1 + y2²/2): y1'' = 3 ŷ1'' + 3 y2'² + 3 y2 y2''
    assert sympy.expand(eqs[0] - (jet_symbol(y3, 2) - sympy.sin(y1) * 3 * (
        jet_symbol(y1, 2) + jet_symbol(y2, 1) ** 2 + y2 * jet_symbol(y2, 2)))) == 0


def test_theorem_6_keeps_its_verdict_after_a_change_of_variables():
    """y3'' = y1''² + y2''² + sin(y1) is not ruled (Thm 6); after y1 ↦ y1 - y2²/2 the sine's argument
    has no exact value at rational points: the test runs in the chart and keeps not_flat."""
    from flatcli.model import jet_symbol as d
    plain = d(y3, 2) - d(y1, 2) ** 2 - d(y2, 2) ** 2 - sympy.sin(y1)
    mixed = d(y3, 2) - (d(y1, 2) - d(y2, 1) ** 2 - y2 * d(y2, 2)) ** 2 - d(y2, 2) ** 2 - sympy.sin(y1 - y2 ** 2 / 2)
    a = run_check("ruled", implicit([y1, y2, y3], [plain]), OPTS)
    b = run_check("ruled", implicit([y1, y2, y3], [mixed]), OPTS)
    assert a.verdict == b.verdict == "not_flat" and a.theorem == b.theorem
    assert "chart" not in a.evidence and b.evidence["chart"] == {"y1": "y1 - y2**2/2"}


def test_rewritten_double_inverted_pendulum_is_ruled_in_the_chart():
    """The rewritten implicit pendulum (forces mixed into the differentiated variables) is ruled as
    written, like the original's Euler-Lagrange form; only the momenta reduction of the original
    model is not ruled (the rewrite drops it): inconclusive, never a contradiction."""
    model = rewrite_model(load_model("models/mech_double_inverted_pendulum.yaml"), 1, True, False)
    res = run_check("ruled", model, OPTS)
    assert res.verdict == "inconclusive" and "ruled" in res.reason and "chart" in res.evidence
