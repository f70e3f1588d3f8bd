"""Worker processes die with the run that started them (orchestration only, no science).

On Linux the kernel can send a signal to a process when its parent ends, however the parent ends
(``prctl(PR_SET_PDEATHSIG)``; SIGKILL of the parent included). The batch runner uses it twice: the fork
server (whose parent is the main ``msdata run`` process) asks for it when it starts
(:mod:`msdata._forkserver`), and every worker (whose parent is the fork server) asks for it in
:func:`worker_init`. So after the main process is killed no worker goes on computing or writing.
Elsewhere (macOS, Windows) :func:`die_with_parent` does nothing and returns False.
"""

from __future__ import annotations

import os
import signal
import sys

__all__ = ["die_with_parent", "worker_init"]

PR_SET_PDEATHSIG = 1


def die_with_parent(sig: int = signal.SIGKILL if hasattr(signal, "SIGKILL") else 9) -> bool:
    """Ask the kernel to send ``sig`` to this process when its parent ends; True when it will."""
    if not sys.platform.startswith("linux"):
        return False
    import ctypes

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        return int(libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0)) == 0
    except (OSError, AttributeError):
        return False


def worker_init(main_pid: int) -> None:
    """Initializer of the runner's worker processes.

    Ctrl-C reaches the whole process group: the workers ignore SIGINT and leave it to the main process,
    which stops them (no traceback from every worker). The worker dies with its parent, and exits at
    once when the run that started it is already gone.
    """
    from msdata.fileio import pid_alive

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent()
    if not pid_alive(main_pid):
        os._exit(1)
