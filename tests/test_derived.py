"""Derived-system test: Theorem 9 (single input) and the multi-input classes."""
import pytest
import sympy as sp

from flatcli.checks.derived import check, single_input_check
from flatcli.checks.derived_multi import brunovsky_indices, multi_input_check, prolong
from flatcli.checks.options import CheckOptions
from flatcli.kernel.jets import ExplicitSystem

x1, x2, x3, x4, u, u1, u2 = sp.symbols("x1 x2 x3 x4 u u1 u2", real=True)
OPT = CheckOptions()


def single(f, states=(x1, x2, x3)):
    return single_input_check(ExplicitSystem(tuple(states[:len(f)]), (u,), tuple(f)), OPT.oracle(), OPT)


def multi(f, states=(x1, x2, x3, x4), inputs=(u1, u2)):
    return multi_input_check(ExplicitSystem(tuple(states[:len(f)]), tuple(inputs), tuple(f)), OPT.oracle(), OPT)


def test_nonlinear_chain_is_flat_with_x1():
    r = single((x2 + x1 ** 2, x3 + sp.sin(x1), u))
    assert r.verdict == "flat" and r.flat_output == ["x1"]
    assert r.evidence["derived_flag_dims"] == [3, 2, 1, 0]
    assert r.evidence["certificate"]["ok"] and r.evidence["certificate"]["order"] == 3


def test_flat_output_by_integration_of_the_kernel():
    # x1' = x2 + x3**2, x2' = x3, x3' = u: z = x1 - ... is found and certified
    r = single((x2, x3 * x1, u))
    assert r.verdict == "flat"
    assert r.evidence["certificate"]["ok"]


def test_quadratic_input_fails_integrability():
    r = single((u, u ** 2 / 2))
    assert r.verdict == "not_flat"
    assert "{I^(1), dt} is not integrable" in r.reason
    assert "Theorem 9" in r.theorem


def test_uncontrollable_single_input_is_not_flat():
    r = single((x2, u, -x3))
    assert r.verdict == "not_flat"
    assert "not controllable" in r.reason


def test_flag_that_drops_by_two_is_not_flat(acceptance_model):
    r = check(acceptance_model("r92_ball_and_beam"), OPT)
    assert r.verdict == "not_flat" and "drop by exactly one" in r.reason


@pytest.mark.parametrize("name, verdict", [
    ("l11_nonflat_quadratic", "not_flat"),
    ("r92_kapitsa_pendulum", "not_flat"),
    ("r92_second_order_example", "not_flat"),
    ("r92_uncontrollable_3x2", "not_flat"),
    ("r92_chained_3x2", "flat"),
    ("r92_driftless_4x2", "flat"),
    ("al08_car", "flat"),
    ("r92_ball_and_beam_averaged", "flat"),
    ("r92_kapitsa_averaged", "flat"),
])
def test_acceptance_verdicts(acceptance_model, name, verdict):
    r = check(acceptance_model(name), OPT)
    assert r.verdict == verdict, r.reason
    if verdict == "flat":
        assert r.flat_output and r.evidence["certificate"]["ok"]


def test_hilbert_monge_is_never_flat(acceptance_model):
    r = check(acceptance_model("r92_hilbert_monge"), OPT)
    assert r.verdict in ("inconclusive", "not_flat")


def test_brunovsky_indices_from_flag_dimensions():
    assert brunovsky_indices([4, 2, 0]) == [2, 2]
    assert brunovsky_indices([5, 3, 1, 0]) == [3, 2]
    assert brunovsky_indices([3, 1, 0]) == [2, 1]
    assert brunovsky_indices([2, 0]) == [1, 1]


def test_two_mass_system_is_static_feedback_linearizable():
    v1, v2 = sp.symbols("v1 v2", real=True)
    r = multi((v1, u1 - (x1 - x3), v2, u2 + (x1 - x3) ** 3), states=(x1, v1, x3, v2))
    assert r.verdict == "flat" and r.evidence["brunovsky_indices"] == [2, 2]
    assert sorted(r.flat_output) == ["x1", "x3"]


