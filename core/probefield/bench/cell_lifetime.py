"""A bench cell's run dies with the process that started it.

Killing the bench driver (SIGKILL, a closed terminal) would otherwise leave its cells'
`probefield run` processes going on as orphans, still writing their records while the
rerun of the same command continues those very records: two writers on one record. On
Linux the kernel can send a child a signal when its parent dies (`PR_SET_PDEATHSIG`); the
run asks for it at start when the bench names its parent in `CELL_PARENT_ENV`. The run's
record is made for being killed at any moment (docs/reliability.md, "Kills and resume"),
so the rerun continues it like any killed run.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
import sys

log = logging.getLogger(__name__)

#: The environment variable holding the pid of the process a cell's run must not outlive.
CELL_PARENT_ENV = "PROBEFIELD_CELL_PARENT"
_PR_SET_PDEATHSIG = 1


def cell_environment() -> dict[str, str]:
    """What a cell's process environment adds so that it dies with this process."""
    return {CELL_PARENT_ENV: str(os.getpid())}


def die_with_parent() -> None:
    """Be killed when the process named in `CELL_PARENT_ENV` dies (Linux; elsewhere a
    debug line says it is not done). Exits at once if that parent is already gone."""
    parent = os.environ.pop(CELL_PARENT_ENV, None)  # not for the processes this one starts
    if not parent:
        return
    try:
        parent_pid = int(parent)
    except ValueError:
        log.warning("%s=%r is not a process id: not tied to a parent", CELL_PARENT_ENV, parent)
        return
    if not sys.platform.startswith("linux"):
        log.debug("%s is set, but dying with the parent is done on Linux only", CELL_PARENT_ENV)
        return
    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) != 0:
        log.warning("could not ask to die with the bench (errno %d)", ctypes.get_errno())
        return
    if os.getppid() != parent_pid:  # it died before the request was in place
        log.error("the bench that started this run (pid %d) is gone: stopping", parent_pid)
        os._exit(1)
