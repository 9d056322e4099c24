"""flatcli export (issue 17 item 3): generated flat maps, round trip, python-control FlatSystem."""
import json
import os

import pytest
from click.testing import CliRunner

from flatcli.cli import main

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden", "models.json")
CAR = os.path.join(ROOT, "models", "mi_kinematic_car.yaml")


def _export(path, *args):
    return CliRunner().invoke(main, ["export", path, "--report", GOLDEN, *args], catch_exceptions=False)


def _load(text):
    from flatcli.plan import load_generated
    return load_generated(text)


def _found_in_golden():
    with open(GOLDEN, encoding="utf-8") as fh:
        report = json.load(fh)
    out = []
    for m in report["models"]:
        tests = [r for r in m["tests"].values() if r["verdict"] == "flat"]
        if m["verdict"] == "flat" and m["point"] == {} and any(
                (r.get("evidence") or {}).get("parameterization", {}).get("found") for r in tests):
            out.append(m["path"])
    return sorted(set(out))


def test_python_target_needs_no_python_control():
    res = _export(CAR, "--to", "python")
    assert res.exit_code == 0
    assert "import control" not in res.output and "def flat_system" not in res.output
    assert "FLAG_LENGTH = 4" in res.output and "the input derivatives the flag" in res.output


def test_kinematic_car_round_trip_and_point_to_point(tmp_path):
    numpy = pytest.importorskip("numpy")
    out = tmp_path / "car_flat.py"
    assert _export(CAR, "-o", str(out)).exit_code == 0
    mod = _load(out.read_text())
    assert mod.selftest() < 1e-9
    fs = pytest.importorskip("control.flatsys")
    sys_ = mod.flat_system({"l": 2.0})
    traj = fs.point_to_point(sys_, [0, 5], [0, 0, 0, 0], [1, 0], [2, 1, 0, 0], [1, 0], basis=fs.PolyFamily(8))
    x, u = traj.eval(numpy.array([0.0, 5.0]))
    assert numpy.allclose(x[:, -1], [2, 1, 0, 0], atol=1e-8) and numpy.allclose(u[:, -1], [1, 0], atol=1e-8)


def test_selftest_runs_as_a_script(tmp_path):
    pytest.importorskip("numpy")
    import subprocess
    import sys
    out = tmp_path / "unicycle_flat.py"
    assert _export(os.path.join(ROOT, "models", "mi_unicycle.yaml"), "--to", "python", "-o", str(out)).exit_code == 0
    run = subprocess.run([sys.executable, str(out), "--selftest"], capture_output=True, text=True)
    assert run.returncode == 0 and run.stdout.startswith("selftest ok")


def test_a_wrong_map_fails_the_selftest():
    pytest.importorskip("numpy")
    res = _export(os.path.join(ROOT, "models", "mi_unicycle.yaml"), "--to", "python")
    mod = _load(res.output.replace("return numpy.array([v*numpy.cos(th)", "return numpy.array([2*v*numpy.cos(th)"))
    mod.selftest()                                   # updfcn is not part of the round trip
    broken = res.output.replace("def reverse(zflag, params=None):\n", "def reverse(zflag, params=None):\n"
                                "    zflag = [z * 1.001 for z in zflag]\n")
    with pytest.raises(AssertionError, match="round trip error"):
        _load(broken).selftest()


def test_not_flat_and_unparameterized_are_one_line_errors():
    res = CliRunner().invoke(main, ["export", os.path.join(ROOT, "models", "si_quadratic_nonflat.yaml"),
                                    "--test", "derived"])
    assert res.exit_code == 1 and "verdict not_flat" in res.output and res.output.count("\n") == 1


@pytest.mark.parametrize("path", [os.path.join(ROOT, "models", n) for n in
                                  ("mi_chained_3.yaml", "si_flexible_joint.yaml", "mi_two_link_arm.yaml")])
def test_some_flat_models_round_trip(path):
    pytest.importorskip("numpy")
    res = _export(path)
    assert res.exit_code == 0
    assert _load(res.output).selftest() < 1e-7


@pytest.mark.slow
@pytest.mark.parametrize("path", _found_in_golden())
def test_every_parameterized_model_round_trips(path):
    pytest.importorskip("numpy")
    res = _export(os.path.join(ROOT, path))
    assert res.exit_code == 0, res.output
    assert _load(res.output).selftest() < 1e-7


def test_selftest_draws_its_points_away_from_the_singular_set():
    # the 2D crane's maps divide by g - Y1'': a flag where it is small relative to g + |Y1''| is drawn
    # again (close to the set the maps amplify forward()'s rounding, ~1e9 on the 3D crane)
    pytest.importorskip("numpy")
    res = _export(os.path.join(ROOT, "models", "mi_crane_2d.yaml"), "--to", "python")
    assert res.exit_code == 0, res.output
    mod = _load(res.output)
    assert ("denominator", "-Y1'' + g") in mod.SINGULAR
    g = mod.PARAMS["g"]
    seen = []
    reverse = mod.reverse

    def recording(zflag, params=None):
        seen.append(float(zflag[0][2]))
        return reverse(zflag, params)

    mod.reverse = recording
    assert mod.selftest() < 1e-9
    ratios = [abs(g - a) / (g + abs(a)) for a in seen[::2]]          # reverse(zflag), then reverse(forward(...))
    assert len(ratios) == 20 and min(ratios) >= 0.1
