"""run_jobs: same results, same order, on local processes and on a dask LocalCluster."""

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.executor import run_jobs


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
