"""What the derived-system checks share: the genericity block of a report, the explicit form
shown in the evidence, and the symbolic parameters of an explicit system."""
from __future__ import annotations

from typing import List

import sympy

from ..kernel.generic import GenericOracle
from ..kernel.jets import TIME, ExplicitSystem
from ..result import canonical
from .options import CheckOptions


def genericity(oracle: GenericOracle, options: CheckOptions) -> dict:
    """Seed, points, skipped and numeric points of the oracle's decisions, and the elementary
    atoms of the tower evaluated exactly (kernel/tower.py), when there are any."""
    tower = oracle.tower_atoms()
    return {"seed": options.seed, "points": options.points, "skipped_points": oracle.skipped,
            "numeric_fallbacks": oracle.numeric_fallbacks,
            "numeric_unstable_points": oracle.numeric_unstable, **({"tower": tower} if tower else {})}


def explicit_form(system: ExplicitSystem) -> List[str]:
    """The explicit system as report lines "x' = f" (canonical strings, in state order)."""
    return [f"{s}' = {canonical(e)}" for s, e in zip(system.states, system.f)]


def system_parameters(system: ExplicitSystem) -> List[sympy.Symbol]:
    """The symbols of the right-hand sides that are neither states, inputs nor time, sorted."""
    used = set().union(*(e.free_symbols for e in system.f)) if system.f else set()
    return sorted(used - set(system.states) - set(system.inputs) - {TIME}, key=lambda s: s.name)
