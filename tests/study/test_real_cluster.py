"""A real dask cluster on loopback, set up as dask's docs show (`dask scheduler`, then `dask
worker ADDRESS` processes with their default threads): a sweep and a Monte Carlo through
``executor.address`` give the local pool's results, warnings included (issue 24: with
`--nthreads 2` workers the sweep exited 1 on a QBoundWarning raised in a worker thread)."""

import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from rsea_design.analysis.montecarlo import monte_carlo
from rsea_design.study.runner import run_study

from .test_sweep import _study

pytestmark = pytest.mark.slow


def _dask_cli() -> str:
    exe = Path(sys.executable).with_name("dask")
    if not exe.exists():
        found = shutil.which("dask")
        if found is None:
            pytest.skip("the dask command line is not installed")
        exe = Path(found)
    return str(exe)


@pytest.fixture(scope="module")
def scheduler_address(tmp_path_factory):
    pytest.importorskip("dask.distributed")
    from dask.distributed import Client

    dask = _dask_cli()
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1"}
    log = tmp_path_factory.mktemp("dask") / "scheduler.log"
    procs = []
    with open(log, "w") as fh:
        procs.append(subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                                       "--no-dashboard"], stdout=fh, stderr=subprocess.STDOUT,
                                      env=env))
    try:
        address = None
        for _ in range(600):
            m = re.search(r"Scheduler at:\s+(tcp://127\.0\.0\.1:\d+)", log.read_text())
            if m:
                address = m.group(1)
                break
            if procs[0].poll() is not None:
                pytest.fail(f"dask scheduler exited: {log.read_text()}")
            time.sleep(0.1)
        assert address, log.read_text()
        for _ in range(2):                  # default threads: one per core
            procs.append(subprocess.Popen([dask, "worker", address, "--no-dashboard",
                                           "--host", "127.0.0.1"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                          env=env))
        with Client(address, timeout="30s") as c:
            c.wait_for_workers(2, timeout=120)
            assert sum(c.nthreads().values()) >= 2
        yield address
    finally:
        for p in procs[::-1]:
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def test_sweep_on_a_real_cluster_equals_the_local_pool(tmp_path, scheduler_address):
    a, b = tmp_path / "a", tmp_path / "b"
    a.mkdir()
    b.mkdir()
    ra = run_study(_study(a, {"kind": "local", "max_workers": 2}), a / "out", quiet=True)
    rb = run_study(_study(b, {"kind": "dask", "address": scheduler_address}), b / "out", quiet=True)
    sa, sb = ra.results["sweep"], rb.results["sweep"]
    assert all(p.ok for p in sb.points)
    assert sa.points == sb.points            # values, metrics, results and warnings
    assert any(p.warnings for p in sb.points)


def test_monte_carlo_on_a_real_cluster_equals_the_local_pool(scheduler_address):
    kw = dict(pid=(5.0, 25.08, 0.2508), q_z=None, n_samples=6, seed=3, sine_s=0.5,
              walking_s=0.5)
    local = monte_carlo(**kw, executor="local", max_workers=2)
    remote = monte_carlo(**kw, executor="dask", address=scheduler_address)
    assert remote.samples == local.samples and remote.n_stable == local.n_stable
