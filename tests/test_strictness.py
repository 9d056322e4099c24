"""CI-grade strictness (issue 13): nothing passes silently, every option means what it says."""
import json
import os
import shutil
import stat
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import click
import pytest
from click.testing import CliRunner

import flatcli.cli as cli
from flatcli.cli import main

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
CHAIN = (DATA / "chain3.yaml").read_text()
DOUBLE_INTEGRATOR = """flatcli: 1
name: {name}
states: [x1, x2]
inputs: [u]
equations:
  x1: x2
  x2: u
"""
CAR = """flatcli: 1
name: car
states: [x, y, th]
inputs: [v, w]
equations:
  x: v*cos(th)
  y: v*sin(th)
  th: w
expect:
  flat: true
  flat_output: [{output}]
"""


def run(*args, env=None):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False, env=env)


def one_line(text):
    lines = [x for x in text.strip().splitlines() if x.strip()]
    assert len(lines) == 1, text
    return lines[0]


# ---------------------------------------------------------------- item 1: duplicate names


def test_two_files_with_the_same_model_name_are_a_located_error_naming_both(tmp_path):
    (tmp_path / "a.yaml").write_text(DOUBLE_INTEGRATOR.format(name="twin"))
    (tmp_path / "b.yaml").write_text("# the second\n" + DOUBLE_INTEGRATOR.format(name="twin"))
    out = tmp_path / "r.json"
    r = run("check", tmp_path, "--test", "derived", "--jobs", "1", "--format", "json", "-o", out, "-q")
    assert r.exit_code == 3
    line = one_line(r.stderr)
    assert line.startswith(f"{tmp_path / 'b.yaml'}:3:7: duplicate model name 'twin'")
    assert f"{tmp_path / 'a.yaml'}:2:7" in line
    rep = json.loads(out.read_text())
    assert [m["path"] for m in rep["models"]] == [str(tmp_path / "a.yaml")]
    assert rep["errors"][0]["path"] == str(tmp_path / "b.yaml")
    assert run("validate", tmp_path).exit_code == 3


# ---------------------------------------------------------------- item 2: paths and parameters


@pytest.mark.parametrize("command", ["check", "validate"])
def test_an_empty_folder_or_a_folder_without_models_is_exit_3(tmp_path, command):
    r = run(command, tmp_path, "--jobs", "1") if command == "check" else run(command, tmp_path)
    assert r.exit_code == 3 and "no model file" in one_line(r.stderr)
    (tmp_path / "notes.txt").write_text("not a model")
    r = run(command, tmp_path)
    assert r.exit_code == 3 and str(tmp_path) in one_line(r.stderr)


@pytest.mark.parametrize("command", ["check", "validate"])
def test_a_missing_path_is_one_line_without_a_fake_location(command):
    r = run(command, "nope.yaml")
    assert r.exit_code == 3
    line = one_line(r.stderr)
    assert line == "error: nope.yaml: no such file or directory"
    assert "model point" not in r.stderr


def test_a_grid_name_the_model_does_not_declare_is_a_usage_error():
    r = run("check", DATA / "swept.yaml", "--grid", "b=1,2", "--jobs", "1")
    assert r.exit_code == 2
    assert one_line(r.stderr).startswith("error: --grid/--param: model swept")
    assert "model swept" in r.stderr and "no parameter b" in r.stderr and "its parameters: k" in r.stderr
    r = run("check", DATA / "quadratic.yaml", "--param", "k=1", "--jobs", "1")
    assert r.exit_code == 2 and "its parameters: none" in r.stderr
    r = run("check", DATA / "quadratic.yaml", DATA / "swept.yaml", "--grid", "kk=1", "--jobs", "1")
    assert r.exit_code == 2 and "no model has a parameter kk" in one_line(r.stderr)


