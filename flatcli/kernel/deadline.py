"""The job's time budget, seen from inside a test: where the test is, and the safe points where it stops.

A job run with ``--timeout T`` runs in a forked child process (:mod:`flatcli.runner`).  Killing the
child at T leaves only the verdict ``timeout``: nothing says what the test was doing.  So the child
also :func:`arm` s a *soft* deadline a little before T (:func:`soft_deadline`).  No signal and no
asynchronous exception is involved: the kernel's loops call :func:`check` at points where an
exception is safe (every generic evaluation, every charged simplification, every derived-flag
level, every case, every phase boundary), and past the soft deadline it raises
:class:`TimeBudgetReached`.  The runner turns that into an ``inconclusive`` result naming the bound
and the phase the test had reached (the phases a test declares with :func:`phase`), or into the
``flat`` result the test had already sent, its parameterization cut short.  A bound reached is never
a verdict.  A computation that reaches no safe point before T is killed as before (``timeout``).

The exception derives from BaseException (like KeyboardInterrupt) so that the tests' own
``except Exception`` guards (display-only simplifications) do not swallow it.

This module imports nothing from flatcli (kernel and checks both use it); outside a job with a
timeout nothing is armed and :func:`check` is a comparison with None.
"""
from __future__ import annotations

import contextlib
import time
from typing import Iterator, List, Optional

#: the soft deadline fires this long before ``--timeout``: 10 % of it, at least MIN and at most MAX seconds
#: (and never before half of it): the test needs the rest to unwind and send its result
SOFT_MARGIN_SHARE = 0.1
SOFT_MARGIN_MIN = 1.0
SOFT_MARGIN_MAX = 2.0

_PHASES: List[str] = []
_DEADLINE: List[Optional[float]] = [None]       # time.monotonic() of the soft deadline, None: not armed


class TimeBudgetReached(BaseException):
    """The job's soft deadline passed (raised by :func:`check` at a safe point); ``phase``: where the
    test was (:func:`current_phase` at that moment: the phases unwind with the exception)."""

    def __init__(self, phase: str = ""):
        super().__init__(phase)
        self.phase = phase


def soft_deadline(timeout: float) -> float:
    """Seconds after the job's start at which its soft deadline fires (1 s -> 0.5, 4 -> 3, 20 -> 18,
    60 -> 58)."""
    margin = min(SOFT_MARGIN_MAX, max(SOFT_MARGIN_MIN, SOFT_MARGIN_SHARE * timeout))
    return max(timeout - margin, timeout / 2)


def arm(seconds: Optional[float]) -> None:
    """Start a job: forget the phases; past ``seconds`` from now (None: never), :func:`check` raises."""
    _PHASES.clear()
    _DEADLINE[0] = None if seconds is None else time.monotonic() + seconds


def disarm() -> None:
    """Remove the armed deadline: later safe points (:func:`check`) never raise."""
    _DEADLINE[0] = None


def check() -> None:
    """A safe point: raise TimeBudgetReached once the armed deadline has passed (at every later safe
    point too, until :func:`disarm`: a guard that swallowed it does not make the test run on)."""
    deadline = _DEADLINE[0]
    if deadline is not None and time.monotonic() > deadline:
        raise TimeBudgetReached(current_phase())


@contextlib.contextmanager
def phase(description: str) -> Iterator[None]:
    """Declare that the test is inside ``description`` (nested phases are joined by " › "); entering
    and leaving a phase are safe points."""
    check()
    _PHASES.append(description)
    try:
        yield
    finally:
        _PHASES.pop()


def current_phase() -> str:
    """The phases the test is in, outermost first ("" when it declared none)."""
    return " › ".join(_PHASES)


def stopped_by_time_budget(result: dict) -> bool:
    """Whether a result (as a report dict) was stopped by its job's time budget (it then depends on
    the machine, not only on the mathematics)."""
    return "time_budget" in ((result or {}).get("assumptions") or {})
