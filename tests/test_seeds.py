"""Seeds of the tests' own random points: one function of (--seed, purpose)."""
import pytest

from flatcli.kernel.seeds import INDEXED, OFFSETS, purpose_seed


def test_every_purpose_has_its_own_stream():
    seeds = {purpose_seed(0, p) for p in OFFSETS}
    assert len(seeds) == len(OFFSETS) and 0 not in seeds      # none is the oracle's own seed
    assert purpose_seed(5, "reduction.conditions") == 5 + OFFSETS["reduction.conditions"]


def test_indexed_purposes_need_the_sample_index():
    p = sorted(INDEXED)[0]
    assert purpose_seed(2, p, 7) != purpose_seed(2, p, 8) != purpose_seed(3, p, 7)
    with pytest.raises(ValueError, match="sample index"):
        purpose_seed(2, p)
    with pytest.raises(KeyError):
        purpose_seed(2, "no such purpose")
