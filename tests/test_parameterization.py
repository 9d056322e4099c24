"""x = φ(y, ...), u = ψ(y, ...) of certified flat outputs (issue 3 item 3), checked by substitution."""
import dataclasses
import json
import pathlib
import time

import sympy as sp

from flatcli.checks import parameterization as P
from flatcli.checks import param_chain as C
from flatcli.checks import param_solvers as S
from flatcli.checks import param_pairs as PP
from flatcli.kernel import dag_walk as W
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem, model_to_explicit
from flatcli.loader import load_model
from flatcli.model import jet_symbol
from flatcli.result import CheckResult
from flatcli.rewrite import rewrite_model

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
    assert C.check_substituted(CAR, [x, y], [Y1, Y2], right, 2, oracle)["ok"]
    wrong = dict(right)
    wrong[w] = d(Y2, 2)
    assert not C.check_substituted(CAR, [x, y], [Y1, Y2], wrong, 2, oracle)["ok"]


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
    assert P.with_parameterization(model, res, CheckOptions()) is res
    res = CheckResult("derived", "flat", flat_output=["x1"])      # strings only: read back with the parser
    out = P.with_parameterization(model, res, CheckOptions())
    assert out.evidence["parameterization"]["found"] is True
    assert "parameterization" not in res.evidence          # a new result: the check's own is unchanged


def test_fed_the_checks_sympy_objects():
    """Issue 14 item 4: the parameterization uses the output and system the check hands over (the
    strings are not read back), and the result leaving the job carries no sympy objects."""
    from flatcli.checks import run_check
    from flatcli.kernel.jets import model_to_explicit
    from flatcli.loader import load_model
    import os
    model = load_model(os.path.join(os.path.dirname(__file__), "data", "chain3.yaml"))
    system = model_to_explicit(model, CheckOptions().oracle())
    x1 = model.states[0]
    # the strings say something unreadable: only the handed-over objects can be used
    res = CheckResult.certified_flat("derived", "", "", [x1], system, {}, {})
    res = dataclasses.replace(res, flat_output=["not an expression ("])
    out = P.with_parameterization(model, res, CheckOptions())
    assert out.evidence["parameterization"]["found"] is True
    for test in ("derived", "smith"):
        done = run_check(test, model, CheckOptions())
        assert done.verdict == "flat" and done.evidence["parameterization"]["found"] is True
        assert done.flat_output_exprs is None and done.system is None


def _trailers(n):
    """Kinematic car with n trailers (Rouchon, Fliess, Levine, Martin 1993), unit hitch lengths."""
    th = sp.symbols(f"th0:{n + 1}")
    X, Yp, v, w = sp.symbols("X Yp v w")
    speeds = [v]
    for i in range(n):
        speeds.append(speeds[-1] * sp.cos(th[i] - th[i + 1]))
    f = [speeds[-1] * sp.cos(th[n]), speeds[-1] * sp.sin(th[n]), w]
    f += [speeds[i] * sp.sin(th[i] - th[i + 1]) for i in range(n)]
    return ExplicitSystem((X, Yp) + th, (v, w), tuple(f)), [X, Yp]


def test_car_with_one_trailer_in_flag_order():
    s, out = _trailers(1)
    p = P.parameterize(s, out, 3, O)
    assert p["found"] and "where" not in p
    assert p["x"]["th1"] == "atan2(Y2', Y1')"             # the last trailer heads along its velocity
    assert p["x"]["th0"].endswith(" + atan2(Y2', Y1')")      # the one before it: plus an angle of its curvature


def test_car_with_two_trailers_reports_the_chain_of_derivatives():
    s, out = _trailers(2)
    p = P.parameterize(s, out, 4, O)
    assert p["found"] and p["where"][0][0] == "W1"
    assert p["u"]["w"].startswith("W") and "60 digits" in p["check"]


def test_shifted_angle_through_its_tangent():
    a, b, c, t = sp.symbols("a b c t")
    sol = S.solve_through_tangent(a * sp.sin(t - c) - b * sp.cos(t - c), t)
    assert sp.simplify(sol - (sp.atan(b / a) + c)) == 0


