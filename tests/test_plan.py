"""flatcli plan (issue 17 item 4) and the optional-dependency boundary (item 5)."""
import json
import os
import subprocess
import sys

import pytest
import sympy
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


def test_rest_to_rest_car_is_a_path_with_a_time_scaling(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = _plan("-o", str(out))
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["method"] == "path + time scaling (driftless)"
    assert data["end_state_error"] < 1e-6
    assert data["path"]["inputs_at_path_ends"] == {"from": {"v": 1.0, "w": 0.0}, "to": {"v": 1.0, "w": 0.0}}
    u, x = data["samples"]["u"], data["samples"]["x"]
    assert u["v"][0] == u["v"][-1] == u["w"][0] == u["w"][-1] == 0
    assert min(u["v"]) >= 0 < max(u["v"])                     # forward all the way, at rest at both ends
    assert abs(x["x"][-1] - 2) < 1e-9 and abs(x["y"][-1] - 1) < 1e-9 and abs(x["th"][-1]) < 1e-9
    assert _plan("-o", str(tmp_path / "again.json")).exit_code == 0
    assert (tmp_path / "again.json").read_bytes() == out.read_bytes()


def test_rest_to_rest_target_behind_the_car_backs_up(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = CliRunner().invoke(main, ["plan", CAR, "--report", GOLDEN, "--from", "0,0,0", "--to", "-2,1,0",
                                    "--time", "5", "-o", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["path"]["inputs_at_path_ends"]["from"] == {"v": -1.0, "w": 0.0}
    assert max(data["samples"]["u"]["v"]) <= 0 and data["end_state_error"] < 1e-6


def test_rest_to_rest_sideways_needs_a_cusp_and_is_refused():
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", CAR, "--report", GOLDEN, "--from", "0,0,0", "--to", "0,1,0",
                                    "--time", "5"])
    assert res.exit_code == 1 and res.output.count("\n") == 1
    assert "the path meets the singular set" in res.output and "Y1' changes sign" in res.output
    assert "(path s = " in res.output


def test_rest_state_on_the_singular_set_is_refused():
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", CAR, "--report", GOLDEN, "--from", "0,0,0", "--to",
                                    "0,0,1.5707963267948966", "--time", "5"])
    assert res.exit_code == 1 and res.output.count("\n") == 1
    assert "the end state" in res.output and "for every unit input" in res.output


def test_time_law_is_monotone_and_at_rest_at_both_ends():
    numpy = pytest.importorskip("numpy")
    from flatcli.plan import time_law
    law = time_law(3.0, 4)
    t = numpy.linspace(0.0, 3.0, 61)
    values = numpy.array([law(v) for v in t])
    assert tuple(values[0]) == (0.0, 0.0) and tuple(values[-1]) == (1.0, 0.0)
    assert numpy.all(values[1:-1, 1] > 0) and numpy.all(numpy.diff(values[:, 0]) > 0)
    assert numpy.allclose(numpy.gradient(values[:, 0], t), values[:, 1], atol=2e-3)
    assert abs(values[30, 0] - 0.5) < 1e-12                   # symmetric about T/2
    early = [law(v)[1] for v in (1e-2, 2e-2)]
    assert 7.5 < early[1] / early[0] < 8.5                    # sigma' ~ t^3 near 0: derivatives 1..3 vanish


def test_driftless_is_decided_at_random_points():
    from flatcli.export import is_driftless
    from flatcli.kernel.generic import GenericOracle
    from flatcli.kernel.jets import ExplicitSystem
    x1, x2, u1, u2, a = sympy.symbols("x1 x2 u1 u2 a")
    oracle = GenericOracle()
    hidden_zero = sympy.sin(x1) ** 2 + sympy.cos(x1) ** 2 - 1       # zero, though not written as 0
    assert is_driftless(ExplicitSystem((x1, x2), (u1, u2), (u1 * sympy.cos(x2) + hidden_zero, u2)), oracle)
    assert not is_driftless(ExplicitSystem((x1, x2), (u1, u2), (x2, u2)), oracle)               # drift
    assert not is_driftless(ExplicitSystem((x1, x2), (u1, u2), (u1 * u2, a * u2)), oracle)      # not affine
    t = sympy.Symbol("t", real=True)
    assert not is_driftless(ExplicitSystem((x1, x2), (u1, u2), (t * u1, u2)), oracle)           # time-varying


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