def test_a_clock_state_is_an_autonomous_element():
    # x3' = 1: h = x3 - t is constant along every trajectory
    r = multi((u1, u2, sp.Integer(1)), states=(x1, x2, x3))
    assert r.verdict == "not_flat" and "autonomous" in r.reason


def test_chained_form_with_five_states_is_goursat():
    r = multi((u1, u2, x2 * u1, x3 * u1, x4 * u1), states=(x1, x2, x3, x4, sp.Symbol("x5", real=True)))
    assert r.verdict == "flat"
    assert r.evidence["distribution_flag_ranks"] == [2, 3, 4, 5]
    assert "Goursat" in r.theorem


def test_prolongation_puts_integrators_before_inputs():
    s = ExplicitSystem((x1,), (u,), (u,))
    p = prolong(s, [2])
    assert [str(v) for v in p.states] == ["x1", "u", "u'"]
    assert [str(v) for v in p.inputs] == ["u''"]


@pytest.mark.slow
def test_numeric_ranks_never_make_the_derived_flag_grow():
    from pathlib import Path

    from flatcli.checks import get_check
    from flatcli.loader import load_model
    model = load_model(str(Path(__file__).parent / "data" / "exp_couplings_16x2.yaml"))
    res = get_check("derived")(model, CheckOptions())
    dims = res.evidence["derived_flag_dims"]
    assert all(a >= b for a, b in zip(dims, dims[1:])), dims
    assert res.verdict != "not_flat"


def test_parameter_weighted_quadric_flat_output_of_the_dc_motor():
    # Khalil §13.2: h = th·x2² + c·x3² (coefficients are parameters, degree 2); the ansatz rows of
    # fields that kill every basis function (∂u, g) must not count towards the rows it needs
    from pathlib import Path

    from flatcli.loader import load_model
    model = load_model(str(Path(__file__).parent.parent / "models" / "si_dc_motor_field_controlled.yaml"))
    res = check(model, CheckOptions())
    assert res.verdict == "flat" and res.flat_output == ["c*x3**2 + th*x2**2"]
    assert res.evidence["certificate"]["ok"]


def test_theorem_without_an_integrated_output_is_a_flat_verdict_without_output():
    # Theorem 9 holds for this chain; if z could not be integrated, the proof is still a verdict
    import flatcli.checks.derived as D
    x1, x2, u = sp.symbols("x1 x2 u")
    s = ExplicitSystem((x1, x2), (u,), (x2 + x1 ** 2, u))
    orig = D.find_first_integral
    try:
        D.find_first_integral = lambda *a: None
        o = CheckOptions()
        res = D.single_input_check(s, o.oracle(), o)
    finally:
        D.find_first_integral = orig
    assert res.verdict == "flat" and res.flat_output is None
    assert "Theorem 9 hold" in res.reason and "not integrated" in res.reason


def test_a_flag_longer_than_100_levels_is_followed_to_its_end():
    # A fixed bound of 100 steps once ended this flag at dim I^(100) = 5 and the
    # caller read it as "not controllable" (issue 18): the 105-state chain is flat.
    from flatcli.kernel.distributions import derived_flag, system_distribution, system_manifold
    n = 105
    xs = sp.symbols(f"c0:{n}", real=True)
    chain = ExplicitSystem(tuple(xs), (u,), tuple(xs[1:]) + (u,))
    M = system_manifold(chain)
    X0, V = system_distribution(chain, M)
    flag = derived_flag(M, X0, V, OPT.oracle())
    assert flag.dims() == list(range(n, -1, -1))
    assert all(flag.involutive)


# ---------------------------------------------------------------------------
# classes recognized after static feedback (DESIGN §2.6; issue 12 item 4)

y1, y2, y3, y4, y5, w1, w2, w3 = sp.symbols("y1 y2 y3 y4 y5 w1 w2 w3", real=True)


def test_chained_form_with_drift_in_the_input_span_is_flat_by_engel():
    # x' = G(x) (v + a(x)): the feedback v = w - a(x) makes it driftless
    a1, a2 = y3, sp.sin(y1)
    f = (w1 + a1, w2 + a2, y2 * (w1 + a1), y3 * (w1 + a1))
    r = multi((f), states=(y1, y2, y3, y4), inputs=(w1, w2))
    assert r.verdict == "flat" and "Theorem 3" in r.theorem
    assert r.evidence["driftless_after_feedback"] is True
    assert r.flat_output and r.evidence["certificate"]["ok"]


