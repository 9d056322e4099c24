import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
ACCEPTANCE = ROOT.parent / "shared" / "acceptance"


@pytest.fixture
def acceptance_model():
    """Load an acceptance model (skipped where ../shared is absent) with its file values substituted."""
    from flatcli.loader import load_model

    def load(name):
        path = ACCEPTANCE / f"{name}.yaml"
        if not path.exists():
            pytest.skip("../shared/acceptance is not available")
        m = load_model(str(path))
        return m.substitute(m.default_point())
    return load


def _stopped_by_the_limit(res, timeout) -> bool:
    """A test result stopped by ``--timeout``: killed at the limit (``timeout``), or stopped by its
    time budget at a safe point before it (``inconclusive`` naming the bound and the phase)."""
    limit = res["assumptions"].get("limit") == {"timeout_seconds": float(timeout)}
    if res["verdict"] == "timeout":
        return limit and "--timeout" in res["reason"]
    budget = res["assumptions"].get("time_budget") or {}
    return (res["verdict"] == "inconclusive" and limit and "time budget" in res["reason"]
            and budget.get("soft_deadline_seconds", 0) < float(timeout))


@pytest.fixture
def stopped_by_the_limit():
    return _stopped_by_the_limit
