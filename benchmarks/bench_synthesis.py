"""Synthesis benchmark: Q synthesis time per order, Monte Carlo samples per second, joint vs two-stage.

Run: ``.venv/bin/python benchmarks/bench_synthesis.py`` (prints tables; no asserts);
``--mc`` prints the Monte Carlo tables only (``--repeat N``: N runs of each row, the median
quoted, default 3; ``--no-dask`` leaves out the dask cluster).
Uses the bench's shipped closed-loop FRF logs (data/logs/closed_loop_frf_*.csv).

The Monte Carlo's scaling (issue 28): samples/s at 1 worker (in this process) and at 2 workers
(the local pool: ``cold``, the pool started in the call; ``warm``, the pool kept from an earlier
call, with the equal batches of before and the guided batches of now, in the same run), the
parallel efficiency ``(samples/s at k) / (k x samples/s at 1)``, the same with the time each
worker waited for a core held by other processes taken out (``corr.``), the worker start-up
(spawn and import of the Monte Carlo's module), and the same on a dask cluster of separate
``dask scheduler`` and ``dask worker`` processes on 127.0.0.1 (each worker warmed by one run,
as a long-lived cluster is). Each row gives the load average when it ran.
"""

from __future__ import annotations

import glob
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


PID0 = (5.0, 25.1, 0.251)


def _paper_q():
    """The paper's Q at the bench's sample time (discretized as the synthesis does)."""
    from rsea_design.bench import default_rig
    from rsea_design.synthesis.discretize import c2d

    return c2d([2500.0], [1.0, 70.5, 2500.0], default_rig("crsea").sample_time_s)


def _proc_cpu(pids) -> float:
    """CPU seconds (user + system) the processes ``pids`` have used so far (Linux /proc)."""
    tick = os.sysconf("SC_CLK_TCK")
    total = 0.0
    for pid in pids:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        total += (int(fields[11]) + int(fields[12])) / tick
    return total


def _pool_pids() -> list[int]:
    from rsea_design.executor import _POOL

    pool = _POOL["pool"]
    return list(getattr(pool, "_processes", None) or {}) if pool is not None else []


def _schedstat(pids) -> dict:
    """(pid, thread id) -> (seconds run, seconds waited on a run queue for a core: runnable,
    not running) of every thread of the processes ``pids`` so far (Linux ``schedstat``;
    ``pids`` None: this thread only)."""
    def read(path):
        try:
            run, wait = Path(path).read_text().split()[:2]
            return int(run) / 1e9, int(wait) / 1e9
        except (OSError, ValueError):
            return 0.0, 0.0
    if pids is None:
        return {(0, 0): read("/proc/thread-self/schedstat")}
    return {(pid, t.name): read(t / "schedstat") for pid in pids
            for t in Path(f"/proc/{pid}/task").glob("*")}


def _waited(before: dict, after: dict, pids) -> float:
    """Mean over the processes of the run-queue wait of each one's busiest thread (the one
    that ran the jobs: a dask worker's other threads wait too, while it computes) between
    two ``_schedstat`` readings."""
    per = {}
    for (pid, tid), (run, wait) in after.items():
        r0, w0 = before.get((pid, tid), (0.0, 0.0))
        if run - r0 > per.get(pid, (-1.0, 0.0))[0]:
            per[pid] = (run - r0, wait - w0)
    return statistics.mean(w for _, w in per.values()) if per else 0.0