def test_a_wrong_chain_fails_its_check():
    s, out = _trailers(1)
    solved = P.solve_parameterization(s, out, 3, O)
    assert solved["found"]
    Ys = solved["flat_symbols"]
    flag = C.FlagJets(Ys)
    wrong = dict(solved["phi"])
    th0 = [x for x in s.states if x.name == "th0"][0]
    wrong[th0] = wrong[th0] + sp.Rational(1, 1000)
    assert not C.check_chain(s, out, Ys, wrong, flag, GenericOracle(points=3))["ok"]
    assert C.check_chain(s, out, Ys, solved["phi"], flag, GenericOracle(points=3))["ok"]


def test_angle_known_only_through_its_sine_in_flag_order():
    # Rouchon 1992 §2.3: a controllable driftless 4x2 system; x3 enters only through sin(x3)
    x1, x2, x3, x4, u1, u2 = sp.symbols("x1 x2 x3 x4 u1 u2")
    s = ExplicitSystem((x1, x2, x3, x4), (u1, u2), (u1, u2, (x2 + x4 ** 2) * u1 + x1 * u2, sp.sin(x3) * u1))
    p = P.parameterize(s, [x1, x1 * x2 - x3], 3, O)
    assert p["found"] and "asin(" in p["x"]["x3"]
    assert any(b.startswith("x3: asin") for b in p["branches"])


def test_crane_load_direction_through_the_reduced_tangent():
    # the 2D overhead crane (Levine 2009): the load's acceleration gives the rope angle
    x, xd, R, Rd, th, thd, u1, u2, g = sp.symbols("x xd R Rd th thd u1 u2 g")
    s = ExplicitSystem((x, xd, R, Rd, th, thd), (u1, u2),
                       (xd, u1, Rd, u2, thd, (-2 * Rd * thd - g * sp.sin(th) - u1 * sp.cos(th)) / R))
    p = P.parameterize(s, [R * sp.sin(th) + x, -R * sp.cos(th)], 4, O)
    assert p["found"] and p["x"]["th"] == "-atan(Y1''/(Y2'' + g))"


def test_angle_from_a_factor_linear_in_its_cosine_and_sine():
    # (b sin t + a cos t)(sin t + 2)/cos t = 0 on the circle: (cos t, sin t) ∝ (b, -a)
    a, b, t = sp.symbols("a b t")
    eq = (b * sp.sin(t) + a * sp.cos(t)) * (sp.sin(t) + 2) / sp.cos(t)
    root = S.solve_through_trig_factors(eq, t, O)
    assert root == sp.atan2(-a, b)
    assert S.solve_through_trig_factors(sp.sin(t) ** 2 + sp.cos(t) ** 2 - 2, t, O) is None


def test_vanishing_on_the_circle_is_decided_exactly():
    # at (S, C) = (-b, a)/sqrt(a^2 + b^2): a S + b C = 0, while S - 3 C and S^2 + C^2 = 1 do not vanish
    a, b, Sd, Cd = sp.symbols("a b S C")
    assert S.on_circle_zero(a * Sd + b * Cd, Sd, Cd, a, b, O)
    assert S.on_circle_zero((a * Sd + b * Cd) * (Sd - 3), Sd, Cd, a, b, O)
    assert not S.on_circle_zero(Sd - 3 * Cd, Sd, Cd, a, b, O)
    assert not S.on_circle_zero(Sd ** 2 + Cd ** 2, Sd, Cd, a, b, O)


def _satellite():
    w1, w2, w3, ph, th, ps, u1, u2 = sp.symbols("w1 w2 w3 ph th ps u1 u2")
    s = ExplicitSystem((w1, w2, w3, ph, th, ps), (u1, u2),
                       (u1, u2, w1 * w2, w1 * sp.cos(th) + w3 * sp.sin(th),
                        w2 + (w1 * sp.sin(th) - w3 * sp.cos(th)) * sp.sin(ph) / sp.cos(ph),
                        -(w1 * sp.sin(th) - w3 * sp.cos(th)) / sp.cos(ph)))
    return s, [ph, ps]


