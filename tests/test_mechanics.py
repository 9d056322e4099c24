"""Mechanical models from their Lagrangian (``mechanics:`` block, flatcli/mechanics.py)."""
import json
from pathlib import Path

import jsonschema
import pytest
import sympy
import yaml
from click.testing import CliRunner

from flatcli.checks.combined import certify_expected
from flatcli.checks.derived import check as derived_check
from flatcli.checks.options import CheckOptions
from flatcli.checks.ruled import check as ruled_check
from flatcli.cli import main
from flatcli.kernel.generic import GenericOracle
from flatcli.loader import MODEL_SCHEMA_PATH, load_model
from flatcli.model import jet_symbol

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
DATA = ROOT / "tests" / "data"
ORACLE = GenericOracle(seed=3, points=3)


def _symbols(model):
    return {s.name: s for e in model.equations + model.implicit for s in e.free_symbols} | \
        {s.name: s for s in model.states + model.variables + model.inputs} | \
        {p.name: p.symbol for p in model.parameters}


def _vanish(exprs):
    assert ORACLE.all_zero([sympy.sympify(e) for e in exprs])


# -- the derived equations equal the hand-derived ones -----------------------------------

def _same_equations(mech, hand):
    """The mechanics model's equations equal the hand-written model's (states matched in order)."""
    s = _symbols(mech)
    rename = {h: s[m.name] for h, m in zip(hand.states, mech.states)}
    rename.update({p.symbol: s[p.name] for p in hand.parameters})
    rename.update({u: s[u.name] for u in hand.inputs})
    _vanish([a - b.xreplace(rename) for a, b in zip(mech.equations, hand.equations)])


def test_pvtol_equations_are_those_of_mi_pvtol():
    mech, hand = load_model(str(MODELS / "mech_pvtol.yaml")), load_model(str(MODELS / "mi_pvtol.yaml"))
    assert [s.name for s in mech.states] == ["x", "x_dot", "z", "z_dot", "th", "th_dot"]
    _same_equations(mech, hand)


def test_cart_pole_equations_are_those_of_si_cart_pole():
    mech, hand = load_model(str(MODELS / "mech_cart_pole.yaml")), load_model(str(MODELS / "si_cart_pole.yaml"))
    _same_equations(mech, hand)


def test_crane_equations_satisfy_the_hand_derived_euler_lagrange_equations():
    m = load_model(str(MODELS / "mech_crane_2d.yaml"))
    s = _symbols(m)
    x, R, th, xd, Rd, thd = (s[n] for n in ("x", "R", "th", "x_dot", "R_dot", "th_dot"))
    M, J, mass, g, u1, u2 = (s[n] for n in ("M", "J", "m", "g", "u1", "u2"))
    rhs = dict(zip(m.states, m.equations))
    assert rhs[x] == xd and rhs[R] == Rd and rhs[th] == thd
    xdd, Rdd, thdd = rhs[xd], rhs[Rd], rhs[thd]
    c, sn = sympy.cos(th), sympy.sin(th)
    # by hand from T = M x'^2/2 + J R'^2/2 + m |load velocity|^2/2, V = -m g R cos(th)
    eq_x = (M + mass) * xdd + mass * sn * Rdd + mass * R * c * thdd + 2 * mass * Rd * thd * c \
        - mass * R * thd ** 2 * sn - u1
    eq_R = (J + mass) * Rdd + mass * sn * xdd - mass * R * thd ** 2 - mass * g * c - u2
    eq_th = R * thdd + 2 * Rd * thd + g * sn + xdd * c          # the th equation of mi_crane_2d
    _vanish([eq_x, eq_R, eq_th])


