"""Constraints of a ``mechanics:`` block (flatcli/constraints.py, flatcli/mechanics.py): holonomic
phi(q) = 0 solved for dependent coordinates, Pfaffian a(q).q' = 0 eliminated on q' = S(q) eta."""
import json
import os
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import sympy
import yaml
from click.testing import CliRunner

from flatcli.checks.combined import certify_expected
from flatcli.checks.derived import check as derived_check
from flatcli.checks.options import CheckOptions
from flatcli.cli import main
from flatcli.constraints import classify, kernel_basis
from flatcli.kernel.generic import GenericOracle
from flatcli.loader import MODEL_SCHEMA_PATH, load_model
from flatcli.mechanics import CONSTRAINED_FORM, EULER_LAGRANGE_FORM
from flatcli.model import Location, ModelError, jet_symbol

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
ORACLE = GenericOracle(seed=5, points=3)
HERE = Location("t.yaml", 1, 1)


def _model(*block, params="", inputs="[u]", extra=""):
    lines = ["flatcli: 1", "name: c", f"inputs: {inputs}"] + ([params] if params else []) + ["mechanics:"]
    return "\n".join(lines + ["  " + b for b in block]) + "\n" + extra


def _load(tmp_path, text, name="m"):
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    return load_model(str(path))


def _symbols(model):
    out = {s.name: s for e in model.equations + model.implicit for s in e.free_symbols}
    out.update({s.name: s for s in model.states + model.variables + model.inputs})
    out.update({p.name: p.symbol for p in model.parameters})
    return out


PENDULUM = ("coordinates: [x, y]", "kinetic: \"m*(x'**2 + y'**2)/2\"", "potential: \"m*g*y\"",
            "forces: {x: u}",
            "constraints: [{constraint: \"x**2 + y**2 - l**2\", solve: {y: \"-sqrt(l**2 - x**2)\"}}]")
POSITIVE = "parameters: {m: {assume: [positive]}, g: {assume: [positive]}, l: {assume: [positive]}}"


# -- holonomic: the pendulum in Cartesian coordinates -------------------------------------

def _on_branch(expr, th, sin, cos, rate, rate_value):
    """``expr`` in (th, th_dot) written in the Cartesian coordinates: sin(th), cos(th) and th_dot
    replaced by the given expressions (the same radical as the model's branch)."""
    out = sympy.expand_trig(expr).xreplace({sympy.sin(th): sin, sympy.cos(th): cos, rate: rate_value})
    assert th not in out.free_symbols
    return out


def test_cartesian_pendulum_has_the_dynamics_of_the_angle_form(tmp_path):
    """x^2 + y^2 = l^2 on the branch y = -sqrt(l^2 - x^2), horizontal force u on the bob: after
    the map x = l sin(th) (cos(th) = sqrt(l^2 - x^2)/l there) x'' is that of the angle form
    th'' = -g sin(th)/l + u cos(th)/(m l)."""
    cart = _load(tmp_path, _model(*PENDULUM, params=POSITIVE))
    assert cart.kind == "explicit" and [s.name for s in cart.states] == ["x", "x_dot"]
    assert cart.form.startswith(EULER_LAGRANGE_FORM) and "y = -sqrt(l**2 - x**2)" in cart.form
    angle = _load(tmp_path, _model("coordinates: [th]", "kinetic: \"m*l**2*th'**2/2\"",
                                   "potential: \"-m*g*l*cos(th)\"", "forces: {th: u*l*cos(th)}",
                                   params=POSITIVE), "angle")
    s, a = _symbols(cart), _symbols(angle)
    x, xd, l = s["x"], s["x_dot"], s["l"]
    th, thd = a["th"], a["th_dot"]
    thdd = angle.equations[1]
    assert ORACLE.is_zero(thdd - (-a["g"] * sympy.sin(th) / a["l"] + a["u"] * sympy.cos(th) / (a["m"] * a["l"])))
    cos = sympy.sqrt(l ** 2 - x ** 2) / l
    same = {a[n]: s[n] for n in ("m", "g", "l", "u")}
    xdd = _on_branch((l * sympy.cos(th) * thdd - l * sympy.sin(th) * thd ** 2).xreplace(same),
                     th, x / l, cos, thd, xd / (l * cos))
    assert ORACLE.is_zero(cart.equations[1] - xdd)
    assert not ORACLE.is_zero(cart.equations[1] - xdd - xd)