def test_satellite_euler_angle_from_the_rotated_accelerations_in_a_compact_chain():
    # Byrnes-Isidori satellite, a = 1 (Rouchon 1992 §2.1): (ph, ps) flat; th from a factor in (cos th, sin th),
    # kept as a name in `where` (sin th, cos th stay sin W, cos W): 869 KB of text before, a few KB now
    s, out = _satellite()
    p = P.parameterize(s, out, 4, O)
    assert p["found"] and "60 digits" in p["check"]
    assert any("a*sin(th) + b*cos(th)" in b for b in p["branches"])
    where = dict(p["where"])
    assert where[p["x"]["th"]].startswith("atan2(")
    assert len(json.dumps(p)) < 10_000 and max(len(e) for e in where.values()) < 2_000
    assert "sqrt" not in json.dumps(p)            # no sin(atan2(n, d)) = n/sqrt(n**2 + d**2) anywhere


def test_a_placeholder_angle_is_differentiated_by_the_chain_rule():
    Y = sp.Symbol("Y1")
    d = lambda k: jet_symbol(Y, k)  # noqa: E731
    flag = C.FlagJets([Y])
    n = d(1) ** 2 + sp.sin(Y)
    angle = flag.hold(sp.atan2(n, d(2)), "a")
    assert angle.is_Symbol and flag.values[angle].args[1] == d(2)
    held_n = flag.values[angle].args[0]
    assert held_n in flag.values                      # the argument is a name of its own
    assert flag.d(sp.sin(angle)) == sp.cos(angle) * flag.dots[angle]      # d/dt sin P = cos P * P_dot
    dot = flag.values[flag.dots[angle]]
    assert sp.count_ops(dot) < 15                     # (D N' - N D')/(N**2 + D**2) in names
    full, = flag.expand_within([flag.dots[angle]], 1000)
    t = sp.Symbol("t")
    f = sp.Function("f")(t)
    jets = {d(k): f.diff(t, k) for k in range(4)} | {Y: f}
    expected = sp.diff(sp.atan2(n, d(2)).xreplace(jets), t)
    assert sp.simplify(full.xreplace(jets) - expected) == 0


def test_circle_reduction_collapses_sine_squared():
    a, b = sp.symbols("a b")
    assert S.circle_reduced(sp.sin(a) ** 2 / sp.cos(a) + sp.cos(a)) == 1 / sp.cos(a)
    e = b * sp.sin(a) + sp.cos(a)
    assert S.circle_reduced(e) == e                  # nothing smaller: kept as it is


def test_pendulum_angle_through_the_form_on_the_circle():
    # Levine 2011 §5.3, the pendulum driven at its end (implicit model, explicit form with inputs x'', z''):
    # the Huygens centre (x + a sin th, z + a cos th) gives tan th = y1'' / (y2'' + 1)
    x, x1, z, z1, t, t1, x2, z2, a = sp.symbols("x x' z z' theta theta' x'' z'' a")
    s = ExplicitSystem((x, x1, z, z1, t, t1), (x2, z2),
                       (x1, x2, z1, z2, t1, (-x2 * sp.cos(t) + (z2 + 1) * sp.sin(t)) / a))
    p = P.parameterize(s, [a * sp.sin(t) + x, a * sp.cos(t) + z], 4, O)
    # solved as its representative (a cos th + z, a sin th + x) (checks/param_affine.py), whose
    # factor gives the other branch, atan2(-Y1'', -Y2'' - 1) + pi; checked on the output itself
    assert p["found"] and p["x"]["theta"] == "atan2(Y1'', Y2'' + 1)"
    q = P.parameterize(s, [a * sp.cos(t) + z, a * sp.sin(t) + x], 4, O)
    assert q["x"]["theta"] == "atan2(Y2'', Y1'' + 1)"       # the same, Y1 and Y2 exchanged


