"""Time and peak memory to validate and fit (friction regression) a 10^6-row log (prints a table).

Log: the bench's friction test (staircase torque, RSEA [JMD11], logged at 1 kHz) stretched
to 1000 s, i.e. 10^6 rows of t, tau_m, theta_m, written once as CSV (full precision,
about 60 MB). Each step then runs in a fresh Python process, so the figures are not
flattered by a warm cache of a previous step or inflated by the log's generation:

- ``validate``: :func:`rsea_design.validate.validate_file` (what ``rsea-design
  validate`` runs: parse, every check);
- ``read_log``: the validated read that every command does;
- ``friction_regression``: :func:`rsea_design.identify.friction_regression` on that log;
- ``total``: read_log then friction_regression, as ``rsea-design identify friction LOG
  --method regression`` does.

Time is wall time and CPU time (user + system) of the step; memory is the process's peak resident set (ru_maxrss)
minus its resident set after the imports (what the step itself adds) and, beside it,
the whole process's peak. Issue 12 asks for under 5 s and under 500 MB.

Run: ``.venv/bin/python benchmarks/bench_large_log.py [ROWS]`` (default 1000000).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

STEP = r"""
import json, resource, sys, time
import numpy as np
from rsea_design.io import read_log
from rsea_design.validate import validate_file
from rsea_design.identify import friction_regression
import rsea_design.identify.friction  # noqa: F401  (imports done before the baseline)

def rss_mb():
    with open("/proc/self/statm") as fh:
        return int(fh.read().split()[1]) * resource.getpagesize() / 2**20

step, path = sys.argv[1], sys.argv[2]
base = rss_mb()
t0 = time.perf_counter()
c0 = time.process_time()
extra = {}
if step == "validate":
    rep = validate_file(path)
    assert rep.ok, rep.problems[:3]
    extra["samples"] = rep.samples
elif step == "read_log":
    log = read_log(path)
    extra["samples"] = log.n_samples
elif step == "friction_regression":
    log = read_log(path)
    t0 = time.perf_counter()
    c0 = time.process_time()
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    friction_regression(log)
elif step == "total":
    friction_regression(read_log(path))
dt = time.perf_counter() - t0
cpu = time.process_time() - c0
peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps({"time_s": dt, "cpu_s": cpu, "peak_mb": peak, "added_mb": peak - base, **extra}))
"""


def _make_log(path: Path, rows: int) -> None:
    import numpy as np

    from rsea_design.bench import run_experiment
    from rsea_design.io import write_log
    from rsea_design.params import load_params

    p = load_params("bae2011_rsea")
    lo, hi = p.friction_a1_Nm - p.friction_a2_Nm - 3.0, p.friction_a1_Nm + p.friction_a2_Nm + 3.0
    n_levels = 2 * len(np.arange(lo, hi + 1e-9, 0.5)) - 1
    log = run_experiment("friction", params=p, seed=0, level_s=rows * 1e-3 / n_levels,
                         decimation=1)
    write_log(path, log)


def main() -> None:
    rows = int(sys.argv[1]) if len(sys.argv) > 1 else 1_000_000
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "large_friction.csv"
        t0 = time.perf_counter()
        _make_log(path, rows)
        n = sum(1 for ln in path.open() if ln[:1] not in "#t")
        print(f"log: {n} rows, {path.stat().st_size / 2**20:.1f} MB CSV "
              f"(generated in {time.perf_counter() - t0:.1f} s)")
        print(f"{'step':<22}{'wall [s]':>10}{'cpu [s]':>9}{'added [MB]':>12}{'peak RSS [MB]':>15}")
        for step in ("validate", "read_log", "friction_regression", "total"):
            out = subprocess.run([sys.executable, "-c", STEP, step, str(path)], check=True,
                                 capture_output=True, text=True).stdout
            r = json.loads(out.strip().splitlines()[-1])
            print(f"{step:<22}{r['time_s']:>10.2f}{r['cpu_s']:>9.2f}{r['added_mb']:>12.0f}"
                  f"{r['peak_mb']:>15.0f}")
    load = os.getloadavg()[0]
    print(f"targets (issue 12): total under 5 s and under 500 MB; load average {load:.1f} on "
          f"{os.cpu_count()} cores (wall time is inflated when it exceeds the cores; cpu is not)")


if __name__ == "__main__":
    main()