def _mc_rate(q, n, workers, pids=None, batch=None, **kw) -> tuple[float, float, float, float]:
    """(samples/s, wall s, CPU s a sample, load-corrected samples/s) of one Monte Carlo of n
    samples (``run_jobs`` of the Monte Carlo's jobs, as ``monte_carlo`` runs them; ``batch``:
    its batch size, None the default). CPU: of this process (``pids`` None) or of the worker
    processes ``pids()`` lists after the run (a cold pool's start-up included). Load-corrected:
    n over the wall time less the mean time a worker (or this thread) waited for a core that
    other processes held (``_waited``): what is left is the time it ran or had nothing to
    do, so idle workers (a tail, dispatch) still count against it."""
    from rsea_design.analysis.montecarlo import run_sample, sample_jobs
    from rsea_design.executor import run_jobs

    jobs = sample_jobs(PID0, q, n, seed=11)
    before = {p: _proc_cpu([p]) for p in pids()} if pids else None
    s0 = _schedstat(pids() if pids else None)
    c0, t0 = time.process_time(), time.perf_counter()
    run_jobs(run_sample, jobs, max_workers=workers, batch=batch, **kw)
    wall = time.perf_counter() - t0
    now = pids() if pids else None
    waited = _waited(s0, _schedstat(now), now)
    cpu = time.process_time() - c0 if pids is None else \
        sum(_proc_cpu([p]) - before.get(p, 0.0) for p in now)
    return n / wall, wall, cpu / n, n / max(wall - waited, 1e-9)


def _start_up(workers: int) -> float:
    """Wall time for a new pool of ``workers`` to run one Monte Carlo sample on each worker
    (spawn, import, first sample) minus one in-process sample's wall time."""
    from rsea_design.analysis.montecarlo import run_sample, sample_jobs
    from rsea_design.executor import run_jobs, shutdown_pool

    jobs = sample_jobs(PID0, _paper_q(), workers, seed=1)
    t0 = time.perf_counter()
    run_sample(jobs[0])
    one = time.perf_counter() - t0
    shutdown_pool()
    t0 = time.perf_counter()
    run_jobs(run_sample, jobs, max_workers=workers, batch=1)
    return time.perf_counter() - t0 - one


def _load() -> float:
    return os.getloadavg()[0]


def _row(label, workers, n, rates, walls, cpus, corrected, loads, base) -> None:
    """One table row; ``base``: the 1-worker (samples/s, CPU s a sample, load-corrected
    samples/s) medians, or None."""
    r, c, rc = statistics.median(rates), statistics.median(cpus), statistics.median(corrected)
    eff = f"{100 * r / (workers * base[0]):>6.1f} %" if base else ""
    ceff = f"{100 * base[1] / c:>6.1f} %" if base else ""
    reff = f"{100 * rc / (workers * base[2]):>6.1f} %" if base else ""
    print(f"{label:<40} {workers:>7} {n:>7} {statistics.median(walls):>8.2f} {r:>9.2f} {eff:>10} "
          f"{min(rates):>6.2f}-{max(rates):<6.2f} {c:>8.3f} {ceff:>9} {rc:>9.2f} {reff:>10} "
          f"{statistics.median(loads):>5.1f}")


def _header() -> None:
    print(f"{'executor':<40} {'workers':>7} {'samples':>7} {'wall [s]':>8} {'samples/s':>9} "
          f"{'efficiency':>10} {'range':>13} {'CPU s/smp':>8} {'CPU eff':>9} {'corr. s/s':>9} "
          f"{'corr. eff':>10} {'load':>5}")
    print("(efficiency: samples/s over k x the 1-worker samples/s; CPU eff: the 1-worker CPU "
          "seconds a sample over these, start-up included; corr.: samples/s and efficiency with "
          "the time a worker waited for a core held by other processes taken out of the wall "
          "time (Linux schedstat), idle time left in; on a loaded machine the first efficiency "
          "is about the share of the cores each run got (fair share: at most (L+1)/(L+2) with "
          "L other busy processes), the corrected one much less)")


