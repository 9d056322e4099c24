"""The drift of an implicit model evaluated through its equations (kernel/jets.py LinearImplicit,
kernel/ring_fields.py ImplicitField, kernel/ring_flows.py LinearSlots and ImplicitIteratedBrackets):
values, Jacobians and the iterated brackets ad_X0^k ∂u at the oracle's points are those of the
solved, converted right-hand side, and a solved form over SOLVED_FORM_BOUND is named, never
converted (issue 15 item 3)."""
import os

import pytest
import sympy

from flatcli.checks import derived
from flatcli.checks.options import CheckOptions
from flatcli.kernel.distributions import system_distribution, system_manifold, vector_fields
from flatcli.kernel.jets import SOLVED_FORM_BOUND, implicit_to_explicit, model_to_explicit, solved_form_bound
from flatcli.kernel.ring_fields import ImplicitField, lazy_bracket
from flatcli.loader import load_model
from flatcli.model import jet_symbol
from flatcli.rewrite import rewrite_model
from flatcli.runner import grid_points, point_values

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _model(name, rewrite_seed=None):
    model = load_model(os.path.join(ROOT, "models", f"{name}.yaml"))
    if rewrite_seed is not None:
        model = rewrite_model(model, rewrite_seed, True, False)
    return model.substitute(point_values(model, grid_points(model)[0]))


def _both_drifts(system):
    """(X0 through the equations, X0 converted from the solved right-hand side, the input fields of each)."""
    M = system_manifold(system)
    X0, V = system_distribution(system, M)
    comps = [(sympy.Integer(1),) + tuple(system.f) + (sympy.Integer(0),) * system.m] + [tuple(v) for v in V]
    converted = vector_fields(M, comps)
    return X0, V, converted[0], converted[1:]


@pytest.mark.parametrize("name, seed", [("mech_double_inverted_pendulum", None), ("si_second_order_example", 1),
                                        ("r92_double_inverted_pendulum_sweep", None)])
def test_values_jacobians_and_brackets_through_the_equations_equal_the_converted_ones(name, seed):
    system = model_to_explicit(_model(name, seed), CheckOptions().oracle())
    assert system.implicit is not None and system.implicit.describes(system)
    X0, V, Y0, W = _both_drifts(system)
    assert isinstance(X0, ImplicitField) and not isinstance(Y0, ImplicitField)
    oracle = CheckOptions().oracle()
    for idx in range(2):
        pt = oracle.point(idx)
        assert X0.values_mod(pt) == Y0.values_mod(pt)
        assert X0.jacobian_mod(pt) == Y0.jacobian_mod(pt)
        for v, w in zip(V, W):
            # [∂u, X0]: the field given by equations is the chain's base, moved along the flow of ∂u
            assert lazy_bracket(v, X0).values_mod(pt) == lazy_bracket(w, Y0).values_mod(pt)
            assert lazy_bracket(v, X0).jacobian_mod(pt) == lazy_bracket(w, Y0).jacobian_mod(pt)
            Z, U = v, w
            for _ in range(3):          # ad_X0^k ∂u, k = 1..3, from the series along the flow of X0
                Z, U = lazy_bracket(X0, Z), lazy_bracket(Y0, U)
                assert Z.values_mod(pt) == U.values_mod(pt)
                assert Z.jacobian_mod(pt) == U.jacobian_mod(pt)


def test_the_slots_follow_the_states_whose_derivatives_were_solved():
    x, y = sympy.symbols("x y", real=True)
    dx, dy, ddx, ddy = jet_symbol(x, 1), jet_symbol(y, 1), jet_symbol(x, 2), jet_symbol(y, 2)
    # x'' + sin(y) y'' = u-free coupling, y'' = cos(x) x' (one input: none; two equations, two unknowns)
    system = implicit_to_explicit([x, y], [ddx + sympy.sin(y) * ddy - y, ddy - sympy.cos(x) * dx],
                                  CheckOptions().oracle())
    slots = {s: j for s, j, _ in system.implicit.slots}
    assert set(slots) == {dx, dy}
    rhs = dict(zip(system.states, system.f))
    assert all(rhs[s] is e for s, _, e in system.implicit.slots)
    assert solved_form_bound(system) is None