def test_double_pendulum_equations_and_the_terms_missing_from_the_printed_ones():
    m = load_model(str(MODELS / "mech_double_inverted_pendulum.yaml"))
    assert m.kind == "implicit"
    assert [v.name for v in m.variables] == ["al1", "al2", "x", "y", "u", "v"]
    s = _symbols(m)
    a1, a2, x, y = (s[n] for n in ("al1", "al2", "x", "y"))
    d1, d2, dx, dy = (jet_symbol(q, 1) for q in (a1, a2, x, y))
    e1, e2, ex, ey = (jet_symbol(q, 2) for q in (a1, a2, x, y))
    I, I1, I2, n1, n2, mass, g = (s[n] for n in ("I", "I1", "I2", "n1", "n2", "m", "g"))
    u, v = s["u"], s["v"]
    c12, s12 = sympy.cos(a1 - a2), sympy.sin(a1 - a2)
    # by hand: d/dt of the momenta of Rouchon 1992 (21) minus dL/dq, with
    # dL/dal1 = -I al1' al2' sin(al1 - al2) + (21)'s right-hand side of p1' (and +I... for al2)
    dp1 = I1 * e1 + I * e2 * c12 - I * d2 * (d1 - d2) * s12 + n1 * ex * sympy.cos(a1) \
        - n1 * dx * d1 * sympy.sin(a1) - n1 * ey * sympy.sin(a1) - n1 * dy * d1 * sympy.cos(a1)
    dp2 = I * e1 * c12 - I * d1 * (d1 - d2) * s12 + I2 * e2 + n2 * ex * sympy.cos(a2) \
        - n2 * dx * d2 * sympy.sin(a2) - n2 * ey * sympy.sin(a2) - n2 * dy * d2 * sympy.cos(a2)
    printed1 = n1 * g * sympy.sin(a1) - n1 * d1 * dx * sympy.sin(a1) - n1 * d1 * dy * sympy.cos(a1)
    printed2 = n2 * g * sympy.sin(a2) - n2 * d2 * dx * sympy.sin(a2) - n2 * d2 * dy * sympy.cos(a2)
    hand = [dp1 - (printed1 - I * d1 * d2 * s12), dp2 - (printed2 + I * d1 * d2 * s12),
            mass * ex + n1 * (e1 * sympy.cos(a1) - d1 ** 2 * sympy.sin(a1))
            + n2 * (e2 * sympy.cos(a2) - d2 ** 2 * sympy.sin(a2)) - u,
            mass * ey - n1 * (e1 * sympy.sin(a1) + d1 ** 2 * sympy.cos(a1))
            - n2 * (e2 * sympy.sin(a2) + d2 ** 2 * sympy.cos(a2)) + mass * g - v]
    _vanish([a - b for a, b in zip(m.implicit, hand)])
    # without the I al1' al2' sin(al1 - al2) terms (the printed (22)) they would not vanish
    assert not ORACLE.is_zero(m.implicit[0] - (dp1 - printed1))


def test_reduced_to_momenta_differs_from_the_printed_22_by_the_missing_terms():
    m = load_model(str(DATA / "mech_double_inverted_pendulum_momenta.yaml"))
    printed = load_model(str(MODELS / "r92_double_inverted_pendulum_sweep.yaml"))
    assert m.kind == "implicit"
    assert [v.name for v in m.variables] == ["al1", "al2", "x", "y", "p_al1", "p_al2"]
    s = _symbols(m)
    rename = {}
    for old, new in zip(printed.variables, m.variables):
        for k in range(2):
            rename[jet_symbol(old, k)] = jet_symbol(new, k)
    rename.update({p.symbol: s[p.name] for p in printed.parameters})
    theirs = [e.xreplace(rename) for e in printed.implicit]
    a1, a2 = s["al1"], s["al2"]
    term = s["I"] * jet_symbol(a1, 1) * jet_symbol(a2, 1) * sympy.sin(a1 - a2)
    # Rouchon's F = 0 has p - (...) and p' - (...); ours is p - dL/dq', p' - dL/dq
    _vanish([m.implicit[0] - theirs[0], m.implicit[1] - theirs[1],
             m.implicit[2] - (theirs[2] + term), m.implicit[3] - (theirs[3] - term)])
    assert not ORACLE.is_zero(m.implicit[2] - theirs[2])


def test_ruled_test_decides_on_the_momenta_form_only():
    reduced = load_model(str(DATA / "mech_double_inverted_pendulum_momenta.yaml"))
    second = load_model(str(MODELS / "mech_double_inverted_pendulum.yaml"))
    r = ruled_check(reduced.substitute(reduced.default_point()), CheckOptions())
    assert r.verdict == "not_flat" and "Thm 5" in r.theorem, r.reason
    assert ruled_check(second.substitute(second.default_point()), CheckOptions()).verdict == "inconclusive"


