"""Batch engine (issue 7): family jobs, worker-count independence, progress bar,
limits on every test and backend, partial reports, resume, cache, Dask."""
import io
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

import flatcli.cli as cli
import flatcli.merge as merge
import flatcli.runner as runner
import flatcli.schedule as schedule
from flatcli.checks.options import CheckOptions
from flatcli.checks.reduction.merge import merge_families
from flatcli.cli import main
from flatcli.loader import load_model
from flatcli.result import CheckResult

DATA = Path(__file__).parent / "data"
ROOT = Path(__file__).resolve().parents[1]
PVTOL = ROOT / "models" / "reduction_pvtol.yaml"
EXPLODING = DATA / "exploding_multi.yaml"
TESTS = ("derived", "reduction", "ruled", "smith")


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], catch_exceptions=False)


def report_of(path):
    return json.loads(Path(path).read_text())


def fits_schema_top_level(rep):
    """Top-level keys of a report against flatcli/schema/report-v1.schema.json
    (additionalProperties is false there)."""
    schema = json.loads((ROOT / "flatcli" / "schema" / "report-v1.schema.json").read_text())
    return set(schema["required"]) <= set(rep) <= set(schema["properties"])


# ---------------------------------------------------------------- job list

def test_one_job_per_candidate_family_in_file_order():
    m = load_model(str(PVTOL))
    jobs = runner.build_jobs([m], ["derived", "reduction"])
    assert [(j.test, j.family) for j in jobs] == [
        ("derived", ""), ("reduction", "point_on_the_thrust_axis"), ("reduction", "body_fixed_point"),
        ("expect", "")]   # the certificate of the model's expected flat output
    assert [j.index for j in jobs] == [0, 1, 2, 3]
    assert [c.name for c in jobs[2].job_model().candidates] == ["body_fixed_point"]


def test_family_jobs_merge_to_the_single_run_result():
    """Rathinam-Sluis §3: families are independent; merging the per-family jobs
    gives the result of one check over all families (PVTOL, lam = eps)."""
    from flatcli.checks import get_check
    m = load_model(str(PVTOL))
    opts = CheckOptions()
    jobs = runner.build_jobs([m], ["reduction"])
    units = [u for u in merge.collect(jobs, runner.run_jobs(jobs, opts, 1)) if u.test == "reduction"]
    assert len(units) == 1
    merged = units[0].result.to_dict()
    assert merged == get_check("reduction")(m, opts).to_dict()
    assert merged["verdict"] == "flat"
    assert sorted(merged["evidence"]["families"]) == ["body_fixed_point", "point_on_the_thrust_axis"]


def test_family_jobs_merge_to_the_single_run_result_when_no_family_is_flat():
    from flatcli.checks import get_check
    m = load_model(str(DATA / "car_families.yaml"))
    opts = CheckOptions()
    jobs = runner.build_jobs([m], ["reduction"])
    assert [j.family for j in jobs] == ["heading_square", "radius"]
    merged = merge.collect(jobs, runner.run_jobs(jobs, opts, 1))[0].result.to_dict()
    assert merged == get_check("reduction")(m, opts).to_dict()
    assert merged["verdict"] == "inconclusive"


def test_merge_keeps_a_failed_family_visible():
    ok = CheckResult("reduction", "inconclusive", "T", "r", None,
                     {"families": {"a": {"verdict": "inconclusive"}}, "findings": ["a: none"]},
                     {"singular_set": ["x"], "genericity": {"skipped_points": 1, "seed": 0}})
    bad = runner.timeout_result("reduction", 2.0)
    out = merge_families("reduction", [("a", ok), ("b", bad)]).to_dict()
    assert out["verdict"] == "timeout" and out["assumptions"]["limit"] == {"timeout_seconds": 2.0}
    assert out["evidence"]["families"]["b"]["verdict"] == "timeout"
    assert out["evidence"]["families"]["a"] == {"verdict": "inconclusive"}
    assert "b" in out["reason"]


