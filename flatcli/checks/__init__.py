"""The four flatness tests.  Each module exposes ``check(model, options) -> CheckResult``.

``model`` has the parameter values of the grid point already substituted;
parameters without value remain symbolic (generic).
"""
from __future__ import annotations

import functools
import importlib
from typing import Callable, Dict

from ..model import TEST_NAMES

_MODULES = {"derived": "derived", "reduction": "reduction", "ruled": "ruled", "smith": "smith"}


def get_check(name: str) -> Callable:
    """The ``check`` function of a test (imported lazily: workers import what they run).

    A ``flat`` result also gets the parameterization x = φ(y, ...), u = ψ(y, ...)
    of its flat output where sympy can solve for it (checked by substitution;
    :mod:`flatcli.checks.parameterization`).
    """
    return functools.partial(_check_and_parameterize, name)


def _check_and_parameterize(name: str, model, options):
    result = importlib.import_module(f"{__name__}.{_MODULES[name]}").check(model, options)
    from .parameterization import attach_parameterization
    attach_parameterization(model, result, options)
    return result


def available_tests() -> Dict[str, str]:
    return {t: _MODULES[t] for t in TEST_NAMES}
