"""flatcli explain (issue 17 item 1): reason, theorem and parameterization of every result."""
import json
import os

import pytest
from click.testing import CliRunner

from flatcli import explain as X
from flatcli.cli import main
from flatcli.report import renderer
from flatcli.report.latex import latex_of

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden", "models.json")


@pytest.fixture(scope="module")
def golden():
    with open(GOLDEN, encoding="utf-8") as fh:
        return json.load(fh)


def _run(*args):
    return CliRunner().invoke(main, ["explain", *args], catch_exceptions=False)


def _found(golden):
    return [(m, t, r["evidence"]["parameterization"]) for m in golden["models"] for t, r in sorted(m["tests"].items())
            if (r.get("evidence") or {}).get("parameterization", {}).get("found")]


def test_text_has_every_model_reason_and_parameterization(golden):
    res = _run(GOLDEN)
    assert res.exit_code == 0
    for m in golden["models"]:
        assert m["name"] in res.output
        for r in m["tests"].values():
            assert " ".join(r["reason"].split()) in res.output
    for m, _, p in _found(golden):
        for state, formula in p["x"].items():
            assert f"      {state} = {formula}" in res.output


def test_markdown_has_math_blocks_for_every_found_parameterization(golden):
    res = _run(GOLDEN, "--format", "markdown")
    assert res.exit_code == 0
    assert res.output.count("\\begin{aligned}") == len(_found(golden)) > 0
    assert res.output.count("### ") == len(golden["models"])
    missed = [r["evidence"]["parameterization"] for m in golden["models"] for r in m["tests"].values()
              if "parameterization" in (r.get("evidence") or {}) and not r["evidence"]["parameterization"]["found"]]
    # a parameterization that was not found says why (none is missing in the golden report today)
    assert res.output.count("parameterization not found: ") == len(missed)


def test_markdown_says_why_a_parameterization_was_not_found(tmp_path, golden):
    one = json.loads(json.dumps(golden))
    model = next(m for m in one["models"] if m["tests"].get("derived", {}).get("evidence", {}).get("parameterization"))
    model["tests"]["derived"]["evidence"]["parameterization"] = {"found": False, "reason": "sympy gave up"}
    path = tmp_path / "one.json"
    path.write_text(json.dumps(one))
    res = _run(str(path), "--format", "markdown")
    assert res.exit_code == 0 and "parameterization not found: sympy gave up" in res.output


def test_latex_uses_sympys_printer_and_dots_for_derivatives(golden):
    res = _run(GOLDEN, "--format", "latex", "--model", "mi_unicycle")
    assert res.exit_code == 0
    assert res.output.count("\\subsection*{") == 1
    assert "\\begin{align*}" in res.output
    assert "w &= \\dot{Y}_{1}" in res.output
    assert "\\frac{" in res.output


def test_point_selects_one_grid_point(golden):
    res = _run(GOLDEN, "--model", "si_flexible_joint", "--point", "k=1")
    assert res.exit_code == 0
    assert res.output.count("si_flexible_joint (k=1)") == 1 and "k=10" not in res.output
    bad = _run(GOLDEN, "--model", "si_flexible_joint", "--point", "k=7")
    assert bad.exit_code == 2 and "no result" in bad.output


def test_a_model_file_is_checked_then_explained(tmp_path):
    out = tmp_path / "car.md"
    res = _run(os.path.join(ROOT, "models", "mi_unicycle.yaml"), "--test", "derived", "--format", "markdown",
               "-o", str(out))
    assert res.exit_code == 0 and res.output == ""
    text = out.read_text(encoding="utf-8")
    assert "**flat**, decided by `derived`" in text and "\\begin{aligned}" in text


def test_short_reason_is_cut_between_words():
    long = "word " * 40
    entry = {"decided_by": "derived", "tests": {"derived": {"verdict": "flat", "reason": long + "end"}}}
    short = X.short_reason(entry, limit=23)
    assert short.endswith(" \u2026") and len(short) <= 25
    assert all(w == "word" for w in short[:-2].split())
    entry["tests"]["derived"]["reason"] = "short reason"
    assert X.short_reason(entry) == "short reason"


def test_latex_of_an_unreadable_string_is_verbatim():
    assert latex_of("__import__('os')") .startswith("\\texttt{")
    assert latex_of("Y1''/Y1'") == "\\frac{\\ddot{Y}_{1}}{\\dot{Y}_{1}}"


def test_check_table_has_a_reason_column_wrapped_at_words():
    res = CliRunner().invoke(main, ["check", os.path.join(ROOT, "models", "si_quadratic_nonflat.yaml"),
                                    "--test", "derived", "--jobs", "1", "-q"], catch_exceptions=False)
    assert "reason" in res.output
    cells = " ".join(line.split("\u2502")[-3].strip() for line in res.output.splitlines() if line.count("\u2502") > 3)
    assert "is not integrable" in cells and "(condition 2 of Theorem 9" in cells


def test_a_chain_parameterization_shows_its_where_rows():
    p = {"found": True, "flat_symbols": {"Y1": "x"}, "x": {"x": "Y1", "th": "atan(W1)"}, "u": {"w": "W2"},
         "where": [["W1", "Y1''/Y1'"], ["W2", "Y1'''"]], "branches": ["th: atan"], "notation": "n", "check": "c"}
    entry = {"name": "m", "point": {}, "verdict": "flat", "decided_by": "derived", "flat_output": ["x"],
             "findings": [], "tests": {"derived": {"verdict": "flat", "reason": "r", "theorem": "t",
                                                   "flat_output": ["x"], "evidence": {"parameterization": p}}}}
    text = renderer("explain", "text").text([entry])
    assert text.index("W1 = Y1''/Y1'") < text.index("th = atan(W1)") and "branch: th: atan" in text
    latex = renderer("explain", "latex").text([entry])
    assert "W_{1} &= \\frac{\\ddot{Y}_{1}}{\\dot{Y}_{1}}" in latex and "w &= W_{2}" in latex
