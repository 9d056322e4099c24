"""``flatcli validate``: model files checked against format v1 only (no analysis)."""
from __future__ import annotations

from typing import Sequence

from . import EXIT_MODEL, EXIT_OK, Ui
from .inputs import load_reporting


def validate(paths: Sequence[str], equations: bool, ui: Ui) -> int:
    """One ``ok`` line per model that loads (a load error is said on stderr, exit 3); the
    equations of a ``mechanics:`` block (and of its momenta form), or of every model with
    ``equations``."""
    models, errors = load_reporting(paths, ui)
    for m in models:
        ui.out(f"{m.path}: ok ({m.name}, {m.kind})")
        for form in [m] + ([m.reduced] if m.reduced is not None else []):
            if equations or form.form:
                if form.form:
                    ui.out(f"  {form.form}:")
                for line in form.equation_lines():
                    ui.out(f"    {line}")
    return EXIT_MODEL if errors else EXIT_OK
