"""Issue 14 item 3: every test writes its genericity block with one set of keys
(checks/common.GENERICITY_KEYS), whatever the verdict or the route that decided it."""
import json
from pathlib import Path

import pytest

from flatcli.checks import run_check
from flatcli.checks.combined import certify_expected
from flatcli.checks.common import GENERICITY_KEYS, genericity_block, merged_genericity
from flatcli.checks.options import CheckOptions
from flatcli.loader import load_model

OPTS = CheckOptions()

CASES = [   # (model, test): flat, not_flat and inconclusive results of every test
    ("models/si_ball_and_beam.yaml", "derived"),
    ("models/mi_kinematic_car.yaml", "derived"),
    ("models/si_noninvolutive.yaml", "derived"),
    ("models/si_quadratic_nonflat.yaml", "ruled"),
    ("models/mi_kinematic_car.yaml", "ruled"),
    ("models/si_cart_pole.yaml", "ruled"),
    ("models/mech_double_inverted_pendulum.yaml", "ruled"),
    ("models/si_ball_and_beam.yaml", "smith"),
    ("models/si_noninvolutive.yaml", "smith"),
    ("models/mi_uncontrollable_3x2.yaml", "smith"),
    ("models/mi_chained_4.yaml", "smith"),
    ("models/reduction_pvtol.yaml", "reduction"),
]


@pytest.mark.parametrize("path,test", CASES)
def test_every_test_writes_the_same_genericity_keys(path, test):
    result = run_check(test, load_model(path), OPTS)
    block = result.assumptions["genericity"]
    assert tuple(sorted(block)) == GENERICITY_KEYS, (result.verdict, result.reason)
    assert block["seed"] == OPTS.seed and block["points"] >= 1 and block["rule"]
    assert all(isinstance(block[k], int) and block[k] >= 0
               for k in ("skipped_points", "numeric_fallbacks", "numeric_unstable_points"))


def test_the_expect_job_writes_the_same_genericity_keys():
    result = certify_expected(load_model("models/mi_kinematic_car.yaml"), OPTS)
    assert result.verdict == "flat"
    assert tuple(sorted(result.assumptions["genericity"])) == GENERICITY_KEYS


def test_merged_blocks_add_their_counts_and_unite_their_atoms():
    a = genericity_block(0, 3, skipped_points=1, numeric_fallbacks=2, tower=[{"atom": "exp(x)", "rule": "d"}])
    b = genericity_block(0, 3, skipped_points=2, numeric_unstable_points=1,
                         tower=[{"atom": "atan(y)", "rule": "e"}, {"atom": "exp(x)", "rule": "d"}])
    m = merged_genericity([a, b])
    assert (m["skipped_points"], m["numeric_fallbacks"], m["numeric_unstable_points"]) == (3, 2, 1)
    assert [t["atom"] for t in m["tower"]] == ["atan(y)", "exp(x)"] and tuple(sorted(m)) == GENERICITY_KEYS


def test_the_golden_report_fits_the_schema_genericity_included():
    jsonschema = pytest.importorskip("jsonschema")
    root = Path(__file__).resolve().parents[1]
    schema = json.loads((root / "flatcli" / "schema" / "report-v1.schema.json").read_text())
    report = json.loads((root / "tests" / "golden" / "models.json").read_text())
    blocks = [t["assumptions"]["genericity"] for m in report["models"] for t in m["tests"].values()]
    assert blocks and all(tuple(sorted(b)) == GENERICITY_KEYS for b in blocks)
    jsonschema.validate(report, schema, cls=jsonschema.Draft202012Validator)
