"""Over the bundled models: the necessary-condition test never says not_flat for a flat model."""
from pathlib import Path

import pytest

from flatcli.checks.options import CheckOptions
from flatcli.checks.ruled import check as ruled_check
from flatcli.loader import load_model
from flatcli.runner import grid_points, point_values

MODELS = sorted((Path(__file__).resolve().parents[1] / "models").glob("*.yaml"))


@pytest.mark.parametrize("path", MODELS, ids=[p.stem for p in MODELS])
def test_ruled_never_contradicts_a_flat_model(path):
    m = load_model(str(path))
    if m.expect.flat is not True:
        pytest.skip("not known to be flat")
    for point in grid_points(m):
        r = ruled_check(m.substitute(point_values(m, point)), CheckOptions())
        assert r.verdict != "not_flat", (path.name, point, r.reason)


def test_double_pendulum_sweep_decides_only_where_the_condition_holds():
    m = load_model(str(Path(__file__).resolve().parents[1] / "models" / "r92_double_inverted_pendulum_sweep.yaml"))
    seen = set()
    for point in grid_points(m):
        v = point_values(m, point)
        # Rouchon 1992 §3.3: not flat when I/n1 != I2/n2 and I1/n1 != I/n2; a ruling exists otherwise
        holds = v["I"] / v["n1"] != v["I2"] / v["n2"] and v["I1"] / v["n1"] != v["I"] / v["n2"]
        seen.add(holds)
        verdict = ruled_check(m.substitute(v), CheckOptions()).verdict
        assert verdict == ("not_flat" if holds else "inconclusive"), (dict(point), verdict)
    assert seen == {True, False}