def test_cartesian_cart_pole_is_mech_cart_pole(tmp_path):
    """The cart-pole with its bob in Cartesian coordinates, (xb - x)^2 + yb^2 = l^2 on the upright
    branch: the dynamics of mech_cart_pole after xb = x + l sin(th), and its derived verdict."""
    text = (MODELS / "mech_cart_pole.yaml").read_text().split("mechanics:")[0] + "\n".join([
        "mechanics:", "  coordinates: [x, xb, yb]", "  kinetic: \"M*x'**2/2 + m*(xb'**2 + yb'**2)/2\"",
        "  potential: \"m*g*yb\"", "  forces: {x: F}", "  constraints:",
        "    - {constraint: \"(xb - x)**2 + yb**2 - l**2\", solve: {yb: \"sqrt(l**2 - (xb - x)**2)\"}}", ""])
    cart = _load(tmp_path, text.replace("name: mech_cart_pole", "name: cartesian"))
    hand = load_model(str(MODELS / "mech_cart_pole.yaml"))
    assert [v.name for v in cart.states] == ["x", "x_dot", "xb", "xb_dot"]
    s, h = _symbols(cart), _symbols(hand)
    x, xd, xb, xbd, l = s["x"], s["x_dot"], s["xb"], s["xb_dot"], s["l"]
    th, thd = h["th"], h["th_dot"]
    cos = sympy.sqrt(l ** 2 - (xb - x) ** 2) / l
    same = {h[n]: s[n] for n in ("M", "m", "g", "l", "F", "x", "x_dot")}
    rhs = dict(zip(hand.states, hand.equations))
    xdd, thdd = rhs[h["x_dot"]], rhs[thd]
    xbdd = xdd + l * sympy.cos(th) * thdd - l * sympy.sin(th) * thd ** 2
    mapped = [_on_branch(e.xreplace(same), th, (xb - x) / l, cos, thd, (xbd - xd) / (l * cos)) for e in (xdd, xbdd)]
    assert ORACLE.all_zero([cart.equations[1] - mapped[0], cart.equations[3] - mapped[1]])
    ours, theirs = derived_check(cart, CheckOptions()), derived_check(hand, CheckOptions())
    assert ours.verdict == theirs.verdict == "not_flat" and ours.theorem == theirs.theorem


def test_dependent_coordinates_are_definitions_of_the_later_sections(tmp_path):
    text = _model(*PENDULUM, params=POSITIVE, extra="expect:\n  flat: true\n  flat_output: [\"y\"]\n")
    m = _load(tmp_path, text)
    s = _symbols(m)
    assert ORACLE.is_zero(m.expect.flat_output[0] + sympy.sqrt(s["l"] ** 2 - s["x"] ** 2))


def test_unique_solution_is_found_from_the_last_coordinate(tmp_path):
    """y - x**2 = 0 is solved for y (the last coordinate with one solution); x - sin(th) = 0 with
    coordinates [x, th] for x (th has two solutions)."""
    bead = _load(tmp_path, _model("coordinates: [x, y]", "kinetic: \"(x'**2 + y'**2)/2\"", "potential: \"y\"",
                                  "forces: {x: u}", "constraints: [\"y - x**2\"]"))
    assert [s.name for s in bead.states] == ["x", "x_dot"] and "y = x**2" in bead.form
    x, xd, u = (_symbols(bead)[n] for n in ("x", "x_dot", "u"))
    # (1 + 4 x^2) x'' + 4 x x'^2 + 2 x = u: Lagrange's equation of T = (1 + 4x^2) x'^2/2, V = x^2
    assert ORACLE.is_zero((1 + 4 * x ** 2) * bead.equations[1] + 4 * x * xd ** 2 + 2 * x - u)
    slope = _load(tmp_path, _model("coordinates: [x, th]", "kinetic: \"(x'**2 + th'**2)/2\"",
                                   "forces: {th: u}", "constraints: [\"x - sin(th)\"]"), "slope")
    assert [s.name for s in slope.states] == ["th", "th_dot"] and "x = sin(th)" in slope.form


# -- Pfaffian: the unicycle and the rolling disk ------------------------------------------

UNICYCLE = ("coordinates: [x, y, th]", "kinetic: \"m*(x'**2 + y'**2)/2 + J*th'**2/2\"",
            "forces: {x: \"u1*cos(th)\", y: \"u1*sin(th)\", th: u2}",
            "constraints: [\"x'*sin(th) - y'*cos(th)\"]")
UNI_PARAMS = "parameters: {m: {assume: [positive]}, J: {assume: [positive]}}"


def _unicycle_equations(m, scale):
    s = _symbols(m)
    th, e1, e2 = s["th"], s["eta1"], s["eta2"]
    return [scale * e1 * sympy.cos(th), scale * e1 * sympy.sin(th), e2]


