"""Content-addressed job cache (``flatcli check --cache DIR``) and resuming a
report (``--resume REPORT``).

Cache: one JSON file per job under ``DIR/ab/abcd....json``, named by the
sha256 of the job's key: model content hash, grid point, test, candidate
family, every :class:`~flatcli.checks.options.CheckOptions` field (seed
included), the flatcli and sympy versions, and a fingerprint of flatcli's own
source files (:func:`code_fingerprint`: a development checkout changes its
code without changing its version).  A changed model file, option, version or
code is a different key, so stale entries are never read.  Results
that depend on the machine (``timeout``, ``error``, an ``inconclusive`` stopped by
the job's time budget) are not stored.  Files are
written through a temporary file and a rename, so concurrent runs sharing a
folder never read half a file.

Resume: the tests of an earlier report whose model (name and content hash),
point and test match a job are taken over as they are (the certificate of
an expected flat output, ``expect_certificate``, too); ``timeout`` and
``error`` results (and those stopped by the time budget) are run again.  The earlier report must be of the same
schema, seed, options and flatcli version.
"""
from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import os
import tempfile
from typing import Any, Dict, List, Mapping, Optional, Sequence, Set, Tuple

import sympy

from . import __version__
from .kernel.deadline import stopped_by_time_budget
from .merge import Unit
from .result import EXPECT_JOB, CheckResult


@functools.lru_cache(maxsize=1)
def code_fingerprint() -> str:
    """sha256 over the paths and contents of flatcli's .py and .json files (sorted): the code
    that computed a cached result.  Read once per process (a few milliseconds)."""
    root = os.path.dirname(os.path.abspath(__file__))
    h = hashlib.sha256()
    for folder, dirs, files in sorted(os.walk(root)):
        dirs.sort()
        for name in sorted(files):
            if name.endswith((".py", ".json")):
                path = os.path.join(folder, name)
                h.update(os.path.relpath(path, root).replace(os.sep, "/").encode() + b"\0")
                with open(path, "rb") as fh:
                    h.update(fh.read())
    return h.hexdigest()

#: verdicts that are not results of the mathematics (never cached, re-run on resume)
NOT_STORED = frozenset({"timeout", "error"})


def machine_dependent(result: Mapping[str, Any]) -> bool:
    """A result that depends on the machine rather than on the mathematics: verdict ``timeout`` or
    ``error``, or an ``inconclusive`` stopped by the job's time budget."""
    return result.get("verdict") in NOT_STORED or stopped_by_time_budget(result)


def umask_mode() -> int:
    """The mode ``open()`` gives a new file: 0o666 less the process umask."""
    mask = os.umask(0o022)
    os.umask(mask)
    return 0o666 & ~mask


def write_atomic(path: str, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename.

    The file gets the mode a plain ``open()`` would give it (the umask's), not
    the 0600 of a temporary file: reports and cache entries are shared.
    """
    write_atomic_stream(path, lambda write: write(text))


def write_atomic_stream(path: str, produce) -> None:
    """Like :func:`write_atomic`, for text written in pieces: ``produce(write)`` writes into a
    temporary file of the same folder, which then replaces ``path`` (mode as the umask gives)."""
    folder = os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".flatcli-", suffix=".tmp", dir=folder)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, umask_mode())
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            produce(fh.write)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


class JobCache:
    """Job results stored by content key; ``hits``/``stored`` count this run's use."""

    def __init__(self, folder: str):
        self.folder = folder
        os.makedirs(folder, exist_ok=True)
        self.hits = 0
        self.stored = 0

    @staticmethod
    def key(job, options) -> str:
        """The content key of a job: sha256 of the model's hash, the point, test, family, the options and
        the versions of flatcli, sympy and the code.
        """
        data = {"model": job.model.sha256, "point": [list(p) for p in job.point_strings], "test": job.test,
                "family": job.family, "options": dataclasses.asdict(options),
                "flatcli": __version__, "sympy": sympy.__version__, "code": code_fingerprint()}
        return hashlib.sha256(json.dumps(data, sort_keys=True).encode()).hexdigest()

    def _path(self, key: str) -> str:
        return os.path.join(self.folder, key[:2], key + ".json")

    def get(self, job, options) -> Optional[Dict[str, Any]]:
        """The stored result of ``job`` as a runner result dict, or None."""
        try:
            with open(self._path(self.key(job, options)), encoding="utf-8") as fh:
                data = json.load(fh)
            result, seconds = data["result"], float(data["seconds"])
        except (OSError, ValueError, KeyError, TypeError):
            return None
        self.hits += 1
        return {"index": job.index, "result": result, "seconds": seconds}

    def put(self, job, options, r: Mapping[str, Any]) -> None:
        """Store a job's result and seconds under its key (atomic write); machine-dependent results are not stored."""
        if machine_dependent(r["result"]):
            return
        path = self._path(self.key(job, options))
        os.makedirs(os.path.dirname(path), exist_ok=True)
        write_atomic(path, json.dumps({"result": r["result"], "seconds": r["seconds"]}, sort_keys=True))
        self.stored += 1


class ResumeError(ValueError):
    """An earlier report that cannot be resumed; ``str()`` is one line."""


def resumed_units(path: str, report: Mapping[str, Any], jobs: Sequence, options,
                  recorded_options: Mapping[str, Any]) -> Tuple[List, Set[int]]:
    """(units taken over from ``report``, indices of the jobs they answer).

    ``report`` was read by :func:`flatcli.diff.load_report` (schema checked);
    ``recorded_options`` is what this run would write under ``options``.
    """
    mine = {"seed": options.seed, "options": dict(recorded_options), "version": __version__}
    theirs = {"seed": report.get("seed"), "options": report.get("options"),
              "version": (report.get("tool") or {}).get("version")}
    for k in ("seed", "options", "version"):
        if mine[k] != theirs[k]:
            raise ResumeError(f"{path}: made with another {k} ({theirs[k]!r}, this run: {mine[k]!r}); "
                              f"cannot resume")
    held: Dict[tuple, Dict[str, Any]] = {}
    for m in report.get("models") or []:
        if not isinstance(m, dict) or not isinstance(m.get("tests"), dict):
            raise ResumeError(f"{path}: malformed report (a model entry without tests)")
        point = tuple(sorted((str(k), str(v)) for k, v in (m.get("point") or {}).items()))
        results = dict(m["tests"])
        if isinstance(m.get("expect_certificate"), dict):
            results[EXPECT_JOB] = m["expect_certificate"]
        for test, res in results.items():
            if isinstance(res, dict) and not machine_dependent(res):
                held[(m.get("name"), m.get("sha256"), point, test)] = res
    units, skip = [], set()
    seen: Set[tuple] = set()
    for job in jobs:
        k = (job.model.name, job.model.sha256, tuple(sorted(job.point_strings)), job.test)
        if k not in held:
            continue
        skip.add(job.index)
        if k not in seen:
            seen.add(k)
            units.append(Unit(job.model, job.point_strings, job.test, CheckResult.from_dict(job.test, held[k]), {}))
    return units, skip
