"""The four flatness tests.  Each module exposes ``check(model, options) -> CheckResult``.

``model`` has the parameter values of the grid point already substituted;
parameters without value remain symbolic (generic).
"""
from __future__ import annotations

import dataclasses
import functools
import importlib
from typing import Callable, Dict, Optional

from ..model import TEST_NAMES
from ..kernel.deadline import phase
from ..kernel.seeds import seed_sympy
from .parameterization import with_parameterization

_MODULES = {"derived": "derived", "reduction": "reduction", "ruled": "ruled", "smith": "smith"}


def get_check(name: str) -> Callable:
    """The ``check`` function of a test (imported lazily: workers import what they run).

    A ``flat`` result also gets the parameterization x = φ(y, ...), u = ψ(y, ...)
    of its flat output where sympy can solve for it (checked by substitution;
    :mod:`flatcli.checks.parameterization`).
    """
    return functools.partial(_check_and_parameterize, name)


#: tests that run on a model's reduced form when it has one: the ruled test decides a mechanics
#: model driven by forces on the momenta form (Rouchon 1992 §3.3), where the Euler-Lagrange form,
#: affine in the forces, is always ruled
REDUCED_FORM_TESTS = frozenset({"ruled"})


def _check_and_parameterize(name: str, model, options):
    return run_check(name, model, options)


def run_check(name: str, model, options, before_parameterization: Optional[Callable] = None):
    """The pipeline of one test on one model point: the form it runs on (the reduced form for
    :data:`REDUCED_FORM_TESTS` when the model has one), the check, then for a ``flat`` result
    the parameterization of its flat output (fed the check's sympy objects, dropped from the
    result it returns), and the form recorded in the evidence.

    ``before_parameterization(result)`` is called between the check and the parameterization
    (the runner sends a provisional result from there, so that a time limit hit while
    parameterizing keeps the verdict)."""
    target = model.reduced if model.reduced is not None and name in REDUCED_FORM_TESTS else model
    seed_sympy(options.seed)          # sympy's own random choices: the same whatever ran before
    with phase(f"the {name} test"):
        result = importlib.import_module(f"{__name__}.{_MODULES[name]}").check(target, options)
    if target.form:
        # the report says which form of the system each test ran on (issue 16)
        result = dataclasses.replace(result, evidence={**result.evidence, "model_form": target.form})
    if before_parameterization is not None:
        before_parameterization(result.for_transport())
    with phase("the parameterization of the flat output"):
        # fed the check's own sympy output and explicit system, which then stay in the job
        return with_parameterization(target, result, options).for_transport()


def available_tests() -> Dict[str, str]:
    """The tests by name, {test: module}, in the order of TEST_NAMES."""
    return {t: _MODULES[t] for t in TEST_NAMES}
