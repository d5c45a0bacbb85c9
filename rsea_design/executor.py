"""Run independent jobs on local processes or on a dask.distributed cluster.

One function, :func:`run_jobs`, used by study sweeps and by the Monte Carlo
analysis. Whichever executor runs them, the results are the same and come back
in the order of the jobs: each job is one call ``fn(job)`` with nothing shared
between calls, so a job's result depends only on ``fn`` and ``job`` (seed any
randomness from the job itself).

``fn`` must be a picklable top-level function (not a lambda or a closure) and
each job picklable data: the ``local`` executor starts its worker processes by
*spawning* (not forking), which is safe with threaded libraries such as CasADi
and dask but means workers import ``fn``'s module afresh (about 2.5 s of CPU a worker for
the Monte Carlo's, ``benchmarks/bench_synthesis.py``). So the pool is kept between calls
(:func:`shutdown_pool` stops it; it is stopped at exit and after any error or Ctrl-C): a
study's sweep and Monte Carlo, or a notebook's repeated Monte Carlo, start their workers
once. Jobs travel in batches of decreasing size (:func:`batch_sizes`: the first about
half a worker's share, the last single jobs): one message each way per batch, and what the
jobs of a batch share (the same parameter-set dict) is pickled once, while no worker waits
at the end for another's long last batch.

>>> run_jobs(abs, [-1, 2, -3], executor="local", max_workers=1)
[1, 2, 3]
"""

from __future__ import annotations

import atexit
import concurrent.futures
import contextlib
import itertools
import logging
import multiprocessing
import os
import signal
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

from .errors import ConfigError, did_you_mean
from .progress import silent_call

#: names accepted by ``executor=``
EXECUTORS = ("local", "dask")

#: seconds a dask address has to send its handshake (a scheduler sends it at once)
HANDSHAKE_TIMEOUT_S = 5.0
#: the largest handshake read from a dask address: a scheduler's is about 60 bytes
MAX_HANDSHAKE_BYTES = 64 * 1024


def _check(executor: str, max_workers: int) -> None:
    if executor not in EXECUTORS:
        raise ConfigError(
            f"executor: found {executor!r}, expected one of {', '.join(EXECUTORS)}"
            f"{did_you_mean(str(executor), EXECUTORS)}")
    if isinstance(max_workers, bool) or not isinstance(max_workers, int) or max_workers < 1:
        raise ConfigError(f"executor.max_workers: found {max_workers!r}, expected an integer >= 1")


