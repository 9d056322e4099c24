"""Automatic body-point families for the reduction test (issue 20 item 3, ``--auto-candidates``)."""
import json
from dataclasses import replace
from pathlib import Path

import pytest
import sympy
from click.testing import CliRunner

from flatcli.candidates import body_point_families, with_auto_candidates
from flatcli.checks.options import CheckOptions
from flatcli.checks.reduction import check as reduction_check
from flatcli.cli import main
from flatcli.loader import load_model

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"


def _families(name):
    return {c.name: [str(o) for o in c.outputs] for c in body_point_families(load_model(str(MODELS / name)))}


def test_angles_and_positions_give_body_point_families():
    fams = _families("mi_pvtol.yaml")
    assert fams["auto_body_point_x_th"] == ["lam1*cos(th) + lam2*sin(th) + x"]
    assert fams["auto_point_on_z_from_x_th"] == ["lam1*z*cos(th) + lam2*z*sin(th) + x"]
    assert "auto_point_on_R_from_x_th" in _families("mi_crane_2d.yaml")
    # no angle (a linear chain), or an angle but four inputs: no family
    assert _families("mi_two_mass_two_forces.yaml") == {}
    assert _families("mi_kinematic_car.yaml") == {}     # driftless: no second-order positions


def test_the_crane_load_is_found_without_a_user_family():
    """mi_crane_2d has no candidates: the automatic point-on-the-rope family has the flat member
    lam2 = 1 for every lam1, and the member lam1 = 0 is the load (x + R sin th, R cos th), certified."""
    model = load_model(str(MODELS / "mi_crane_2d.yaml"))
    assert not model.candidates
    res = reduction_check(with_auto_candidates(model), CheckOptions())
    assert res.verdict == "flat" and res.flat_output == ["R*sin(th) + x", "R*cos(th)"]
    fam = res.evidence["families"]["auto_point_on_R_from_x_th"]
    assert fam["verdict"] == "flat" and fam["conditions"] == [["lam2 = 1"]]
    # Prop. 16 for a family with no flat member: a point at fixed distance from the trolley
    assert res.evidence["families"]["auto_body_point_x_th"]["verdict"] == "not_flat"


def test_own_families_are_kept_and_listed_first():
    model = load_model(str(MODELS / "reduction_pvtol.yaml"))
    auto = with_auto_candidates(model)
    assert auto.candidates[:len(model.candidates)] == model.candidates
    res = reduction_check(auto, CheckOptions())
    assert res.verdict == "flat" and "family body_fixed_point" in res.reason


def test_cli_flag(tmp_path):
    out = tmp_path / "r.json"
    r = CliRunner().invoke(main, ["check", str(MODELS / "mi_pvtol.yaml"), "--test", "reduction",
                                                  "--auto-candidates", "--jobs", "1", "--format", "json",
                                                  "-o", str(out), "--quiet"])
    assert r.exit_code in (0, 1), r.output
    t = json.loads(out.read_text())["models"][0]["tests"]["reduction"]
    assert t["verdict"] == "flat" and t["flat_output"] == ["-eps*sin(th) + x", "eps*cos(th) + z"]
    r = CliRunner().invoke(main, ["check", str(MODELS / "mi_pvtol.yaml"), "--test", "reduction",
                                                  "--jobs", "1", "--format", "json", "-o", str(out), "--quiet"])
    assert json.loads(out.read_text())["models"][0]["tests"]["reduction"]["verdict"] == "not_applicable"


# -- three inputs: the point on a rope hanging in a direction given by two angles -------------

def _second_derivative(f, q, v, acc):
    """f(q)'' along q' = v, q'' = acc (chain rule)."""
    out = sum(sympy.diff(f, qi) * ai for qi, ai in zip(q, acc))
    return out + sum(sympy.diff(f, qi, qj) * vi * vj for qi, vi in zip(q, v) for qj, vj in zip(q, v))


