"""The executors of sweeps: chunks computed in local worker processes or on a Dask cluster.

A task is ``(plan, chunk, tag)``: a :class:`dzvload.sweep.execute.SweepPlan`, a chunk index
and a tag the result carries back (which sweep of several it belongs to). The task body
``fn(plan, chunk, tag) -> (tag, chunk, table, seconds)`` is passed in, a module-level
function (it is pickled to the workers). No task queue of our own: the standard library's
process pool and Dask's scheduler are used as they are (:mod:`dzvload.sweep.execute`).
"""

from __future__ import annotations

import contextlib
import os
from typing import Any, Callable, Iterator

from dzvload.blas import workers_single_threaded
from dzvload.errors import DzvloadError, InputError, SimulationError

#: A unit of work: (plan, chunk, tag); the tag comes back with the result.
Task = tuple[Any, int, Any]


def local_results(fn: Callable, tasks: list[Task], jobs: int, max_restarts: int) -> Iterator[tuple[Any, int, Any, float]]:
    """``fn(plan, chunk, tag)`` of every task computed locally, yielded as they finish."""
    if jobs <= 1 or len(tasks) <= 1:
        for plan, c, tag in tasks:
            yield fn(plan, c, tag)
        return
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor, as_completed
    from concurrent.futures.process import BrokenProcessPool

    from dzvload.guard import die_with_parent

    todo = {(t[2], t[1]): t for t in tasks}
    restarts = 0
    ctx = mp.get_context("spawn")
    while todo:
        with workers_single_threaded():  # workers die with this process, whatever kills it
            pool = ProcessPoolExecutor(max_workers=min(jobs, len(todo)), mp_context=ctx,
                                       initializer=die_with_parent, initargs=(os.getpid(),))
        try:
            futs = {pool.submit(fn, plan, c, tag): key for key, (plan, c, tag) in todo.items()}
            broken = False
            for f in as_completed(futs):
                try:
                    res = f.result()
                except BrokenProcessPool:
                    broken = True
                    break
                del todo[(res[0], res[1])]
                yield res
            if broken:  # chunks that finished before the pool broke are results too
                for f in futs:
                    if futs[f] in todo and f.done() and not f.cancelled() and f.exception() is None:
                        res = f.result()
                        del todo[(res[0], res[1])]
                        yield res
        except BaseException:  # an interrupt, an error, or the consumer closing the iterator
            pool.shutdown(wait=False, cancel_futures=True)
            for proc in mp.active_children():  # the running chunks stop now, not when they end
                proc.terminate()
            raise
        pool.shutdown(wait=True, cancel_futures=True)
        if todo:
            restarts += 1
            if restarts > max_restarts:
                left = [c for _, c in list(todo)[:5]]
                raise SimulationError("--jobs", jobs, f"worker processes that stay alive (the pool broke {restarts} times; chunks left: {left}...)")


def dask_results(fn: Callable, tasks: list[Task], client: Any, label: str | None = None) -> Iterator[tuple[Any, int, Any, float]]:
    """``fn(plan, chunk, tag)`` of every task computed on a Dask cluster, yielded as they finish.

    *label* names the tasks on the cluster (``dzvload-<label>-<chunk>``; default: the sweep
    plan's key)."""
    from distributed import as_completed

    # The plan travels inside each task (not scattered): a task lost with its worker can be
    # run again anywhere, whatever other workers have died.
    futs = [client.submit(fn, plan, c, tag, key=f"dzvload-{label or 'sweep-' + plan.key[:16]}-chunk-{c:06d}", pure=False)
            for plan, c, tag in tasks]
    try:
        for f in as_completed(futs):
            if f.status == "error":
                exc = f.exception()
                if isinstance(exc, DzvloadError):
                    raise exc
                raise SimulationError("--scheduler", f.key, f"a chunk that computes (it failed on the cluster: {type(exc).__name__}: {exc})")
            res = f.result()
            f.release()
            yield res
    finally:
        client.cancel(futs)


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, scheduler_file: str | None = None, workers: int | None = None, **cluster_kwargs: Any) -> Iterator[Any]:
    """A :class:`distributed.Client`: to a scheduler address or file, or to a new LocalCluster.

    Parameters
    ----------
    scheduler : str, optional
        Scheduler address, e.g. ``tcp://127.0.0.1:8786``.
    scheduler_file : str, optional
        Scheduler file written by ``dask scheduler --scheduler-file``.
    workers : int, optional
        Start a :class:`distributed.LocalCluster` with this many worker processes, one
        thread each (``cluster_kwargs`` are passed on, e.g. ``memory_limit``).
    """
    from distributed import Client, LocalCluster

    given = sum(x is not None for x in (scheduler, scheduler_file, workers))
    if given != 1:
        raise InputError("--scheduler/--scheduler-file/--workers", None, "exactly one of them for a Dask run")
    if workers is not None:
        if workers < 1:
            raise InputError("--workers", workers, "at least 1 worker")
        # each worker dies with this process, whatever kills it (dzvload.guard)
        kw = dict(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                  preload=["dzvload.guard"])
        kw.update(cluster_kwargs)
        with workers_single_threaded():
            cluster = LocalCluster(**kw)
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()
        return
    try:
        client = Client(scheduler_file=scheduler_file, timeout="20s") if scheduler_file else Client(scheduler, timeout="20s")
    except (OSError, TimeoutError, ValueError) as exc:
        where = "--scheduler-file" if scheduler_file else "--scheduler"
        raise InputError(where, scheduler_file or scheduler, f"a reachable Dask scheduler ({type(exc).__name__}: {exc})") from None
    try:
        yield client
    finally:
        client.close()