def mc_local(repeat: int) -> float:
    """The local executor's table; returns the 1-worker samples/s (median)."""
    from rsea_design.executor import batch_sizes, shutdown_pool

    q = _paper_q()
    _mc_rate(q, 2, 1)                                   # this process's imports and caches
    print("Monte Carlo on the bench (paper PID + matched paper Q, sine 2 s + walking 4 s per "
          f"sample), median of {repeat}")
    starts = [_start_up(2) for _ in range(repeat)]
    print(f"worker start-up (spawn + imports + first-sample set-up), 2 workers: "
          f"{statistics.median(starts):.2f} s (range {min(starts):.2f}-{max(starts):.2f}, "
          f"load {_load():.1f})")
    _header()
    # before: equal batches, four a worker (5 of 40 on 2); now: batch_sizes' guided batches
    rows = {"1 (in this process)": [], "2 cold (pool started in the call)": [],
            "2 warm, equal batches of 5 (before)": [],
            f"2 warm, guided {'/'.join(map(str, batch_sizes(40, 2)[:3]))}/../1 (now)": []}
    for _ in range(repeat):                              # interleaved: the load drifts
        loads0 = _load()
        got = iter(rows.values())
        next(got).append((*_mc_rate(q, 20, 1), loads0))
        shutdown_pool()
        next(got).append((*_mc_rate(q, 40, 2, _pool_pids), _load()))
        next(got).append((*_mc_rate(q, 40, 2, _pool_pids, batch=5), _load()))
        next(got).append((*_mc_rate(q, 40, 2, _pool_pids), _load()))
    one = rows["1 (in this process)"]
    base = tuple(statistics.median(g[i] for g in one) for i in (0, 2, 3))
    for label, got in rows.items():
        workers, n = (1, 20) if label.startswith("1") else (2, 40)
        _row(f"local {label}", workers, n, *zip(*got), None if workers == 1 else base)
    shutdown_pool()
    return base[0]


def _dask_cluster(tmp: str, n_workers: int) -> list[subprocess.Popen]:
    """A ``dask scheduler`` and ``n_workers`` single-threaded ``dask worker`` processes on
    127.0.0.1 (the scheduler first); the caller stops them."""
    dask = str(Path(sys.executable).with_name("dask"))
    f = str(Path(tmp) / "scheduler.json")
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--no-dashboard", "--scheduler-file", f], **quiet)]
    for _ in range(600):
        if Path(f).exists() and Path(f).stat().st_size > 0:
            break
        time.sleep(0.1)
    # one OpenBLAS thread a worker, as the local pool's (docs/guide/studies.md)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "1")}
    procs += [subprocess.Popen([dask, "worker", "--scheduler-file", f, "--nthreads", "1",
                                "--nworkers", "1", "--host", "127.0.0.1", "--no-dashboard",
                                "--memory-limit", "0", "--no-nanny"], env=env, **quiet)
              for _ in range(n_workers)]
    return procs


def _stop(procs: list[subprocess.Popen]) -> None:
    """Stop the processes this benchmark started (SIGTERM, then SIGKILL after 10 s)."""
    for p in reversed(procs):
        p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _address(tmp: str) -> str:
    return json.loads((Path(tmp) / "scheduler.json").read_text())["address"]


def mc_dask(repeat: int, counts=(1, 2, 3)) -> None:
    """The dask table: a scheduler and k worker processes on 127.0.0.1 for each k."""
    from dask.distributed import Client

    q = _paper_q()
    print()
    print(f"Monte Carlo on a dask cluster (dask scheduler + k dask worker processes, 1 thread "
          f"each, 127.0.0.1; {os.cpu_count()} cores), median of {repeat}; efficiency against k = 1")
    _header()
    base = None
    for k in counts:
        with tempfile.TemporaryDirectory() as tmp:
            procs = _dask_cluster(tmp, k)
            try:
                addr = _address(tmp)
                with Client(addr, timeout="60s") as c:
                    c.wait_for_workers(k, timeout=300)
                n = 20 * k
                kw = dict(executor="dask", address=addr)
                workers = lambda: [p.pid for p in procs[1:]]  # noqa: E731
                _mc_rate(q, 2 * k, k, workers, **kw)         # each worker imports once
                got = [(*_mc_rate(q, n, k, workers, **kw), _load()) for _ in range(repeat)]
            finally:
                _stop(procs)
        one = tuple(statistics.median(g[i] for g in got) for i in (0, 2, 3))
        base = one if base is None else base
        _row(f"dask, {k} worker process{'es' if k > 1 else ''}", k, n, *zip(*got),
             None if k == 1 else base)


