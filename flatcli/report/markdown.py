"""The markdown format (GitHub-flavoured): pull-request comments of ``flatcli diff`` (tables of the
changes) and of ``flatcli explain`` (formulas as ``$$ ... $$`` math blocks, by :mod:`flatcli.report.latex`)."""
from __future__ import annotations

import re
from typing import Any, Iterator, List, Mapping, Sequence, Tuple

from .. import diff
from ..explain import explanation, point_text
from .latex import latex_of, math_rows


# ---------------------------------------------------------------- diff

def _md_cell(text: str) -> str:
    """Table cell: pipes escaped; text with markdown syntax in a code span
    (intraword underscores, as in ``not_flat``, are plain text in GFM)."""
    text = text.replace("|", "\\|").replace("\n", " ").replace("`", "'")
    markup = any(ch in text for ch in "*[]<>\\~") or re.search(r"(^|\W)_|_(\W|$)", text)
    return f"`{text}`" if markup else text


def _md_table(rows: List[Tuple[str, ...]]) -> List[str]:
    lines = ["| " + " | ".join(diff.TABLE_COLUMNS) + " |", "|" + "---|" * len(diff.TABLE_COLUMNS)]
    lines += ["| " + " | ".join(_md_cell(x) for x in row) + " |" for row in rows]
    return lines


def render_diff(result) -> Iterator[str]:
    """``flatcli diff`` as a pull-request comment (of a :class:`flatcli.diff.DiffResult`): a heading
    with counts, a table of regressions, a table of the other changes (changes and improvements),
    a table of the inputs that changed."""
    n = result.counts()
    lines = [f"## flatcli diff: {n['regression']} regression(s), {n['change']} change(s), "
             f"{n['improvement']} improvement(s), {n['input']} input(s) changed", ""]
    if not result.has_changes:
        yield "\n".join(lines + ["No changes.", ""])
        return
    rows = diff.table_rows(result)
    regress = [r for r in rows if r[0] == "regression"]
    other = [r for r in rows if r[0] in ("change", "improvement")]
    inputs = [r for r in rows if r[0] == "input"]
    if regress:
        lines += ["### Regressions", ""] + _md_table(regress) + [""]
    if other:
        lines += ["### Other changes", ""] + _md_table(other) + [""]
    if inputs:
        lines += ["### Inputs changed", ""] + _md_table(inputs) + [""]
    yield "\n".join(lines)


# ---------------------------------------------------------------- explain

def _md_escape(text: str) -> str:
    """Markdown's inline syntax characters of ``text`` escaped."""
    return re.sub(r"([\\`*_|<>\[\]])", r"\\\1", str(text))


def render_explanation(entries: Sequence[Mapping[str, Any]]) -> Iterator[str]:
    """``flatcli explain`` as markdown for pull-request comments; formulas as ``$$ ... $$`` math blocks."""
    yield explanation(entries, _markdown_head, _markdown_test,
                      lambda f: [f"- finding ({f.get('kind')}): {_md_escape(f.get('message'))}"])


def _markdown_head(entry: Mapping[str, Any]) -> List[str]:
    point = point_text(entry.get("point", {}))
    head = f"**{entry.get('verdict')}**" + (f", decided by `{entry['decided_by']}`" if entry.get("decided_by") else "")
    if entry.get("flat_output"):
        head += ", flat output " + ", ".join(f"${latex_of(y)}$" for y in entry["flat_output"])
    return [f"### {_md_escape(entry.get('name'))}" + (f" ({_md_escape(point)})" if point else ""), "", head, ""]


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
            out += [f"    {row.replace(' = ', ' &= ', 1)} \\\\" for row in math_rows(p)]
            out.append("    \\end{aligned}")
            out.append("    $$")
            out.append("")
            out += [f"    branch: {_md_escape(b)}" for b in p.get("branches") or []]
        else:
            out.append(f"  - parameterization not found: {_md_escape(p.get('reason', ''))}")
    return out
