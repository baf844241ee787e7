"""Quieting native libraries that print to the process's file descriptors (pybullet, VHACD)."""

from __future__ import annotations

import contextlib
import os
import sys


@contextlib.contextmanager
def silence_native_stdout(fds: tuple[int, ...] = (1,)):
    """Redirect file descriptors (default: stdout) to /dev/null while native code prints
    (VHACD's progress, pybullet's ``argv[0]=`` on connect, its build time on import).
    Python's own buffered output is flushed first."""
    sys.stdout.flush()
    sys.stderr.flush()
    saved = []
    try:
        with open(os.devnull, "w") as devnull:
            for fd in fds:
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # pragma: no cover - descriptor not open
                    continue
                os.dup2(devnull.fileno(), fd)
            yield
    finally:
        for fd, copy in saved:
            os.dup2(copy, fd)
            os.close(copy)
