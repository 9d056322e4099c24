"""Options shared by all checks (frozen: part of the cache key of a job)."""
from __future__ import annotations

from dataclasses import dataclass

from ..kernel.generic import GenericOracle


@dataclass(frozen=True)
class CheckOptions:
    """The options of one job shared by every check: the seed, points per decision and the order bounds."""
    seed: int = 0
    points: int = 3                 # independent generic points per decision
    smith_max_order: int = 2        # degree bound of the unimodular M (Smith test)
    certificate_max_order: int = 6  # K bound of the flat-output certificate
    ruled_max_order: int = 4        # truncation of λ-expansions for non-polynomial p-dependence

    def oracle(self):
        """A new generic oracle with this seed and number of points."""
        return GenericOracle(seed=self.seed, points=self.points)
