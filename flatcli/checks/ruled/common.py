"""Names, exceptions and report pieces shared by the modules of the ruled-manifold test."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

from ...kernel.generic import GenericPoint
from ...model import Model
from ...result import singular_set
from ..common import genericity_block
from ..options import CheckOptions

TEST = "ruled"
THEOREM_5 = "ruled-manifold criterion (Rouchon 1992 Thm 5 / Sluis 1993)"
THEOREM_6 = "higher-order ruled-manifold criterion (Rouchon 1992 Thm 6)"
MIN_POINTS = 3           # a verdict from random points is confirmed on at least this many
MAX_TRIES = 40           # point indices tried before giving up on regular points
MAX_SYMBOLIC_KERNEL = 8  # largest n for which ruling directions are also given symbolically
BUDGET_SECONDS = 8.5     # wall clock of one ruled test; the symbolic routes stop (by name) past it
GRACE_SECONDS = 0.5      # the whole test is stopped this long after the budget (its routes stop first)

REAL_PROVED = "proved"          # a direction's "real" field: a real solution was exhibited
REAL_NOT_PROVED = "not proved"  # directions exist over C; no real one was found or excluded


class Skip(Exception):
    """This point is not usable (singular); the message says why."""


class Unsupported(Exception):
    """The exact procedure does not apply to this model (message says why)."""


#: How the ruled test uses its points (the genericity block's rule).
RULED_RULE = ("verdict confirmed at every regular random exact point; a direction set is discarded only when "
              "it has no complex point or provably no real point (finite sets: Sturm count of univariate "
              "eliminants; any set: a definite combination of the second-order forms), the latter only at "
              "real points and without symbolic parameters; a direction counts as a ruling only when a real "
              "one is exhibited")


def evaluations(points: Sequence[dict]) -> str:
    """How the values at the certified real points were obtained, for a reason ("exact rational
    arithmetic and/or certified interval arithmetic")."""
    return " and ".join(sorted({"exact rational arithmetic" if p["evaluation"].startswith("exact") else
                                "certified interval arithmetic" for p in points}))


def needed_points(options: CheckOptions) -> int:
    """The number of regular points the ruled test requires (at least MIN_POINTS)."""
    return max(MIN_POINTS, options.points)


def assumptions(options: CheckOptions, model: Model, singular: Sequence[str] = (), extra: Optional[dict] = None):
    """The assumptions block of a ruled-test result: genericity rule and seed, singular set and symbolic
    parameters (with ``extra`` added).
    """
    out = {
        "genericity": genericity_block(options.seed, needed_points(options), RULED_RULE),
        "singular_set": singular_set(list(singular)),
        "symbolic_parameters": sorted(s.name for s in model.symbolic_parameters()),
    }
    if extra:
        out.update(extra)
    return out


@dataclass
class PointResult:
    """The record of one regular point of {F = 0}: its values, the λ-conditions on the direction, and the
    ruling direction found (or the definite second-order form that excluded every real one).
    """
    index: int
    coordinates: Dict[str, str]
    circle: Dict[str, List[str]]
    conditions: List[str]
    truncated: bool
    direction: Optional[dict]
    second_order: Optional[dict] = None   # the definite form that excluded every real direction


@dataclass
class Outcome:
    """The points of the ruled test (regular and skipped), the order r of the model, whether parametric."""
    points: List[PointResult] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    order: int = 1
    parametric: bool = False


def point_record(gp: GenericPoint) -> Tuple[Dict[str, str], Dict[str, List[str]]]:
    """The point's coordinate values and circle points as report strings (sorted by name)."""
    coords = {k: str(v) for k, v in sorted(gp._values.items())}
    circ = {k: [str(c), str(s)] for k, (c, s) in sorted(gp._circle.items())}
    return coords, circ