def test_no_slip_unicycle_is_the_dynamic_unicycle(tmp_path):
    m = _load(tmp_path, _model(*UNICYCLE, params=UNI_PARAMS, inputs="[u1, u2]"))
    assert m.kind == "explicit" and m.form.startswith(CONSTRAINED_FORM)
    assert [s.name for s in m.states] == ["x", "y", "th", "eta1", "eta2"]
    s = _symbols(m)
    hand = _unicycle_equations(m, 1) + [s["u1"] / s["m"], s["u2"] / s["J"]]
    assert ORACLE.all_zero([a - b for a, b in zip(m.equations, hand)])
    r = derived_check(m, CheckOptions())
    assert r.verdict == "flat", r.reason


def test_flatcli_check_says_flat_for_the_unicycle(tmp_path):
    path = tmp_path / "uni.yaml"
    path.write_text(_model(*UNICYCLE, params=UNI_PARAMS, inputs="[u1, u2]",
                           extra="expect:\n  flat: true\n  flat_output: [x, y]\n"))
    out = tmp_path / "report.json"
    r = CliRunner().invoke(main, ["check", str(path), "--jobs", "1", "--test", "derived", "-o", str(out)])
    assert r.exit_code == 0, r.output
    report = json.loads(out.read_text())
    (entry,) = report["models"]
    assert entry["tests"]["derived"]["verdict"] == "flat"
    assert CONSTRAINED_FORM in entry["tests"]["derived"]["evidence"]["model_form"]


def test_rolling_disk_model():
    m = load_model(str(MODELS / "mech_rolling_disk.yaml"))
    assert [s.name for s in m.states] == ["x", "y", "th", "phi", "eta1", "eta2"]
    s = _symbols(m)
    hand = _unicycle_equations(m, s["R"]) + [s["eta1"], s["u1"] / (s["J"] + s["m"] * s["R"] ** 2),
                                             s["u2"] / s["I"]]
    assert ORACLE.all_zero([a - b for a, b in zip(m.equations, hand)])
    assert certify_expected(m, CheckOptions()).verdict == "flat"
    schema = json.loads(Path(MODEL_SCHEMA_PATH).read_text())
    jsonschema.validate(yaml.safe_load((MODELS / "mech_rolling_disk.yaml").read_text()), schema)
    jsonschema.validate(yaml.safe_load(_model(*PENDULUM, params=POSITIVE)), schema)


def test_holonomic_and_pfaffian_together(tmp_path):
    """The unicycle with the height z of its centre held at r by a holonomic constraint: the
    same dynamics (z is solved first, the no-slip constraint then eliminated)."""
    block = ("coordinates: [x, y, th, z]", "kinetic: \"m*(x'**2 + y'**2 + z'**2)/2 + J*th'**2/2\"",
             "potential: \"m*g*z\"", "forces: {x: \"u1*cos(th)\", y: \"u1*sin(th)\", th: u2}",
             "constraints: [\"x'*sin(th) - y'*cos(th)\", \"z - r\"]")
    m = _load(tmp_path, _model(*block, inputs="[u1, u2]", params="parameters: {m: {assume: [positive]}, "
                               "J: {assume: [positive]}, g: {value: 10}, r: {value: 1}}"))
    assert [s.name for s in m.states] == ["x", "y", "th", "eta1", "eta2"] and "z = r" in m.form
    s = _symbols(m)
    hand = _unicycle_equations(m, 1) + [s["u1"] / s["m"], s["u2"] / s["J"]]
    assert ORACLE.all_zero([a - b for a, b in zip(m.equations, hand)])


def test_many_free_velocities_stay_implicit(tmp_path):
    m = _load(tmp_path, _model("coordinates: [a, b, c, d, e]",
                               "kinetic: \"(a'**2 + b'**2 + c'**2 + d'**2 + e'**2)/2\"",
                               "forces: {a: u, e: w}", "constraints: [\"a' - b'\"]", inputs="[u, w]"))
    assert m.kind == "implicit"
    assert [v.name for v in m.variables] == ["a", "b", "c", "d", "e", "eta1", "eta2", "eta3", "eta4", "u", "w"]
    assert len(m.implicit) == 9


def test_kernel_basis_is_exact_and_deterministic():
    x, y, th, phi, R = sympy.symbols("x y th phi R", real=True)
    rows = [[1, 0, 0, -R * sympy.cos(th)], [0, 1, 0, -R * sympy.sin(th)]]
    s = kernel_basis(rows, (x, y, th, phi), HERE)
    assert s.shape == (4, 2) and s == kernel_basis(rows, (x, y, th, phi), HERE)
    assert ORACLE.all_zero(list(sympy.Matrix(rows) * s))
    assert list(s[:, 1]) == [0, 0, 1, 0]
    c = classify(jet_symbol(x, 1) * sympy.sin(th) - jet_symbol(y, 1) * sympy.cos(th), (x, y, th), HERE)
    assert c.kind == "pfaffian" and c.row == (sympy.sin(th), -sympy.cos(th), 0)
    with pytest.raises(ModelError, match="dependent constraints"):
        kernel_basis([[1, 1, 0], [2, 2, 0]], (x, y, th), HERE)


