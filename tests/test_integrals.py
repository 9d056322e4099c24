"""kernel/integrals.py: the kernel functions of stacked rows from the echelon form of one block."""
import random

import sympy as sp

from flatcli.kernel.generic import PRIME
from flatcli.kernel.integrals import functions_of_vectors, kernel_functions, kernel_functions_within
from flatcli.kernel.packed_echelon import rref_mod


def _rows(rng, count, ncols, rank_cols):
    """Rows supported on the columns ``rank_cols`` (so the kernel holds every other column), with small
    entries (their kernel vectors reconstruct)."""
    return [[rng.randint(-3, 3) % PRIME if c in rank_cols else 0 for c in range(ncols)] for _ in range(count)]


def test_kernel_within_an_echelon_form_is_the_kernel_of_the_stacked_rows():
    """kernel_functions_within(rref(E), R) gives the very functions of kernel_functions(E + R), in the same
    canonical basis (one vector per free column, 0 at the other free columns), on random sparse rows."""
    rng = random.Random(7)
    basis = list(sp.symbols("b0:14"))
    for trial in range(30):
        E = _rows(rng, rng.randint(0, 9), 14, set(rng.sample(range(14), 8)))
        R = _rows(rng, rng.randint(0, 6), 14, set(rng.sample(range(14), 6)))
        echelon = rref_mod(E, 14, PRIME) if E else ([], [])
        expected = kernel_functions(E + R if E + R else [[0] * 14], basis)
        assert kernel_functions_within(echelon, R, basis) == expected, trial


def test_functions_of_vectors_drop_a_vector_that_does_not_reconstruct():
    x, y = sp.symbols("x y")
    half = (PRIME + 1) // 2                        # 1/2 mod p
    assert functions_of_vectors([[1, half], [1, 1234567890123456789]], [x, y]) == [x + y / 2]
