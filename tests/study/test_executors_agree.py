"""A sweep's points give the same results and the same warnings, bit for bit, in this process,
in the local process pool, on dask worker processes and on dask worker threads (two threads a
worker: the case where a process-global warnings filter raced), each repeated (issue 24)."""

import logging

import pytest

from rsea_design.executor import run_jobs
from rsea_design.study.schema import load_study
from rsea_design.study.stages import REGISTRY, run_point, run_stages, sweep_jobs

from .test_sweep import _study


@pytest.fixture(scope="module")
def jobs(tmp_path_factory):
    d = tmp_path_factory.mktemp("sweep")
    p = _study(d, {"kind": "local"})
    cfg = load_study(p)
    before = [s.name for s in REGISTRY.active(cfg) if s.name != "sweep"]
    return sweep_jobs(cfg, p, run_stages(cfg, p, before))


@pytest.fixture(scope="module")
def reference(jobs):
    out = [run_point(j) for j in jobs]
    assert any(p["warnings"] for p in out) and all(p["ok"] for p in out)
    return out


def _agree(jobs, reference, repeats):
    pytest.importorskip("dask.distributed")
    from dask.distributed import LocalCluster

    for _ in range(repeats):
        assert run_jobs(run_point, jobs, executor="local", max_workers=2) == reference
    for processes in (True, False):
        # threads: one worker in this process (inproc://, no network); processes: on loopback
        net = {"host": "127.0.0.1"} if processes else {}
        with LocalCluster(n_workers=2 if processes else 1, threads_per_worker=2,
                          processes=processes, dashboard_address=None,
                          silence_logs=logging.ERROR, **net) as cl:
            for _ in range(repeats):
                got = run_jobs(run_point, jobs, executor="dask", address=cl.scheduler_address, batch=1)
                assert got == reference, f"dask {'processes' if processes else 'threads'}"


def test_points_agree_across_executors(jobs, reference):
    _agree(jobs[:2], reference[:2], repeats=2)


@pytest.mark.slow
def test_points_agree_across_executors_20_times(jobs, reference):
    _agree(jobs, reference, repeats=20)
