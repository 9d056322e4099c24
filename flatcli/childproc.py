"""Reading a forked child's result through a pipe, killing it at a deadline.

One helper for the two places that run work in a forked child with a wall-clock limit: the
runner's per-job ``--timeout`` (:mod:`flatcli.runner`) and the ruled test's per-route budget
(:mod:`flatcli.checks.ruled.budget`).  No flatcli imports: a leaf module either may use.
"""
from __future__ import annotations

import os
import select
import signal
import time
from typing import Callable, List, Optional, Tuple


def read_child(pid: int, rfd: int, deadline: Optional[float]) -> Tuple[bytes, bool]:
    """(bytes the child sent, whether it was killed at ``deadline``, a ``time.monotonic()`` value
    or None for no limit); the child is killed too when this process is interrupted (Ctrl-C,
    SIGTERM)."""
    chunks: List[bytes] = []
    killed = False
    try:
        with os.fdopen(rfd, "rb", buffering=0) as fh:
            while True:
                wait = None if deadline is None else max(0.0, deadline - time.monotonic())
                ready, _, _ = select.select([fh], [], [], wait)
                if not ready:
                    os.kill(pid, signal.SIGKILL)
                    killed = True
                    break
                chunk = fh.read(1 << 16)
                if not chunk:
                    break
                chunks.append(chunk)
    except BaseException:
        os.kill(pid, signal.SIGKILL)
        os.waitpid(pid, 0)
        raise
    return b"".join(chunks), killed


def fork_and_read(child: Callable[[int], None], deadline: Optional[float]) -> Tuple[bytes, bool, int]:
    """Fork; the child runs ``child(write_fd)`` (it must end with ``os._exit``), the parent reads
    what it sends until ``deadline`` (:func:`read_child`) and reaps it: (bytes, killed, the
    child's wait status)."""
    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:                                  # child
        os.close(rfd)
        child(wfd)
    os.close(wfd)
    data, killed = read_child(pid, rfd, deadline)
    _, status = os.waitpid(pid, 0)
    return data, killed, status
