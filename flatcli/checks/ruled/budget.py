"""A wall-clock budget for the symbolic routes of the ruled test (elimination, Gröbner bases).

A sympy computation cannot be interrupted from inside the process without raising an
exception asynchronously (which :mod:`flatcli.runner` rules out: it can land in a finalizer),
so a route that may blow up runs in a forked child process that the parent kills at the
deadline; the child returns its result (or its exception) pickled through a pipe.  The child
also arms a plain ``SIGALRM`` with the *default* action a little after the deadline: it ends
the child even if the parent died first (no handler, no exception in the computation).

Where ``fork`` is missing the route runs in-process, without a bound.  In a multi-threaded
process (a Dask worker) the child could in principle block on a lock another thread held at
the fork, as with the runner's forked jobs; it is then killed at the deadline like any slow
route (an ``inconclusive`` naming the route, never a wrong verdict).
"""
from __future__ import annotations

import os
import pickle
import signal
import time
from typing import Any, Callable, Tuple

from ...childproc import fork_and_read

GRACE_SECONDS = 1.0     # the child's own alarm fires this long after the parent's deadline


class OutOfTime(Exception):
    """The route did not finish before the deadline (the message says which route)."""


def run_before(deadline: float, what: str, fn: Callable[..., Any], *args) -> Any:
    """``fn(*args)`` if it finishes before ``deadline`` (``time.monotonic()``), else OutOfTime.

    An exception raised by ``fn`` is raised here again (it must be picklable)."""
    remaining = deadline - time.monotonic()
    if remaining <= 0:
        raise OutOfTime(f"{what}: not started, the time budget was used up")
    if not hasattr(os, "fork"):
        return fn(*args)
    data, killed, _ = fork_and_read(lambda wfd: _child(wfd, remaining, fn, args), deadline)
    if killed:
        raise OutOfTime(f"{what}: not finished within the time budget")
    try:
        kind, value = pickle.loads(data)
    except Exception:
        raise OutOfTime(f"{what}: the child process ended without a result") from None
    if kind == "raise":
        raise value
    return value


def _child(wfd: int, remaining: float, fn, args) -> None:
    try:
        signal.signal(signal.SIGALRM, signal.SIG_DFL)
        signal.setitimer(signal.ITIMER_REAL, remaining + GRACE_SECONDS)
        try:
            out: Tuple[str, Any] = ("ok", fn(*args))
        except BaseException as exc:          # sent to the parent, raised there
            out = ("raise", exc)
        try:
            data = pickle.dumps(out)
        except Exception as exc:
            data = pickle.dumps(("raise", RuntimeError(f"unpicklable result of the route: {exc!r}")))
        with os.fdopen(wfd, "wb") as fh:
            fh.write(data)
    finally:
        os._exit(0)


