"""What the checks share: the genericity block of every test's assumptions (one set of keys), the
explicit form shown in the evidence, and the symbolic parameters of an explicit system."""
from __future__ import annotations

from typing import Dict, List, Sequence

import sympy

from ..kernel.generic import GenericOracle
from ..kernel.jets import TIME, ExplicitSystem
from ..result import canonical
from .options import CheckOptions


#: The keys of every genericity block, whatever the test (issue 14 item 3).  ``points``: the seeded
#: random points each generic decision is confirmed at (or requires); ``skipped_points``: points
#: rejected as singular (a vanishing denominator, a pole, no exact value) and replaced;
#: ``numeric_fallbacks`` / ``numeric_unstable_points``: decisions taken in floating point, points
#: dropped because a numeric rank changed with the precision; ``rule``: how the verdict uses the
#: points; ``tower``: the elementary atoms evaluated exactly (kernel/tower.py), [] when none.
GENERICITY_KEYS = ("numeric_fallbacks", "numeric_unstable_points", "points", "rule", "seed",
                   "skipped_points", "tower")

#: The rule of the tests that decide ranks, kernels and zero tests by values (Schwartz–Zippel).
VALUES_RULE = ("each rank, kernel and zero test is decided by exact evaluation mod p at seeded random "
               "points; a generic property is accepted only when it holds at every one of them")


def genericity_block(seed: int, points: int, rule: str = VALUES_RULE, skipped_points: int = 0,
                     numeric_fallbacks: int = 0, numeric_unstable_points: int = 0,
                     tower: Sequence[Dict[str, str]] = ()) -> dict:
    """The genericity block of a test's assumptions, with the keys :data:`GENERICITY_KEYS`."""
    return {"seed": seed, "points": points, "rule": rule, "skipped_points": skipped_points,
            "numeric_fallbacks": numeric_fallbacks, "numeric_unstable_points": numeric_unstable_points,
            "tower": list(tower)}


def genericity(oracle: GenericOracle, options: CheckOptions, rule: str = VALUES_RULE) -> dict:
    """The genericity block of the oracle's decisions: seed, points, skipped and numeric points, and
    the elementary atoms of the tower evaluated exactly (kernel/tower.py)."""
    return genericity_block(options.seed, options.points, rule, oracle.skipped, oracle.numeric_fallbacks,
                            oracle.numeric_unstable, oracle.tower_atoms())


def merged_genericity(blocks: Sequence[dict]) -> dict:
    """One genericity block for results merged from several runs (a reduction family's split jobs):
    the counts add up, the tower atoms are united, seed, points and rule are the first block's."""
    if not blocks:
        return {}
    out = dict(blocks[0])
    for key in ("skipped_points", "numeric_fallbacks", "numeric_unstable_points"):
        out[key] = sum(b.get(key, 0) for b in blocks)
    atoms = {(a["atom"], a["rule"]): a for b in blocks for a in b.get("tower", ())}
    out["tower"] = [atoms[k] for k in sorted(atoms)]
    return out


def explicit_form(system: ExplicitSystem) -> List[str]:
    """The explicit system as report lines "x' = f" (canonical strings, in state order)."""
    return [f"{s}' = {canonical(e)}" for s, e in zip(system.states, system.f)]


def system_parameters(system: ExplicitSystem) -> List[sympy.Symbol]:
    """The symbols of the right-hand sides that are neither states, inputs nor time, sorted."""
    used = set().union(*(e.free_symbols for e in system.f)) if system.f else set()
    return sorted(used - set(system.states) - set(system.inputs) - {TIME}, key=lambda s: s.name)
