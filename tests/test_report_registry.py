"""The one registry of output formats (issue 14, item 5): ``report.renderer(kind, fmt)`` serves
``check``, ``diff`` and ``explain``; only ``cli.py`` prints or exits."""
import ast
import importlib
import json
import os

import click
import pytest

from flatcli import cli, report
from flatcli.diff import diff_reports, load_report
from flatcli.explain import select_entries
from flatcli.report import UnknownFormat, formats, renderer

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden", "models.json")


def test_each_kind_lists_its_formats_default_first():
    assert formats("report") == ("table", "json", "junit")
    assert formats("diff") == ("table", "json", "markdown")
    assert formats("explain") == ("text", "markdown", "latex")


def test_an_unknown_format_or_kind_names_what_there_is():
    with pytest.raises(UnknownFormat, match=r"no format 'latex' for a diff \(formats: table, json, markdown\)"):
        renderer("diff", "latex")
    with pytest.raises(UnknownFormat, match=r"kinds: report, diff, explain"):
        renderer("poster", "json")


def test_every_registered_format_is_a_module_with_the_kinds_function():
    for kind, function in report.KINDS.items():
        for fmt in formats(kind):
            module = importlib.import_module(f"flatcli.report.{fmt}")
            assert callable(getattr(module, function)), (kind, fmt)


@pytest.mark.parametrize("command, kind", [("check", "report"), ("diff", "diff"), ("explain", "explain")])
def test_the_commands_offer_exactly_the_registered_formats(command, kind):
    option = next(p for p in cli.main.commands[command].params if p.name == "fmt")
    assert isinstance(option.type, click.Choice)
    assert tuple(option.type.choices) == formats(kind) and option.default == formats(kind)[0]


def test_a_terminal_format_gives_a_renderable_and_no_text():
    table = renderer("diff", "table")
    assert table.terminal and not renderer("diff", "json").terminal
    result = diff_reports(load_report(GOLDEN), load_report(GOLDEN))
    assert str(table.render(result)) == "No changes."
    with pytest.raises(TypeError, match="not text"):
        table.text(result)


def test_diff_and_explain_renderers_of_the_golden_report():
    golden = load_report(GOLDEN)
    changed = json.loads(json.dumps(golden))
    changed["models"][0]["verdict"] = "timeout"
    result = diff_reports(golden, changed)
    data = json.loads(renderer("diff", "json").text(result))
    assert data["counts"]["regression"] == 1 and data["changes"][0]["new"] == "timeout"
    assert "### Regressions" in renderer("diff", "markdown").text(result)
    entries = select_entries(golden, "mi_unicycle")
    assert renderer("explain", "text").text(entries).startswith("mi_unicycle")
    assert renderer("explain", "markdown").text(entries).startswith("### mi\\_unicycle")
    assert renderer("explain", "latex").text(entries).startswith(r"\subsection*{mi\_unicycle")


def test_the_streamed_json_report_is_the_whole_report_rendered(tmp_path):
    from flatcli.checks.options import CheckOptions
    from flatcli.report.spool import ReportSpool, SpooledReport
    golden = load_report(GOLDEN)
    spool = ReportSpool()
    for seq, entry in enumerate(golden["models"][:5]):
        spool.add(seq, entry, {f"{entry['name']}|{{}}|derived": 0.5 + seq})
    header = report.report_header([], CheckOptions(), timing=True, total_seconds=1.0)
    document = SpooledReport(spool, header)
    text = renderer("report", "json").text(document)
    assert text == report.render_json(document.report())
    assert [m["name"] for m in json.loads(text)["models"]] == [m["name"] for m in golden["models"][:5]]
    assert renderer("report", "junit").text(document).startswith('<?xml version="1.0" encoding="utf-8"?>')
    spool.close()


def test_only_the_cli_prints_imports_click_or_exits():
    package = os.path.join(ROOT, "flatcli")
    offenders = []
    for folder, _, names in os.walk(package):
        for name in names:
            path = os.path.join(folder, name)
            if not name.endswith(".py") or path == os.path.join(package, "cli.py"):
                continue
            with open(path, encoding="utf-8") as fh:
                tree = ast.parse(fh.read())
            for node in ast.walk(tree):
                imported = [a.name for a in node.names] if isinstance(node, ast.Import) else \
                    [node.module or ""] if isinstance(node, ast.ImportFrom) else []
                called = node.func if isinstance(node, ast.Call) else None
                if any(m.split(".")[0] == "click" for m in imported) or \
                        (isinstance(called, ast.Name) and called.id in ("print", "exit")) or \
                        (isinstance(called, ast.Attribute) and called.attr == "exit"
                         and isinstance(called.value, ast.Name) and called.value.id == "sys"):
                    offenders.append(f"{os.path.relpath(path, ROOT)}:{node.lineno}")
    assert offenders == []
