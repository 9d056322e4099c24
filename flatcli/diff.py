"""Compare two flatcli reports (``flatcli diff OLD.json NEW.json``).

Pure functions, no I/O besides :func:`load_report`: the CLI prints and exits.  The
result is written by the ``diff`` renderers of :mod:`flatcli.report` (table, json,
markdown), from :func:`table_rows` or :meth:`DiffResult.to_dict`.

Both reports are indexed by the key ``(model, point, test, family)``:

* ``test == "combined"``, ``family == ""``: the model's combined verdict;
* ``test == <name>``,     ``family == ""``: one test (``tests.<name>``);
* ``test == <name>``,     ``family == <f>``: one candidate family
  (``tests.<name>.evidence.families.<f>`` as the reduction test writes it,
  or ``tests.<name>.families.<f>``).

A point is the canonical tuple ``(("a", "1"), ("b", "2"))`` of the report's
``point`` mapping.  ``timing`` and every key named ``seconds`` are dropped
before comparing, so two runs that differ only in speed have no changes.

What is compared at each key:

* ``verdict``: classified by :func:`classify_verdict`.
* ``flat_output`` and, for families, ``conditions`` (conditions and cases):
  only when the verdict did not change (a verdict change already implies
  them); kind ``change``.
* ``added`` / ``removed``: an entry in one report only.  A removed model or
  point is a regression; a removed test or family is a regression if its old
  verdict was decided (flat / not_flat), otherwise a change; anything added
  is a change.
* ``load_error`` (key: model = the file's path, other fields empty): a load
  error new in the new report is a regression, a changed message a change,
  a load error gone an improvement.
* ``complete`` (empty key): a new report with ``complete: false`` (an
  interrupted run) is a regression; the reverse an improvement.
* kind ``input`` ("inputs changed"): what the reports were made from differs
  -- ``seed``, ``options`` or ``flatcli_version`` (empty key), or a model's
  content hash (``sha256``) or set of grid points (``points``; key: the model,
  empty point).  So "No changes." means same results *from the same inputs*.

A report with two entries of the same (model, point) -- e.g. two files with
the same ``name:`` -- is refused (:class:`ReportError`), never merged.

Changes are sorted regressions first, then changes, then improvements, and
within each kind by key and ``what``: the output does not depend on the
order of models, tests or errors in either report.
"""
from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Dict, List, Mapping, Optional, Tuple

#: The only report schema this module reads (= flatcli.result.SCHEMA_VERSION;
#: not imported from there to keep ``diff`` free of sympy).
SUPPORTED_SCHEMA = "flatcli-report/1"
#: Schema name of :meth:`DiffResult.to_dict` (the JSON of ``flatcli diff --format json``).
DIFF_SCHEMA = "flatcli-diff/1"

KINDS = ("regression", "change", "improvement", "input")
FAIL_ON = ("regression", "change", "never")
DECIDED = frozenset({"flat", "not_flat"})
UNDECIDED = frozenset({"inconclusive", "not_applicable", "timeout", "error"})
FAILED = frozenset({"error", "timeout", "inconsistent"})
IGNORED_KEYS = frozenset({"timing", "seconds"})

Point = Tuple[Tuple[str, str], ...]
Key = Tuple[str, Point, str, str]


class ReportError(ValueError):
    """A report file that cannot be diffed; ``str()`` is one line naming the file."""


# --------------------------------------------------------------------------
# loading


def load_report(path) -> Dict[str, Any]:
    """Read a report file; raise :class:`ReportError` unless it is a JSON
    object of schema ``flatcli-report/1``."""
    try:
        with open(path, encoding="utf-8") as fh:
            text = fh.read()
    except FileNotFoundError:
        raise ReportError(f"{path}: no such report file") from None
    except (OSError, UnicodeDecodeError) as exc:
        reason = getattr(exc, "strerror", None) or str(exc)
        raise ReportError(f"{path}: cannot read report: {reason}") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ReportError(
            f"{path}: not a JSON report ({exc.msg} at line {exc.lineno}, column {exc.colno})"
        ) from None
    if not isinstance(data, dict):
        raise ReportError(f"{path}: not a flatcli report (JSON {type(data).__name__}, expected an object)")
    if "schema" not in data:
        raise ReportError(f"{path}: not a flatcli report (no 'schema' key; supported: {SUPPORTED_SCHEMA!r})")
    if data["schema"] != SUPPORTED_SCHEMA:
        raise ReportError(
            f"{path}: unsupported report schema {data['schema']!r} "
            f"(this flatcli reads only {SUPPORTED_SCHEMA!r})"
        )
    for name in ("models", "errors"):
        if not isinstance(data.get(name, []), list):
            raise ReportError(f"{path}: malformed report ('{name}' is not a list)")
    dup = duplicate_entry(data)
    if dup:
        raise ReportError(f"{path}: {dup}; refusing to merge them")
    return data