def _trailers(out, *args):
    return CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_car_2_trailers.yaml"), "--report", GOLDEN,
                                     "--from", "0,0,0,0,0", "--to", "2,1,0,0,0", "--time", "5", "-o", str(out), *args],
                              catch_exceptions=False)


def test_car_with_two_trailers_rest_to_rest(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = _trailers(out)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["method"] == "path + time scaling (driftless)" and data["end_state_error"] < 1e-6
    assert data["samples"]["u"]["v"][0] == data["samples"]["u"]["v"][-1] == 0


@pytest.mark.slow
def test_car_with_two_trailers_plan_with_speed_at_the_ends(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = _trailers(out, "--inputs-at-ends", "0.5,0,0.5,0")
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["method"] == "polynomials in the flat output" and data["end_state_error"] < 1e-6


@pytest.mark.slow
def test_crane_plan_from_its_certified_expected_flat_output():
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_crane_2d.yaml"), "--report", GOLDEN,
                                    "--param", "g=9.81", "--from", "0,0,1,0,0,0", "--to", "1,0,1,0,0,0", "--time", "4"],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    assert "passes the certificate" in res.output
    assert float(res.output.split("end-state error ")[1].split()[0]) < 1e-6


def test_pvtol_hover_to_hover_has_drift_and_keeps_the_polynomials(tmp_path):
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_pvtol.yaml"), "--report", GOLDEN,
                                    "--param", "eps=0.1", "--from", "0,0,0,0,0,0", "--to", "1,0,1,0,0,0", "--time", "4",
                                    "--inputs-at-ends", "1,0,1,0", "-o", str(out)], catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert data["method"] == "polynomials in the flat output" and "path" not in data
    assert data["end_state_error"] < 1e-6


def test_angles_are_the_states_the_equations_and_the_flat_output_see_modulo_two_pi():
    pytest.importorskip("scipy")
    from flatcli.plan import angle_states, load_generated
    res = CliRunner().invoke(main, ["export", CAR, "--report", GOLDEN, "--to", "python"], catch_exceptions=False)
    mod = load_generated(res.output)
    assert [mod.STATES[i] for i in angle_states(mod, None)] == ["th", "ph"]      # not the position x, y


@pytest.mark.slow
def test_three_dimensional_crane_plan_around_the_rope_ends_modulo_two_pi(tmp_path):
    # the load's acceleration turns once around: the simulated azimuth ends at ph + 2 pi, the same state
    pytest.importorskip("scipy")
    out = tmp_path / "plan.json"
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_crane_3d.yaml"), "--report", GOLDEN,
                                    "--param", "g=9.81", "--from", "0,0,0,0,1,0,-0.3,0,0,0",
                                    "--to", "1,0,1,0,1,0,-0.3,0,0.5,0", "--time", "4", "-o", str(out)],
                             catch_exceptions=False)
    assert res.exit_code == 0, res.output
    data = json.loads(out.read_text())
    assert abs(data["simulated_end_state"]["ph"] - (0.5 + 2 * 3.141592653589793)) < 1e-6
    assert data["end_state_error"] < 1e-6


@pytest.mark.slow
def test_three_dimensional_crane_at_rest_is_refused_where_its_equations_are_singular():
    # rope vertical: the model divides by sin th (the azimuth is no coordinate there), forward's flag is nan
    pytest.importorskip("scipy")
    res = CliRunner().invoke(main, ["plan", os.path.join(ROOT, "models", "mi_crane_3d.yaml"), "--report", GOLDEN,
                                    "--param", "g=9.81", "--from", "0,0,0,0,1,0,0,0,0,0",
                                    "--to", "1,0,1,0,1,0,0,0,0,0", "--time", "4"], catch_exceptions=False)
    assert res.exit_code == 1 and "flat flag of the start state is not defined" in res.output
    assert res.output.count("\n") == 1