def test_a_repeated_grid_name_merges_its_values_and_help_says_so(tmp_path):
    out = tmp_path / "r.json"
    r = run("check", DATA / "swept.yaml", "--test", "derived", "--grid", "k=1,2", "--grid", "k=3,1", "--jobs", "1",
            "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0
    assert [m["point"]["k"] for m in json.loads(out.read_text())["models"]] == ["1", "2", "3"]
    assert "merges the values" in " ".join(run("check", "--help").stdout.split())
    r = run("check", DATA / "swept.yaml", "--grid", "k=1,2", "--param", "k=3", "--jobs", "1")
    assert r.exit_code == 2 and "also swept by --grid" in r.stderr


# ---------------------------------------------------------------- item 3: expect.flat_output


def test_a_wrong_expected_flat_output_is_a_mismatch_with_the_certificate_reason(tmp_path):
    (tmp_path / "car.yaml").write_text(CAR.format(output="x, th"))
    out = tmp_path / "r.json"
    r = run("check", tmp_path, "--test", "derived", "--jobs", "1", "--format", "json", "-o", out)
    assert r.exit_code == 1
    m = json.loads(out.read_text())["models"][0]
    assert m["expect_ok"] is False
    (f,) = [f for f in m["findings"] if f["kind"] == "mismatch"]
    assert f["test"] == "expect" and "[x, th] fails the certificate" in f["message"]
    assert m["expect_certificate"]["reason"] in f["message"]
    assert m["expect_certificate"]["verdict"] == "inconclusive"
    assert "fails the certificate" in r.stderr


def test_a_right_expected_flat_output_is_recorded_as_certified(tmp_path):
    (tmp_path / "car.yaml").write_text(CAR.format(output="x, y"))
    out = tmp_path / "r.json"
    r = run("check", tmp_path, "--test", "derived", "--jobs", "1", "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0
    m = json.loads(out.read_text())["models"][0]
    cert = m["expect_certificate"]
    assert cert["verdict"] == "flat" and cert["flat_output"] == ["x", "y"]
    assert cert["evidence"]["certificate"]["ok"] is True and m["findings"] == []


# ---------------------------------------------------------------- item 5


@pytest.mark.parametrize("mask,mode", [(0o022, 0o644), (0o027, 0o640)])
def test_reports_and_cache_entries_get_the_mode_of_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        out = tmp_path / "r.json"
        r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "-o", out,
                "--cache", tmp_path / "cache", "-q")
        junit = tmp_path / "r.xml"
        run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "junit", "-o", junit, "-q")
    finally:
        os.umask(old)
    assert r.exit_code == 0
    entries = list((tmp_path / "cache").rglob("*.json"))
    assert entries
    for path in [out, junit] + entries:
        assert stat.S_IMODE(path.stat().st_mode) == mode, path


def test_grid_points_are_ordered_numerically(tmp_path):
    out = tmp_path / "r.json"
    r = run("check", DATA / "swept.yaml", "--test", "derived", "--grid", "k=-1,-4,1/2,10,2", "--jobs", "1",
            "-o", out)
    assert r.exit_code == 0
    assert [m["point"]["k"] for m in json.loads(out.read_text())["models"]] == ["-4", "-1", "0.5", "2", "10"]
    rows = [line for line in r.stdout.splitlines() if "swept" in line]
    assert [row.split("│")[2].strip() for row in rows] == ["k=-4", "k=-1", "k=0.5", "k=2", "k=10"]


def test_expect_column_is_a_dash_without_an_expect_block():
    r = run("check", DATA / "swept.yaml", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "-q")
    assert r.exit_code == 0
    rows = {line.split("│")[1].strip(): line.split("│")[-2].strip() for line in r.stdout.splitlines()
            if line.startswith("│")}
    assert rows["swept"] == "\u2013"
    assert rows["chain3"] == "ok"


def test_every_option_has_help_text():
    for name, command in main.commands.items():
        for param in command.params:
            if isinstance(param, click.Option):
                assert param.help, f"flatcli {name} {param.opts[0]} has no help text"


def _prolonged(tmp_path, q):
    text = (DATA / "z_depends_on_y.yaml").read_text().replace("prolong: 0", f"prolong: {q}")
    path = tmp_path / f"p{q}.yaml"
    path.write_text(text.replace("name: z_depends_on_y", f"name: p{q}"))
    return path