def test_forces_on_coordinates_give_the_momenta_form_automatically(tmp_path):
    """Issue 16 item 2: with each input the whole force of one coordinate and no ``reduce`` key,
    the model carries its momenta reduction; the ruled test runs there (and says so), the other
    tests on the Euler-Lagrange form; ``reduce: none`` turns it off."""
    from flatcli.checks import get_check
    from flatcli.mechanics import EULER_LAGRANGE_FORM, MOMENTA_FORM
    second = load_model(str(MODELS / "mech_double_inverted_pendulum.yaml"))
    reduced = load_model(str(DATA / "mech_double_inverted_pendulum_momenta.yaml"))
    assert second.form == EULER_LAGRANGE_FORM and second.reduced is not None
    assert second.reduced.form == MOMENTA_FORM and second.reduced.variables == reduced.variables
    _vanish([a - b for a, b in zip(second.reduced.implicit, reduced.implicit)])
    point = second.substitute(second.default_point())
    assert point.reduced.implicit == reduced.substitute(reduced.default_point()).implicit
    r = get_check("ruled")(point, CheckOptions())
    assert r.verdict == "not_flat" and r.evidence["model_form"] == MOMENTA_FORM
    text = (MODELS / "mech_double_inverted_pendulum.yaml").read_text().replace("mechanics:\n", "mechanics:\n  reduce: none\n")
    (tmp_path / "m.yaml").write_text(text)
    assert load_model(str(tmp_path / "m.yaml")).reduced is None


# -- same verdicts and flat outputs as the equations versions ----------------------------

@pytest.mark.parametrize("mech, hand", [("mech_crane_2d", "mi_crane_2d"), ("mech_pvtol", "mi_pvtol"),
                                        ("mech_cart_pole", "si_cart_pole")])
def test_same_derived_verdict_and_flat_output_as_the_equations_version(mech, hand):
    a, b = (load_model(str(MODELS / f"{n}.yaml")) for n in (mech, hand))
    ra, rb = derived_check(a, CheckOptions()), derived_check(b, CheckOptions())
    assert (ra.verdict, ra.flat_output) == (rb.verdict, rb.flat_output)
    assert ra.verdict in a.expect.tests["derived"]
    assert a.expect.flat == b.expect.flat
    if b.expect.flat_output:
        assert [str(e) for e in a.expect.flat_output] == [str(e) for e in b.expect.flat_output]
        assert certify_expected(a, CheckOptions()).verdict == "flat"


def test_the_content_hash_covers_the_block(tmp_path):
    text = (MODELS / "mech_pvtol.yaml").read_text()
    other = tmp_path / "m.yaml"
    other.write_text(text.replace('potential: "z"', 'potential: "2*z"'))
    a, b = load_model(str(MODELS / "mech_pvtol.yaml")), load_model(str(other))
    assert a.sha256 != b.sha256 and a.equations != b.equations


def test_dissipation_and_large_systems_kept_implicit(tmp_path):
    path = tmp_path / "damped.yaml"
    path.write_text(_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "dissipation: \"c*x'**2/2\"",
                           "forces: {x: u}", params="parameters: {c: {assume: [positive]}}"))
    m = load_model(str(path))
    assert m.kind == "explicit" and str(m.equations[1]) == "-c*x_dot + u"
    chain = tmp_path / "chain.yaml"
    chain.write_text(_model("coordinates: [a, b, c, d]", "kinetic: \"(a'**2 + b'**2 + c'**2 + d'**2)/2\"",
                            "forces: {a: u, d: u}"))
    assert load_model(str(chain)).kind == "implicit"


@pytest.mark.parametrize("name", ["mech_double_inverted_pendulum", "mech_double_inverted_pendulum_momenta"])
def test_data_model_validates_against_the_schema(name):
    schema = json.loads(Path(MODEL_SCHEMA_PATH).read_text())
    folder = MODELS if (MODELS / f"{name}.yaml").exists() else DATA
    jsonschema.validate(yaml.safe_load((folder / f"{name}.yaml").read_text()), schema)


