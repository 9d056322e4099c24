"""What the commands read: the model files of the paths given (discovered, loaded, one
model per name)."""
from __future__ import annotations

import os
import re
from typing import Dict, List, Sequence, Tuple

from ..loader import discover, load_model
from ..model import ModelError
from . import EXIT_MODEL, CommandError, Ui


class InputError(Exception):
    """A path that names no model (missing, or a folder without model files): one line, exit 3."""


def discover_models(paths: Sequence[str]) -> List[str]:
    """The model files of ``paths``; :class:`InputError` for a path that does not
    exist or contains no model file."""
    files: List[str] = []
    for path in paths:
        if not os.path.exists(path):
            raise InputError(f"{path}: no such file or directory")
        found = discover([path])
        if not found:
            raise InputError(f"{path}: no model file (*.yaml, *.yml) in this folder")
        files += [f for f in found if f not in files]
    return files


def name_location(path: str) -> str:
    """``path:line:col`` of the top-level ``name:`` value of a model file (``path`` if not found)."""
    try:
        with open(path, encoding="utf-8") as fh:
            for number, line in enumerate(fh, 1):
                match = re.match(r"name\s*:\s*", line)
                if match:
                    return f"{path}:{number}:{match.end() + 1}"
    except (OSError, UnicodeDecodeError):
        pass
    return path


def load_all(paths: Sequence[str]) -> Tuple[list, List[Dict[str, str]]]:
    """Loaded models and load errors.  Of two files with the same model name the
    first (in discovery order) is kept and the other is a load error naming both."""
    models, errors = [], []
    by_name: Dict[str, str] = {}
    for f in discover_models(paths):
        try:
            model = load_model(f)
        except ModelError as exc:
            errors.append({"path": f, "message": str(exc)})
            continue
        if model.name in by_name:
            errors.append({"path": f, "message": f"{name_location(f)}: duplicate model name {model.name!r}, "
                                                 f"already used by {name_location(by_name[model.name])}"})
            continue
        by_name[model.name] = f
        models.append(model)
    return models, errors


def load_reporting(paths: Sequence[str], ui: Ui) -> Tuple[list, List[Dict[str, str]]]:
    """(models, errors) of :func:`load_all`, each load error said on its own line; a path that
    does not exist ends the command (:class:`CommandError`, exit 3)."""
    try:
        models, errors = load_all(paths)
    except InputError as exc:
        raise CommandError(str(exc), EXIT_MODEL) from None
    for e in errors:
        ui.note(e["message"])
    return models, errors