def test_identical_json_for_one_and_two_workers(tmp_path):
    outs = []
    for n in ("1", "2"):
        out = tmp_path / f"r{n}.json"
        r = run("check", PVTOL, DATA / "swept.yaml", DATA / "chain3.yaml", "--test", "derived",
                "--test", "reduction", "--test", "ruled", "--grid", "k=1,2,3", "--jobs", n,
                "--format", "json", "-o", out, "-q")
        assert r.exit_code in (0, 1), r.output
        outs.append(out.read_bytes())
    assert outs[0] == outs[1]
    rep = json.loads(outs[0])
    assert sorted(m["point"].get("k") for m in rep["models"] if m["name"] == "swept") == ["1", "2", "3"]


def test_without_joblib_the_jobs_run_in_process_with_the_same_report(tmp_path, monkeypatch):
    out1, out2 = tmp_path / "a.json", tmp_path / "b.json"
    args = ("check", DATA / "swept.yaml", DATA / "chain3.yaml", "--test", "derived", "--format", "json", "-q")
    assert run(*args, "--jobs", "2", "-o", out1).exit_code in (0, 1)
    monkeypatch.setattr(runner, "have_joblib", lambda: False)
    monkeypatch.setattr(runner, "_parallel", lambda *a: pytest.fail("joblib must not be used"))
    assert run(*args, "--jobs", "2", "-o", out2).exit_code in (0, 1)
    assert out1.read_bytes() == out2.read_bytes()


def test_default_jobs_is_the_number_of_cores(monkeypatch):
    seen = {}

    def fake(jobs, options, on_result, n_jobs=1, *a, **kw):
        seen["n"] = n_jobs
        for j in jobs:
            on_result(j, runner.run_job(j, options))

    monkeypatch.setattr(runner, "stream_jobs", fake)
    run("check", DATA / "chain3.yaml", "--test", "derived", "-q")
    assert seen["n"] == cli._cpu_count() >= 1


# ---------------------------------------------------------------- progress

HUNDRED = "k=" + ",".join(str(i) for i in range(1, 101))


def test_progress_bar_on_a_terminal_for_a_100_point_sweep(monkeypatch):
    from rich.console import Console
    buf = io.StringIO()
    monkeypatch.setattr(cli, "_stderr_console", lambda: Console(file=buf, force_terminal=True, width=100))
    r = run("check", DATA / "swept.yaml", "--test", "derived", "--grid", HUNDRED, "--jobs", "1",
            "--format", "json")
    assert r.exit_code == 0
    assert "100/100" in buf.getvalue() and "swept derived" in buf.getvalue()
    assert len(json.loads(r.stdout)["models"]) == 100
    assert "100/100" not in r.stdout


def test_no_progress_bar_when_stderr_is_not_a_terminal_or_quiet(monkeypatch):
    monkeypatch.delenv("CI", raising=False)
    r = run("check", DATA / "swept.yaml", "--test", "derived", "--grid", "k=1,2,3", "--jobs", "1",
            "--format", "json")
    assert "3/3" not in r.stderr and "checking" not in r.stderr
    from rich.console import Console
    buf = io.StringIO()
    monkeypatch.setattr(cli, "_stderr_console", lambda: Console(file=buf, force_terminal=True))
    run("check", DATA / "swept.yaml", "--test", "derived", "--grid", "k=1,2,3", "--jobs", "1", "-q",
        "--format", "json")
    assert buf.getvalue() == ""


# ---------------------------------------------------------------- limits

class _SlowToFree:
    """Stands for the caches of a stopped test: freeing it takes longer than the margin to the timeout."""

    def __del__(self):
        import time
        time.sleep(4)


