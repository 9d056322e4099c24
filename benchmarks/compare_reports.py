"""Compare two flatcli JSON reports, ignoring what measures time.

usage: python benchmarks/compare_reports.py A.json B.json

The two reports are equal when they are equal after dropping every ``seconds`` key and the
``timing`` block (wall and CPU times differ from run to run; nothing else may).  Prints the
first paths that differ and exits 1, or prints ``identical`` and exits 0.
"""
from __future__ import annotations

import json
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from flatcli.diff import IGNORED_KEYS  # noqa: E402  (the keys ``flatcli diff`` ignores: timing, seconds)


def load_without_times(path: str):
    """The report at ``path`` with every ``seconds`` key and the ``timing`` block dropped."""
    with open(path) as f:
        return json.load(f, object_hook=lambda d: {k: v for k, v in d.items() if k not in IGNORED_KEYS})


def differences(a, b, path="", out=None, limit=20):
    """Paths (``models[3].tests.smith.reason``) where ``a`` and ``b`` differ (at most ``limit``)."""
    out = [] if out is None else out
    if len(out) >= limit:
        return out
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'B' if k not in a else 'A'}")
            else:
                differences(a[k], b[k], f"{path}.{k}", out, limit)
    elif isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            differences(x, y, f"{path}[{i}]", out, limit)
    elif a != b:
        out.append(f"{path}: {json.dumps(a)[:200]} != {json.dumps(b)[:200]}")
    return out


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    a, b = load_without_times(args[0]), load_without_times(args[1])
    diff = differences(a, b)
    if not diff:
        print("identical")
        return 0
    print("\n".join(diff))
    return 1


if __name__ == "__main__":
    sys.exit(main())