def main() -> None:
    from rsea_design.analysis import discrete_check, monte_carlo
    from rsea_design.bench import default_rig
    from rsea_design.identify.frf import sine_dwell_frf
    from rsea_design.io import read_log
    from rsea_design.params import load_params
    from rsea_design.synthesis.closed_loop import PidGains
    from rsea_design.synthesis.joint import joint_design
    from rsea_design.synthesis.qfilter import design_torque_controller, discretize_controller, verify_q
    from rsea_design.uncertainty import fit_weight

    warnings.simplefilter("ignore")
    frfs = [sine_dwell_frf(read_log(p)) for p in sorted(glob.glob(str(ROOT / "data/logs/closed_loop_frf_*.csv")))]
    t0 = time.perf_counter()
    W = fit_weight(frfs)
    t_w = time.perf_counter() - t0
    paper = design_torque_controller(W, frfs, use_paper_q=True)
    print(f"W(s): order {W.order}, fitted in {t_w:.2f} s (uncertainty helper)")
    print(f"paper Q 2500/(s^2+70.5s+2500): -3 dB {paper.q_bandwidth_rad_s:.2f} rad/s, margin "
          f"pointwise on FRFs {paper.verification.margin_frf_db:.2f} dB at "
          f"{paper.verification.margin_frf_at_rad_s:.1f} rad/s, on W {paper.verification.margin_w_db:.2f} dB")
    print()
    print("Q synthesis at a 15 dB margin (bench FRFs; PID K_P = 5, p1 = p2 = 10 rad/s)")
    print(f"{'order':>5} {'constrain':>9} {'bw [rad/s]':>10} {'vs paper':>8} {'margin FRF':>10} "
          f"{'margin W':>8} {'G*_DO bw':>8} {'solve [s]':>9} {'rounds':>6}")
    pid0 = PidGains(5.0, 25.1, 0.251)
    designs = {}
    for constrain in ("frf", "both"):
        for order in (2, 3, 4):
            t0 = time.perf_counter()
            c = design_torque_controller(W, frfs, pid0, order=order, constrain=constrain)
            dt = time.perf_counter() - t0
            designs[(constrain, order)] = c
            v = c.verification
            print(f"{order:>5} {constrain:>9} {c.q_bandwidth_rad_s:>10.2f} "
                  f"{100 * (c.q_bandwidth_rad_s / paper.q_bandwidth_rad_s - 1):>+7.1f}% "
                  f"{v.margin_frf_db:>10.3f} {v.margin_w_db:>8.3f} {c.closed_loop_bandwidth_rad_s:>8.1f} "
                  f"{dt:>9.2f} {c.stats.rounds:>6}")
    print()
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea")
    print("Joint PID + Q (data) vs two-stage (C0 kept), 15 dB pointwise, checked on the bench")
    print(f"{'order':>5} {'design':>9} {'K_P':>6} {'K_I':>6} {'K_D':>6} {'bw [rad/s]':>10} "
          f"{'lin |z|max':>10} {'MC stable':>9} {'sine RMS':>9} {'walk RMS':>9}")
    for order in (2, 3):
        j = joint_design(frfs, pid0, order=order)
        for name, pid, qn, qd in (("two-stage", pid0, j.two_stage_q_num, j.two_stage_q_den),
                                  ("joint", j.pid, j.q_num, j.q_den)):
            d = discretize_controller(qn, qd, pid, rig.sample_time_s)
            chk = discrete_check(p, rig, pid, (d.q_num, d.q_den), n_mu=1, mu_range=(0.2, 0.2))
            mc = monte_carlo(pid, (d.q_num, d.q_den), n_samples=20, seed=7, max_workers=2)
            bw = verify_q(qn, qd, frfs=frfs).q_bandwidth_rad_s
            print(f"{order:>5} {name:>9} {pid.KP:>6.3g} {pid.KI:>6.3g} {pid.KD:>6.3g} {bw:>10.2f} "
                  f"{chk.nominal_max_pole_abs:>10.4f} {mc.n_stable:>5}/{mc.n_samples:<3} "
                  f"{mc.sine_rms_error_median_Nm:>9.4f} {mc.walking_rms_error_median_Nm:>9.4f}")
    print()


def _arg(name: str, default: int) -> int:
    return int(sys.argv[sys.argv.index(name) + 1]) if name in sys.argv else default


if __name__ == "__main__":
    if "--mc" not in sys.argv:
        main()
    reps = _arg("--repeat", 3)
    mc_local(reps)
    if "--no-dask" not in sys.argv:
        mc_dask(reps)
