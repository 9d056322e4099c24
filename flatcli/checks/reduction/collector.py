"""The cyclic garbage collector paused while a case tree is explored (Rathinam-Sluis 1995 §3).

The case tree keeps long-lived, acyclic caches: per symbolic point the Q(λ) value of every DAG node
(:class:`~flatcli.checks.reduction.lam.PointStore`), per GF(p) point the value of every node
(:class:`~flatcli.kernel.dag_oracle.DagOracle`), and the hash-consed nodes, derivatives and free
symbols of :class:`~flatcli.kernel.restrict.Differ`.  For the 3D rigid body of §4.2 they hold
16 million container objects (1.5 million LazyFrac values with their polynomials): every full
collection re-traverses them all and finds almost nothing to free (measured: 21 of 81 CPU s in 24
full collections, about 190 000 objects collected in the whole check).  Reference counting still
frees every acyclic object as soon as it is dropped; the collector is restored on exit, whatever
the exit (a time limit included), and stays off if it was off.
"""
from __future__ import annotations

import contextlib
import gc


@contextlib.contextmanager
def collector_paused():
    """Disable automatic cyclic garbage collection inside the block (restored on exit)."""
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was_enabled:
            gc.enable()
