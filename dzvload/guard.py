"""Worker processes that die with their parent, whatever kills it.

A sweep's worker processes (the local process pool, a Dask LocalCluster's workers) and the
processes that draw a run's figures are children of the ``dzvload`` process. If that
process is killed outright (SIGKILL, an out-of-memory kill, a CI runner cancelling the job)
nothing in it runs any more, so the workers would stay alive, still computing and still
holding the terminal or pipe the parent wrote to. Each worker therefore guards itself when it starts:

* on Linux, ``prctl(PR_SET_PDEATHSIG, SIGKILL)``: the kernel kills it the moment its
  parent exits;
* everywhere, a daemon thread that polls the parent's process id and ends the worker
  (``os._exit``) within :data:`POLL_S` once the worker has been re-parented.

:func:`die_with_parent` is the local pools' initializer; :func:`dask_setup` is the
preload hook of a Dask worker (``LocalCluster(preload=["dzvload.guard"])``).
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time

#: How often the watchdog looks at the parent's process id [s].
POLL_S = 0.5
_PR_SET_PDEATHSIG = 1


def _death_signal() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no prctl: the watchdog remains
        pass


def die_with_parent(parent_pid: int | None = None) -> None:
    """Make this process end when its parent does (see the module docstring).

    Parameters
    ----------
    parent_pid : int, optional
        The parent's process id as the parent saw it (default: the current parent). A
        worker whose parent is already gone exits at once.
    """
    _death_signal()
    parent = os.getppid() if parent_pid is None else int(parent_pid)
    if os.getppid() != parent:
        os._exit(1)

    def watch() -> None:
        while True:
            time.sleep(POLL_S)
            if os.getppid() != parent:
                os._exit(1)

    threading.Thread(target=watch, name="dzvload-parent-watchdog", daemon=True).start()


def dask_setup(worker) -> None:  # noqa: ARG001 - the Dask preload hook's signature
    """Dask preload hook: the worker process dies with the process that started it."""
    die_with_parent()