def test_a_stopped_job_answers_before_its_frames_are_freed(tmp_path, monkeypatch):
    from flatcli.kernel.deadline import TimeBudgetReached

    def stopped_check(name, model, options, before=None):
        caches = _SlowToFree()          # alive in this frame until the traceback is dropped
        raise TimeBudgetReached(f"the {name} test › {type(caches).__name__}")

    monkeypatch.setattr(runner, "run_check", stopped_check)
    out = tmp_path / "r.json"
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--timeout", "3", "--jobs", "1",
            "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0, r.output
    res = report_of(out)["models"][0]["tests"]["derived"]
    assert res["verdict"] == "inconclusive", res["reason"]      # not `timeout`: the 4 s of freeing were skipped
    assert res["assumptions"]["time_budget"]["phase"] == "the derived test › _SlowToFree"


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_timeout_on_the_exploding_model_for_every_test(tmp_path, jobs, stopped_by_the_limit):
    # the ruled test decides this fixture (not_flat by a definite quadratic form) in about a
    # second, so it is left out: the other three still need far longer than the timeout
    slow = ("derived", "reduction", "smith")
    out = tmp_path / "r.json"
    r = run("check", EXPLODING, DATA / "chain3.yaml", "--timeout", "2", "--jobs", jobs,
            *[a for t in slow for a in ("--test", t)], "--format", "json", "-o", out)
    assert r.exit_code == 0, r.output
    assert "limit reached by 3 test(s) (--timeout)" in r.stderr
    rep = report_of(out)
    by = {m["name"]: m for m in rep["models"]}
    for t in slow:
        res = by["exploding_multi"]["tests"][t]
        assert stopped_by_the_limit(res, 2), (t, res["reason"])
        if res["verdict"] == "inconclusive":     # stopped at a safe point: it says where
            assert res["assumptions"]["time_budget"]["phase"].startswith(f"the {t} test")
    assert set(by["exploding_multi"]["tests"]["reduction"]["evidence"]["families"]) == {"mixed", "plain"}
    assert by["chain3"]["verdict"] == "flat"
    assert rep["complete"] is True


