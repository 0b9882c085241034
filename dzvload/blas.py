"""One way to keep BLAS/LAPACK single-threaded: in this process, and in the workers it starts.

dzvload's linear algebra works on many small dense matrices (eigen-decompositions and
exponentials of loops of a few dozen to a few hundred states, the aeroelastic chain's
balanced reduction). Multi-threaded OpenBLAS gains little there on an idle machine and
loses a lot on a busy one (measured on the shared 2-core machine: ``eigvals`` of a
210 x 210 matrix 25 ms on one thread, 0.2-3 s on two; an 18 x 18 ``expm`` 25x slower), and
single-threaded the results do not depend on the machine's core count (the chain's small
Hankel singular values depend on rounding). Parallelism comes from the engine's own
threads and from worker processes instead.
"""

from __future__ import annotations

import contextlib
import os
from typing import Iterator

#: Environment variables that set the BLAS/OpenMP threads of a new process, and the
#: engine's kernel threads (:func:`dzvload.sim.modal.threads`).
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "DZVLOAD_THREADS")

_CONTROLLER: list = []  # (modules loaded when made, threadpoolctl's controller)


def _controller():
    """threadpoolctl's controller of every BLAS/OpenMP library loaded, made again when modules
    were imported since (a library loaded after the controller was made would escape its limit).

    scipy's own BLAS/LAPACK is loaded first: scipy.linalg imported lazily inside a limited block
    would otherwise run on all cores there, and its results would depend on the core count."""
    import sys

    if "scipy.linalg" not in sys.modules:
        import scipy.linalg  # noqa: F401
    if not _CONTROLLER or _CONTROLLER[0][0] != len(sys.modules):
        from threadpoolctl import ThreadpoolController

        ctl = ThreadpoolController()
        _CONTROLLER[:] = [(len(sys.modules), ctl)]
    return _CONTROLLER[0][1]


@contextlib.contextmanager
def single_thread(n: int = 0) -> Iterator[None]:
    """Context: one BLAS/LAPACK and OpenMP thread in this process (threadpoolctl).

    Parameters
    ----------
    n : int
        Order of the matrices handled inside (documentation; every order is limited).
    """
    limits = _controller().limit(limits=1)
    try:
        yield
    finally:
        limits.restore_original_limits()


@contextlib.contextmanager
def workers_single_threaded() -> Iterator[None]:
    """Context: processes started inside inherit one BLAS/OpenMP thread and one kernel
    thread each (:data:`THREAD_ENV`, set where the user has not set them; restored after)."""
    old = {k: os.environ.get(k) for k in THREAD_ENV}
    for k in THREAD_ENV:
        os.environ.setdefault(k, "1")
    try:
        yield
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
