"""Simulation speed of the virtual bench: simulated seconds per wall-clock second.

Run: ``.venv/bin/python benchmarks/bench_speed.py``. One row per experiment (the
cRSEA closed-loop FRF sweep over all five amplitudes as one row). ``cold``
includes building the CasADi step function and its ``mapaccum`` record (done
once per parameter set and rig, then cached); ``warm`` is a second run with the
cache filled, the cost of each further simulation (e.g. a Monte Carlo sample).
The issue asks >= 100x real time for the cRSEA FRF sweep. The machine's load
average is printed: on a shared machine the figures are pessimistic.
"""

from __future__ import annotations

import os
import time

from rsea_design.bench import FRF_AMPLITUDES_NM, run_experiment


def _simulated_s(log) -> float:
    t = log["t"]
    return float(t[-1] - t[0] + (t[1] - t[0]))


def _run(name):
    if name == "closed_loop_frf":
        return sum(_simulated_s(run_experiment(name, amplitude_Nm=a)) for a in FRF_AMPLITUDES_NM)
    return _simulated_s(run_experiment(name))


def main() -> None:
    print(f"load average (1 min): {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"{'experiment':24s} {'simulated_s':>11s} {'cold_s':>7s} {'cold_x':>7s} {'warm_s':>7s} {'warm_x':>7s}")
    for name in ("friction", "inertia", "spring", "closed_loop_frf", "walking"):
        t0 = time.perf_counter()
        sim = _run(name)
        cold = time.perf_counter() - t0
        t0 = time.perf_counter()
        _run(name)
        warm = time.perf_counter() - t0
        label = "closed_loop_frf (x5)" if name == "closed_loop_frf" else name
        print(f"{label:24s} {sim:11.1f} {cold:7.2f} {sim / cold:7.0f} {warm:7.2f} {sim / warm:7.0f}")


if __name__ == "__main__":
    main()