@contextlib.contextmanager
def _workers_without_sigint():
    """SIGINT blocked in this thread while worker processes (and a pool's threads) start.

    The mask is inherited by the processes spawned meanwhile, so a Ctrl-C (SIGINT to the
    whole process group) reaches only this process, which stops the workers itself
    (:func:`_stop_pool`, a cluster's ``close``): no worker prints a ``KeyboardInterrupt``
    traceback. A SIGINT that arrives meanwhile is held, and raised here when the block ends.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def batch_sizes(n_jobs: int, workers: int) -> list[int]:
    """Jobs per batch, in the order sent: guided self-scheduling (each batch 1 / (2 x workers)
    of the jobs not yet sent, at least one).

    A batch is one call in a worker (one pickled message each way), so a job's set-up
    (unpickling a parameter set the jobs share) is paid once a batch; the batches shrink to
    single jobs at the end, so when the last one finishes the other workers have been idle
    for at most about one job (with equal batches, about half a batch: issue 28 measured
    0.9 s idle of a 17 s run of 40 samples in batches of 5 on 2 workers).

    >>> batch_sizes(40, 2)
    [10, 8, 6, 4, 3, 3, 2, 1, 1, 1, 1]
    >>> batch_sizes(3, 2), batch_sizes(1, 4), batch_sizes(200, 1)[:4]
    ([1, 1, 1], [1], [100, 50, 25, 13])
    """
    left, out = int(n_jobs), []
    while left > 0:
        out.append(max(1, -(-left // (2 * max(int(workers), 1)))))
        left -= out[-1]
    return out


#: the environment variable of OpenBLAS's thread count (numpy's and scipy's), set to 1 in
#: the local pool's workers and a LocalCluster's unless it is set here
BLAS_THREADS_VAR = "OPENBLAS_NUM_THREADS"


def run_batch(fn, batch: Sequence) -> list:
    """``[fn(job) for job in batch]``, progress off: what one worker runs for one batch."""
    return [silent_call(fn, job) for job in batch]


def _batches(jobs: Sequence, size: int | None, workers: int) -> list[list]:
    """``jobs`` cut in batches of ``size`` each, or of :func:`batch_sizes` when None."""
    sizes = batch_sizes(len(jobs), workers) if size is None else [size] * -(-len(jobs) // size)
    edges = list(itertools.accumulate(sizes, initial=0))
    return [list(jobs[a:b]) for a, b in zip(edges[:-1], edges[1:])]


#: the local pool, kept between calls (its workers have imported the jobs' modules and
#: filled their caches): (pool, number of workers) or None
_POOL: dict[str, Any] = {"pool": None, "workers": 0}


def _local_pool(workers: int) -> concurrent.futures.ProcessPoolExecutor:
    """The kept pool of ``workers`` spawned processes (a new one when the size differs)."""
    pool = _POOL["pool"]
    if pool is not None and (_POOL["workers"] != workers or getattr(pool, "_broken", False)):
        shutdown_pool()
        pool = None
    if pool is None:
        ctx = multiprocessing.get_context("spawn")
        # one BLAS thread a worker (unless the user chose a number): OpenBLAS reads it when
        # numpy loads, which in a spawned worker is after this initializer (os.putenv: no
        # import); its idle threads otherwise spin on the other workers' cores
        env = () if BLAS_THREADS_VAR in os.environ else (BLAS_THREADS_VAR, "1")
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=os.putenv if env else None,
            initargs=env)
        _POOL.update(pool=pool, workers=workers)
    return pool


def shutdown_pool() -> None:
    """Stop the kept local pool, if any (also run at exit); the next call starts a new one.

    >>> shutdown_pool()
    """
    pool = _POOL["pool"]
    _POOL.update(pool=None, workers=0)
    if pool is not None:
        pool.shutdown(wait=True, cancel_futures=True)


atexit.register(shutdown_pool)


def _run_local(fn, jobs: Sequence, max_workers: int, progress, size: int | None) -> list:
    n = len(jobs)
    workers = min(max_workers, n)
    if workers <= 1:
        out = []
        for i, job in enumerate(jobs):
            out.append(silent_call(fn, job))    # a job reports no progress of its own
            if progress is not None:
                progress(i + 1, n)
        return out
    batches = _batches(jobs, size, workers)
    results: list[Any] = [None] * len(batches)
    pool = _local_pool(workers)
    try:
        with _workers_without_sigint():   # the pool starts its workers on submit
            futures = {pool.submit(run_batch, fn, b): i for i, b in enumerate(batches)}
        done = 0
        for fut in concurrent.futures.as_completed(futures):
            results[futures[fut]] = fut.result()
            done += len(results[futures[fut]])
            if progress is not None:
                progress(done, n)
    except BaseException:
        # an error, Ctrl-C or SystemExit: no job is left running or queued
        _POOL.update(pool=None, workers=0)
        _stop_pool(pool)
        raise
    return [r for batch in results for r in batch]


def _stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Cancel the queued jobs and terminate the workers of ``pool`` (without waiting for jobs)."""
    def workers():
        return list((getattr(pool, "_processes", None) or {}).values())

    procs = workers()
    # the pool's manager thread reaps the workers too (a broken pool's clean-up): a worker it
    # has reaped but not yet marked (its returncode) looks alive to any other thread
    manager = getattr(pool, "_executor_manager_thread", None)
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
            p.join(timeout=5)
    if manager is not None:
        manager.join(timeout=10)    # it has joined every worker: their exit codes are set


def _probe_failure(sock: socket.socket, deadline: float) -> str | None:
    """Why the peer on ``sock`` is not a dask scheduler (None: it sent a scheduler's handshake).

    A dask comm frames each message as ``total: u64, n: u64, n lengths: u64, frames`` and a
    scheduler writes its handshake (msgpack with ``pickle-protocol``) as soon as it accepts
    a connection. At most :data:`MAX_HANDSHAKE_BYTES` are read, each read with the time
    left before ``deadline``; nothing of the peer's bytes sizes an allocation.
    """
    closed = []

    def read(n: int) -> bytes:
        buf = b""
        while len(buf) < n:
            sock.settimeout(max(deadline - time.monotonic(), 0.01))
            try:
                chunk = sock.recv(n - len(buf))
            except (socket.timeout, TimeoutError):
                break
            except OSError:             # reset by the peer
                chunk = b""
            if not chunk:
                closed.append(True)
                break
            buf += chunk
        return buf

    head = read(16)
    if not head and closed:
        return "it closed the connection without sending anything"
    if not head:
        # an HTTP server (e.g. the dashboard's port) speaks only when asked
        try:
            sock.sendall(b"GET / HTTP/1.0\r\n\r\n")
        except OSError:
            return "it closed the connection without sending anything"
        deadline = time.monotonic() + 1.0
        answer = read(64)
        if answer.startswith(b"HTTP/"):
            first = answer.split(b"\r\n")[0].decode("ascii", "replace")
            return (f"an HTTP server answered ({first!r}; a dask dashboard's port?), and the "
                    f"scheduler's port (8786 by default) is another one")
        if answer:
            return f"it sent {answer[:32]!r} only when written to"
        return f"it accepted the connection but sent nothing within {HANDSHAKE_TIMEOUT_S:g} s"
    if head.startswith(b"HTTP/"):
        first = (head + read(48)).split(b"\r\n")[0].decode("ascii", "replace")
        return f"an HTTP server answered ({first!r})"
    if len(head) < 16:
        return f"it sent {head!r} and closed the connection"
    total, n_frames = struct.unpack("<QQ", head)
    if not (16 <= total <= MAX_HANDSHAKE_BYTES and 1 <= n_frames <= 64
            and total >= 8 * (1 + n_frames)):
        return f"it sent {head!r}, not the frame header of a dask message"
    body = read(total - 8)
    if len(body) < total - 8 or b"pickle-protocol" not in body:
        return f"it sent {(head + body)[:32]!r}..., not a dask scheduler's handshake"
    return None


