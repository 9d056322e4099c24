"""``flatcli explain``: a report read as text, markdown or LaTeX (issue 17, item 1).

For every model point and test: the verdict, the theorem that justifies it (DESIGN §2),
the reason or obstruction, the singular set the verdict holds off, the certified flat
output and its parameterization x = A(y, ..., y^(K)), u = B(y, ..., y^(K+1))
(:mod:`flatcli.checks.parameterization`; Fliess-Levine-Martin-Rouchon 1995, Def. 1).

Pure functions of a JSON report (the ``flatcli-report/1`` dictionary): no printing,
no click, no rich.  Expression strings of a report are read back only through the
whitelist parser (:func:`flatcli.parser.parse_expression`), never ``sympify``: a
report file is untrusted input like a model file.
"""
from __future__ import annotations

import re
from fractions import Fraction
from typing import Any, Dict, Iterable, List, Mapping, Optional, Sequence

import sympy

from .model import TEST_NAMES, Location, ModelError
from .parser import parse_expression

FORMATS = ("text", "markdown", "latex")
#: Characters of the short reason shown in ``check``'s table (cut at a word boundary).
SHORT_REASON_CHARS = 80
_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
_FUNCTIONS = {"sin", "cos", "tan", "atan", "atan2", "asin", "acos", "sinh", "cosh", "tanh", "exp", "log",
              "sqrt", "Abs", "sign", "asinh", "acosh", "atanh", "pi", "E", "I", "re", "im"}


def select_entries(report: Mapping[str, Any], model: Optional[str] = None,
                   point: Optional[Mapping[str, str]] = None) -> List[Mapping[str, Any]]:
    """The report's model points, of model ``model`` and at ``point`` (a subset of its
    parameter values, compared as exact strings or numbers) when given; report order."""
    def same(a: str, b: str) -> bool:
        try:
            return Fraction(str(a)) == Fraction(str(b))
        except (ValueError, ZeroDivisionError):
            return str(a) == str(b)

    out = []
    for entry in report.get("models", []):
        if model is not None and entry.get("name") != model:
            continue
        if point and not all(k in entry.get("point", {}) and same(entry["point"][k], v) for k, v in point.items()):
            continue
        out.append(entry)
    return out


def deciding_result(entry: Mapping[str, Any]) -> Optional[Mapping[str, Any]]:
    """The test result that says why the combined verdict is what it is: the deciding test,
    else the first test (in TEST_NAMES order) with the combined verdict, else the first test run."""
    tests = entry.get("tests", {})
    if entry.get("decided_by") in tests:
        return tests[entry["decided_by"]]
    ordered = [t for t in TEST_NAMES if t in tests] + sorted(t for t in tests if t not in TEST_NAMES)
    for t in ordered:
        if tests[t].get("verdict") == entry.get("verdict"):
            return tests[t]
    return tests[ordered[0]] if ordered else None


def short_reason(entry: Mapping[str, Any], limit: int = SHORT_REASON_CHARS) -> str:
    """The reason of :func:`deciding_result`, cut after whole words to at most ``limit``
    characters (an ellipsis says so); empty when no test ran."""
    result = deciding_result(entry)
    text = " ".join(str((result or {}).get("reason") or "").split())
    if len(text) <= limit:
        return text
    cut = text[:limit + 1]
    cut = cut[:cut.rfind(" ")] if " " in cut else text[:limit]
    return cut.rstrip(" ,;:(") + " \u2026"