def test_two_input_driftless_flag_with_other_growth_is_not_flat_by_martin_rouchon():
    # Hilbert's system (ranks 2, 3, 5), here with a drift in the span of the input fields
    a1, a2 = y2 ** 2, y1
    f = (w1 + a1, w2 + a2, y2 * (w1 + a1), y2 ** 2 * (w1 + a1), y3 * (w1 + a1))
    r = multi(f, states=(y1, y2, y3, y4, y5), inputs=(w1, w2))
    assert r.verdict == "not_flat" and "Martin-Rouchon 1994" in r.theorem
    assert r.evidence["distribution_flag_ranks"] == [2, 3, 5]


def test_driftless_with_m_inputs_and_m_plus_2_states_is_flat():
    r = multi((w1, w2, w3, y2 * w1, y3 * w1), states=(y1, y2, y3, y4, y5), inputs=(w1, w2, w3))
    assert r.verdict == "flat" and "Martin-Rouchon 1995" in r.theorem


def test_a_system_affine_after_a_nonlinear_feedback_is_classified():
    # velocity sets {(u1^3, u2, y2 u1^3)} are affine planes: v1 = u1^3 makes the system affine
    r = multi((w1 ** 3, w2, y2 * w1 ** 3), states=(y1, y2, y3), inputs=(w1, w2))
    assert r.verdict == "flat" and "affine after the feedback" in r.evidence["affine_form"]
    assert r.evidence["certificate"]["ok"]


def test_a_genuine_drift_is_not_taken_for_a_driftless_class():
    # y4' = y3 w1 + y1: the drift (0, 0, 0, y1) is not in span{g1, g2}: no driftless theorem applies
    r = multi((w1, w2, y2 * w1, y3 * w1 + y1), states=(y1, y2, y3, y4), inputs=(w1, w2))
    assert "distribution_flag_ranks" not in r.evidence and "driftless_after_feedback" not in r.evidence
    assert "Martin-Rouchon" not in r.theorem and "Theorem 3" not in r.theorem


def test_flat_outputs_of_a_rewritten_chained_form_come_from_its_own_subexpressions():
    # chained form with 5 states, rewritten by a seeded change of coordinates (nested trigonometric
    # terms) and feedback: the Goursat outputs are found among the model's subexpressions,
    # certified, in seconds (the fields stay in the differential ring; the series certificate
    # evaluates sin of polynomial arguments exactly)
    import time
    from flatcli.rewrite import explicit_model, rewrite_model
    chain5 = explicit_model("chain5", (y1, y2, y3, y4, y5), (w1, w2),
                            (w1, w2, y2 * w1, y3 * w1, y4 * w1))
    model = rewrite_model(chain5, 3)
    assert any(a.has(sp.sin) for a in model.equations)
    start = time.monotonic()
    r = check(model, OPT)
    assert r.verdict == "flat" and r.flat_output and r.evidence["certificate"]["ok"]
    assert "Goursat" in r.theorem
    assert time.monotonic() - start < 60        # a guard against expression swell (1.5 s measured)


def test_subexpression_dictionary_reads_old_coordinates_off_the_equations():
    from flatcli.kernel.integrals import subexpression_dictionary
    f = (y2 * (y1 - sp.sin(y2 ** 2 / 3)) + 3, sp.cos(y1 - sp.sin(y2 ** 2 / 3)) * w1)
    basis = subexpression_dictionary([y1, y2], f)
    assert y1 - sp.sin(y2 ** 2 / 3) in basis and sp.sin(y2 ** 2 / 3) in basis
    assert all(not (b.free_symbols & {w1}) for b in basis)