def test_the_form_on_the_circle_drops_a_part_that_vanishes_there():
    a, b, Sd, Cd = sp.symbols("a b S C")
    p = Cd * b * (Cd ** 2 + Sd ** 2 - 1) + a * Sd ** 2 * (Cd ** 2 - 1)       # = -a S^4 on the circle
    assert sp.expand(S.on_circle_form(p, Sd, Cd, O) + a * Sd ** 4) == 0
    q = Sd + 1                                                            # both parities: unchanged
    assert S.on_circle_form(q, Sd, Cd, O) == q


def test_shifted_angles_in_the_factor_route():
    # sin(t - c), cos(t - c) by the addition formulas: a sin(t - c) - b cos(t - c) = 0 gives t = c + atan(b/a)
    a, b, c, t = sp.symbols("a b c t")
    eq = (a * sp.sin(t - c) - b * sp.cos(t - c)) / sp.cos(t)
    root = S.solve_through_trig_factors(eq, t, O)
    assert root is not None and root.has(sp.atan2)
    assert O.is_zero(eq.xreplace({t: root}))
    assert S.shifted_trig_rules(sp.sin(2 * t), t, *sp.symbols("S C")) is None


def test_constants_of_the_flat_output_may_stay_in_the_parameterization():
    # lam is a constant of the output (a point on a trailer's axis), not of the system: allowed in phi
    lam, x1, x2, u1, u2 = sp.symbols("lam x1 x2 u1 u2")
    s = ExplicitSystem((x1, x2), (u1, u2), (u1, u2 * sp.cos(x1)))
    p = P.parameterize(s, [x1 + lam * x2, x2], 1, O)
    assert p["found"] and p["x"]["x1"] == "Y1 - Y2*lam"


def test_an_incommensurate_angle_is_named_as_the_obstruction():
    a, k, t = sp.symbols("a k t")
    why = S.trig_obstruction(sp.sin(t) + a * sp.cos(k * t + 1), t)
    assert "transcendental in t" in why and "{k}" in why
    assert "multiple angles" in S.trig_obstruction(sp.sin(2 * t) + a, t)
    assert S.trig_obstruction(sp.sin(t - a) + a, t) is None


def test_a_radicand_negative_at_every_exact_point_is_checked_with_complex_roots():
    # the averaged ball and beam (Rouchon 1992): u2 = sqrt(2 (r'' + B g sin th - B r th'^2) / (B r)), a radicand
    # the exact points miss; the identities are checked with the principal complex roots
    r, rd, th, z, u2, u1, w2, B, g = sp.symbols("r rd th z u2 u1 w2 B g", positive=True)
    s = ExplicitSystem((r, rd, th, z, u2), (u1, w2),
                       (rd, -B * g * sp.sin(th) + B * r * (z ** 2 + u2 ** 2 / 2), z, u1, w2))
    p = P.parameterize(s, [r, th], 4, O)
    assert p["found"]            # since dd5f7c0 the oracle's own numeric check finds these points regular
    Y1, Y2 = sp.symbols("Y1 Y2")
    d = lambda k: jet_symbol(Y1, k)  # noqa: E731
    phi = {r: Y1, rd: d(1), th: Y2, z: jet_symbol(Y2, 1), u1: jet_symbol(Y2, 2)}
    root = sp.sqrt(2 * (d(2) + B * g * sp.sin(Y2) - B * Y1 * jet_symbol(Y2, 1) ** 2) / (B * Y1))
    right = {**phi, u2: root, w2: C.flat_derivative(root, [Y1, Y2])}
    wrong = {**right, w2: right[w2] + 1}
    flag = C.FlagJets([Y1, Y2])
    assert C.check_chain(s, [r, th], [Y1, Y2], right, flag, O, complex_values=True)["ok"]
    assert not C.check_chain(s, [r, th], [Y1, Y2], wrong, flag, O, complex_values=True)["ok"]


