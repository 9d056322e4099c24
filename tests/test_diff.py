"""Tests of flatcli.diff (comparison of two reports, ``flatcli diff``)."""
import copy
import json
import random

import pytest

from flatcli import diff
from flatcli.diff import ReportError, diff_reports, exit_code, load_report
from flatcli.report import renderer


def make_report(seconds=1.0):
    """A small report of schema flatcli-report/1 with two models, one swept."""
    def model(name, point, verdict, flat_output, red_verdict="flat"):
        return {
            "name": name, "path": f"models/{name}.yaml", "sha256": "ab" * 32,
            "point": point, "verdict": verdict, "decided_by": "reduction",
            "flat_output": flat_output,
            "tests": {
                "derived": {"verdict": "inconclusive", "theorem": "T", "reason": "r",
                            "flat_output": None, "evidence": {}, "assumptions": {},
                            "seconds": seconds},
                "reduction": {
                    "verdict": red_verdict, "theorem": "T", "reason": "r",
                    "flat_output": flat_output, "evidence": {"seconds": seconds},
                    "assumptions": {},
                    "families": {
                        "pos": {"verdict": red_verdict, "conditions": ["lam"],
                                "cases": [{"when": "lam != 0", "seconds": seconds}]},
                        "vel": {"verdict": "not_flat", "conditions": [], "cases": []},
                    },
                },
            },
            "expect": {}, "expect_ok": True,
        }

    return {
        "schema": "flatcli-report/1",
        "tool": {"name": "flatcli", "version": "0.1.0"},
        "seed": 0, "complete": True, "options": {},
        "models": [
            model("al08_car", {"a": "1"}, "flat", ["x", "y"]),
            model("al08_car", {"a": "2"}, "flat", ["x", "y"]),
            model("pendulum", {}, "not_flat", None, red_verdict="not_flat"),
        ],
        "errors": [{"path": "models/old_bad.yaml", "message": "models/old_bad.yaml:1:1: bad"}],
        "timing": {"total_seconds": seconds, "jobs": {"x": seconds}},
    }


def find(models, name, a=None):
    for m in models:
        if m["name"] == name and (a is None or m["point"].get("a") == a):
            return m
    raise KeyError(name)


def test_schema_constant_matches_result_module():
    from flatcli.result import SCHEMA_VERSION
    assert diff.SUPPORTED_SCHEMA == SCHEMA_VERSION


def test_identical_reports_even_with_other_timing_have_no_changes():
    result = diff_reports(make_report(1.0), make_report(99.5))
    assert result.changes == ()
    assert not result.has_changes
    assert exit_code(result, "change") == 0
    assert "No changes." in renderer("diff", "markdown").text(result)
    assert json.loads(renderer("diff", "json").text(result))["changes"] == []
    assert diff.table_rows(result) == []


def test_flat_to_inconclusive_is_regression_exit_1():
    new = make_report()
    find(new["models"], "al08_car", "1")["verdict"] = "inconclusive"
    find(new["models"], "al08_car", "1")["flat_output"] = None
    result = diff_reports(make_report(), new)
    assert len(result.changes) == 1  # flat_output is implied by the verdict change
    (c,) = result.regressions
    assert (c.model, c.point, c.test, c.family, c.what) == (
        "al08_car", (("a", "1"),), "combined", "", "verdict")
    assert (c.old, c.new) == ("flat", "inconclusive")
    assert "flat -> inconclusive" in c.message
    assert exit_code(result) == 1
    assert exit_code(result, "regression") == 1
    assert exit_code(result, "never") == 0


def test_inconclusive_to_flat_is_improvement():
    old, new = make_report(), make_report()
    fam = find(old["models"], "pendulum")["tests"]["derived"]
    assert fam["verdict"] == "inconclusive"
    find(new["models"], "pendulum")["tests"]["derived"]["verdict"] = "flat"
    result = diff_reports(old, new)
    (c,) = result.changes
    assert c.kind == "improvement" and c.test == "derived" and c.point == ()
    assert result.regressions == ()
    assert exit_code(result, "regression") == 0
    assert exit_code(result, "change") == 1
    assert exit_code(result, "never") == 0


