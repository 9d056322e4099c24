"""The LaTeX format: ``flatcli explain --format latex`` (a fragment for a paper or notes), and the
LaTeX of a report's expression strings that the markdown format's math blocks share.

Expression strings of a report are read back only through the whitelist parser
(:func:`flatcli.parser.parse_expression`), never ``sympify``: a report file is untrusted
input like a model file (DESIGN §3).
"""
from __future__ import annotations

import re
from typing import Any, Iterator, List, Mapping, Sequence

import sympy

from ..explain import explanation, parameterization_rows, point_text
from ..model import Location, ModelError
from ..parser import parse_expression

_NAME = re.compile(r"[A-Za-z_][A-Za-z_0-9]*")
_FUNCTIONS = {"sin", "cos", "tan", "atan", "atan2", "asin", "acos", "sinh", "cosh", "tanh", "exp", "log",
              "sqrt", "Abs", "sign", "asinh", "acosh", "atanh", "pi", "E", "I", "re", "im"}


def latex_name(name: str) -> str:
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
        return r"\texttt{%s}" % latex_escape(text)
    symbol_names = {s: latex_name(s.name) for s in expr.free_symbols}
    return sympy.latex(expr, symbol_names=symbol_names)


def latex_escape(text: str) -> str:
    """``text`` with LaTeX's special characters escaped (for text mode)."""
    for a, b in (("\\", r"\textbackslash{}"), ("_", r"\_"), ("%", r"\%"), ("&", r"\&"), ("#", r"\#"),
                 ("$", r"\$"), ("{", r"\{"), ("}", r"\}"), ("^", r"\^{}"), ("~", r"\~{}")):
        text = text.replace(a, b)
    return text


def math_rows(p: Mapping[str, Any]) -> List[str]:
    """``lhs = rhs`` LaTeX rows of a found parameterization."""
    rows = []
    for _, name, formula in parameterization_rows(p):
        rows.append(f"{latex_name(name)} = {latex_of(formula)}")
    return rows


def render_explanation(entries: Sequence[Mapping[str, Any]]) -> Iterator[str]:
    """``flatcli explain`` as a LaTeX fragment (needs ``amsmath``): a subsection per model point,
    formulas by sympy's printer."""
    yield explanation(entries, _latex_head, _latex_test, tail=lambda entry: [r"\end{itemize}"])


def _latex_head(entry: Mapping[str, Any]) -> List[str]:
    point = point_text(entry.get("point", {}))
    return [r"\subsection*{%s}" % latex_escape(str(entry.get("name")) + (f" ({point})" if point else "")),
            r"Verdict: \textbf{%s}" % latex_escape(str(entry.get("verdict")))
            + (r", decided by \texttt{%s}." % latex_escape(entry["decided_by"]) if entry.get("decided_by") else "."),
            r"\begin{itemize}"]


def _latex_test(name: str, f: Mapping[str, Any]) -> List[str]:
    out = [r"\item \texttt{%s}: \textbf{%s}" % (latex_escape(name), latex_escape(f["verdict"]))
           + (". " + latex_escape(f["reason"]) if f["reason"] else "")]
    if f["theorem"]:
        out.append(r"  \\ Theorem: %s" % latex_escape(f["theorem"]))
    if f["singular_set"]:
        out.append(r"  \\ Holds off: " + ", ".join(f"${latex_of(s)} = 0$" for s in f["singular_set"]))
    if f["flat_output"]:
        out.append(r"  \\ Flat output: " + ", ".join(f"${latex_of(y)}$" for y in f["flat_output"]))
    p = f["parameterization"]
    if isinstance(p, dict):
        if p.get("found"):
            out.append(r"  \begin{align*}")
            out += [f"    {row.replace(' = ', ' &= ', 1)} \\\\" for row in math_rows(p)]
            out.append(r"  \end{align*}")
            out += [r"  Branch: %s\\" % latex_escape(b) for b in p.get("branches") or []]
        else:
            out.append(r"  \\ Parameterization not found: %s" % latex_escape(p.get("reason", "")))
    return out
