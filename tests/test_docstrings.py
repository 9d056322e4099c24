"""Every public function, class and method of flatcli has a docstring (issue 14, item 6).

Public: a module-level function or class, or a method of a module-level class, whose name has
no leading underscore (methods of private classes count too).  The two parameterization modules
are being rewritten by another change and are checked there.
"""
import ast
import pathlib

import pytest

ROOT = pathlib.Path(__file__).resolve().parent.parent / "flatcli"
SKIPPED: set = set()        # files exempt from the rule (none)


def missing_docstrings(source: str):
    """The public definitions of ``source`` without a docstring, as qualified names."""
    tree = ast.parse(source)
    out = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            if not node.name.startswith("_") and ast.get_docstring(node) is None:
                out.append(node.name)
        if isinstance(node, ast.ClassDef):
            for member in node.body:
                if (isinstance(member, (ast.FunctionDef, ast.AsyncFunctionDef))
                        and not member.name.startswith("_") and ast.get_docstring(member) is None):
                    out.append(f"{node.name}.{member.name}")
    return out


def test_the_checker_finds_a_missing_docstring():
    source = ('def f():\n    """Doc."""\n\ndef g():\n    pass\n\nclass _P:\n    def m(self):\n'
              '        return 1\n\n    def _h(self):\n        pass\n\ndef _private():\n    pass\n')
    assert missing_docstrings(source) == ["g", "_P.m"]


def _modules():
    files = sorted(ROOT.rglob("*.py"))
    assert files
    return [f for f in files if f.relative_to(ROOT).as_posix() not in SKIPPED]


@pytest.mark.parametrize("path", _modules(), ids=lambda p: p.relative_to(ROOT).as_posix())
def test_public_definitions_have_docstrings(path):
    assert missing_docstrings(path.read_text(encoding="utf-8")) == []