def test_dependence_through_a_nonlinear_trigonometric_argument_without_the_oracles_numeric_fallback():
    # rewritten models: sin of a nonlinear argument has no exact value mod p; decided by one shared
    # numeric evaluation of each subexpression instead of sympy's evalf on the tree
    a, b = sp.symbols("a b")
    oracle = GenericOracle(points=3)
    work = P._Work(100)
    arg = b * sp.sin(a / 2) ** 3 / sp.cos(a / 2) + a
    hidden = sp.sin(arg) ** 2 + sp.cos(arg) ** 2 + a      # 1 + a on the circle
    assert not P._depends(hidden, b, oracle, work)
    assert P._depends(sp.sin(arg) + a, b, oracle, work)
    assert oracle.numeric_fallbacks == 0 and work.spent == 22
    assert C.depends_numerically(sp.atan2(a, b) + sp.sqrt(a), b, oracle)
    assert not C.depends_numerically(sp.sin(arg) ** 2 + sp.cos(arg) ** 2 + sp.atan2(a, 1), b, oracle)


def test_a_rewritten_crane_is_given_up_by_name_within_seconds():
    # flatcli.rewrite (seed 0) of the 2D crane: its derived flat output holds sin of half angles; the
    # equations reached hold trigonometric functions of nonlinear arguments (no exact value mod p):
    # before, numeric evalf on 1000-node trees ran past the job's deadline
    model = rewrite_model(load_model(str(pathlib.Path(__file__).parent.parent / "models" / "mi_crane_2d.yaml")), 0)
    model = model.substitute(dict(model.default_point()))
    oracle = GenericOracle()
    system = model_to_explicit(model, oracle)
    outputs = P.parse_outputs(model, ["-2*z1*cos(z5/2) - z5*cos(z5/2)/6 + sin(z5/2)**2",
                                      "2*z1*sin(z5/2) + z5*sin(z5/2)/6 + z5 - z6 + sin(z5/2)*cos(z5/2)"])
    start = time.process_time()
    p = P.parameterize(system, outputs, 4, oracle)
    assert time.process_time() - start < 30
    assert not p["found"] and "could not solve" in p["reason"]


def test_multiple_angles_are_written_in_the_angle():
    t, a = sp.symbols("t a")
    assert PP.expand_multiple_angles(sp.sin(2 * t) + a) == 2 * sp.sin(t) * sp.cos(t) + a
    assert PP.expand_multiple_angles(sp.cos(2 * t)) == 2 * sp.cos(t) ** 2 - 1
    e = sp.sin(t / 2) + sp.cos(t + a)
    assert PP.expand_multiple_angles(e) is e                  # half angles and shifts: unchanged


def test_linear_form_on_the_circle_through_the_half_angle_tangent():
    # cos a (k cos a + l) / cos a and sin a (k sin a + l cos a) / sin a written with sin^2 = 1 - cos^2
    a, k, l = sp.symbols("a k l")
    assert PP.linear_on_circle(sp.cos(a) * (k * sp.cos(a) + l) / sp.cos(a), a, O) == (0, k, l)
    p, q, r = PP.linear_on_circle((k * (1 - sp.cos(a) ** 2) + l * sp.sin(a) * sp.cos(a)) / sp.sin(a), a, O)
    assert (p, q, r) == (k, l, 0)
    assert PP.linear_on_circle(sp.sin(a) ** 2 - k, a, O) is None      # quadratic on the circle


