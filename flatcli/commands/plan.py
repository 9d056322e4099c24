"""``flatcli plan``: a motion from X0 to XF in time T by polynomials in the flat output, then
simulated (:mod:`flatcli.plan`, the plan extra: importing this module needs numpy and scipy).

The body of the ``plan`` command, moved as it was from ``cli.py``."""
from __future__ import annotations

import json
from typing import List, Mapping, Optional, Sequence

from .. import plan as planner
from ..cache import write_atomic
from . import EXIT_FINDINGS, EXIT_OK, CommandError, OptionError, Ui
from .export import generated_module


def plan(path: str, start: List[float], end: List[float], T: float, inputs: Optional[List[float]],
         plot_path: Optional[str], output: Optional[str], model_name: Optional[str], selected: Sequence[str],
         overrides: Mapping[str, list], timeout, report_path: Optional[str], ui: Ui) -> int:
    """Plan from the state ``start`` to ``end`` (missing trailing states are 0) in time ``T``, with
    the inputs at the ends ``inputs`` (2m numbers, or m for both; None: 0, rest to rest); the plan
    as JSON samples to ``output``, its figure to ``plot_path``, one line on stdout."""
    _, maps, text = generated_module(path, model_name, selected, overrides, timeout, report_path, "python", ui)
    n, m = len(maps.states), len(maps.inputs)
    if len(start) > n or len(end) > n:
        raise OptionError(f"at most {n} states ({', '.join(s.name for s in maps.states)})")
    inputs = inputs if inputs is not None else [0.0] * m
    if len(inputs) == m:
        inputs = inputs * 2
    if len(inputs) != 2 * m:
        raise OptionError(f"{m} or {2 * m} numbers expected", param_hint="--inputs-at-ends")
    mod = planner.load_generated(text)
    start = start + [0.0] * (n - len(start))
    end = end + [0.0] * (n - len(end))
    try:
        result = planner.make_plan(mod, start, end, T, inputs[:m], inputs[m:])
    except planner.PlanError as exc:
        raise CommandError(f"{maps.name}: {exc}", EXIT_FINDINGS) from None
    data = planner.plan_json(mod, result, T)
    if output:
        write_atomic(output, json.dumps(data, sort_keys=True, indent=1) + "\n")
    if plot_path:
        planner.plot_plan(mod, result, plot_path)
    ui.out(f"{maps.name}: flat output {', '.join(mod.FLAT_OUTPUT)}; planned {T:g} s from "
           f"{_pairs(mod.STATES, start)} to {_pairs(mod.STATES, end)}; simulated end-state error "
           f"{result.end_error:.3g} (relative)")
    return EXIT_OK


def _pairs(names, values) -> str:
    return "(" + ", ".join(f"{k}={v:g}" for k, v in zip(names, values)) + ")"