def test_a_job_past_its_soft_deadline_stops_at_a_safe_point_and_names_its_phase(tmp_path):
    # the 3D rigid body's reduction takes minutes, in many small steps (derivatives, generic
    # evaluations): the soft deadline (1 s before the timeout) meets a safe point
    out = tmp_path / "r.json"
    r = run("check", ROOT / "models" / "reduction_rigid_body_3d.yaml", "--test", "reduction", "--timeout", "5",
            "--jobs", "1", "--format", "json", "-o", out, "-q")
    assert r.exit_code == 0, r.output
    res = report_of(out)["models"][0]["tests"]["reduction"]
    assert res["verdict"] == "inconclusive", res["reason"]
    assert res["assumptions"]["limit"] == {"timeout_seconds": 5.0}
    budget = res["assumptions"]["time_budget"]
    assert budget["soft_deadline_seconds"] == 4
    assert budget["phase"].startswith("the reduction test › family body_fixed_point › case generic")
    assert "time budget" in res["reason"] and budget["phase"] in res["reason"]
    assert set(res["evidence"]["families"]) == {"body_fixed_point"}


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_memory_limit_gives_error_naming_the_limit(tmp_path, jobs):
    # the derived test on this fixture evaluates 60-digit numerics (irrational phases) with no
    # size bound that could end it first: it reaches any small memory limit.  In a fresh process:
    # the limit is the job's address space at its start + 2 MiB, and a job forked from a process
    # that has freed memory (this test run after others) reuses those free pages without growing it
    out = tmp_path / "r.json"
    r = subprocess.run([sys.executable, "-m", "flatcli", "check", str(EXPLODING), str(DATA / "quadratic.yaml"),
                        "--test", "derived", "--memory", "2", "--timeout", "60", "--jobs", jobs,
                        "--format", "json", "-o", str(out), "-q"], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode in (0, 1), r.stderr
    rep = report_of(out)
    res = {m["name"]: m for m in rep["models"]}["exploding_multi"]["tests"]["derived"]
    assert res["verdict"] == "error", res["reason"]
    # a MemoryError, or what sympy turned it into, or a child killed by it: the reason names the limit
    assert "memory limit" in res["reason"] and "2 MiB" in res["reason"]
    assert res["assumptions"]["limit"] == {"memory_mb": 2}
    assert {m["name"] for m in rep["models"]} == {"exploding_multi", "quadratic"}


def test_limits_in_a_thread_use_a_child_process(stopped_by_the_limit):
    """Dask runs tasks in threads, where SIGALRM cannot be used: run_job forks."""
    import threading
    m = load_model(str(EXPLODING))
    job = runner.build_jobs([m], ["derived"])[0]
    out = {}
    t = threading.Thread(target=lambda: out.update(runner.run_job(job, CheckOptions(), runner.Limits(1.0))))
    t.start()
    t.join(60)
    assert stopped_by_the_limit(out["result"], 1) and out["index"] == 0


# ---------------------------------------------------------------- nothing lost

def test_ctrl_c_writes_a_partial_report_and_resume_completes_it(tmp_path, monkeypatch):
    files = [DATA / "chain3.yaml", DATA / "quadratic.yaml", DATA / "swept.yaml"]
    full = tmp_path / "full.json"
    run("check", *files, "--test", "derived", "--test", "ruled", "--jobs", "1", "--format", "json", "-o", full, "-q")
    real = runner.run_job
    calls = []

    def interrupted(job, options, limits=None):
        calls.append(job.index)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(job, options, limits)

    monkeypatch.setattr(runner, "run_job", interrupted)
    part = tmp_path / "part.json"
    r = run("check", *files, "--test", "derived", "--test", "ruled", "--jobs", "1", "--format", "json",
            "-o", part, "-q")
    assert r.exit_code == 1
    rep = report_of(part)
    assert rep["complete"] is False and rep["interrupted"] == "SIGINT"
    # chain3: derived, ruled and the certificate of its expected flat output
    assert sum(len(m["tests"]) + ("expect_certificate" in m) for m in rep["models"]) == 3
    assert fits_schema_top_level(rep) and fits_schema_top_level(report_of(full))
    assert report_of(full)["complete"] is True and "interrupted" not in report_of(full)
    monkeypatch.setattr(runner, "run_job", real)
    again = tmp_path / "again.json"
    r = run("check", *files, "--test", "derived", "--test", "ruled", "--jobs", "1", "--format", "json",
            "-o", again, "--resume", part)
    assert r.exit_code == 0 and "resumed: 3 job(s)" in r.stderr
    assert again.read_bytes() == full.read_bytes()


def test_a_worker_crash_keeps_the_finished_jobs():
    m = load_model(str(DATA / "swept.yaml"))
    jobs = runner.build_jobs([m], ["derived", "ruled"], {"k": [1, 2, 3]})

    def crash_on_last(job, options, limits):
        import os as _os
        if job.index == len(jobs) - 1:
            _os._exit(3)
        return runner.run_job(job, options, limits)

    with pytest.raises(runner.BatchInterrupted) as info:
        runner.run_jobs(jobs, CheckOptions(), n_jobs=2, func=crash_on_last)
    assert "batch aborted" in info.value.reason
    res = info.value.results
    assert len(res) == len(jobs) and res[-1] is None
    assert all(r["result"]["verdict"] in ("flat", "inconclusive") for r in res if r is not None)


def test_a_crash_writes_the_partial_report(tmp_path, monkeypatch):
    def crashing(jobs, options, on_result, *a, **kw):
        first = next(iter(jobs))
        on_result(first, runner.run_job(first, options))
        raise runner.BatchInterrupted("batch aborted: TerminatedWorkerError: a worker died", [])

    monkeypatch.setattr(runner, "stream_jobs", crashing)
    out = tmp_path / "r.json"
    r = run("check", DATA / "chain3.yaml", DATA / "quadratic.yaml", "--test", "derived", "--format", "json",
            "-o", out)
    assert r.exit_code == 1 and "writing the partial report" in r.stderr
    rep = report_of(out)
    assert rep["complete"] is False and "TerminatedWorkerError" in rep["interrupted"]
    assert [m["name"] for m in rep["models"]] == ["chain3"]


@pytest.mark.parametrize("content, message", [
    ("{not json", "not a JSON report"),
    ('{"schema": "other/2", "models": []}', "unsupported report schema"),
    ("[1, 2]", "not a flatcli report"),
])
def test_resume_refuses_a_bad_report(tmp_path, content, message):
    bad = tmp_path / "bad.json"
    bad.write_text(content)
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--resume", bad, "-q")
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in r.output


def test_resume_refuses_a_report_of_another_seed(tmp_path):
    out = tmp_path / "r.json"
    run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "json", "-o", out, "-q")
    r = run("check", DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--seed", "7", "--resume", out, "-q")
    assert r.exit_code == 2 and "another seed" in r.stderr


def test_resume_reruns_a_changed_model_and_timeouts(tmp_path):
    folder = tmp_path / "m"
    folder.mkdir()
    shutil.copy(DATA / "chain3.yaml", folder / "chain3.yaml")
    shutil.copy(DATA / "quadratic.yaml", folder / "quadratic.yaml")
    old = tmp_path / "old.json"
    run("check", folder, "--test", "derived", "--jobs", "1", "--format", "json", "-o", old, "-q")
    rep = report_of(old)
    rep["models"][0]["tests"]["derived"]["verdict"] = "timeout"   # chain3: must run again
    old.write_text(json.dumps(rep))
    r = run("check", folder, "--test", "derived", "--jobs", "1", "--format", "json", "--resume", old)
    assert "resumed: 2 job(s)" in r.stderr   # quadratic derived, chain3's expected-output certificate
    assert {m["name"]: m["verdict"] for m in json.loads(r.stdout)["models"]} == {"chain3": "flat",
                                                                                  "quadratic": "not_flat"}


def test_cache_second_run_does_no_symbolic_work(tmp_path, monkeypatch):
    cache = tmp_path / "cache"
    files = [PVTOL, DATA / "chain3.yaml", DATA / "swept.yaml"]
    args = ["--test", "derived", "--test", "reduction", "--jobs", "1", "--format", "json", "--cache", cache]
    first = run("check", *files, *args)
    assert "cache: 0 hit(s), 11 stored" in first.stderr   # 9 tests, 2 certificates of expected outputs
    calls = []
    monkeypatch.setattr(runner, "run_check", lambda name, *a: calls.append(name) or 1 / 0)
    second = run("check", *files, *args)
    assert calls == [] and "cache: 11 hit(s), 0 stored" in second.stderr
    assert second.stdout == first.stdout
    # another option is another key
    third = run("check", *files, *args, "--seed", "1")
    assert "cache: 0 hit(s)" in third.stderr


def test_cache_key_covers_model_content_point_family_and_options():
    from flatcli.cache import JobCache
    m = load_model(str(PVTOL))
    jobs = runner.build_jobs([m], ["reduction"], {})
    o = CheckOptions()
    keys = {JobCache.key(j, o) for j in jobs} | {JobCache.key(jobs[0], CheckOptions(points=4))}
    assert len(jobs) == 3 and len(keys) == 4      # two families, the expected output's certificate
    from dataclasses import replace
    assert JobCache.key(replace(jobs[0], model=replace(m, sha256="0" * 64)), o) != JobCache.key(jobs[0], o)
    assert JobCache.key(replace(jobs[0], index=9), o) == JobCache.key(jobs[0], o)


def test_cache_key_covers_the_code(monkeypatch):
    """A development checkout changes its code, not its version: the key holds a fingerprint of
    flatcli's sources, so results computed by other code are never read back."""
    import flatcli.cache as cache
    jobs = runner.build_jobs([load_model(str(PVTOL))], ["reduction"], {})
    before = cache.JobCache.key(jobs[0], CheckOptions())
    assert len(cache.code_fingerprint()) == 64
    monkeypatch.setattr(cache, "code_fingerprint", lambda: "0" * 64)
    assert cache.JobCache.key(jobs[0], CheckOptions()) != before


def test_model_that_fails_to_load_is_located_and_others_run(tmp_path):
    (tmp_path / "bad.yaml").write_text((DATA / "broken.yaml.txt").read_text())
    shutil.copy(DATA / "swept.yaml", tmp_path / "swept.yaml")
    r = run("check", tmp_path, "--test", "derived", "--jobs", "2", "--format", "json")
    assert r.exit_code == 3 and "bad.yaml:6:" in r.stderr
    assert len(json.loads(r.stdout)["models"]) == 2


# ---------------------------------------------------------------- dask

@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(host="127.0.0.1", n_workers=2, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as c:
        yield c


def _strip_timing(text):
    rep = json.loads(text)
    rep.pop("timing", None)
    return rep


def test_dask_cluster_gives_the_loky_report(cluster, tmp_path):
    files = [PVTOL, DATA / "swept.yaml", DATA / "chain3.yaml"]
    args = ["--test", "derived", "--test", "reduction", "--test", "ruled", "--grid", "k=1,2,3,4",
            "--format", "json", "--timing", "-q"]
    loky = run("check", *files, *args, "--jobs", "2")
    dask = run("check", *files, *args, "--backend", "dask", "--scheduler", cluster.scheduler_address)
    assert dask.exit_code == loky.exit_code
    assert _strip_timing(dask.stdout) == _strip_timing(loky.stdout)
    assert len(json.loads(dask.stdout)["models"]) == 9


def test_dask_workers_enforce_the_timeout(cluster, stopped_by_the_limit):
    r = run("check", EXPLODING, DATA / "chain3.yaml", "--test", "derived", "--test", "smith", "--timeout", "1",
            "--backend", "dask", "--scheduler", cluster.scheduler_address, "--format", "json", "-q")
    rep = json.loads(r.stdout)
    by = {m["name"]: m for m in rep["models"]}
    for t in ("derived", "smith"):
        assert stopped_by_the_limit(by["exploding_multi"]["tests"][t], 1)
    assert by["chain3"]["verdict"] == "flat"


def test_scheduler_needs_the_dask_backend():
    assert run("check", DATA / "chain3.yaml", "--scheduler", "tcp://127.0.0.1:1").exit_code == 2


def test_output_in_a_missing_folder_is_refused_before_running(tmp_path):
    r = run("check", DATA / "chain3.yaml", "-o", tmp_path / "nope" / "r.json", "--jobs", "1")
    assert r.exit_code == 2 and "no folder" in r.stderr


def test_unreachable_scheduler_is_a_one_line_usage_error():
    dask = pytest.importorskip("dask")
    pytest.importorskip("distributed")
    with dask.config.set({"distributed.comm.timeouts.connect": "1s"}):
        r = run("check", DATA / "chain3.yaml", "--test", "derived", "--backend", "dask",
                "--scheduler", "tcp://127.0.0.1:1", "-q")
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "cannot connect to the Dask scheduler at tcp://127.0.0.1:1" in lines[0]


def test_a_corrupt_cache_entry_is_a_miss_and_is_rewritten(tmp_path):
    from flatcli.cache import JobCache
    m = load_model(str(DATA / "chain3.yaml"))
    job = runner.build_jobs([m], ["derived"])[0]
    opts = CheckOptions()
    cache = JobCache(str(tmp_path / "c"))
    first = runner.run_jobs([job], opts, 1, cache=cache)[0]
    path = Path(cache._path(cache.key(job, opts)))
    assert path.exists() and cache.stored == 1
    path.write_text("{half a fi")
    again = JobCache(str(tmp_path / "c"))
    second = runner.run_jobs([job], opts, 1, cache=again)[0]
    assert again.hits == 0 and again.stored == 1 and second["result"] == first["result"]
    assert json.loads(path.read_text())["result"] == first["result"]
    # timeouts depend on the machine: never stored
    again.put(job, opts, {"result": runner.timeout_result("derived", 1.0).to_dict(), "seconds": 1.0})
    assert JobCache(str(tmp_path / "c")).get(job, opts)["result"] == first["result"]


# ---------------------------------------------------------------- huge sweeps (issue 18, item 3)

TWO_PARAMETERS = """flatcli: 1
name: grid2
states: [x1, x2]
inputs: [u]
parameters:
  a: 1
  b: 1
equations:
  x1: a*x2
  x2: b*u
sweep:
  a: [{a}]
  b: [{b}]
"""


def _grid_model(tmp_path, na, nb):
    path = tmp_path / "grid2.yaml"
    path.write_text(TWO_PARAMETERS.format(a=", ".join(str(i) for i in range(1, na + 1)),
                                          b=", ".join(str(i) for i in range(1, nb + 1))))
    return path


def test_a_million_job_sweep_is_refused_in_one_line_before_anything_runs(tmp_path, monkeypatch):
    path = _grid_model(tmp_path, 1000, 1000)
    monkeypatch.setattr(runner, "stream_jobs", lambda *a, **k: pytest.fail("nothing may run"))
    r = run("check", path, "--test", "derived", "--format", "json")
    assert r.exit_code == 2 and r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "1000000 jobs" in lines[0] and "limit of 10000" in lines[0] and "--max-jobs 1000000" in lines[0]


def test_the_job_count_is_stated_on_stderr_and_max_jobs_allows_more(tmp_path):
    path = _grid_model(tmp_path, 3, 4)
    r = run("check", path, DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--format", "json",
            "--max-jobs", "14")
    # grid2: 12 points; chain3: derived and the certificate of its expected flat output
    assert r.stderr.splitlines()[0] == "14 job(s) for 2 model(s), tests: derived"
    assert "job(s)" not in r.stdout and len(json.loads(r.stdout)["models"]) == 13
    r = run("check", path, DATA / "chain3.yaml", "--test", "derived", "--jobs", "1", "--max-jobs", "13")
    assert r.exit_code == 2 and "--max-jobs 14" in r.stderr
    assert run("check", path, "--test", "derived", "--jobs", "1", "-q", "--format", "json").stderr == ""


def test_job_count_matches_the_jobs_built():
    m = load_model(str(PVTOL))
    for tests in (["derived"], ["reduction"], list(TESTS)):
        for overrides in ({}, {"eps": [1, 2, 3]}):
            if overrides and not any(p.name == "eps" for p in m.parameters):
                continue
            assert runner.count_jobs([m], tests, overrides) == len(runner.build_jobs([m], tests, overrides))
    swept = load_model(str(DATA / "swept.yaml"))
    assert runner.count_jobs([swept], ["derived"], {"k": [5, 1, 3]}) == 3
    assert [dict(p)["k"] for p in runner.iter_grid_points(swept, {"k": [5, -1, 3]})] == [-1, 3, 5]


def test_results_are_collected_as_they_arrive(tmp_path):
    """Only the model points that wait for a job are held: with one job per point,
    none stays behind; the streamed JSON is the report ``render_json`` gives."""
    from flatcli.report import render_json, report_header
    from flatcli.report.spool import EntryCollector, ReportSpool
    from flatcli.result import CheckResult
    m = load_model(str(_grid_model(tmp_path, 40, 50)))
    spool = ReportSpool()
    collector = EntryCollector(spool, runner.job_families)
    held = []

    def fake(job, options, limits):
        return {"index": job.index, "result": CheckResult(job.test, "inconclusive", reason="r").to_dict(),
                "seconds": 0.0}

    def on_result(job, r):
        collector.add(job, r)
        held.append(collector.held)

    runner.stream_jobs(runner.iter_jobs([m], ["derived", "ruled"]), CheckOptions(), on_result, func=fake)
    assert len(spool) == 2000 and max(held) <= 1
    header = report_header([], CheckOptions())
    pieces = []
    spool.write_json(header, pieces.append)
    assert "".join(pieces) == render_json(spool.report(header))


def test_long_jobs_are_dispatched_first_within_a_window():
    """Issue 15: with several workers the reduction jobs of big models start first (the report
    places results by index, so it does not depend on the order)."""
    models = [load_model(str(DATA / "chain3.yaml")), load_model(str(PVTOL))]
    jobs = runner.build_jobs(models, ["derived", "reduction", "ruled"], {})
    order = list(schedule.longest_first(jobs))
    assert sorted(j.index for j in order) == [j.index for j in jobs]
    assert order[0].test == "reduction" and order[0].model.name == "reduction_pvtol"
    costs = [schedule.job_cost(j) for j in order]
    assert costs == sorted(costs, reverse=True)
    small = list(schedule.longest_first(jobs, window=1))
    assert [j.index for j in small] == [j.index for j in jobs]


def test_short_tests_of_one_model_point_are_one_task():
    """Issue 15: with many model points, derived/reduction/ruled/smith/expect of one (model, point) run
    as one task (one worker, shared per-process memos: the reduction's flat leaves parameterize the
    derived test's outputs again); few model points keep job-by-job tasks so that every worker is busy."""
    models = [load_model(str(p)) for p in sorted(DATA.glob("chain*.yaml"))] + [load_model(str(PVTOL))]
    jobs = runner.build_jobs(models, ["derived", "reduction", "ruled", "smith"], {})
    tasks = list(schedule.model_point_tasks(jobs, n_jobs=1))
    assert sorted(j.index for t in tasks for j in t) == [j.index for j in jobs]
    for t in tasks:
        if len(t) > 1:
            assert len({j.entry for j in t}) == 1
            assert [j.index for j in t] == sorted(j.index for j in t)
        else:
            assert sum(j.entry == t[0].entry for j in jobs) == 1
    assert any(len(t) > 1 for t in tasks)
    pvtol = [t for t in tasks if t[0].model.name == "reduction_pvtol"]
    assert len(pvtol) == 1 and {j.test for j in pvtol[0]} >= {"derived", "reduction", "smith"}
    few = list(schedule.model_point_tasks(jobs, n_jobs=len(jobs)))
    assert all(len(t) == 1 for t in few)


def test_bundled_tasks_give_the_same_report(tmp_path):
    args = ["--test", "derived", "--test", "ruled", "--test", "smith", "--format", "json", "-q"]
    files = sorted(DATA.glob("chain*.yaml")) + [PVTOL, DATA / "quadratic.yaml"]
    one = run("check", *files, *args, "--jobs", "1", "-o", tmp_path / "1.json")
    two = run("check", *files, *args, "--jobs", "2", "-o", tmp_path / "2.json")
    assert one.exit_code == two.exit_code
    assert report_of(tmp_path / "1.json")["models"] == report_of(tmp_path / "2.json")["models"]


def test_merge_prefers_the_models_own_family_as_the_single_run_does():
    """The flat family shown is the one the single-run check shows: the model's own families before
    the automatic ones (--auto-candidates), then by name (one order: checks/reduction/merge.py)."""
    def flat(name):
        leaf = {"family": name, "conditions": [], "flat_output": [name], "generic": True}
        return CheckResult("reduction", "flat", "T", f"family {name}", [name],
                           {"families": {name: {"verdict": "flat"}}, "flat_leaves": [leaf]}, {"singular_set": []})
    out = merge_families("reduction", [("auto_body_point", flat("auto_body_point")), ("rope", flat("rope"))])
    assert out.flat_output == ["rope"] and out.reason == "family rope"
    assert [f["family"] for f in out.evidence["flat_leaves"]] == ["rope", "auto_body_point"]
