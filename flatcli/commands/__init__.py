"""The bodies of the commands: one module per command (``check``, ``diff``, ``explain``,
``export``, ``plan``, ``validate``), each with one function that :mod:`flatcli.cli` calls
once its options are parsed.

A command never prints or exits: it writes through the :class:`Ui` the CLI passes in
(lines on stderr, documents by their renderer of :mod:`flatcli.report`, the progress of
a batch), returns the exit code, and raises :class:`CommandError` (a one-line ``error:``
and an exit code) or :class:`OptionError` (a bad option value found once the model is
known) for the CLI to report.
"""
from __future__ import annotations

from typing import Any, Dict, Optional, Protocol

EXIT_OK, EXIT_FINDINGS, EXIT_USAGE, EXIT_MODEL = 0, 1, 2, 3
#: Default of ``check --max-jobs``: a bigger sweep is refused unless asked for (issue 18).
MAX_JOBS_DEFAULT = 10_000


class CommandError(Exception):
    """A command that cannot go on: ``error: <message>`` on stderr (nothing for an empty
    message: the command said why already), exit ``code``."""

    def __init__(self, message: str, code: int):
        super().__init__(message)
        self.code = code


class OptionError(Exception):
    """A bad option value (a usage error, exit 2) that shows only once the model is known;
    ``param_hint`` names the option (None: the message names it)."""

    def __init__(self, message: str, param_hint: Optional[str] = None):
        super().__init__(message)
        self.param_hint = param_hint


class Progress(Protocol):
    """The progress of a batch: told of every finished job, closed at the end."""

    def update(self, job, result) -> None:
        """Called once per finished job with its result."""

    def close(self) -> None:
        """Called once after the last job."""


class Ui(Protocol):
    """What a command writes to, implemented by :mod:`flatcli.cli` (the only module that prints)."""

    def note(self, line: str) -> None:
        """One line on stderr."""

    def out(self, line: str) -> None:
        """One line on stdout."""

    def write(self, renderer, document: Any, output: Optional[str] = None) -> None:
        """``document`` by ``renderer`` (:func:`flatcli.report.renderer`) to the file ``output``
        (atomically) or, without one, to stdout."""

    def write_text(self, text: str, output: Optional[str] = None) -> None:
        """``text`` to the file ``output`` (atomically) or, without one, to stdout."""

    def progress(self, total: int, per_model: Dict[tuple, int]) -> Progress:
        """The progress reporter of a batch of ``total`` jobs, ``per_model[(path, name)]`` per model."""