def test_the_prolong_hint_is_not_given_where_a_larger_prolong_changes_nothing(tmp_path):
    paths = [_prolonged(tmp_path, q) for q in (0, 1)]
    out = tmp_path / "r.json"
    r = run("check", *paths, "--test", "reduction", "--jobs", "1", "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0
    reasons = []
    for m in json.loads(out.read_text())["models"]:
        (leaf,) = m["tests"]["reduction"]["evidence"]["families"]["fam"]["cases"]
        assert leaf["z_depends_on_Y"] is True and leaf["verdict"] == "inconclusive"
        reasons.append(leaf["reason"])
    assert reasons[0] == reasons[1]             # prolong 1 changed nothing, as the reason says
    assert "try prolong" not in reasons[0] and "the same z" in reasons[0]


# ---------------------------------------------------------------- item 6: timeouts


def test_timeouts_never_raise_inside_the_computation(tmp_path, monkeypatch, stopped_by_the_limit):
    """No SIGALRM handler, no unraisable exception: the kernel stops at its safe points
    (flatcli.kernel.deadline.check), or the child process is killed."""
    import signal
    unraisable, handlers = [], []
    monkeypatch.setattr(sys, "unraisablehook", unraisable.append)
    real_signal = signal.signal
    monkeypatch.setattr(signal, "signal", lambda s, h: (handlers.append(s), real_signal(s, h))[1])
    out = tmp_path / "r.json"
    r = run("check", DATA / "exploding.yaml", DATA / "chain3.yaml", "--test", "derived", "--timeout", "1",
            "--jobs", "1", "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0
    by = {m["name"]: m for m in json.loads(out.read_text())["models"]}
    assert stopped_by_the_limit(by["exploding"]["tests"]["derived"], 1)
    assert by["chain3"]["verdict"] == "flat"
    assert unraisable == [] and signal.SIGALRM not in handlers


# ---------------------------------------------------------------- item 7: progress


def test_plain_progress_prints_one_line_per_finished_model():
    r = run("check", DATA / "chain3.yaml", DATA / "swept.yaml", "--test", "derived", "--jobs", "1",
            "--format", "json", "--progress", "plain")
    assert r.exit_code == 0
    lines = [x for x in r.stderr.splitlines() if x.startswith("[")]
    assert len(lines) == 2
    # chain3: derived + the certificate of its expected flat output; swept: two points
    assert lines[0].startswith("[2/4 jobs,") and lines[0].endswith("chain3: done")
    assert lines[1].startswith("[4/4 jobs,") and lines[1].endswith("swept: done")


def test_plain_progress_is_the_default_when_ci_is_set(monkeypatch):
    monkeypatch.setenv("CI", "true")
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "json")
    assert "chain3: done" in r.stderr
    monkeypatch.delenv("CI")
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "json")
    assert "chain3: done" not in r.stderr
    monkeypatch.setenv("CI", "true")
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "json", "-q")
    assert r.stderr == ""


def test_plain_progress_heartbeat(monkeypatch):
    monkeypatch.setattr(cli._Plain, "HEARTBEAT", 0.2)
    r = run("check", DATA / "exploding.yaml", "--test", "derived", "--timeout", "1", "--jobs", "1",
            "--format", "json", "--progress", "plain")
    assert "running" in r.stderr and "exploding: done" in r.stderr


# ---------------------------------------------------------------- item 8: JUnit XML


def test_junit_report_one_testcase_per_model_point_and_test(tmp_path):
    (tmp_path / "car.yaml").write_text(CAR.format(output="x, th"))
    shutil.copy(DATA / "wrong_expect.yaml", tmp_path)
    shutil.copy(DATA / "chain3.yaml", tmp_path)
    (tmp_path / "zz_bad.yaml").write_text("flatcli: 1\nname: bad\n")
    r = run("check", tmp_path, "--test", "derived", "--test", "ruled", "--jobs", "1", "--format", "junit", "-q")
    assert r.exit_code == 3
    root = ET.fromstring(r.stdout)
    cases = {(c.get("classname"), c.get("name")): c for c in root.iter("testcase")}
    assert ("chain3", "derived") in cases and ("chain3", "ruled") in cases and ("chain3", "combined") in cases
    assert cases[("car", "expect.flat_output")].find("failure") is not None
    assert "fails the certificate" in cases[("car", "expect.flat_output")].find("failure").get("message")
    assert cases[("wrong_expect", "combined")].find("failure") is not None
    assert cases[("chain3", "derived")].find("failure") is None
    assert [c.find("error") is not None for k, c in cases.items() if k[1] == "load"] == [True]
    assert root.get("failures") == "2" and root.get("errors") == "1"
    assert root.get("tests") == str(len(cases))


def test_junit_skips_an_inconclusive_where_the_expectation_decides(tmp_path):
    r = run("check", DATA / "swept.yaml", "--test", "ruled", "--grid", "k=1,2", "--jobs", "1", "--format", "junit")
    names = {c.get("name") for c in ET.fromstring(r.stdout).iter("testcase")}
    assert names == {"ruled [k=1]", "ruled [k=2]", "combined [k=1]", "combined [k=2]"}
    (tmp_path / "m.yaml").write_text((DATA / "chain3.yaml").read_text())
    rep = run("check", tmp_path, "--test", "ruled", "--jobs", "1", "--format", "junit")
    combined = [c for c in ET.fromstring(rep.stdout).iter("testcase") if c.get("name") == "combined"]
    assert combined and combined[0].find("skipped") is not None