def test_same_equations_under_every_hash_seed(tmp_path):
    """The kernel basis, the solved branch and the derived equations do not depend on set order."""
    pendulum = tmp_path / "pendulum.yaml"
    pendulum.write_text(_model(*PENDULUM, params=POSITIVE))
    outputs = set()
    for seed in ("1", "2"):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        run = subprocess.run([sys.executable, "-m", "flatcli", "validate", str(pendulum),
                              str(MODELS / "mech_rolling_disk.yaml")], env=env, capture_output=True, text=True)
        assert run.returncode == 0, run.stderr
        outputs.add(run.stdout)
    assert len(outputs) == 1 and "eta1' = u1/(J + R**2*m)" in outputs.pop()


# -- every bad block is a located one-line error -------------------------------------------

TWO = ("coordinates: [x, y]", "kinetic: \"(x'**2 + y'**2)/2\"", "forces: {x: u}")


def _bad(constraints, *block, **kw):
    return _model(*(block or TWO), f"constraints: {constraints}", **kw)


BAD = {
    "unknown_symbol": (_bad("[\"x - k\"]"), "undeclared symbol 'k'", 8),
    "input_in_constraint": (_bad("[\"x - u\"]"), "must not depend on 'u'", 8),
    "identically_zero": (_bad("[\"sin(x)**2 + cos(x)**2 - 1\"]"), "holds identically", 8),
    "no_coordinate": (_bad("[\"l - 1\"]", params="parameters: {l: {assume: [positive]}}"),
                      "involves no coordinate", 9),
    "dependent_holonomic": (_bad("[\"x - y\", \"2*x - 2*y\"]"), "dependent constraints", 8),
    "dependent_pfaffian": (_bad("[\"x' - y'\", \"2*x' - 2*y'\"]"), "dependent constraints", 8),
    "dependent_mixed": (_bad("[\"x - y\", \"x' - y'\"]"), "dependent constraints", 8),
    "nonlinear_velocity": (_bad("[\"x'**2 - y'\"]"), "not linear in the velocities", 8),
    "affine_velocity": (_bad("[\"x' - 1\"]"), "has a term without velocities", 8),
    "second_derivative": (_bad("[\"x''\"]"), "at most first derivatives", 8),
    "singular_reduced_mass": (_model("coordinates: [x, y]", "kinetic: \"x'**2/2\"", "forces: {y: u}",
                                     "constraints: [\"x'\"]"), "singular reduced mass matrix", 8),
    "no_unique_solution": (_bad("[\"x**2 + y**2 - 1\"]"), "no unique solution for a coordinate", 8),
    "wrong_branch": (_bad("[{constraint: \"x**2 + y**2 - 1\", solve: {y: \"sqrt(1 - x**2) + 1\"}}]"),
                     "does not satisfy", 8),
    "branch_unknown_coordinate": (_bad("[{constraint: \"y - x\", solve: {w: \"x\"}}]"),
                                  "solve: unknown coordinate 'w'", 8),
    "branch_of_pfaffian": (_bad("[{constraint: \"x'\", solve: {x: \"0\"}}]"), "solve: is for holonomic", 8),
    "branch_velocity": (_bad("[{constraint: \"y - x\", solve: {y: \"x'\"}}]"),
                        "solution for 'y' must not depend on \"x'\"", 8),
    "item_unknown_key": (_bad("[{phi: \"y - x\"}]"), "unknown key 'phi'", 8),
    "not_a_list": (_bad("\"y - x\""), "mechanics.constraints must be a list", 8),
    "all_coordinates_fixed": (_bad("[\"x\", \"y\"]"), "leave no independent coordinate", 8),
    "no_free_velocity": (_bad("[\"x'\", \"y'\"]"), "leave no velocity free", 8),
    "momenta_with_pfaffian": (_bad("[\"x' - y'\"]", *TWO, "reduce: momenta"), "reduce: momenta is not available", 8),
    "eta_clash": (_bad("[\"x' - y'\"]", params="parameters: {eta1: {value: 1}}"), "'eta1' is already declared", 9),
    "force_does_no_work": (_model("coordinates: [x, y]", "kinetic: \"(x'**2 + y'**2)/2\"",
                                  "forces: {x: u, y: w}", "constraints: [\"x\"]", inputs="[u, w]"),
                           "its virtual work J^T Q on the holonomic constraints vanishes", 3),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_constraint_is_a_located_one_line_error(tmp_path, name, validate_gives_located_error):
    validate_gives_located_error(tmp_path, name, *BAD[name])
