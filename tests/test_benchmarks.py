"""`python -m benchmarks` (issue 15 item 4): the runner lists its benchmarks and their targets, and
every benchmark it names exists (the runs themselves are measured in benchmarks/, not here)."""
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_benchmark_runner_lists_every_benchmark_with_its_targets():
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-m", "benchmarks", "--list"], cwd=ROOT, env=env,
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    names = [ln.split(":")[0] for ln in lines]
    assert {"derived", "scale", "invariance", "tower"} <= set(names)
    for ln in lines:
        script = ln.split(": ", 1)[1].split(" ")[0]
        assert (ROOT / "benchmarks" / script).is_file(), script
        assert "<" in ln or ">=" in ln
