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


def _validate_gives_located_error(tmp_path, name: str, text: str, message: str, line: int) -> None:
    """``flatcli validate`` on the model ``text`` exits 3 with one located line naming ``message``."""
    import re
    from click.testing import CliRunner
    from flatcli.cli import main
    path = tmp_path / f"{name}.yaml"
    path.write_text(text)
    result = CliRunner().invoke(main, ["validate", str(path)])
    assert result.exit_code == 3, result.output
    out = result.output.strip()
    assert "\n" not in out and "Traceback" not in out, out
    assert re.match(r"^\S+\.yaml:\d+:\d+: \S.*$", out) and message in out, out
    assert out.startswith(f"{path}:{line}:"), out


@pytest.fixture
def validate_gives_located_error():
    return _validate_gives_located_error