def _crane_yaml(tmp_path, chart, rope=True):
    """A point mass hanging from a trolley (x, y) (and, without a rope coordinate, at a fixed
    length L from a hoist z driven by u3) on a rope of direction n(a, b) = chart(a, b): the
    components of P'' + g e_z on dn/da and dn/db vanish (only the tension acts along the rope)."""
    a, b, ad, bd, x, y, R, Rd, z, g, L = sympy.symbols("a b ad bd x y R Rd z g L")
    A2, B2, u1, u2, u3 = sympy.symbols("A2 B2 u1 u2 u3")
    n = sympy.Matrix(chart(a, b))
    ell, X = (R, sympy.Matrix([x, y, 0])) if rope else (L, sympy.Matrix([x, y, z]))
    Xdd = sympy.Matrix([u1, u2, 0]) if rope else sympy.Matrix([u1, u2, u3])
    q, v, acc = ([a, b, R], [ad, bd, Rd], [A2, B2, u3]) if rope else ([a, b], [ad, bd], [A2, B2])
    Pdd = Xdd + sympy.Matrix([_second_derivative(ell * c, q, v, acc) for c in n]) + sympy.Matrix([0, 0, g])
    eqs = [Pdd.dot(n.diff(a)), Pdd.dot(n.diff(b))]
    sol = sympy.solve(eqs, [A2, B2], dict=True)[0]
    states = {"x": "xd", "xd": "u1", "y": "yd", "yd": "u2"}
    states.update({"R": "Rd", "Rd": "u3"} if rope else {"z": "zd", "zd": "u3"})
    states.update({"a": "ad", "ad": str(sol[A2]), "b": "bd", "bd": str(sol[B2])})
    params = {"g": {"assume": ["positive"]}} | ({} if rope else {"L": {"assume": ["positive"]}})
    text = json.dumps({"flatcli": 1, "name": "generated_crane", "states": list(states), "inputs": ["u1", "u2", "u3"],
                       "parameters": params, "equations": states})
    path = tmp_path / "crane.yaml"
    path.write_text(text)          # JSON is YAML
    return {c.name: [str(o) for o in c.outputs] for c in body_point_families(load_model(str(path)))}


def test_the_3d_crane_gets_the_rope_point_families_only():
    """mi_crane_3d: the angles (th, ph) are a spherical chart with th from the vertical, R is the
    rope length; the planar body-point pairs are not offered for a sphere chart's angles."""
    fams = _families("mi_crane_3d.yaml")
    assert sorted(fams) == ["auto_rope_point_x_y_on_R_spherical_th_ph",
                            "auto_rope_point_x_y_on_R_spherical_th_ph_mirrored"]
    assert fams["auto_rope_point_x_y_on_R_spherical_th_ph"] == [
        "R*(lam1*sin(th)*cos(ph) - lam2*sin(ph)*sin(th)) + x",
        "R*(lam1*sin(ph)*sin(th) + lam2*sin(th)*cos(ph)) + y"]


