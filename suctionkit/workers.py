"""Pool workers that do not outlive the process that started them.

A pool worker whose parent is killed (``kill -9``, an out-of-memory kill, a CI timeout) is
re-parented to init and keeps running: it finishes its current unit, then waits forever on a
queue nobody reads, holding its memory. :func:`exit_with_parent`, called from a pool's
initializer, asks Linux to send the worker SIGTERM the moment its parent dies
(``prctl(PR_SET_PDEATHSIG)``). Elsewhere it does nothing: macOS and Windows have no such call,
and their pools are left as the standard library makes them.
"""

from __future__ import annotations

import os
import signal
import sys

PR_SET_PDEATHSIG = 1
"""``<sys/prctl.h>``: the signal the calling process gets when its parent dies."""


def exit_with_parent(sig: int = signal.SIGTERM) -> bool:
    """Have this process receive ``sig`` when its parent dies (Linux only).

    Returns
    -------
    bool
        True where the request was made (Linux, prctl available), else False.
    """
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        parent = os.getppid()
        if libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
            return False
    except (OSError, AttributeError):  # pragma: no cover - a libc without prctl
        return False
    if os.getppid() != parent:  # the parent died before the request took effect
        os.kill(os.getpid(), sig)
    return True
