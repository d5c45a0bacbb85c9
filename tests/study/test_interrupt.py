"""Ctrl-C during an IPOPT solve stops `rsea-design run` with exit 130 and caches nothing of that
stage (CasADi catches the KeyboardInterrupt itself; rsea_design.solver re-raises it); worker
pools are shut down on any exit."""

import os
import signal
import subprocess
import sys
import time

import pytest
import yaml

from rsea_design.executor import run_jobs

from .conftest import synthetic_frfs

# the real CLI, with call_solver wrapped to say on stderr when a solve starts
_DRIVER = """
import sys
import rsea_design.solver as s
import rsea_design.synthesis.qsolve as q
real = s.call_solver
def announced(fn, *a, **k):
    print("SOLVING", file=sys.stderr, flush=True)
    return real(fn, *a, **k)
q.call_solver = announced
from rsea_design.cli import main
sys.exit(main(sys.argv[1:]))
"""


@pytest.mark.slow
def test_sigint_during_ipopt_exits_130_and_caches_no_synthesis(tmp_path):
    synthetic_frfs(tmp_path, n=20, w_max_exp=2.5)
    study = {"name": "sigint", "actuator": {"params": "kong2012_crsea"},
             "uncertainty": {"frfs": ["g0.csv", "g1.csv"], "order": 2},
             "synthesis": {"compare_paper_q": False,
                           "q_filter": {"order": 3, "margin_db": 6.0, "starts": 20}}}
    p = tmp_path / "study.yaml"
    p.write_text(yaml.safe_dump(study), encoding="utf-8")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-c", _DRIVER, "run", str(p), "--out", str(out)],
                            stderr=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            start_new_session=True)
    try:
        for line in proc.stderr:
            if line.startswith("SOLVING"):
                break
        else:
            pytest.fail(f"no solve started; exit {proc.wait()}")
        time.sleep(0.2)                      # well inside the first IPOPT solve
        t0 = time.perf_counter()
        proc.send_signal(signal.SIGINT)
        _, rest = proc.communicate(timeout=120)
        stopped_after = time.perf_counter() - t0
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert proc.returncode == 130, (proc.returncode, rest)
    assert "interrupted" in rest.lower()
    cache = out / ".cache"
    stages = sorted(f.name.split("-")[0] for f in cache.glob("*.json"))
    assert stages == ["actuator", "plant", "uncertainty"]        # nothing of the synthesis
    assert not (out / "results.json").exists()
    print(f"stopped {stopped_after:.2f} s after SIGINT")


def _sleep_then(x):
    time.sleep(x)
    return x


def test_worker_pool_is_shut_down_on_interrupt():
    import multiprocessing

    calls = {"n": 0}

    def progress(done, total):
        calls["n"] += 1
        raise KeyboardInterrupt          # as if Ctrl-C arrived after the first finished job

    before = set(multiprocessing.active_children())
    with pytest.raises(KeyboardInterrupt):
        run_jobs(_sleep_then, [0.0, 30.0, 30.0, 30.0], max_workers=2, progress=progress)
    left = [c for c in multiprocessing.active_children() if c not in before and c.is_alive()]
    assert calls["n"] == 1 and left == []   # no worker left running a 30 s job