def test_a_replaced_right_hand_side_is_not_read_through_old_equations():
    system = model_to_explicit(_model("si_second_order_example"), CheckOptions().oracle())
    changed = type(system)(system.states, system.inputs, tuple(e + 0 * e for e in system.f[:-1]) +
                           (system.f[-1] + 1,), system.singular, system.origin, system.implicit)
    assert not changed.implicit.describes(changed)
    X0, _ = system_distribution(changed, system_manifold(changed))
    assert not isinstance(X0, ImplicitField)


@pytest.mark.slow
def test_a_rewritten_double_pendulum_stops_by_the_named_bound_and_never_converts_the_solved_form():
    model = _model("mech_double_inverted_pendulum", 1)
    system = model_to_explicit(model, CheckOptions().oracle())
    assert system.implicit.size > SOLVED_FORM_BOUND
    r = derived.check(model, CheckOptions())
    assert r.verdict == "inconclusive"
    assert "SOLVED_FORM_BOUND" in r.reason
    slots = {f"{s}'" for s, _, _ in system.implicit.slots}
    shown = {line.split(" = ")[0]: line for line in r.evidence["explicit_form"]}
    assert slots and all("not shown" in shown[s] for s in slots)


def test_over_the_bound_the_expression_steps_are_named_not_run_and_the_verdict_stays(monkeypatch):
    from flatcli.kernel import jets
    model = _model("r92_double_inverted_pendulum_sweep")
    before = derived.check(model, CheckOptions())
    monkeypatch.setattr(jets, "SOLVED_FORM_BOUND", 100)     # the sweep's solved form has 186 operations
    after = derived.check(model, CheckOptions())
    assert before.verdict == after.verdict == "inconclusive"
    assert "SOLVED_FORM_BOUND" not in before.reason and "SOLVED_FORM_BOUND" in after.reason
    assert after.evidence.get("not_run") and "not_run" not in before.evidence
    assert after.evidence["derived_flag_dims"] == before.evidence["derived_flag_dims"]
    assert after.evidence["prolongations_tried"] == before.evidence["prolongations_tried"]
    assert any("not shown" in line for line in after.evidence["explicit_form"])


def test_an_oversized_drift_is_never_multiplied_out(monkeypatch):
    from flatcli.kernel import jets
    monkeypatch.setattr(jets, "SOLVED_FORM_BOUND", 100)
    system = model_to_explicit(_model("r92_double_inverted_pendulum_sweep"), CheckOptions().oracle())
    X0, V = system_distribution(system, system_manifold(system))
    pt = CheckOptions().oracle().point(0)
    assert X0.values_mod(pt) and lazy_bracket(X0, V[0]).jacobian_mod(pt) is not None    # through the equations
    with pytest.raises(jets.SolvedFormBound, match="SOLVED_FORM_BOUND"):
        X0.elems


@pytest.mark.parametrize("equations, variables", [
    (["x'' - sin(x) - y"], ["x", "y"]),                                           # one input: Theorem 9
    (["x1'' - x2*x1' - u1", "x2'' - cos(x1) - u2"], ["x1", "x2", "u1", "u2"]),   # Gardner-Shadwick
])
def test_a_proven_flat_verdict_stands_over_the_bound(monkeypatch, tmp_path, equations, variables):
    from flatcli.kernel import jets
    path = tmp_path / "implicit_flat.yaml"
    path.write_text("flatcli: 1\nname: implicit_flat\nvariables: [" + ", ".join(variables) + "]\nimplicit:\n"
                    + "".join(f'  - "{e}"\n' for e in equations))
    model = load_model(str(path))
    plain = derived.check(model, CheckOptions())
    monkeypatch.setattr(jets, "SOLVED_FORM_BOUND", 0)
    bounded = derived.check(model, CheckOptions())
    assert plain.verdict == bounded.verdict == "flat"
    # the outputs come from values at points through the equations: found and certified all the same
    assert plain.flat_output and bounded.flat_output == plain.flat_output