def _point_text(point: Mapping[str, str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(point.items()))


def _facts(result: Mapping[str, Any]) -> Dict[str, Any]:
    """What the renderers show of one test result (missing parts are None)."""
    evidence = result.get("evidence") or {}
    assumptions = result.get("assumptions") or {}
    cert = evidence.get("certificate") if isinstance(evidence.get("certificate"), dict) else None
    limit = assumptions.get("limit") if isinstance(assumptions.get("limit"), dict) else None
    return {"verdict": result.get("verdict", ""), "theorem": result.get("theorem") or "",
            "reason": result.get("reason") or "", "singular_set": list(assumptions.get("singular_set") or []),
            "flat_output": result.get("flat_output"), "limit": limit,
            "certificate": cert.get("statement") if cert and cert.get("ok") else None,
            "parameterization": evidence.get("parameterization"),
            # a mechanics model: the form the test ran on and its derived equations (issue 16)
            "model_form": evidence.get("model_form"),
            "equations": (evidence.get("explicit_form") or evidence.get("equations") or None)
            if evidence.get("model_form") else None}


def _ordered_tests(entry: Mapping[str, Any]) -> List[str]:
    tests = entry.get("tests", {})
    return [t for t in TEST_NAMES if t in tests] + sorted(t for t in tests if t not in TEST_NAMES)


def _parameterization_rows(p: Mapping[str, Any]) -> List[tuple]:
    """(kind, name, formula) of a found parameterization: flat symbols, then states, then inputs."""
    rows = [("y", k, v) for k, v in sorted((p.get("flat_symbols") or {}).items())]
    rows += [("where", k, v) for k, v in p.get("where") or []]
    rows += [("x", k, v) for k, v in (p.get("x") or {}).items()]
    rows += [("u", k, v) for k, v in (p.get("u") or {}).items()]
    return rows


# ---------------------------------------------------------------- text

def render_text(entries: Sequence[Mapping[str, Any]]) -> str:
    """Plain text, one block per model point."""
    lines: List[str] = []
    for entry in entries:
        point = _point_text(entry.get("point", {}))
        lines.append(f"{entry.get('name')}" + (f" ({point})" if point else "") + f": {entry.get('verdict')}"
                     + (f", decided by {entry['decided_by']}" if entry.get("decided_by") else ""))
        if entry.get("flat_output"):
            lines.append(f"  flat output: {', '.join(entry['flat_output'])}")
        for f in entry.get("findings") or []:
            lines.append(f"  finding ({f.get('kind')}): {f.get('message')}")
        for t in _ordered_tests(entry):
            lines += _text_test(t, _facts(entry["tests"][t]))
        lines.append("")
    return "\n".join(lines)


def _text_test(name: str, f: Mapping[str, Any]) -> List[str]:
    out = [f"  [{name}] {f['verdict']}"]
    if f["reason"]:
        out.append(f"    reason: {f['reason']}")
    if f["theorem"]:
        out.append(f"    theorem: {f['theorem']}")
    if f["model_form"]:
        out.append(f"    ran on: {f['model_form']}")
        out += [f"      {e}" if "=" in e else f"      {e} = 0" for e in f["equations"] or []]
    if f["limit"]:
        out.append("    limit: " + ", ".join(f"{k} = {v}" for k, v in sorted(f["limit"].items())))
    if f["singular_set"]:
        out.append(f"    holds off the singular set: {'; '.join(str(s) + ' = 0' for s in f['singular_set'])}")
    if f["flat_output"]:
        out.append(f"    flat output: {', '.join(f['flat_output'])}")
    if f["certificate"]:
        out.append(f"    certificate: {f['certificate']}")
    p = f["parameterization"]
    if isinstance(p, dict):
        if p.get("found"):
            out.append("    parameterization (" + (p.get("notation") or "") + "):")
            out += [f"      {name_} = {formula}" for _, name_, formula in _parameterization_rows(p)]
            out += [f"      branch: {b}" for b in p.get("branches") or []]
            if p.get("check"):
                out.append(f"      checked: {p['check']}")
        else:
            out.append(f"    parameterization not found: {p.get('reason', '')}")
    return out


# ---------------------------------------------------------------- LaTeX / markdown math

def _latex_name(name: str) -> str:
    """LaTeX of a symbol name with the jet notation: Y1'' -> \\ddot{Y}_{1}, Y1''' -> Y_{1}^{(3)}."""
    base = name.rstrip("'")
    k = len(name) - len(base)
    m = re.fullmatch(r"([A-Za-z]+)_?(\d+)", base)
    head, sub = (m.group(1), m.group(2)) if m else (base, "")
    head = sympy.latex(sympy.Symbol(head))
    if k == 1:
        head = r"\dot{%s}" % head
    elif k == 2:
        head = r"\ddot{%s}" % head
    text = head + (f"_{{{sub}}}" if sub else "")
    return text + (f"^{{({k})}}" if k > 2 else "")


def latex_of(text: str) -> str:
    """LaTeX of a canonical expression string of a report (read with the whitelist parser;
    a string it refuses is shown verbatim in \\texttt)."""
    names = {n for n in _NAME.findall(text) if n not in _FUNCTIONS}
    table = {n: sympy.Symbol(n) for n in names}
    try:
        expr = parse_expression(text, table, Location("<report>", 1, 1), allow_derivatives=True)
    except ModelError:
        return r"\texttt{%s}" % _latex_escape(text)
    symbol_names = {s: _latex_name(s.name) for s in expr.free_symbols}
    return sympy.latex(expr, symbol_names=symbol_names)


def _latex_escape(text: str) -> str:
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"), ("#", r"\#"),
                 ("$", r"\$"), ("{", r"\{"), ("}", r"\}"), ("^", r"\^{}"), ("~", r"\~{}")):
        text = text.replace(a, b)
    return text


def _math_rows(p: Mapping[str, Any]) -> List[str]:
    """``lhs = rhs`` LaTeX rows of a found parameterization."""
    rows = []
    for _, name, formula in _parameterization_rows(p):
        rows.append(f"{_latex_name(name)} = {latex_of(formula)}")
    return rows


def _md_escape(text: str) -> str:
    return re.sub(r"([\\`*_|<>\[\]])", r"\\\1", str(text))