@pytest.mark.parametrize("old, new, kind", [
    ("flat", "not_flat", "regression"),
    ("not_flat", "inconclusive", "regression"),
    ("inconclusive", "timeout", "regression"),
    ("not_applicable", "error", "regression"),
    ("flat", "inconsistent", "regression"),
    ("timeout", "not_flat", "improvement"),
    ("error", "flat", "improvement"),
    ("not_applicable", "inconclusive", "change"),
    ("timeout", "inconclusive", "change"),
])
def test_classify_verdict(old, new, kind):
    assert diff.classify_verdict(old, new) == kind


def test_missing_model_is_regression_and_added_model_is_change():
    old, new = make_report(), make_report()
    new["models"] = [m for m in new["models"] if m["name"] != "pendulum"]
    extra = copy.deepcopy(find(old["models"], "pendulum"))
    extra["name"] = "crane"
    new["models"].append(extra)
    result = diff_reports(old, new)
    assert [(c.kind, c.model, c.what) for c in result.changes] == [
        ("regression", "pendulum", "removed"),
        ("change", "crane", "added"),
    ]
    assert exit_code(result) == 1


def test_missing_point_is_regression():
    new = make_report()
    new["models"] = [m for m in new["models"] if m["point"] != {"a": "2"}]
    c, i = diff_reports(make_report(), new).changes
    assert (c.kind, c.model, c.point, c.what) == ("regression", "al08_car", (("a", "2"),), "removed")
    # the point set is an input of the model: listed under "inputs changed" too
    assert (i.kind, i.model, i.what, i.old, i.new) == ("input", "al08_car", "points", ["a=1", "a=2"], ["a=1"])


def test_changed_flat_output():
    new = make_report()
    m = find(new["models"], "al08_car", "2")
    m["flat_output"] = ["x", "theta"]
    result = diff_reports(make_report(), new)
    (c,) = result.changes
    assert (c.kind, c.test, c.what) == ("change", "combined", "flat_output")
    assert (c.old, c.new) == (["x", "y"], ["x", "theta"])
    assert exit_code(result) == 0 and exit_code(result, "change") == 1
    row = diff.table_rows(result)[0]
    assert len(row) == len(diff.TABLE_COLUMNS)
    assert row[diff.TABLE_COLUMNS.index("new")] == "[x, theta]"


def test_changed_family_conditions_and_removed_family():
    new = make_report()
    fams = find(new["models"], "al08_car", "1")["tests"]["reduction"]["families"]
    fams["pos"]["conditions"] = ["lam", "mu"]
    del fams["vel"]  # decided (not_flat) family gone -> regression
    result = diff_reports(make_report(), new)
    assert [(c.kind, c.family, c.what) for c in result.changes] == [
        ("regression", "vel", "removed"),
        ("change", "pos", "conditions"),
    ]
    cond = result.changes[1]
    assert cond.new["conditions"] == ["lam", "mu"]
    assert "seconds" not in json.dumps(cond.old)


def test_load_errors():
    new = make_report()
    new["errors"] = [{"path": "models/bad.yaml", "message": "models/bad.yaml:3:5: unknown key 'x'"}]
    result = diff_reports(make_report(), new)
    assert [(c.kind, c.model, c.what) for c in result.changes] == [
        ("regression", "models/bad.yaml", "load_error"),
        ("improvement", "models/old_bad.yaml", "load_error"),
    ]
    assert exit_code(result) == 1


def test_sorting_is_deterministic_under_shuffled_input():
    old, new = make_report(), make_report()
    find(new["models"], "al08_car", "1")["verdict"] = "timeout"
    find(new["models"], "al08_car", "2")["flat_output"] = ["y", "x"]
    find(new["models"], "pendulum")["tests"]["derived"]["verdict"] = "not_flat"
    new["models"].append(dict(find(old["models"], "pendulum"), name="aaa"))
    new["errors"].append({"path": "models/zz.yaml", "message": "m"})
    expected = renderer("diff", "json").text(diff_reports(old, new))
    kinds = [c["kind"] for c in json.loads(expected)["changes"]]
    assert kinds == sorted(kinds, key=diff.KINDS.index)
    assert kinds[0] == "regression" and kinds[-1] == "improvement"
    rng = random.Random(7)
    for _ in range(10):
        o, n = copy.deepcopy(old), copy.deepcopy(new)
        for rep in (o, n):
            rng.shuffle(rep["models"])
            rng.shuffle(rep["errors"])
            for m in rep["models"]:
                m["tests"] = dict(rng.sample(list(m["tests"].items()), len(m["tests"])))
                m["point"] = dict(reversed(list(m["point"].items())))
        assert renderer("diff", "json").text(diff_reports(o, n)) == expected


