"""``flatcli export``: the flat maps of a model's certified flat output as a generated Python
module (:mod:`flatcli.export`); :func:`generated_module` also serves ``flatcli plan``."""
from __future__ import annotations

from typing import Mapping, Optional, Sequence

import sympy

from ..checks.options import CheckOptions
from ..diff import ReportError, load_report
from ..explain import select_entries
from ..export import ExportError, flat_maps, generate_module
from . import EXIT_FINDINGS, EXIT_OK, EXIT_USAGE, CommandError, Ui
from .inprocess import report_of_models
from .inputs import InputError, load_all


def _flat_entry(path: str, models, report, model_name: Optional[str], ui: Ui):
    """The report entry whose flat output is exported: of ``model_name`` (else the first model),
    flat, or else not flat but with an expected flat output that passed the certificate (said on
    stderr); no entry is an error (exit 2), no certified flat output an error (exit 1)."""
    entries = select_entries(report, models[0].name if models else model_name) if models else []
    if not entries:
        raise CommandError(f"{path}: no model{' ' + model_name if model_name else ''} with results", EXIT_USAGE)
    entry = entries[0]
    expected = entry.get("expect_certificate") or {}
    if entry["verdict"] != "flat" and expected.get("verdict") == "flat" and expected.get("flat_output"):
        ui.note(f"note: {entry['name']}: verdict {entry['verdict']}; using the model's expected flat output "
                f"{', '.join(expected['flat_output'])}, which passes the certificate")
        entry = dict(entry, verdict="flat", flat_output=expected["flat_output"])
    if entry["verdict"] != "flat" or not entry.get("flat_output"):
        raise CommandError(f"{entry['name']}: verdict {entry['verdict']}, no certified flat output "
                           f"(tests: {', '.join(sorted(entry['tests']))}); nothing to export", EXIT_FINDINGS)
    return entry


def generated_module(path: str, model_name: Optional[str], selected: Sequence[str], overrides: Mapping[str, list],
                     timeout, report_path: Optional[str], target: str, ui: Ui):
    """(model, FlatMaps, module text) of the flat output the ``selected`` tests find on the model
    file ``path`` (or ``report_path`` holds), at the parameter values ``overrides``; a model that
    is not flat or has no parameterization is a one-line error, exit 1."""
    options = CheckOptions()
    if report_path:
        try:
            models, _ = load_all([path])
            report = load_report(report_path)
        except (InputError, ReportError) as exc:
            raise CommandError(str(exc), EXIT_USAGE) from None
    else:
        models, report = report_of_models([path], selected, overrides, options, timeout, ui)
    models = [m for m in models if model_name in (None, m.name)]
    entry = _flat_entry(path, models, report, model_name, ui)
    values = {k: float(v[0]) for k, v in overrides.items()}
    point = dict(models[0].default_point())
    point.update({k: sympy.Rational(v) for k, v in entry["point"].items()})
    point.update({k: v[0] for k, v in overrides.items()})
    try:
        maps = flat_maps(models[0], entry["flat_output"], options.oracle(), options.certificate_max_order, values,
                         point)
    except ExportError as exc:
        raise CommandError(str(exc), EXIT_FINDINGS) from None
    return models[0], maps, generate_module(maps, target)


def export(path: str, target: str, output: Optional[str], model_name: Optional[str], selected: Sequence[str],
           overrides: Mapping[str, list], timeout, report_path: Optional[str], ui: Ui) -> int:
    """The generated module (flat maps for ``target``: ``python-control`` or ``python``) to
    ``output`` or stdout."""
    _, _, text = generated_module(path, model_name, selected, overrides, timeout, report_path, target, ui)
    ui.write_text(text, output)
    return EXIT_OK