def render_markdown(entries: Sequence[Mapping[str, Any]]) -> str:
    """Markdown for pull-request comments; formulas as ``$$ ... $$`` math blocks."""
    lines: List[str] = []
    for entry in entries:
        point = _point_text(entry.get("point", {}))
        lines.append(f"### {_md_escape(entry.get('name'))}" + (f" ({_md_escape(point)})" if point else ""))
        lines.append("")
        head = f"**{entry.get('verdict')}**" + (f", decided by `{entry['decided_by']}`"
                                                if entry.get("decided_by") else "")
        if entry.get("flat_output"):
            head += ", flat output " + ", ".join(f"${latex_of(y)}$" for y in entry["flat_output"])
        lines.append(head)
        lines.append("")
        for f in entry.get("findings") or []:
            lines.append(f"- finding ({f.get('kind')}): {_md_escape(f.get('message'))}")
        for t in _ordered_tests(entry):
            lines += _markdown_test(t, _facts(entry["tests"][t]))
        lines.append("")
    return "\n".join(lines)


def _markdown_test(name: str, f: Mapping[str, Any]) -> List[str]:
    out = [f"- **{name}**: {f['verdict']}" + (f" \u2014 {_md_escape(f['reason'])}" if f["reason"] else "")]
    if f["theorem"]:
        out.append(f"  - theorem: {_md_escape(f['theorem'])}")
    if f["limit"]:
        out.append("  - limit: " + ", ".join(f"`{k}` = {v}" for k, v in sorted(f["limit"].items())))
    if f["singular_set"]:
        out.append("  - holds off the singular set: " + ", ".join(f"${latex_of(s)} = 0$" for s in f["singular_set"]))
    if f["flat_output"]:
        out.append("  - flat output: " + ", ".join(f"${latex_of(y)}$" for y in f["flat_output"]))
    p = f["parameterization"]
    if isinstance(p, dict):
        if p.get("found"):
            out.append("  - parameterization:")
            out.append("")
            out.append("    $$")
            out.append("    \\begin{aligned}")
            out += [f"    {row.replace(' = ', ' &= ', 1)} \\\\" for row in _math_rows(p)]
            out.append("    \\end{aligned}")
            out.append("    $$")
            out.append("")
            out += [f"    branch: {_md_escape(b)}" for b in p.get("branches") or []]
        else:
            out.append(f"  - parameterization not found: {_md_escape(p.get('reason', ''))}")
    return out


def render_latex(entries: Sequence[Mapping[str, Any]]) -> str:
    """A LaTeX fragment (needs ``amsmath``): a subsection per model point, formulas by sympy's printer."""
    lines: List[str] = []
    for entry in entries:
        point = _point_text(entry.get("point", {}))
        lines.append(r"\subsection*{%s}" % _latex_escape(str(entry.get("name")) + (f" ({point})" if point else "")))
        lines.append(r"Verdict: \textbf{%s}" % _latex_escape(str(entry.get("verdict")))
                     + (r", decided by \texttt{%s}." % _latex_escape(entry["decided_by"])
                        if entry.get("decided_by") else "."))
        lines.append(r"\begin{itemize}")
        for t in _ordered_tests(entry):
            lines += _latex_test(t, _facts(entry["tests"][t]))
        lines.append(r"\end{itemize}")
        lines.append("")
    return "\n".join(lines)


def _latex_test(name: str, f: Mapping[str, Any]) -> List[str]:
    out = [r"\item \texttt{%s}: \textbf{%s}" % (_latex_escape(name), _latex_escape(f["verdict"]))
           + (". " + _latex_escape(f["reason"]) if f["reason"] else "")]
    if f["theorem"]:
        out.append(r"  \\ Theorem: %s" % _latex_escape(f["theorem"]))
    if f["singular_set"]:
        out.append(r"  \\ Holds off: " + ", ".join(f"${latex_of(s)} = 0$" for s in f["singular_set"]))
    if f["flat_output"]:
        out.append(r"  \\ Flat output: " + ", ".join(f"${latex_of(y)}$" for y in f["flat_output"]))
    p = f["parameterization"]
    if isinstance(p, dict):
        if p.get("found"):
            out.append(r"  \begin{align*}")
            out += [f"    {row.replace(' = ', ' &= ', 1)} \\\\" for row in _math_rows(p)]
            out.append(r"  \end{align*}")
            out += [r"  Branch: %s\\" % _latex_escape(b) for b in p.get("branches") or []]
        else:
            out.append(r"  \\ Parameterization not found: %s" % _latex_escape(p.get("reason", "")))
    return out


RENDERERS = {"text": render_text, "markdown": render_markdown, "latex": render_latex}


def render(entries: Iterable[Mapping[str, Any]], fmt: str) -> str:
    """The entries in ``fmt`` (one of :data:`FORMATS`)."""
    return RENDERERS[fmt](list(entries))
