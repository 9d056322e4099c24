"""flatcli plan (issue 17 item 4) and the optional-dependency boundary (item 5)."""
import json
import os
import subprocess
import sys

import pytest
from click.testing import CliRunner

from flatcli.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden", "models.json")
CAR = os.path.join(ROOT, "models", "mi_kinematic_car.yaml")

NO_PLAN_IMPORTS = r'''
import sys
from click.testing import CliRunner
from flatcli.cli import main
r = CliRunner()
for args in (["check", "models/si_quadratic_nonflat.yaml", "--test", "derived", "--jobs", "1", "-q"],
             ["validate", "models/mi_kinematic_car.yaml"],
             ["diff", "tests/golden/models.json", "tests/golden/models.json"],
             ["explain", "tests/golden/models.json", "--model", "mi_unicycle", "--format", "latex"],
             ["explain", "models/mi_unicycle.yaml", "--test", "derived"],
             ["export", "models/mi_unicycle.yaml", "--report", "tests/golden/models.json", "--to", "python"]):
    assert r.invoke(main, args).exit_code == 0, args
print(sorted({m.split(".")[0] for m in sys.modules} & {"numpy", "scipy", "matplotlib", "control"}))
'''


def test_check_diff_validate_explain_export_never_import_the_plan_extra():
    run = subprocess.run([sys.executable, "-c", NO_PLAN_IMPORTS], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "[]"


def _plan(*args):
    return CliRunner().invoke(main, ["plan", CAR, "--report", GOLDEN, "--from", "0,0,0", "--to", "2,1,0",
                                     "--time", "5", *args], catch_exceptions=False)


def test_kinematic_car_plan_ends_on_target(tmp_path):
    pytest.importorskip("scipy")
    pytest.importorskip("matplotlib")
    out, fig = tmp_path / "plan.json", tmp_path / "plan.png"
    res = _plan("--inputs-at-ends", "0.5,0,0.5,0", "-o", str(out), "--plot", str(fig))
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["end_state_error"] < 1e-6
    assert data["samples"]["x"]["x"][0] == 0 and abs(data["samples"]["x"]["y"][-1] - 1) < 1e-9
    assert len(data["samples"]["t"]) == len(data["samples"]["u"]["v"]) == 201
    assert fig.read_bytes()[:4] == b"\x89PNG"


def test_rest_to_rest_car_meets_the_singular_set_and_says_where():
    pytest.importorskip("scipy")
    res = _plan()
    assert res.exit_code == 1
    assert "singular set" in res.output and "t = 0" in res.output and res.output.count("\n") == 1


def test_turning_back_crosses_the_singular_set():
    pytest.importorskip("scipy")
    res = _plan("--inputs-at-ends", "1,0,1,0")
    assert res.exit_code == 1 and "Y1' changes sign" in res.output


def test_hermite_polynomial_matches_both_ends():
    numpy = pytest.importorskip("numpy")
    from flatcli.plan import derivative_tables, flag_at, hermite_coefficients
    start, end = [1.0, -2.0, 0.5], [3.0, 0.0, 1.0]
    tables = derivative_tables([hermite_coefficients(start, end, 2.0)], 3, 2.0)
    assert numpy.allclose(flag_at(tables, 2.0, 0.0)[0], start)
    assert numpy.allclose(flag_at(tables, 2.0, 2.0)[0], end)


def test_wrong_sizes_are_usage_errors():
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", CAR, "--report", GOLDEN, "--from", "0,0,0,0,0", "--to", "1",
                                    "--time", "1"])
    assert res.exit_code == 2 and "at most 4 states" in res.output


@pytest.mark.slow
def test_car_with_two_trailers_plan_ends_on_target(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_car_2_trailers.yaml"), "--report", GOLDEN,
                                    "--from", "0,0,0,0,0", "--to", "2,1,0,0,0", "--time", "5",
                                    "--inputs-at-ends", "0.5,0,0.5,0", "-o", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert json.loads(out.read_text())["end_state_error"] < 1e-6


@pytest.mark.slow
def test_crane_plan_from_its_certified_expected_flat_output():
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_crane_2d.yaml"), "--report", GOLDEN,
                                    "--param", "g=9.81", "--from", "0,0,1,0,0,0", "--to", "1,0,1,0,0,0", "--time", "4"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "passes the certificate" in res.output
    assert float(res.output.split("end-state error ")[1].split()[0]) < 1e-6