def test_render_json_format():
    new = make_report()
    find(new["models"], "pendulum")["verdict"] = "error"
    text = renderer("diff", "json").text(diff_reports(make_report(), new))
    assert text.endswith("}\n")
    data = json.loads(text)
    assert data["schema"] == "flatcli-diff/1"
    assert data["counts"] == {"regression": 1, "change": 0, "improvement": 0, "input": 0}
    assert data["changes"][0]["point"] == {}
    assert text == json.dumps(data, sort_keys=True, indent=2) + "\n"


def test_markdown_contains_tables():
    old, new = make_report(), make_report()
    find(new["models"], "al08_car", "1")["verdict"] = "not_flat"
    find(new["models"], "pendulum")["tests"]["derived"]["verdict"] = "flat"
    md = renderer("diff", "markdown").text(diff_reports(old, new))
    assert md.startswith("## flatcli diff: 1 regression(s), 0 change(s), 1 improvement(s)")
    assert "### Regressions" in md and "### Other changes" in md
    header = "| " + " | ".join(diff.TABLE_COLUMNS) + " |"
    assert md.count(header) == 2
    assert "| regression | al08_car | a=1 | combined |  | verdict | flat | not_flat |" in md
    assert "| improvement | pendulum |  | derived |  | verdict | inconclusive | flat |" in md
    assert "No changes." not in md


def test_markdown_escapes_pipes():
    new = make_report()
    new["errors"] = [{"path": "models/a|b.yaml", "message": "x"}]
    md = renderer("diff", "markdown").text(diff_reports(make_report(), new))
    assert "a\\|b.yaml" in md


def test_bad_fail_on():
    with pytest.raises(ValueError, match="fail_on"):
        exit_code(diff.DiffResult(), "sometimes")


# ---------------------------------------------------------------- load_report

def test_load_report_roundtrip(tmp_path):
    p = tmp_path / "r.json"
    p.write_text(json.dumps(make_report()))
    assert load_report(p) == make_report()
    assert load_report(str(p))["schema"] == "flatcli-report/1"


def test_unknown_schema_is_refused(tmp_path):
    p = tmp_path / "r.json"
    p.write_text(json.dumps(dict(make_report(), schema="flatcli-report/2")))
    with pytest.raises(ReportError) as err:
        load_report(p)
    msg = str(err.value)
    assert "\n" not in msg
    assert str(p) in msg
    assert "'flatcli-report/2'" in msg and "'flatcli-report/1'" in msg


@pytest.mark.parametrize("text, words", [
    ("{not json", "not a JSON report"),
    ("", "not a JSON report"),
    ("[1, 2]", "expected an object"),
    ('{"models": []}', "no 'schema' key"),
    ('{"schema": "flatcli-report/1", "models": {}}', "'models' is not a list"),
])
def test_bad_report_files(tmp_path, text, words):
    p = tmp_path / "bad.json"
    p.write_text(text)
    with pytest.raises(ReportError, match=words) as err:
        load_report(p)
    assert str(p) in str(err.value) and "\n" not in str(err.value)


def test_missing_and_binary_files(tmp_path):
    with pytest.raises(ReportError, match="no such report file"):
        load_report(tmp_path / "nope.json")
    p = tmp_path / "bin.json"
    p.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(ReportError, match=str(p).replace("\\", "\\\\")):
        load_report(p)
    with pytest.raises(ReportError):
        load_report(tmp_path)  # a directory


def test_kernel_rule_no_cli_imports_or_prints():
    import ast
    import inspect
    tree = ast.parse(inspect.getsource(diff))
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            names.add((node.module or "").split(".")[0])
        elif isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            assert node.func.id not in {"print", "exit", "quit"}
    assert not names & {"click", "rich", "sys", "sympy"}


