"""The plain-text format: ``flatcli explain`` (issue 17, item 1) on a terminal or in a log."""
from __future__ import annotations

from typing import Any, Iterator, List, Mapping, Sequence

from ..explain import explanation, parameterization_rows, point_text


def render_explanation(entries: Sequence[Mapping[str, Any]]) -> Iterator[str]:
    """``flatcli explain`` as plain text, one block per model point (the entries of
    :func:`flatcli.explain.select_entries`)."""
    yield explanation(entries, _text_head, _text_test,
                      lambda f: [f"  finding ({f.get('kind')}): {f.get('message')}"])


def _text_head(entry: Mapping[str, Any]) -> List[str]:
    point = point_text(entry.get("point", {}))
    lines = [f"{entry.get('name')}" + (f" ({point})" if point else "") + f": {entry.get('verdict')}"
             + (f", decided by {entry['decided_by']}" if entry.get("decided_by") else "")]
    if entry.get("flat_output"):
        lines.append(f"  flat output: {', '.join(entry['flat_output'])}")
    return lines


def _text_test(name: str, f: Mapping[str, Any]) -> List[str]:
    out = [f"  [{name}] {f['verdict']}"]
    out += [f"    {key}: {f[key]}" for key in ("reason", "theorem") if f[key]]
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
            out += [f"      {name_} = {formula}" for _, name_, formula in parameterization_rows(p)]
            out += [f"      branch: {b}" for b in p.get("branches") or []]
            if p.get("check"):
                out.append(f"      checked: {p['check']}")
        else:
            out.append(f"    parameterization not found: {p.get('reason', '')}")
    return out
