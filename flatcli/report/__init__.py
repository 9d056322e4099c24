"""Reports and their formats: one module per output format, chosen through one registry.

Three kinds of document are written (DESIGN §4):

* ``report``: a check report (:class:`flatcli.report.spool.SpooledReport`; assembled by
  :mod:`flatcli.report.assemble`), written by ``flatcli check``;
* ``diff``: a :class:`flatcli.diff.DiffResult`, written by ``flatcli diff``;
* ``explain``: the report entries :func:`flatcli.explain.select_entries` picks, written by
  ``flatcli explain``.

A format is a module of this package (``json``, ``table``, ``junit``, ``markdown``,
``text``, ``latex``) with one function per kind it supports: ``render_report``,
``render_diff``, ``render_explanation``.  :func:`renderer` finds it; a renderer returns the
text in pieces (an iterator of strings, so that a big report streams), except a *terminal*
format (``table``), which returns a rich renderable that the CLI prints.  Format modules are
imported when chosen, so that rich is loaded only for a table.
"""
from __future__ import annotations

import importlib
from dataclasses import dataclass
from typing import Any, Dict, Optional, Tuple

from .assemble import build_report, entry_of_units, model_entry, point_order, report_header, report_options
from .json import render_json

__all__ = ["KINDS", "Renderer", "UnknownFormat", "build_report", "entry_of_units", "formats", "model_entry",
           "point_order", "render_json", "renderer", "report_header", "report_options"]

#: The kinds of document, and the function of a format module that renders each.
KINDS: Dict[str, str] = {"report": "render_report", "diff": "render_diff", "explain": "render_explanation"}


@dataclass(frozen=True)
class Renderer:
    """One format of one kind of document.

    ``width``: for a terminal format (a rich renderable, not text), the columns used when
    stdout is not a terminal (CI logs); None for a text format."""
    kind: str
    fmt: str
    width: Optional[int] = None

    @property
    def terminal(self) -> bool:
        """True when :meth:`render` gives a rich renderable for a terminal (not text)."""
        return self.width is not None

    def render(self, document) -> Any:
        """The document in this format: an iterator of text pieces, or a rich renderable
        (:attr:`terminal`)."""
        module = importlib.import_module(f"{__name__}.{self.fmt}")
        return getattr(module, KINDS[self.kind])(document)

    def text(self, document) -> str:
        """The whole text of a text format."""
        if self.terminal:
            raise TypeError(f"format {self.fmt!r} of {self.kind!r} gives a renderable for a terminal, not text")
        return "".join(self.render(document))


#: Every (kind, format), the default format of each kind first (the order of ``--format``'s choices).
_REGISTRY: Tuple[Renderer, ...] = (
    Renderer("report", "table", width=160), Renderer("report", "json"), Renderer("report", "junit"),
    Renderer("diff", "table", width=200), Renderer("diff", "json"), Renderer("diff", "markdown"),
    Renderer("explain", "text"), Renderer("explain", "markdown"), Renderer("explain", "latex"),
)


class UnknownFormat(ValueError):
    """A kind of document, or a format of one, that the registry does not hold."""


def formats(kind: str) -> Tuple[str, ...]:
    """The formats of documents of ``kind``, the default first."""
    if kind not in KINDS:
        raise UnknownFormat(f"no document kind {kind!r} (kinds: {', '.join(KINDS)})")
    return tuple(r.fmt for r in _REGISTRY if r.kind == kind)


def renderer(kind: str, fmt: str) -> Renderer:
    """The renderer of ``kind`` documents in format ``fmt``; :class:`UnknownFormat` names the
    formats ``kind`` supports."""
    for r in _REGISTRY:
        if r.kind == kind and r.fmt == fmt:
            return r
    raise UnknownFormat(f"no format {fmt!r} for a {kind} (formats: {', '.join(formats(kind))})")
