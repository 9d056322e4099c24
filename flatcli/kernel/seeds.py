"""Seeds of the random points a test draws besides the oracle's own: one function of the user's
``--seed`` and a named purpose, so that two purposes never share a stream by accident and every
offset is written down in one place.  (The values are those the tests used before they were named
here: reports stay byte-identical.)"""
from __future__ import annotations

from typing import Optional

import sympy.core.random as sympy_random

#: purpose -> offset added to the user's seed
OFFSETS = {
    "reduction.conditions": 7919,          # coordinate points of the obstruction conditions (lam.py)
    "reduction.last_output.symbolic": 29,  # symbolic points of the last output's 1-form (output.py)
    "reduction.last_output.unknowns": 31,  # fixed values of the unknowns for that 1-form
    "reduction.last_output.points": 37,    # its coordinate points
    "reduction.case.parameters": 43,       # random parameter values below the root of a case tree
    "reduction.case.parameters_again": 47, # a second, independent set of them
    "derived.xflat.nearby": 53,            # the cluster of nearby points of the x-flat search (derived_xflat.py)
    "derived.configuration": 61,           # points of the configuration flat output search (derived_config.py)
    "sympy": 59,                           # sympy's own generator (factorization), seed_sympy
}

#: purposes with one seed per sample index: seed · INDEX_STRIDE + index
INDEXED = frozenset({"ruled.direction", "ruled.definite_combination"})
INDEX_STRIDE = 1000003


def purpose_seed(seed: int, purpose: str, index: Optional[int] = None) -> int:
    """The seed of ``purpose`` for the user's ``seed`` (``index``: the sample, for an indexed purpose)."""
    if purpose in INDEXED:
        if index is None:
            raise ValueError(f"the purpose {purpose!r} needs a sample index")
        return seed * INDEX_STRIDE + index
    return seed + OFFSETS[purpose]


def seed_sympy(seed: int) -> None:
    """Seed sympy's module-level random generator, which its multivariate factorization (Wang's
    algorithm: random evaluation points) and its assumption queries draw from.  Unseeded, it starts
    from os.urandom and moves with everything the process computed before, so that one ``factor``
    of an export took seconds alone and over ten minutes after other tests.  Called at the start of
    each test pipeline and of an export: the same work whatever ran before (results are unique
    factorizations either way; only the time and the search order depended on it)."""
    sympy_random.seed(purpose_seed(seed, "sympy"))