def test_an_angle_from_two_equations_by_cramers_rule():
    # sin a = x, cos a = y: a = atan2(x, y) and x^2 + y^2 = 1 left for the other unknowns
    a, x, y = sp.symbols("a x y")
    forms = [PP.linear_on_circle(e, a, O) for e in (sp.sin(a) - x, 2 * sp.cos(a) - 2 * y)]
    kind, angle, left = PP.solve_angle_pair(*forms, O)
    assert kind == "angle" and angle == sp.atan2(x, y) and sp.expand(left - (x ** 2 + y ** 2 - 1)) == 0
    # homogeneous (the crane): sin b sin a + k1 cos a = 0 = cos b sin a + k2 cos a: the determinant is the
    # equation left for b, a from the combination sin b E1 + cos b E2 with a positive coefficient of sin a
    bb, k1, k2 = sp.symbols("bb k1 k2")
    forms = [PP.linear_on_circle(e, a, O) for e in (sp.sin(bb) * sp.sin(a) + k1 * sp.cos(a),
                                                    sp.cos(bb) * sp.sin(a) + k2 * sp.cos(a))]
    kind, angle, det = PP.solve_angle_pair(*forms, O)
    assert kind == "condition" and sp.expand(det + k1 * sp.cos(bb) - k2 * sp.sin(bb)) == 0
    assert angle == -sp.atan(k1 * sp.sin(bb) + k2 * sp.cos(bb))
    # b sin a + c cos a = 0 twice (scaled) is one equation, no pair
    b, c = sp.symbols("b c")
    same = [PP.linear_on_circle(k * (b * sp.sin(a) + c * sp.cos(a)), a, O) for k in (1, 3)]
    assert PP.solve_angle_pair(*same, O) is None


def _crane_3d():
    x, xd, y, yd, R, Rd, th, thd, ph, phd, u1, u2, u3, g = sp.symbols("x xd y yd R Rd th thd ph phd u1 u2 u3 g")
    s, c = sp.sin, sp.cos
    f = (xd, u1, yd, u2, Rd, u3, thd,
         phd ** 2 * s(th) * c(th) - (2 * Rd * thd + g * s(th) + c(th) * (u1 * c(ph) + u2 * s(ph))) / R, phd,
         (u1 * s(ph) - u2 * c(ph) - 2 * Rd * phd * s(th) - 2 * R * thd * phd * c(th)) / (R * s(th)))
    system = ExplicitSystem((x, xd, y, yd, R, Rd, th, thd, ph, phd), (u1, u2, u3), f)
    return system, [R * c(th), R * s(ph) * s(th) + y, R * s(th) * c(ph) + x]


def test_three_dimensional_crane_rope_angles_from_two_equations_at_once():
    # Levine 2009, the 3D crane: the rope is parallel to the load's acceleration minus gravity. After the
    # inputs are eliminated, two equations hold both angles, each homogeneous in (cos th, sin th): their
    # determinant gives ph = atan2(Y2'', Y3''), their combination th = -atan(rho/(g - Y1'')) (rope length > 0)
    system, out = _crane_3d()
    start = time.process_time()
    p = P.parameterize(system, out, 4, O)
    assert time.process_time() - start < 30
    assert p["found"] and "60 digits" in p["check"]
    assert p["x"]["ph"] == "atan2(Y2'', Y3'')" and p["x"]["th"] == "-atan(W1)"
    where = dict(p["where"])
    assert where["W1"].endswith("/(-Y1'' + g)") and p["x"]["R"] == "Y1*sqrt(W1**2 + 1)"
    assert any("two equations homogeneous in (cos th, sin th)" in b for b in p["branches"])
    assert len(json.dumps(p)) < 6_000
    # u1 = x'' from the trolley's own integrator, not by elimination from Y1'' = ... (which divided by
    # sin th cos ph cos th: a spurious 1/(W1*Y3'') that its numerator cancels)
    for u in ("u1", "u2", "u3"):
        text = p["u"][u]
        for k in ("''''", "'''", "''", "'"):
            text = text.replace(k, "_" + str(len(k)))
        denominator = sp.denom(sp.together(sp.sympify(text)))      # only (W1**2 + 1)^k, (Y2''^2 + Y3''^2)^k
        assert all(f.as_base_exp()[0].is_Add for f in sp.Mul.make_args(denominator) if not f.is_number), (u, denominator)