def duplicate_entry(report: Mapping[str, Any]) -> Optional[str]:
    """A message naming the first (model, point) that has two entries, else None."""
    seen: Dict[Tuple[str, Point], Any] = {}
    for model in report.get("models") or []:
        if not isinstance(model, dict):
            continue
        key = (str(model.get("name", "")), canonical_point(model.get("point")))
        if key in seen:
            label = _label((key[0], key[1], "", ""))
            return (f"two entries for model {label} (paths {seen[key]} and {model.get('path')}: "
                    f"duplicate model name)")
        seen[key] = model.get("path")
    return None


# --------------------------------------------------------------------------
# result types


@dataclass(frozen=True)
class Change:
    """One difference between the reports.

    kind: regression | change | improvement | input.
    model, point, test, family: the key (see the module docstring).
    what: verdict | flat_output | conditions | added | removed | load_error | complete
    (kind ``input``: seed | options | flatcli_version | sha256 | points).
    old, new: the compared values (None when absent), JSON-ready.
    message: one human-readable line.
    """
    kind: str
    model: str
    point: Point
    test: str
    family: str
    what: str
    old: Any
    new: Any
    message: str

    @property
    def key(self) -> Key:
        """The key (model, point, test, family) of the result that changed."""
        return (self.model, self.point, self.test, self.family)

    def sort_key(self):
        """The deterministic order of changes: kind (as in KINDS), key, what, old and new values."""
        return (KINDS.index(self.kind), self.key, self.what, _dump(self.old), _dump(self.new))

    def to_dict(self) -> Dict[str, Any]:
        """The change for the JSON diff."""
        return {
            "kind": self.kind,
            "model": self.model,
            "point": dict(self.point),
            "test": self.test,
            "family": self.family,
            "what": self.what,
            "old": self.old,
            "new": self.new,
            "message": self.message,
        }


@dataclass(frozen=True)
class DiffResult:
    """All changes, sorted (regressions, changes, improvements, inputs; then by key)."""
    changes: Tuple[Change, ...] = ()

    def of_kind(self, kind: str) -> Tuple[Change, ...]:
        """The changes of one kind, in order."""
        return tuple(c for c in self.changes if c.kind == kind)

    @property
    def regressions(self) -> Tuple[Change, ...]:
        """The changes of kind "regression"."""
        return self.of_kind("regression")

    @property
    def improvements(self) -> Tuple[Change, ...]:
        """The changes of kind "improvement"."""
        return self.of_kind("improvement")

    @property
    def has_changes(self) -> bool:
        """Whether the reports differ at all."""
        return bool(self.changes)

    def counts(self) -> Dict[str, int]:
        """Number of changes per kind (every kind present)."""
        return {k: len(self.of_kind(k)) for k in KINDS}

    def to_dict(self) -> Dict[str, Any]:
        """The diff for the JSON format (``flatcli-diff/1``): schema, counts and the changes."""
        return {
            "schema": DIFF_SCHEMA,
            "counts": self.counts(),
            "changes": [c.to_dict() for c in self.changes],
        }


# --------------------------------------------------------------------------
# comparing


def classify_verdict(old: Optional[str], new: Optional[str]) -> str:
    """Kind of a verdict change ``old -> new`` (they differ).

    regression: old decided (flat/not_flat) and new differs, or new is
    error/timeout/inconsistent; improvement: undecided
    (inconclusive/not_applicable/timeout/error) -> decided; otherwise change.
    """
    if old in DECIDED or new in FAILED:
        return "regression"
    if old in UNDECIDED and new in DECIDED:
        return "improvement"
    return "change"


