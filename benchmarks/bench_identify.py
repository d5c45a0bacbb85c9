"""Time to identify friction and inertia from a 40 s, 1 kHz bench log (prints a table).

Logs: the bench's friction test (staircase torque, RSEA [JMD11], logged at 1 kHz, levels
stretched to 40 s) and its inertia test (cRSEA open loop, periodic multisine, 20 periods
of 2 s). The friction fits are timed ``REPEATS`` times (min / median / max printed: the
machine may be shared), the inertia fit once, after a warm-up of the imports; the error
against the bench's truth is printed beside it. The simulation-error fit is timed both
started from the regression (what ``identify friction`` does) and including it.
Run: ``.venv/bin/python benchmarks/bench_identify.py [REPEATS]``.
"""

from __future__ import annotations

import sys
import time

import numpy as np

from rsea_design.bench import run_experiment
from rsea_design.identify import friction_regression, friction_simulation, identify_inertia
from rsea_design.params import load_params


def _friction_log(duration_s: float = 40.0):
    p = load_params("bae2011_rsea")
    lo, hi = p.friction_a1_Nm - p.friction_a2_Nm - 3.0, p.friction_a1_Nm + p.friction_a2_Nm + 3.0
    n_levels = 2 * len(np.arange(lo, hi + 1e-9, 0.5)) - 1
    return run_experiment("friction", params=p, seed=0, level_s=duration_s / n_levels, decimation=1)


def main(repeats: int = 3) -> None:
    rows = []
    log = _friction_log()
    truth = np.array([float(log.metadata[f"truth_{k}"]) for k in
                      ("friction_a1_Nm", "friction_a2_Nm", "friction_a3_Nm_s_per_rad", "inertia_kg_m2")])
    dur = log["t"][-1] - log["t"][0]
    t_reg, t_sim = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        reg = friction_regression(log)
        t_reg.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        sim = friction_simulation(log, start=reg)
        t_sim.append(time.perf_counter() - t0)
    for name, fit, t in (("friction: regression", reg, t_reg), ("friction: simulation error", sim, t_sim)):
        err = np.max(np.abs(fit.params / truth - 1)) * 100
        note = f"max |err| {err:.3f} % of a1,a2,a3,I"
        if fit.method == "simulation":
            note += f"; {fit.n_segments} segments, {fit.iterations} Gauss-Newton it."
        rows.append((name, log.n_samples, dur, t, note))
    ilog = run_experiment("inertia", seed=0, periods=20, period_s=2.0)
    ie = float(ilog.metadata["truth_extended_inertia_kg_m2"])
    t0 = time.perf_counter()
    fit = identify_inertia(ilog)
    t_in = time.perf_counter() - t0
    rows.append(("inertia: periodic FRF + 1/(I s^2)", ilog.n_samples, ilog["t"][-1] - ilog["t"][0], [t_in],
                 f"|err| {abs(fit.IE_kg_m2 / ie - 1) * 100:.3f} %, {fit.n_lines} lines"))
    print(f"{'task':36s} {'samples':>8s} {'log [s]':>8s} {'min [s]':>8s} {'median':>8s} {'max':>8s}  notes")
    for name, n, d, t, note in rows:
        print(f"{name:36s} {n:8d} {d:8.1f} {min(t):8.3f} {float(np.median(t)):8.3f} {max(t):8.3f}  {note}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 3)
