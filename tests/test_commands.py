"""The command bodies of flatcli.commands run without click: they write through a Ui and
return exit codes or raise CommandError (only cli.py prints or exits)."""
import json
import os

import pytest

from flatcli.commands import EXIT_FINDINGS, EXIT_MODEL, EXIT_OK, EXIT_USAGE, CommandError
from flatcli.commands.diff import diff
from flatcli.commands.explain import explain
from flatcli.commands.validate import validate

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
GOLDEN = os.path.join(ROOT, "tests", "golden", "models.json")
DATA = os.path.join(ROOT, "tests", "data")


class Recorder:
    """A Ui that keeps what a command writes."""

    def __init__(self):
        self.notes, self.lines, self.documents = [], [], []

    def note(self, line):
        self.notes.append(line)

    def out(self, line):
        self.lines.append(line)

    def write(self, renderer, document, output=None):
        self.documents.append((renderer.kind, renderer.fmt, output,
                               None if renderer.terminal else renderer.text(document)))

    def write_text(self, text, output=None):
        self.documents.append(("text", None, output, text))

    def progress(self, total, per_model):
        raise AssertionError("no batch here")


def test_validate_says_ok_lines_and_load_errors():
    ui = Recorder()
    assert validate([os.path.join(DATA, "chain3.yaml")], False, ui) == EXIT_OK
    assert ui.lines == [f"{os.path.join(DATA, 'chain3.yaml')}: ok (chain3, explicit)"] and ui.notes == []
    ui = Recorder()
    with pytest.raises(CommandError) as exc:
        validate([os.path.join(DATA, "no_such.yaml")], False, ui)
    assert exc.value.code == EXIT_MODEL and "no such file or directory" in str(exc.value)


def test_diff_writes_through_its_renderer_and_returns_the_exit_code(tmp_path):
    changed = json.load(open(GOLDEN))
    changed["models"][0]["verdict"] = "error"
    new = tmp_path / "new.json"
    new.write_text(json.dumps(changed))
    ui = Recorder()
    assert diff(GOLDEN, str(new), "json", "regression", ui) == EXIT_FINDINGS
    kind, fmt, output, text = ui.documents[0]
    assert (kind, fmt, output) == ("diff", "json", None) and json.loads(text)["counts"]["regression"] == 1
    assert diff(GOLDEN, str(new), "markdown", "never", Recorder()) == EXIT_OK
    with pytest.raises(CommandError) as exc:
        diff(GOLDEN, str(tmp_path / "missing.json"), "table", "regression", Recorder())
    assert exc.value.code == EXIT_USAGE and "no such report file" in str(exc.value)


def test_explain_of_a_report_and_of_no_matching_entry():
    ui = Recorder()
    assert explain(GOLDEN, "mi_unicycle", {}, "text", [], None, None, 0, None, ui) == EXIT_OK
    assert ui.documents[0][:3] == ("explain", "text", None) and ui.documents[0][3].startswith("mi_unicycle")
    with pytest.raises(CommandError, match="no result for model nope") as exc:
        explain(GOLDEN, "nope", {}, "text", [], None, None, 0, None, Recorder())
    assert exc.value.code == EXIT_USAGE
