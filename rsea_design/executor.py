"""Run independent jobs on local processes or on a dask.distributed cluster.

One function, :func:`run_jobs`, used by study sweeps and by the Monte Carlo
analysis. Whichever executor runs them, the results are the same and come back
in the order of the jobs: each job is one call ``fn(job)`` with nothing shared
between calls, so a job's result depends only on ``fn`` and ``job`` (seed any
randomness from the job itself).

``fn`` must be a picklable top-level function (not a lambda or a closure) and
each job picklable data: the ``local`` executor starts its worker processes by
*spawning* (not forking), which is safe with threaded libraries such as CasADi
and dask but means workers import ``fn``'s module afresh.

>>> run_jobs(abs, [-1, 2, -3], executor="local", max_workers=1)
[1, 2, 3]
"""

from __future__ import annotations

import concurrent.futures
import functools
import logging
import multiprocessing
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .errors import ConfigError, did_you_mean
from .progress import silent_call

#: names accepted by ``executor=``
EXECUTORS = ("local", "dask")


def _check(executor: str, max_workers: int) -> None:
    if executor not in EXECUTORS:
        raise ConfigError(
            f"executor: found {executor!r}, expected one of {', '.join(EXECUTORS)}"
            f"{did_you_mean(str(executor), EXECUTORS)}")
    if isinstance(max_workers, bool) or not isinstance(max_workers, int) or max_workers < 1:
        raise ConfigError(f"executor.max_workers: found {max_workers!r}, expected an integer >= 1")


def _run_local(fn, jobs: Sequence, max_workers: int, progress) -> list:
    fn = functools.partial(silent_call, fn)    # a job reports no progress of its own
    n = len(jobs)
    workers = min(max_workers, n)
    if workers <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(fn(job))
            if progress is not None:
                progress(i + 1, n)
        return out
    ctx = multiprocessing.get_context("spawn")
    results: list[Any] = [None] * n
    pool = concurrent.futures.ProcessPoolExecutor(max_workers=workers, mp_context=ctx)
    try:
        futures = {pool.submit(fn, job): i for i, job in enumerate(jobs)}
        done = 0
        for fut in concurrent.futures.as_completed(futures):
            results[futures[fut]] = fut.result()
            done += 1
            if progress is not None:
                progress(done, n)
    except BaseException:
        # an error, Ctrl-C or SystemExit: no job is left running or queued
        _stop_pool(pool)
        raise
    pool.shutdown(wait=True)
    return results


def _stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel the queued jobs and terminate the workers of ``pool`` (without waiting for jobs)."""
    def workers():
        return list((getattr(pool, "_processes", None) or {}).values())

    procs = workers()
    pool.shutdown(wait=False, cancel_futures=True)
    # a worker the pool was still starting (on demand, e.g. under load) appears only now
    procs += [p for p in workers() if p not in procs]
    for p in procs:
        if p.is_alive():
            p.terminate()
    for p in procs:
        p.join(timeout=5)
        if p.is_alive():
            p.kill()


def _run_dask(fn, jobs: Sequence, address: str | None, max_workers: int, processes: bool,
              progress) -> list:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as err:
        raise ConfigError(f"executor.kind: 'dask' needs dask.distributed, which is not installed "
                          f"({err}); install the extra: pip install 'rsea-design[distributed]', "
                          f"or use executor kind 'local'") from None

    n = len(jobs)
    cluster = None
    if address is None:
        cluster = LocalCluster(n_workers=min(max_workers, max(n, 1)), threads_per_worker=1,
                               processes=processes, dashboard_address=None,
                               silence_logs=logging.ERROR)
        client = Client(cluster)
    else:
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError(f"executor.address: cannot connect to the dask scheduler at "
                              f"{address!r} ({err}); expected a running scheduler, e.g. "
                              f"tcp://host:8786, or no address for a local cluster") from None
    try:
        futures = client.map(functools.partial(silent_call, fn), list(jobs), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * n
        done = 0
        for fut in as_completed(futures):
            results[index[fut.key]] = fut.result()
            done += 1
            if progress is not None:
                progress(done, n)
        return results
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_jobs(fn: Callable[[Any], Any], jobs: Iterable, executor: str = "local",
             address: str | None = None, max_workers: int = 2, *, processes: bool = True,
             progress: Callable[[int, int], None] | None = None) -> list:
    """Run ``fn(job)`` for every job; return the results in the order of the jobs.

    Parameters
    ----------
    fn : callable
        A picklable top-level function of one argument.
    jobs : iterable
        The arguments, one per call (picklable).
    executor : {"local", "dask"}
        ``local``: a pool of ``max_workers`` spawned processes (``max_workers=1``
        or a single job runs in this process). ``dask``: a dask.distributed
        ``Client`` connected to ``address``, or to a ``LocalCluster`` of
        ``max_workers`` single-threaded workers started (and closed) here when
        ``address`` is None.
    address : str, optional
        Scheduler address for ``dask`` (e.g. ``tcp://10.0.0.5:8786``); ignored by ``local``.
    max_workers : int
        Number of worker processes (default 2: both cores of a small machine).
    processes : bool
        For a dask ``LocalCluster`` only: workers as processes (default) or
        threads in this process (quick to start, used in tests).
    progress : callable, optional
        Called as ``progress(done, total)`` after each finished job (e.g.
        :meth:`rsea_design.progress.Task.jobs_callback`). The jobs themselves run with
        progress off (:func:`rsea_design.progress.silent_call`).

    Returns
    -------
    list
        ``[fn(job) for job in jobs]``, whichever executor ran them.

    Raises
    ------
    ConfigError
        Unknown executor name, bad ``max_workers`` or an unreachable scheduler.
        An exception raised by ``fn`` is re-raised unchanged.

    Examples
    --------
    >>> run_jobs(str.upper, ["a", "b"], max_workers=1)
    ['A', 'B']
    """
    _check(executor, max_workers)
    jobs = list(jobs)
    if not jobs:
        return []
    if executor == "local":
        return _run_local(fn, jobs, max_workers, progress)
    return _run_dask(fn, jobs, address, max_workers, processes, progress)
