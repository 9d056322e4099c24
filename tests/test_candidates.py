"""Automatic body-point families for the reduction test (issue 20 item 3, ``--auto-candidates``)."""
import json
from dataclasses import replace
from pathlib import Path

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