def test_crane_trolley_acceleration_is_regular_at_rest():
    # mi_crane_2d: u1 was eliminated from Y1'' = ... with u2 and divided by sin^2 th (0 at rest, Y2'' = 0);
    # solved again from xd' = u1 and compacted it is the derivative of the trolley velocity over (g - Y1'')^3
    model = load_model(str(pathlib.Path(__file__).parent.parent / "models" / "mi_crane_2d.yaml"))
    oracle = GenericOracle()
    system = model_to_explicit(model, oracle)
    p = P.parameterize(system, P.parse_outputs(model, ["R*cos(th)", "R*sin(th) + x"]), 4, oracle)
    assert p["found"] and p["u"]["u1"].endswith("/(Y1'' - g)**3") and "sqrt" not in p["u"]["u1"]


def test_lagrangian_crane_with_double_angles_in_its_explicit_form():
    # mech_crane_2d's explicit form from its Lagrangian, written with sin(2*th), cos(2*th) (trigsimp; the
    # mechanics reader keeps sin th cos th since 2026-12-18); written in sin th, cos th before solving,
    # the rope angle follows from a factor of its equation (atan2 of the load's acceleration)
    model = load_model(str(pathlib.Path(__file__).parent.parent / "models" / "mech_crane_2d.yaml"))
    oracle = GenericOracle()
    system = model_to_explicit(model, oracle)
    system = dataclasses.replace(system, f=tuple(sp.trigsimp(e) for e in system.f))
    assert any(e.has(sp.sin(2 * sp.Symbol("th"))) or "sin(2*th)" in str(e) for e in system.f)
    start = time.process_time()
    p = P.parameterize(system, P.parse_outputs(model, ["R*cos(th)", "R*sin(th) + x"]), 4, oracle)
    assert time.process_time() - start < 30
    assert p["found"] and p["x"]["th"] == "atan2(-Y2'', -Y1'' + g)"
    assert p["x"]["x"] == "Y1*Y2''/(-Y1'' + g) + Y2"          # the trolley: the load minus the rope


def test_dag_walks_are_sympy_walks_on_shared_subexpressions():
    """dag_free_symbols and dag_xreplace (each subexpression object once) give sympy's
    free_symbols and xreplace; back_substitute of a chain that nests each solution twice in the
    next (a tree of 2^40 nodes, a DAG of 40) ends at once with the same fixpoint."""
    x, y, z = sp.symbols("x y z")
    e = sp.atan2(x * y, z - 1) + sp.sqrt(x + sp.sin(y * z)) * sp.Integral(x * z, (z, 0, 1))
    assert W.dag_free_symbols(e) == e.free_symbols
    rule = {x: y - 1, y: sp.cos(x)}
    assert W.dag_xreplace(e, rule, {}) == e.xreplace(rule)
    us = sp.symbols("u0:41")
    solved = {us[k]: us[k + 1] * sp.sin(us[k + 1]) + us[k + 1] for k in range(40)}
    start = time.process_time()
    final = C.back_substitute(solved)
    assert time.process_time() - start < 10
    assert W.dag_free_symbols(final[us[0]]) == {us[40]}
    assert S.tree_size(final[us[0]], 10 ** 4) > 10 ** 4


def test_rewritten_ball_and_beam_gives_up_by_a_named_size_bound():
    """issue 12 item 6: the ball and beam rewritten with seed 1 (smith: flat, output certified).
    Its flag order eliminates the inputs into each other: back-substituted, the solutions are DAGs of
    ~900 nodes and trees of millions, which nothing can write out; the parameterization names
    ABSTRACT_MAX_OPS within seconds (57 CPU s, cut by the job's time limit, before)."""
    path = pathlib.Path(__file__).parent.parent / "models" / "mi_ball_and_beam_averaged.yaml"
    model = rewrite_model(load_model(str(path)), 1)
    from flatcli.checks import run_check
    start = time.process_time()
    result = run_check("smith", model, CheckOptions())
    assert result.verdict == "flat"
    found = result.evidence["parameterization"]
    assert not found["found"] and "ABSTRACT_MAX_OPS = 20000 tree nodes" in found["reason"]
    assert time.process_time() - start < 30