def test_families_under_evidence_are_keyed_by_family():
    """The reduction test writes its families under ``evidence.families``."""
    def rep(verdict):
        r = make_report()
        for m in r["models"]:
            red = m["tests"]["reduction"]
            red["evidence"] = {"families": red.pop("families")}
        r["models"][2]["tests"]["reduction"]["evidence"]["families"]["vel"]["verdict"] = verdict
        return r

    result = diff_reports(rep("not_flat"), rep("inconclusive"))
    keys = [(c.model, c.test, c.family, c.what) for c in result.changes]
    assert keys == [("pendulum", "reduction", "vel", "verdict")]
    assert result.changes[0].kind == "regression"


def test_an_incomplete_new_report_is_a_regression():
    old, new = make_report(), make_report()
    new["complete"] = False
    new["interrupted"] = "interrupted (Ctrl-C)"
    result = diff_reports(old, new)
    assert [(c.kind, c.what) for c in result.changes] == [("regression", "complete")]
    assert "Ctrl-C" in result.changes[0].message and exit_code(result) == 1
    back = diff_reports(new, old)
    assert [(c.kind, c.what) for c in back.changes] == [("improvement", "complete")]


# ---------------------------------------------------------------- issue 13: strictness


def _write(tmp_path, name, report):
    path = tmp_path / name
    path.write_text(json.dumps(report))
    return path


def _cli(*args):
    from click.testing import CliRunner
    from flatcli.cli import main
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def test_diff_refuses_a_report_with_duplicate_model_entries(tmp_path):
    old = make_report()
    new = make_report()
    twin = copy.deepcopy(find(new["models"], "pendulum"))
    twin["path"], twin["verdict"] = "models/other/pendulum.yaml", "flat"
    new["models"].append(twin)
    r = _cli("diff", _write(tmp_path, "old.json", old), _write(tmp_path, "new.json", new))
    assert r.exit_code == 2
    line = r.stderr.strip()
    assert "\n" not in line and "new.json" in line and "pendulum" in line
    assert "models/pendulum.yaml" in line and "models/other/pendulum.yaml" in line
    with pytest.raises(ReportError):
        diff_reports(old, new)


def test_reports_differing_only_by_seed_are_no_no_change(tmp_path):
    old, new = make_report(), make_report()
    new["seed"] = 7
    r = _cli("diff", _write(tmp_path, "old.json", old), _write(tmp_path, "new.json", new))
    assert r.exit_code == 0 and "No changes." not in r.stdout
    assert "seed" in r.stdout and "input" in r.stdout
    md = _cli("diff", tmp_path / "old.json", tmp_path / "new.json", "--format", "markdown").stdout
    assert "### Inputs changed" in md and "No changes." not in md
    assert _cli("diff", tmp_path / "old.json", tmp_path / "new.json", "--fail-on", "change").exit_code == 1


@pytest.mark.parametrize("field,value", [("options", {"points": 5}), ("tool", {"name": "flatcli", "version": "9"})])
def test_other_options_or_version_are_inputs_changed(field, value):
    new = make_report()
    new[field] = value
    (c,) = diff_reports(make_report(), new).changes
    assert c.kind == "input" and c.what in ("options", "flatcli_version")


def test_a_changed_model_content_is_an_input_change():
    new = make_report()
    find(new["models"], "pendulum")["sha256"] = "cd" * 32
    (c,) = diff_reports(make_report(), new).changes
    assert (c.kind, c.model, c.what, c.new) == ("input", "pendulum", "sha256", ["cd" * 32])


def test_diff_table_shows_both_flat_output_lists_in_full_outside_a_terminal(tmp_path):
    old, new = make_report(), make_report()
    for m in new["models"]:
        if m["name"] == "al08_car":
            m["flat_output"] = ["y", "x"]
            m["tests"]["reduction"]["flat_output"] = ["y", "x"]
    new["models"][0]["name"] = "a_model_with_a_rather_long_name_that_would_be_cut_in_eighty_columns"
    r = _cli("diff", _write(tmp_path, "old.json", old), _write(tmp_path, "new.json", new), "--fail-on", "never")
    assert r.exit_code == 0
    assert "[x, y]" in r.stdout and "[y, x]" in r.stdout           # no markup interpretation
    assert "regression" in r.stdout and "…" not in r.stdout           # no truncation
    assert "a_model_with_a_rather_long_name_that_would_be_cut_in_eighty_columns" in r.stdout
    assert max(len(line) for line in r.stdout.splitlines()) <= 200