def test_the_angle_convention_is_detected_from_the_equations(tmp_path):
    """The chart is read from the velocity-quadratic terms, not from names or the order of the
    states: the polar angle listed second, and the chart of two successive rotations."""
    polar_second = _crane_yaml(tmp_path, lambda a, b: (sympy.sin(b) * sympy.cos(a), sympy.sin(b) * sympy.sin(a),
                                                       -sympy.cos(b)))
    assert sorted(polar_second) == ["auto_rope_point_x_y_on_R_spherical_b_a",
                                    "auto_rope_point_x_y_on_R_spherical_b_a_mirrored"]
    rotations = _crane_yaml(tmp_path, lambda a, b: (sympy.sin(a), sympy.cos(a) * sympy.sin(b),
                                                    -sympy.cos(a) * sympy.cos(b)))
    assert sorted(rotations) == ["auto_rope_point_x_y_on_R_rotations_a_b",
                                 "auto_rope_point_x_y_on_R_rotations_a_b_mirrored"]
    assert rotations["auto_rope_point_x_y_on_R_rotations_a_b"] == [
        "R*(lam1*sin(a) - lam2*sin(b)*cos(a)) + x", "R*(lam1*sin(b)*cos(a) + lam2*sin(a)) + y"]
    # a rope of fixed length L from a suspension point (x, y, z): no rope coordinate, l = 1
    fixed = _crane_yaml(tmp_path, lambda a, b: (sympy.sin(a) * sympy.cos(b), sympy.sin(a) * sympy.sin(b),
                                                -sympy.cos(a)), rope=False)
    assert sorted(fixed) == sorted(f"auto_rope_point_{p}_{q}_spherical_a_b{m}" for p, q in
                                   (("x", "y"), ("x", "z"), ("y", "z")) for m in ("", "_mirrored"))
    assert fixed["auto_rope_point_x_y_spherical_a_b"] == [
        "lam1*sin(a)*cos(b) - lam2*sin(a)*sin(b) + x", "lam1*sin(a)*sin(b) + lam2*sin(a)*cos(b) + y"]


LOAD_3D = ["R*sin(th)*cos(ph) + x", "R*sin(ph)*sin(th) + y", "R*cos(th)"]


def _load_or_undecided(res, family):
    """flat only with the load (and its height) as output; otherwise the load is the one case left."""
    if res.verdict == "flat":
        assert sorted(res.flat_output) == sorted(LOAD_3D) or sorted(res.flat_output) == sorted(
            LOAD_3D[:2] + ["-R*cos(th)"])
        return
    assert res.verdict == "inconclusive" and res.flat_output is None
    ev = res.evidence["families"][family]
    assert ev["verdict"] == "inconclusive"
    assert [u.split(" (")[0] for u in ev["undecided_cases"]] == ["lam1 = 1 and lam2 = 0"]


def test_the_3d_crane_load_is_the_undecided_member():
    """The reduction on the rope-point family of mi_crane_3d: every member but the load
    (lam1 = 1, lam2 = 0) is part of no flat output (Prop. 16).  The load's own restriction is not
    computed today (the restriction substitutes R = 0 into a coefficient with a 1/R that cancels and
    reports the point singular; its completion constraint y1'' sin ph = y2'' cos ph would then have
    to be solved for the angle): inconclusive, never not_flat; flat only with the load."""
    model = load_model(str(MODELS / "mi_crane_3d.yaml"))
    name = "auto_rope_point_x_y_on_R_spherical_th_ph"
    fam = [c for c in with_auto_candidates(model).candidates if c.name == name]
    _load_or_undecided(reduction_check(replace(model, candidates=tuple(fam)), CheckOptions()), name)


@pytest.mark.slow
def test_cli_3d_crane_with_auto_candidates(tmp_path):
    """The brief's command: both rope-point families, one job each (about 10 s)."""
    out = tmp_path / "r.json"
    r = CliRunner().invoke(main, ["check", str(MODELS / "mi_crane_3d.yaml"), "--test", "reduction",
                                  "--auto-candidates", "--timeout", "120", "--jobs", "1", "--format", "json",
                                  "-o", str(out), "--quiet"])
    assert r.exit_code in (0, 1), r.output
    t = json.loads(out.read_text())["models"][0]["tests"]["reduction"]
    assert t["verdict"] in ("flat", "inconclusive")
    if t["verdict"] == "flat":
        assert sorted(t["flat_output"]) in (sorted(LOAD_3D), sorted(LOAD_3D[:2] + ["-R*cos(th)"]))
    else:
        fams = t["evidence"]["families"]
        assert sorted(fams) == ["auto_rope_point_x_y_on_R_spherical_th_ph",
                                "auto_rope_point_x_y_on_R_spherical_th_ph_mirrored"]
        assert all(f["verdict"] == "inconclusive" for f in fams.values())