def _strip(value):
    """Copy of ``value`` without ``timing`` / ``seconds`` keys at any depth."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if k not in IGNORED_KEYS}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def _dump(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), default=str)


def canonical_point(point: Optional[Mapping[str, Any]]) -> Point:
    """``{"b": 2, "a": "1"}`` -> ``(("a", "1"), ("b", "2"))``."""
    return tuple(sorted((str(k), str(v)) for k, v in (point or {}).items()))


def _index(report: Mapping[str, Any]) -> Dict[Key, Dict[str, Any]]:
    """Map every key of a report to ``{"verdict", "flat_output", "conditions"?}``.

    The model/point itself is stored under ``test == ""`` (for added/removed).
    A duplicated (model, point) raises :class:`ReportError`.
    """
    dup = duplicate_entry(report)
    if dup:
        raise ReportError(f"{dup}; refusing to merge them")
    out: Dict[Key, Dict[str, Any]] = {}
    for model in _strip(report.get("models") or []):
        if not isinstance(model, dict):
            continue
        name = str(model.get("name", ""))
        point = canonical_point(model.get("point"))
        out[(name, point, "", "")] = {"path": model.get("path")}
        if isinstance(model.get("expect_certificate"), dict):
            out[(name, point, "expect", "")] = {
                "verdict": model["expect_certificate"].get("verdict"),
                "flat_output": model["expect_certificate"].get("flat_output"),
            }
        out[(name, point, "combined", "")] = {
            "verdict": model.get("verdict"),
            "flat_output": model.get("flat_output"),
        }
        for test, res in sorted((model.get("tests") or {}).items()):
            if not isinstance(res, dict):
                continue
            out[(name, point, test, "")] = {
                "verdict": res.get("verdict"),
                "flat_output": res.get("flat_output"),
            }
            for fam, fres in sorted(_families(res).items()):
                if not isinstance(fres, dict):
                    continue
                out[(name, point, test, fam)] = {
                    "verdict": fres.get("verdict"),
                    "flat_output": fres.get("flat_output"),
                    "conditions": {
                        "conditions": fres.get("conditions"),
                        "cases": fres.get("cases"),
                    },
                }
    return out


def _families(res: Mapping[str, Any]) -> Mapping[str, Any]:
    """Candidate families of a test result: ``evidence.families`` (what the
    reduction test writes) or a top-level ``families`` mapping."""
    fams = res.get("families")
    if not isinstance(fams, dict):
        fams = (res.get("evidence") or {}).get("families") if isinstance(res.get("evidence"), dict) else None
    return fams if isinstance(fams, dict) else {}


def _label(key: Key) -> str:
    """``al08_car [a=1] reduction/family`` for messages."""
    model, point, test, family = key
    parts = [model]
    if point:
        parts.append("[" + ", ".join(f"{k}={v}" for k, v in point) + "]")
    if test:
        parts.append(test + (f"/{family}" if family else ""))
    return " ".join(parts)


def _change(kind, key: Key, what, old, new, message) -> Change:
    return Change(kind, key[0], key[1], key[2], key[3], what, old, new, message)


def _compare_entries(key: Key, old: Dict[str, Any], new: Dict[str, Any]) -> List[Change]:
    label = _label(key)
    if old.get("verdict") != new.get("verdict"):
        ov, nv = old.get("verdict"), new.get("verdict")
        return [_change(classify_verdict(ov, nv), key, "verdict", ov, nv,
                        f"{label}: verdict {ov} -> {nv}")]
    out = []
    if old.get("flat_output") != new.get("flat_output"):
        of, nf = old.get("flat_output"), new.get("flat_output")
        out.append(_change("change", key, "flat_output", of, nf,
                           f"{label}: flat output {_fmt(of)} -> {_fmt(nf)}"))
    if old.get("conditions") != new.get("conditions"):
        out.append(_change("change", key, "conditions", old.get("conditions"), new.get("conditions"),
                           f"{label}: conditions changed"))
    return out


def _compare_errors(old: Mapping[str, Any], new: Mapping[str, Any]) -> List[Change]:
    def by_path(report):
        return {str(e.get("path", "")): e.get("message") for e in (report.get("errors") or [])
                if isinstance(e, dict)}

    before, after = by_path(old), by_path(new)
    out = []
    for path in sorted(set(before) | set(after)):
        key: Key = (path, (), "", "")
        if path not in before:
            out.append(_change("regression", key, "load_error", None, after[path],
                               f"{path}: new load error: {after[path]}"))
        elif path not in after:
            out.append(_change("improvement", key, "load_error", before[path], None,
                               f"{path}: load error fixed"))
        elif before[path] != after[path]:
            out.append(_change("change", key, "load_error", before[path], after[path],
                               f"{path}: load error changed: {after[path]}"))
    return out


def _compare_complete(old: Mapping[str, Any], new: Mapping[str, Any]) -> List[Change]:
    """An interrupted new report (``complete: false``) is a regression; an
    interrupted old one completed is an improvement."""
    a, b = old.get("complete", True) is not False, new.get("complete", True) is not False
    key: Key = ("", (), "", "")
    if a and not b:
        why = new.get("interrupted") or "interrupted"
        return [_change("regression", key, "complete", True, False, f"the new report is incomplete ({why})")]
    if b and not a:
        return [_change("improvement", key, "complete", False, True, "the new report is complete")]
    return []


def _model_inputs(report: Mapping[str, Any]) -> Dict[str, Dict[str, List]]:
    """Per model name: its content hashes and grid points (sorted lists)."""
    out: Dict[str, Dict[str, set]] = {}
    for model in report.get("models") or []:
        if not isinstance(model, dict):
            continue
        entry = out.setdefault(str(model.get("name", "")), {"sha256": set(), "points": set()})
        entry["sha256"].add(str(model.get("sha256")))
        entry["points"].add(canonical_point(model.get("point")))
    return {name: {"sha256": sorted(e["sha256"]),
                   "points": [", ".join(f"{k}={v}" for k, v in p) or "(file values)" for p in sorted(e["points"])]}
            for name, e in out.items()}


def _compare_inputs(old: Mapping[str, Any], new: Mapping[str, Any]) -> List[Change]:
    """Kind ``input``: seed, options, flatcli version, and per model present in
    both reports its content hash and point set."""
    out = []
    top: Key = ("", (), "", "")
    for what, get in (("seed", lambda r: r.get("seed")), ("options", lambda r: r.get("options")),
                      ("flatcli_version", lambda r: (r.get("tool") or {}).get("version"))):
        a, b = get(old), get(new)
        if a != b:
            out.append(_change("input", top, what, a, b, f"inputs changed: {what} {_fmt(a)} -> {_fmt(b)}"))
    before, after = _model_inputs(old), _model_inputs(new)
    for name in sorted(set(before) & set(after)):
        key: Key = (name, (), "", "")
        for what, text in (("sha256", "model content (sha256)"), ("points", "grid points")):
            a, b = before[name][what], after[name][what]
            if a != b:
                out.append(_change("input", key, what, a, b, f"{name}: inputs changed: {text}"))
    return out


def diff_reports(old: Mapping[str, Any], new: Mapping[str, Any]) -> DiffResult:
    """All differences from report ``old`` to report ``new`` (module docstring)."""
    a, b = _index(old), _index(new)
    changes: List[Change] = []
    # An added/removed model or point is one change; its tests are not listed.
    gone = {k[:2] for k in a if k[2] == "" and k not in b}
    fresh = {k[:2] for k in b if k[2] == "" and k not in a}
    for key in sorted(set(a) | set(b)):
        label = _label(key)
        if key[2] == "":  # the model/point itself
            if key[:2] in gone:
                changes.append(_change("regression", key, "removed", a[key].get("path"), None,
                                       f"{label}: missing in the new report"))
            elif key[:2] in fresh:
                changes.append(_change("change", key, "added", None, b[key].get("path"),
                                       f"{label}: only in the new report"))
            continue
        if key[:2] in gone or key[:2] in fresh:
            continue
        if key not in b:
            ov = a[key].get("verdict")
            kind = "regression" if ov in DECIDED else "change"
            changes.append(_change(kind, key, "removed", ov, None,
                                   f"{label}: missing in the new report (was {ov})"))
        elif key not in a:
            nv = b[key].get("verdict")
            changes.append(_change("change", key, "added", None, nv,
                                   f"{label}: only in the new report ({nv})"))
        else:
            changes.extend(_compare_entries(key, a[key], b[key]))
    changes.extend(_compare_errors(old, new))
    changes.extend(_compare_complete(old, new))
    changes.extend(_compare_inputs(old, new))
    return DiffResult(tuple(sorted(changes, key=Change.sort_key)))


def exit_code(result: DiffResult, fail_on: str = "regression") -> int:
    """1 if ``result`` fails under ``fail_on`` (regression | change | never), else 0."""
    if fail_on == "regression":
        return 1 if result.regressions else 0
    if fail_on == "change":
        return 1 if result.has_changes else 0
    if fail_on == "never":
        return 0
    raise ValueError(f"fail_on must be one of {', '.join(FAIL_ON)}, not {fail_on!r}")


# --------------------------------------------------------------------------
# the rows of the table and markdown renderers

TABLE_COLUMNS: Tuple[str, ...] = ("kind", "model", "point", "test", "family", "what", "old", "new")


def _fmt(value) -> str:
    """Compact cell text: '-' for None, lists joined by ', ', dicts as JSON."""
    if value is None:
        return "-"
    if isinstance(value, list):
        return "[" + ", ".join(_fmt(v) if isinstance(v, (list, dict)) else str(v) for v in value) + "]"
    if isinstance(value, dict):
        return _dump(value)
    return str(value)


def table_rows(result: DiffResult) -> List[Tuple[str, ...]]:
    """One row of strings per change, in :data:`TABLE_COLUMNS` order."""
    return [
        (c.kind, c.model, ", ".join(f"{k}={v}" for k, v in c.point), c.test, c.family,
         c.what, _fmt(c.old), _fmt(c.new))
        for c in result.changes
    ]
