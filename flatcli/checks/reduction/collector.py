"""The cyclic garbage collector paused while a case tree is explored (Rathinam-Sluis 1995 §3).

The case tree keeps long-lived, acyclic caches: per symbolic point the Q(λ) value of every DAG node
(:class:`~flatcli.checks.reduction.lam.PointStore`), per GF(p) point the value of every node
(:class:`~flatcli.kernel.dag_oracle.DagOracle`), and the hash-consed nodes, derivatives and free
symbols of :class:`~flatcli.kernel.restrict.Differ`.  For the 3D rigid body of §4.2 they hold
16 million container objects (1.5 million LazyFrac values with their polynomials): every full
collection re-traverses them all and finds almost nothing to free (measured: 21 of 81 CPU s in 24
full collections, about 190 000 objects collected in the whole check).  Reference counting still
frees every acyclic object as soon as it is dropped.

How the block ends matters for a job with ``--timeout``
(:mod:`flatcli.kernel.deadline`).  On a normal exit the caller has already dropped the caches
(``Family.release``), so the collector resumes over a small heap.  On an exception (the soft
deadline's :class:`~flatcli.kernel.deadline.TimeBudgetReached`, Ctrl-C, a memory error) the caches
are still held by the exception's frames; re-enabling the collector over them made its next
collection traverse every object allocated in the block -- in a child forked from a large pytest
process, with gen-2 collections over the parent's heap as well, 0.9 s after the soft deadline was
measured (0.1-0.3 s without the pause), so a job at ``--timeout 5`` (soft deadline 4 s) was killed
at 5 s instead of reporting.  So on the time budget's exception the block's caches are parked (``keep``: held here until the next
block starts, so that dropping the exception's frames does not free millions of objects one by one:
1.3 s wall at a 40 s deadline was measured, the margin before ``--timeout`` is 1-2 s; a job stopped
by its time budget is a forked child that exits right after reporting; a memory error or Ctrl-C
frees them at once, the result needs the memory), on every exception the objects allocated in the
block are moved to the collector's permanent generation (:func:`gc.freeze`: no traversal; only
reference cycles among them are never collected), and then the collector resumes.  It stays off if
it was off.
"""
from __future__ import annotations

import contextlib
import gc
from typing import Iterator, List, Sequence

from ...kernel.deadline import TimeBudgetReached

#: the caches of the last block stopped by the time budget (released when the next block starts)
_PARKED: List[object] = []


@contextlib.contextmanager
def collector_paused(keep: Sequence[object] = ()) -> Iterator[None]:
    """Disable automatic cyclic garbage collection inside the block (restored on exit); on an
    exception the block's objects are frozen first, and on the time budget's, ``keep`` (the block's
    caches) is parked (module docstring)."""
    _PARKED.clear()
    was_enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    except BaseException as exc:
        if isinstance(exc, TimeBudgetReached):
            _PARKED.extend(keep)
        if was_enabled:
            gc.freeze()
        raise
    finally:
        if was_enabled:
            gc.enable()
