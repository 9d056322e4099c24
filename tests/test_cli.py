"""Command-line interface (click's CliRunner) and report determinism."""
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

from click.testing import CliRunner

from flatcli import __version__
from flatcli.cli import main

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_version():
    r = run("--version")
    assert r.exit_code == 0 and __version__ in r.output


def test_check_json_report(tmp_path):
    out = tmp_path / "r.json"
    r = run("check", DATA / "chain3.yaml", DATA / "quadratic.yaml", "--test", "derived", "--format", "json",
            "-o", out, "--jobs", "1", "-q")
    assert r.exit_code == 0, r.output
    rep = json.loads(out.read_text())
    assert rep["schema"] == "flatcli-report/1" and rep["complete"] is True
    by = {m["name"]: m for m in rep["models"]}
    assert by["chain3"]["verdict"] == "flat" and by["chain3"]["flat_output"] == ["x1"]
    assert by["chain3"]["decided_by"] == "derived"
    assert by["quadratic"]["verdict"] == "not_flat"
    t = by["quadratic"]["tests"]["derived"]
    assert set(t) >= {"verdict", "theorem", "reason", "evidence", "assumptions"}
    assert "timing" not in rep
    assert len(by["chain3"]["sha256"]) == 64


def test_table_output_and_summary():
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1")
    assert r.exit_code == 0
    assert "chain3" in r.output and "flat" in r.output


def test_expectation_mismatch_exits_1():
    r = run("check", DATA / "wrong_expect.yaml", "--test", "derived", "--jobs", "1")
    assert r.exit_code == 1
    assert "expected not_flat" in r.output


def test_model_error_exits_3_and_other_models_still_run(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text((DATA / "broken.yaml.txt").read_text())
    shutil.copy(DATA / "chain3.yaml", tmp_path / "chain3.yaml")
    out = tmp_path / "r.json"
    r = run("check", tmp_path, "--test", "derived", "--format", "json", "-o", out, "--jobs", "1", "-q")
    assert r.exit_code == 3
    assert "bad.yaml:6:" in r.output and "Traceback" not in r.output
    rep = json.loads(out.read_text())
    assert [m["name"] for m in rep["models"]] == ["chain3"]
    assert rep["errors"][0]["path"].endswith("bad.yaml")


def test_validate(tmp_path):
    assert run("validate", DATA / "chain3.yaml").exit_code == 0
    bad = tmp_path / "bad.yaml"
    bad.write_text("flatcli: 1\nname: x\nstates: [a]\ninputs: [u]\nequations: {a: u}\nbogus: 1\n")
    r = run("validate", bad)
    assert r.exit_code == 3 and "bad.yaml:6:1" in r.output and "unknown key" in r.output


def test_usage_error_exits_2():
    assert run("check", DATA / "chain3.yaml", "--test", "nonsense").exit_code == 2
    assert run("check", DATA / "chain3.yaml", "--param", "k").exit_code == 2
    assert run("check").exit_code == 2


def test_missing_path_is_a_model_error():
    r = run("check", "does/not/exist.yaml", "--jobs", "1", "-q")
    assert r.exit_code == 3


def test_timeout_stops_the_job_by_name_and_the_batch_goes_on(tmp_path, stopped_by_the_limit):
    out = tmp_path / "r.json"
    r = run("check", DATA / "exploding.yaml", DATA / "chain3.yaml", "--test", "derived", "--timeout", "1",
            "--jobs", "1", "--format", "json", "-o", out, "-q")
    rep = json.loads(out.read_text())
    by = {m["name"]: m for m in rep["models"]}
    assert stopped_by_the_limit(by["exploding"]["tests"]["derived"], 1)
    assert by["chain3"]["verdict"] == "flat"
    assert r.exit_code == 0


def test_timeout_in_worker_processes(tmp_path, stopped_by_the_limit):
    out = tmp_path / "r.json"
    run("check", DATA / "exploding.yaml", DATA / "chain3.yaml", "--test", "derived", "--timeout", "1",
        "--jobs", "2", "--format", "json", "-o", out, "-q")
    by = {m["name"]: m for m in json.loads(out.read_text())["models"]}
    assert stopped_by_the_limit(by["exploding"]["tests"]["derived"], 1)
    assert by["chain3"]["verdict"] == "flat"


def test_param_override_appears_as_point(tmp_path):
    out = tmp_path / "r.json"
    run("check", DATA / "chain3.yaml", "--test", "derived", "--param", "k=3/2", "--jobs", "1",
        "--format", "json", "-o", out, "-q")
    rep = json.loads(out.read_text())
    assert rep["models"][0]["point"] == {"k": "1.5"}


def _cli(args, env):
    return subprocess.run([sys.executable, "-m", "flatcli", *args], capture_output=True, env=env, cwd=ROOT)


def test_reports_are_byte_identical_across_hash_seeds_and_worker_counts(tmp_path):
    files = [str(DATA / "chain3.yaml"), str(DATA / "quadratic.yaml"), str(DATA / "wrong_expect.yaml")]
    outs = []
    for seed, jobs in (("0", "1"), ("12345", "2")):
        env = dict(os.environ, PYTHONHASHSEED=seed)
        out = tmp_path / f"r{seed}.json"
        _cli(["check", *files, "--test", "derived", "--format", "json", "-o", str(out), "--jobs", jobs, "-q"], env)
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]


def test_diff_of_a_report_with_itself_and_a_regression(tmp_path):
    out = tmp_path / "r.json"
    run("check", DATA / "chain3.yaml", "--test", "derived", "--format", "json", "-o", out, "--jobs", "1", "-q")
    assert run("diff", out, out).exit_code == 0
    rep = json.loads(out.read_text())
    rep["models"][0]["verdict"] = "inconclusive"
    rep["models"][0]["tests"]["derived"]["verdict"] = "inconclusive"
    new = tmp_path / "new.json"
    new.write_text(json.dumps(rep))
    r = run("diff", out, new, "--format", "markdown")
    assert r.exit_code == 1 and "regression" in r.output.lower()
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    r = run("diff", out, bad)
    assert r.exit_code == 2 and "not a JSON report" in r.output


def test_sweep_values_override_the_file_value():
    """A parameter with a value in the file and a sweep: each point uses its own value."""
    from flatcli.loader import load_model
    from flatcli.runner import build_jobs, point_values
    m = load_model(str(DATA / "swept.yaml"))
    jobs = build_jobs([m], ["derived"])
    values = sorted(str(point_values(m, j.point)["k"]) for j in jobs)
    assert values == ["1", "3"]
    f = [m.substitute(point_values(m, j.point)).equations[0] for j in jobs]
    assert sorted(map(str, f)) == ["3*x1**2 + x2", "x1**2 + x2"]
