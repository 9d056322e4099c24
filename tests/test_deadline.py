"""The job's time budget seen from inside a test (flatcli.kernel.deadline) and what the runner,
the merge and the cache make of a result it stopped."""
from flatcli.cache import machine_dependent
from flatcli.checks.combined import expectation_findings
import pytest

from flatcli.kernel import deadline
from flatcli.kernel.deadline import TimeBudgetReached, current_phase, phase, soft_deadline, stopped_by_time_budget
from flatcli.checks.reduction.merge import merge_families
from flatcli.result import CheckResult
from flatcli.model import Expect
from flatcli.runner import budget_result


def test_soft_deadline_leaves_a_margin_before_the_timeout():
    assert soft_deadline(1) == 0.5
    assert soft_deadline(4) == 3
    assert soft_deadline(20) == 18
    assert soft_deadline(60) == 58
    assert all(t / 2 <= soft_deadline(t) < t for t in (0.1, 0.7, 3, 17, 1000))


def test_phases_nest_and_unwind():
    assert current_phase() == ""
    with phase("the reduction test"):
        with phase("family rope"):
            assert current_phase() == "the reduction test › family rope"
        assert current_phase() == "the reduction test"
    assert current_phase() == ""


def test_a_stopped_result_names_bound_and_phase_and_is_never_cached():
    r = budget_result("smith", 20.0, "the smith test › the Smith decomposition of P(F)").to_dict()
    assert r["verdict"] == "inconclusive" and r["flat_output"] is None
    assert "time budget" in r["reason"] and "Smith decomposition" in r["reason"] and "20 s" in r["reason"]
    assert r["assumptions"]["limit"] == {"timeout_seconds": 20.0}
    assert r["assumptions"]["time_budget"]["soft_deadline_seconds"] == 18
    assert stopped_by_time_budget(r) and machine_dependent(r)
    assert not machine_dependent({"verdict": "inconclusive", "assumptions": {}})


def _family(verdict, name, reason="r"):
    ev = {"families": {name: {"verdict": verdict}}}
    return CheckResult("reduction", verdict, "", reason, ["y"] if verdict == "flat" else None, ev,
                       {"singular_set": []})


def test_merge_keeps_a_flat_family_and_names_a_stopped_one():
    stopped = budget_result("reduction", 10.0, "the reduction test › family b")
    flat = merge_families("reduction", [("a", _family("flat", "a")), ("b", stopped)]).to_dict()
    assert flat["verdict"] == "flat" and flat["evidence"]["families"]["b"]["reason"] == stopped.reason
    undecided = merge_families("reduction", [("a", _family("inconclusive", "a")), ("b", stopped)]).to_dict()
    assert undecided["verdict"] == "inconclusive" and undecided["reason"].startswith("families b: stopped")
    assert stopped_by_time_budget(undecided) and undecided["assumptions"]["limit"] == {"timeout_seconds": 10.0}
    alone = merge_families("reduction", [("b", stopped), ("c", stopped)]).to_dict()
    assert alone["verdict"] == "inconclusive" and stopped_by_time_budget(alone)


def test_an_expected_verdict_missed_at_the_time_budget_is_a_limit_not_a_mismatch():
    stopped = budget_result("reduction", 10.0, "the reduction test").to_dict()
    expect = Expect(flat=True, tests={"reduction": ("flat",)})
    out = expectation_findings(expect, "inconclusive", {"reduction": stopped}, {})
    assert [f["kind"] for f in out if f["test"] == "reduction"] == ["limit"]


def test_safe_points_raise_only_once_armed_and_past_the_deadline(monkeypatch):
    deadline.check()                         # not armed: nothing happens
    deadline.arm(60)
    deadline.check()                         # armed, not yet passed
    with phase("the smith test"):
        later = deadline.time.monotonic() + 61
        monkeypatch.setattr(deadline.time, "monotonic", lambda: later)
        with pytest.raises(TimeBudgetReached) as info:
            deadline.check()
    assert info.value.phase == "the smith test"
    with pytest.raises(TimeBudgetReached):   # still passed: a swallowed one is raised again
        deadline.check()
    with pytest.raises(TimeBudgetReached):   # entering a phase is a safe point too
        with phase("x"):
            pass
    deadline.disarm()
    deadline.check()
    assert current_phase() == ""
