"""The job's time budget, seen from inside a test: where the test is, and the exception that ends it.

A job run with ``--timeout T`` runs in a forked child process (:mod:`flatcli.runner`).  Killing the
child at T leaves only the verdict ``timeout``: nothing says what the test was doing.  So the child
also arms a *soft* deadline a little before T (:func:`soft_deadline`); when it passes,
:class:`TimeBudgetReached` is raised in the computation, and the runner turns it into an
``inconclusive`` result that names the bound and the phase the test had reached (the phases a test
declares with :func:`phase`), or into the ``flat`` result the test had already sent, its
parameterization cut short.  A bound reached is never a verdict.

The exception derives from BaseException (like KeyboardInterrupt) so that the tests' own
``except Exception`` guards (display-only simplifications) do not swallow it.  Raised
asynchronously it can still land in a finalizer, where Python ignores it: the runner then raises it
again shortly after, and the hard kill at T remains the last resort (verdict ``timeout``).

This module imports nothing from flatcli; the tests use it without knowing about processes.
"""
from __future__ import annotations

import contextlib
from typing import Iterator, List

#: the soft deadline fires this long before ``--timeout``: 10 % of it, at least MIN and at most MAX seconds
#: (and never before half of it): the test needs the rest to unwind and send its result
SOFT_MARGIN_SHARE = 0.1
SOFT_MARGIN_MIN = 0.5
SOFT_MARGIN_MAX = 2.0

_PHASES: List[str] = []


class TimeBudgetReached(BaseException):
    """The job's soft deadline passed (raised asynchronously by the runner's alarm); ``phase``: where
    the test was when it fired (:func:`current_phase` at that moment: the phases unwind with it)."""

    def __init__(self, phase: str = ""):
        super().__init__(phase)
        self.phase = phase


def stopped_by_time_budget(result: dict) -> bool:
    """Whether a result (as a report dict) was stopped by its job's time budget (it then depends on
    the machine, not only on the mathematics)."""
    return "time_budget" in ((result or {}).get("assumptions") or {})


def soft_deadline(timeout: float) -> float:
    """Seconds after the job's start at which its soft deadline fires (1 s -> 0.5, 4 -> 3.5, 20 -> 18,
    60 -> 58)."""
    margin = min(SOFT_MARGIN_MAX, max(SOFT_MARGIN_MIN, SOFT_MARGIN_SHARE * timeout))
    return max(timeout - margin, timeout / 2)


@contextlib.contextmanager
def phase(description: str) -> Iterator[None]:
    """Declare that the test is inside ``description`` (nested phases are joined by " › ")."""
    _PHASES.append(description)
    try:
        yield
    finally:
        _PHASES.pop()


def current_phase() -> str:
    """The phases the test is in, outermost first ("" when it declared none)."""
    return " › ".join(_PHASES)


def reset_phases() -> None:
    """Forget the phases (a new job starts)."""
    _PHASES.clear()