def test_a_150_state_chain_is_flat_with_its_head():
    # issue 18's acceptance: the derived test decides a 150-state chain (flag by incremental
    # sparse echelons, certificate by the sparse Taylor mode) and certifies x0
    from flatcli.checks.derived import single_input_check
    n = 150
    xs = sp.symbols(f"c0:{n}", real=True)
    chain = ExplicitSystem(tuple(xs), (u,), tuple(xs[1:]) + (u,))
    res = single_input_check(chain, OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["c0"]
    assert res.evidence["certificate"]["ok"] and res.evidence["certificate"]["order"] == n


def test_a_rewritten_rolling_disk_gets_certified_outputs_from_a_prolongation():
    # a state rewrite of the rolling disk: prolonging u2 twice is static feedback linearizable, but its
    # linearizing outputs need the rewritten angle z1/2 of the equations; with cos, sin and log tan of the
    # equations' linear trig arguments in the dictionary the search integrates those of u2 x3 (it once said
    # "flat" without an output, and before that "no prolongation within the search bound is linearizable")
    from pathlib import Path
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    model = rewrite_model(load_model(str(Path(__file__).resolve().parents[1] / "models" / "mech_rolling_disk.yaml")),
                          1, True, False)
    r = check(model.substitute(model.default_point()), CheckOptions())
    assert r.verdict == "flat" and r.flat_output is not None and r.evidence["certificate"]["ok"]
    assert r.evidence["prolongation"] == {"u1": 0, "u2": 3}
    assert any("z1/2" in y for y in r.flat_output) and r.theorem.startswith("a Cartan prolongation")


def test_linear_trig_arguments_are_dictionary_phases():
    from flatcli.kernel.integrals import dictionary, linear_trig_arguments
    f = (sp.sin(3 * x3 / 2) * u1, sp.cos(x1 / 4 - 3 * x2 / 2 + 1) + sp.sin(x1) + sp.sin(x1 * x2))
    args = linear_trig_arguments(f, [x1, x2, x3])
    assert args == sorted([3 * x3 / 2, x1 / 4 - 3 * x2 / 2 + 1], key=sp.default_sort_key)   # not x1, not x1*x2
    basis = dictionary([x1, x2, x3], f, 1)
    assert sp.cos(3 * x3 / 2) in basis and sp.log((1 - sp.cos(3 * x3 / 2)) / sp.sin(3 * x3 / 2)) in basis
    assert sp.cos(x1 * x2) not in basis


def test_a_rewritten_kapitsa_pendulum_shows_its_static_linearizing_outputs():
    # the rewritten angle is 3*z3/2: its log tan is a basis function (it once said flat without an output)
    from pathlib import Path
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    model = rewrite_model(load_model(str(Path(__file__).resolve().parents[1] / "models" / "mi_kapitsa_averaged.yaml")),
                          0, True, False)
    r = check(model.substitute(model.default_point()), CheckOptions())
    assert r.verdict == "flat" and r.evidence["certificate"]["ok"]
    assert any("log((-cos(3*z3/2) + 1)/sin(3*z3/2))" in y for y in r.flat_output)


def test_the_whole_cauchy_characteristic_at_points():
    # Δ^(2) = span{g1, ∂2, ∂3, ∂4} of the chained form (g1 = ∂1 + x2∂3 + x3∂4 + x4∂5) written with generators
    # none of which is characteristic: C(Δ^(2)) = span{∂2, ∂3} is spanned by their combinations only; the
    # generator test finds none of it, the kernel at points all of it
    from flatcli.kernel.characteristics import Characteristic
    from flatcli.kernel.distributions import Manifold, cauchy_characteristics, vector_fields
    x5 = sp.Symbol("x5", real=True)
    X = Manifold((x1, x2, x3, x4, x5))
    W = vector_fields(X, [(1, 1, x2, x3, x4), (0, 1, 0, 1, 0), (0, 0, 1, 1, 0), (0, 0, 0, 1, 0)])   # g1 + ∂2, ...
    oracle = OPT.oracle()
    assert cauchy_characteristics(X, W, W, oracle) == []
    C = Characteristic(X, W)
    assert C.dim(oracle) == 2
    ints = C.first_integrals([x1, x2, x3, x4, x5, x1 * x4, x2 * x3], oracle)
    assert sorted(map(str, ints)) == ["x1", "x1*x4", "x4", "x5"]


def test_a_rewritten_car_with_two_trailers_shows_goursat_outputs():
    # seed 1's state map: C(Δ^(2)) is spanned by combinations of the flag's generators only, and its first
    # integrals (x, y and the last angle, rewritten) are read off the kernel at points (it once said flat
    # without an output: the generators' characteristic left a fourth integral that hid the quadric x(z))
    from pathlib import Path
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    model = rewrite_model(load_model(str(Path(__file__).resolve().parents[1] / "models" / "mi_car_2_trailers.yaml")),
                          1, True, False)
    r = check(model.substitute(model.default_point()), CheckOptions())
    assert r.verdict == "flat" and r.evidence["certificate"]["ok"]
    assert r.evidence["cauchy_characteristic_dim"] == 1 and len(r.flat_output) == 2


def test_a_feedback_rewritten_rolling_disk_is_linearized_after_velocity_inputs():
    # seed 0's feedback u2 = 2*eta1 - phi/2 + v2/2: prolonging v2 twice is not prolonging u2 twice (the offset
    # moves with u1); the inputs w = (eta1', eta2') read off the equations give back the original's, and
    # prolonging w2 twice is static feedback linearizable (it once ended inconclusive: issue 12's lost pair)
    from pathlib import Path
    from flatcli.checks.derived_velocity import PROLONGATION_AFTER_FEEDBACK
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    model = rewrite_model(load_model(str(Path(__file__).resolve().parents[1] / "models" / "mech_rolling_disk.yaml")),
                          0, False, True)
    r = check(model.substitute(model.default_point()), CheckOptions())
    assert r.verdict == "flat" and r.theorem == PROLONGATION_AFTER_FEEDBACK and r.evidence["certificate"]["ok"]
    assert r.evidence["velocity_inputs"] == {"w1": "eta1'", "w2": "eta2'"}
    assert r.evidence["prolongation"] == {"w1": 0, "w2": 2}
    assert r.flat_output == ["th", "-R*phi + x*cos(th) + y*sin(th)"]


def test_velocity_inputs_need_a_state_free_determinant_decided_by_values():
    """derived_velocity: w = f_I(x, u) is used only when det ∂f_I/∂u is free of the states, decided
    at random points (a double pendulum's mass matrix made sympy's simplifying det take minutes)."""
    from flatcli.checks.derived_velocity import velocity_input_systems
    from flatcli.kernel.generic import GenericOracle
    x1, x2, x3, u1, u2 = sp.symbols("x1 x2 x3 u1 u2")
    oracle = GenericOracle(seed=0)
    constant = ExplicitSystem((x1, x2, x3), (u1, u2), (u1 + sp.sin(x3) * u2, u2 * 2 + x1, x1 * u1))
    found = list(velocity_input_systems(constant, oracle))
    assert found and sp.simplify(found[0][2] - 2) == 0            # det [[1, sin x3], [0, 2]] = 2
    moving = ExplicitSystem((x1, x2), (u1, u2), (u1 + x2 * u2, (1 + x1 ** 2) * u2))
    assert list(velocity_input_systems(moving, oracle)) == []     # det = 1 + x1**2 depends on x1


def test_velocity_inputs_that_are_the_inputs_already_are_not_tried_again():
    """derived_velocity: states whose equations are c_j u_j (constant c_j) give w_j = c_j u_j, whose
    prolongations are those the search tried on the system itself: no velocity-input form for them."""
    from flatcli.checks.derived_velocity import velocity_input_systems
    from flatcli.kernel.generic import GenericOracle
    x1, x2, x3, u1, u2 = sp.symbols("x1 x2 x3 u1 u2")
    oracle = GenericOracle(seed=0)
    scaled = ExplicitSystem((x1, x2, x3), (u1, u2), (u1, 3 * u2, x1 * u1 + u2))
    assert [s for _, s, _ in velocity_input_systems(scaled, oracle)] == [[x1, x3]]   # (x2, x3): det -3*x1
    swapped = ExplicitSystem((x1, x2, x3), (u1, u2), (u2, u1, x1 * u1))     # not in the inputs' order: tried
    assert [s for _, s, _ in velocity_input_systems(swapped, oracle)][0] == [x1, x2]
