"""run_jobs: same results, same order, on local processes and on a dask LocalCluster."""

import os

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.executor import batch_sizes, run_jobs, shutdown_pool


def _pid_sweep_jobs():
    # Characteristic polynomial of the cRSEA PID loop [TMECH12]:
    # K_D s^2 + (K_P + 1/(N_S N_W)) s + K_I, N_S = 6, N_W = 10, swept over K_P.
    kd, ki = 0.251, 25.1
    return [[kd, kp + 1 / 60, ki] for kp in (1.0, 2.0, 5.0, 8.0, 12.0)]


def test_local_processes_equal_inline_and_keep_order():
    jobs = _pid_sweep_jobs()
    inline = [np.roots(j) for j in jobs]
    got = run_jobs(np.roots, jobs, executor="local", max_workers=2)
    assert len(got) == len(jobs)
    for a, b in zip(got, inline):
        np.testing.assert_array_equal(a, b)  # bitwise: same function, same inputs
    # K_P = 5 gives the paper's double pole at -10 rad/s ([TMECH12], 1e-3 rounding of K_D, K_I)
    np.testing.assert_allclose(np.sort(got[2].real), [-10, -10], atol=0.1)


def test_dask_local_cluster_equals_local():
    pytest.importorskip("dask.distributed")
    jobs = _pid_sweep_jobs()
    local = run_jobs(np.roots, jobs, executor="local", max_workers=1)
    seen = []
    dask = run_jobs(np.roots, jobs, executor="dask", max_workers=2, processes=False,
                    progress=lambda d, n: seen.append((d, n)))
    for a, b in zip(dask, local):
        np.testing.assert_array_equal(a, b)
    assert seen[-1] == (len(jobs), len(jobs))


def test_empty_and_bad_executor():
    assert run_jobs(np.roots, [], executor="dask") == []
    with pytest.raises(ConfigError, match="did you mean 'dask'"):
        run_jobs(np.roots, [[1, 1]], executor="dusk")
    with pytest.raises(ConfigError, match="max_workers: found 0"):
        run_jobs(np.roots, [[1, 1]], max_workers=0)


def test_job_error_propagates():
    with pytest.raises(ValueError):
        run_jobs(float, ["1.0", "not a number"], executor="local", max_workers=2)


def _pid_of(_):
    return os.getpid()


def test_batches_do_not_change_results_or_order():
    jobs = _pid_sweep_jobs() * 3                      # 15 jobs
    inline = [np.roots(j) for j in jobs]
    for batch in (None, 1, 2, 4, 15, 100):
        got = run_jobs(np.roots, jobs, executor="local", max_workers=2, batch=batch)
        assert len(got) == len(jobs)
        for a, b in zip(got, inline):
            np.testing.assert_array_equal(a, b)       # bitwise, in the jobs' order
    with pytest.raises(ConfigError, match="batch: found 0"):
        run_jobs(np.roots, jobs, batch=0)
    # guided: each batch a quarter (2 workers) of the jobs not yet sent, at least one; every
    # job in exactly one batch, single jobs last
    for n, w in ((40, 2), (8, 2), (3, 2), (1, 4), (200, 4)):
        sizes = batch_sizes(n, w)
        assert sum(sizes) == n and sizes == sorted(sizes, reverse=True) and sizes[-1] == 1
        assert sizes[0] == -(-n // (2 * w))
    assert batch_sizes(40, 2) == [10, 8, 6, 4, 3, 3, 2, 1, 1, 1, 1]


def test_local_pool_is_kept_between_calls_and_stopped_on_demand():
    shutdown_pool()
    a = set(run_jobs(_pid_of, range(8), max_workers=2, batch=1))
    b = set(run_jobs(_pid_of, range(8), max_workers=2, batch=1))
    assert os.getpid() not in a and b <= a           # the second call ran on the same workers
    shutdown_pool()
    c = set(run_jobs(_pid_of, range(8), max_workers=2, batch=1))
    assert not (c & a)                               # a new pool after shutdown_pool
    shutdown_pool()


def test_progress_counts_jobs_of_finished_batches():
    seen = []
    run_jobs(abs, list(range(-7, 0)), max_workers=2, batch=3, progress=lambda d, n: seen.append((d, n)))
    assert sorted(d for d, _ in seen)[-1] == 7 and {n for _, n in seen} == {7}
    assert sorted(d for d, _ in seen) in ([3, 6, 7], [1, 4, 7], [3, 4, 7])


def _threads_with_numpy(_):
    import numpy  # noqa: F401  (loaded: OpenBLAS has started its threads, if any)

    return len(os.listdir("/proc/self/task"))


@pytest.mark.skipif(not os.path.isdir("/proc/self/task") or "OPENBLAS_NUM_THREADS" in os.environ,
                    reason="Linux /proc; the user's own OpenBLAS thread count is kept")
def test_local_workers_run_one_blas_thread():
    # issue 28: OpenBLAS's idle threads spin; in each of two workers on two cores they took
    # the other worker's core. The pool's workers start with OPENBLAS_NUM_THREADS=1: one
    # thread in a worker that loaded numpy
    shutdown_pool()
    assert set(run_jobs(_threads_with_numpy, range(4), max_workers=2, batch=1)) == {1}
    shutdown_pool()