# -- every bad block is a located one-line error -----------------------------------------

def _model(*block, params="", inputs="[u]", extra=""):
    lines = ["flatcli: 1", "name: bad", f"inputs: {inputs}"] + ([params] if params else []) + ["mechanics:"]
    return "\n".join(lines + ["  " + b for b in block]) + "\n" + extra


BAD = {
    "missing_velocity": (_model("coordinates: [x, th]", "kinetic: \"x'**2/2\"", "forces: {x: u}"),
                         "coordinate 'th' is missing from the kinetic energy", 6),
    "unknown_coordinate": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {w: u}"),
                           "force on unknown coordinate 'w'", 7),
    "singular_mass": (_model("coordinates: [x, y]", "kinetic: \"(x' + y')**2/2\"", "forces: {x: u}"),
                      "singular mass matrix", 6),
    "velocity_clash": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {x: u}",
                              inputs="[x_dot]").replace("{x: u}", "{x: x_dot}"),
                       "already declared as a velocity", 3),
    "input_in_kinetic": (_model("coordinates: [x]", "kinetic: \"u*x'**2/2\"", "forces: {x: u}"),
                         "mechanics.kinetic must not depend on 'u'", 6),
    "second_derivative": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {x: \"x''\"}"),
                          "at most first derivatives", 7),
    "velocity_in_potential": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "potential: \"x'\"",
                                     "forces: {x: u}"), "mechanics.potential must not depend on \"x'\"", 7),
    "unused_input": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {x: u}", inputs="[u, w]"),
                     "input 'w' appears in no generalized force", 3),
    "constraints": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {x: u}",
                           "constraints: [\"x\"]"), "the holonomic constraints leave no independent coordinate", 8),
    "unknown_key": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "lagrangian: x"), "unknown key 'lagrangian'", 7),
    "missing_kinetic": (_model("coordinates: [x]", "forces: {x: u}"), "missing key 'kinetic' in mechanics", 5),
    "mixed_forms": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "forces: {x: u}", extra="states: [x]\n"),
                    "cannot mix the mechanics form", 8),
    "no_inputs": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"").replace("inputs: [u]\n", ""),
                  "missing key 'inputs'", 1),
    "reduce_not_a_force": (_model("coordinates: [x, y]", "kinetic: \"(x'**2 + y'**2)/2\"", "reduce: momenta",
                                  "forces: {x: 2*u}"), "input 'u' is not", 7),
    "reduce_all_actuated": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "reduce: momenta",
                                   "forces: {x: u}"), "needs an unactuated coordinate", 7),
    "reduce_unknown": (_model("coordinates: [x]", "kinetic: \"x'**2/2\"", "reduce: hamilton",
                              "forces: {x: u}"), "unknown reduction 'hamilton'", 7),
    "undeclared": (_model("coordinates: [x]", "kinetic: \"k*x'**2/2\"", "forces: {x: u}"),
                   "undeclared symbol 'k'", 6),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_block_is_a_located_one_line_error(tmp_path, name, validate_gives_located_error):
    validate_gives_located_error(tmp_path, name, *BAD[name])


def test_validate_and_explain_show_the_derived_equations():
    """Issue 16 item 3: validate prints the equations a mechanics block derives (and its momenta
    form); explain says which form each test ran on, with its equations."""
    r = CliRunner().invoke(main, ["validate", str(MODELS / "mech_double_inverted_pendulum.yaml")])
    assert r.exit_code == 0
    assert "Euler-Lagrange equations" in r.output and "momenta reduction" in r.output
    assert "p_al1' = 0" in r.output and "I*al1'*al2'*sin(al1 - al2)" in r.output
    plain = CliRunner().invoke(main, ["validate", str(MODELS / "si_cart_pole.yaml")])
    assert plain.output.count("\n") == 1          # written equations: not repeated unless --equations
    r = CliRunner().invoke(main, ["explain", str(MODELS / "mech_cart_pole.yaml"), "--test", "derived"])
    assert r.exit_code == 0 and "ran on: Euler-Lagrange equations" in r.output and "x' = x_dot" in r.output
