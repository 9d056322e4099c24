"""Compound-angle charts of the reduction test (checks/reduction/angles.py): a rewritten model whose angle
is a compound expression of several states gets a chart in which it is a coordinate, and so is the
family's base point; textbook families get none (their reports do not change)."""
import glob
import pathlib

import sympy as sp

from flatcli.checks.reduction.angles import compound_angle_chart, family_chart
from flatcli.kernel.dag_oracle import DagOracle
from flatcli.kernel.jets import ExplicitSystem, model_to_explicit
from flatcli.loader import load_model
from flatcli.model import jet_symbol

MODELS = pathlib.Path(__file__).parent.parent / "models"


def _rewritten(acceptance_model, seed):
    from flatcli.rewrite import rewrite_model
    return rewrite_model(acceptance_model("rs95_coupled_rigid_bodies"), seed, True, False)


def _trig_args(e):
    return {t.args[0] for t in sp.sympify(e).atoms(sp.sin, sp.cos)}


def test_implicit_model_in_the_chart_of_its_compound_angle(acceptance_model):
    """Rewritten coupled rigid bodies (seed 0): th2 and y become coordinates a1, b2; the equation, written in
    them, is solved with a constant pivot (as in the paper's coordinates), and every trigonometric
    argument of the outputs is a function of one variable."""
    model = _rewritten(acceptance_model, 0)
    oracle = DagOracle(seed=0, points=3)
    original = model_to_explicit(model, oracle)
    chart, cand, system = family_chart(model, model.candidates[0], original, ("Y1", "Y2"), oracle)
    assert [str(st.state) for st in chart.steps] == ["z3", "z4"]
    assert {str(s) for s in system.states} == {"z1", "z1'", "z2", "z2'", "a1", "a1'", "b2", "b2'"}
    names = {str(s) for s in system.states}
    assert system.singular and all(not {str(s) for s in sp.sympify(p).free_symbols} & names for p in system.singular)
    args = set().union(*map(_trig_args, cand.outputs))
    assert all(len(a.free_symbols) == 1 for a in args)
    for o, h in zip(cand.outputs, model.candidates[0].outputs):
        assert sp.expand(chart.to_model(o) - h) == 0
    # jets map back through total derivatives: a1' is the derivative of th2 along the model's variables
    a1 = chart.steps[0].angle
    back = chart.to_model(jet_symbol(a1, 1))
    z = {s.name: s for s in chart.steps[0].form.free_symbols}
    expected = sum(sp.diff(chart.steps[0].form, q) * jet_symbol(q, 1) for q in z.values())
    assert sp.expand(back - expected) == 0


def test_chart_is_a_change_of_coordinates_of_the_vector_field():
    """Explicit model: ȧ = a_1, a_1's rate the second derivative of A along the old flow in the new chart,
    the rates of the other states the old ones at the inverse."""
    x1, x2 = sp.symbols("x1 x2", real=True)
    v1, v2 = jet_symbol(x1, 1), jet_symbol(x2, 1)
    u1, u2 = jet_symbol(x1, 2), jet_symbol(x2, 2)
    A = 3 * x2 / 2 + sp.cos(x1)
    system = ExplicitSystem((x1, v1, x2, v2), (u1, u2), (v1, u1, v2, u2 + sp.sin(A) * v1 ** 2))
    chart = compound_angle_chart(system.states, [x1 + sp.sin(A), sp.cos(A)])
    new = chart.system(system)
    rhs_new = dict(zip(new.states, new.f))
    a, a1 = chart.steps[0].angle, sp.Symbol(chart.steps[0].angle.name + "_1", real=True)
    old = dict(zip(system.states, system.f))
    lie = lambda e: sum(sp.diff(e, s) * old[s] for s in system.states)      # noqa: E731
    inv = {x2: (a - sp.cos(x1)) * sp.Rational(2, 3)}
    inv[v2] = (a1 + sp.sin(x1) * v1) * sp.Rational(2, 3)
    assert sp.simplify(rhs_new[a1] - lie(lie(A)).xreplace(inv)) == 0
    assert rhs_new[a] == a1 and rhs_new[v1] == u1
    # back to the model's states: a_1 is the derivative of A along the flow
    assert sp.expand(chart.to_model(a1) - lie(A)) == 0 and sp.expand(chart.to_model(a) - A) == 0


def _no_chart(model, oracle):
    system = model_to_explicit(model, oracle)
    for c in model.candidates:
        assert family_chart(model, c, system, (), oracle)[0] is None, (model.name, c.name)


def test_textbook_families_get_no_chart():
    oracle = DagOracle(seed=0, points=3)
    models = [load_model(p) for p in sorted(glob.glob(str(MODELS / "reduction_*.yaml")))]
    assert len(models) >= 4
    for model in models:
        _no_chart(model, oracle)


def test_the_papers_coupled_rigid_bodies_get_no_chart(acceptance_model):
    _no_chart(acceptance_model("rs95_coupled_rigid_bodies"), DagOracle(seed=0, points=3))