def check_dask_address(address: str, timeout_s: float = HANDSHAKE_TIMEOUT_S) -> None:
    """Refuse an ``executor.address`` whose peer is not a dask scheduler, before any work.

    distributed reads a peer's first 8 bytes as the size of the frame to allocate, so an
    HTTP server's ``HTTP/1.1`` becomes a 3 EiB allocation: the address is probed first,
    with a timeout and a size bound (:func:`_probe_failure`). Only ``tcp://`` addresses
    (and ``host:port``) are probed; other protocols (``tls://``, ``ucx://``) are left to
    distributed.

    >>> check_dask_address("tcp://127.0.0.1:1")          # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    rsea_design.errors.ConfigError: executor.address: cannot connect to 'tcp://127.0.0.1:1' (...); expected a running dask scheduler, e.g. tcp://host:8786, or no address for a local cluster
    """
    scheme, _, loc = address.rpartition("://")
    if scheme not in ("", "tcp"):
        return
    host, sep, port = loc.rpartition(":")
    host = host.strip("[]")
    expected = "expected a running dask scheduler, e.g. tcp://host:8786, or no address for a " \
               "local cluster"
    if not sep or not host or not port.isdigit() or not 0 < int(port) < 65536:
        raise ConfigError(f"executor.address: found {address!r}, expected tcp://HOST:PORT "
                          f"(a dask scheduler's address, e.g. tcp://host:8786)")
    deadline = time.monotonic() + timeout_s
    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout_s)
    except OSError as err:
        raise ConfigError(f"executor.address: cannot connect to {address!r} "
                          f"({err.strerror or err}); {expected}") from None
    with sock:
        problem = _probe_failure(sock, deadline)
    if problem is not None:
        raise ConfigError(f"executor.address: {address!r} is not a dask scheduler: {problem}; "
                          f"{expected}")


def _run_dask(fn, jobs: Sequence, address: str | None, max_workers: int, processes: bool,
              progress, size: int | None) -> list:
    try:
        from dask.distributed import Client, LocalCluster, as_completed
    except ImportError as err:
        raise ConfigError(f"executor.kind: 'dask' needs dask.distributed, which is not installed "
                          f"({err}); install the extra: pip install 'rsea-design[distributed]', "
                          f"or use executor kind 'local'") from None

    n = len(jobs)
    cluster = None
    if address is None:
        env = {} if not processes or BLAS_THREADS_VAR in os.environ else {BLAS_THREADS_VAR: "1"}
        with _workers_without_sigint():
            cluster = LocalCluster(n_workers=min(max_workers, max(n, 1)), threads_per_worker=1,
                                   processes=processes, dashboard_address=None,
                                   silence_logs=logging.ERROR, **({"env": env} if env else {}))
            client = Client(cluster)
    else:
        check_dask_address(address)
        try:
            client = Client(address, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise ConfigError(f"executor.address: cannot connect to the dask scheduler at "
                              f"{address!r} ({err}); expected a running scheduler, e.g. "
                              f"tcp://host:8786, or no address for a local cluster") from None
    try:
        batches = _batches(jobs, size, sum(client.nthreads().values()) or max_workers)
        futures = client.map(run_batch, [fn] * len(batches), batches, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results: list[Any] = [None] * len(batches)
        done = 0
        for fut in as_completed(futures):
            i = index[fut.key]
            results[i] = fut.result()
            done += len(results[i])
            if progress is not None:
                progress(done, n)
        return [r for batch in results for r in batch]
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def run_jobs(fn: Callable[[Any], Any], jobs: Iterable, executor: str = "local",
             address: str | None = None, max_workers: int = 2, *, processes: bool = True,
             progress: Callable[[int, int], None] | None = None,
             batch: int | None = None) -> list:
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
        Called as ``progress(done, total)`` after each finished batch, ``done`` counting
        jobs (e.g. :meth:`rsea_design.progress.Task.jobs_callback`). The jobs themselves run
        with progress off (:func:`rsea_design.progress.silent_call`).
    batch : int, optional
        Jobs sent to a worker together (one call, one message each way); default
        :func:`batch_sizes` (decreasing, single jobs last). The results do not depend on it.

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
    if batch is not None and (isinstance(batch, bool) or not isinstance(batch, int) or batch < 1):
        raise ConfigError(f"executor batch: found {batch!r}, expected an integer >= 1")
    if executor == "local":
        return _run_local(fn, jobs, max_workers, progress, batch)
    return _run_dask(fn, jobs, address, max_workers, processes, progress, batch)
