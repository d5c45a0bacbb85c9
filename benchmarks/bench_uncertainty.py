"""Uncertainty weight W(s): tightness against dkpy 0.1.9 and fit time against order.

Datasets: (1) the virtual bench's closed-loop G_RO FRFs (sine dwell, five amplitudes
0.2-1.0 N m), nominal 1 [TMECH12 Fig. 10a]; (2) the motor-bench multisine (real data,
data/real/frf/motorbench_flexible_coupling), period-by-period FRFs (first period, a start-up
transient, and the last skipped) relative to their mean. For each order: our mean/max excess
over the envelope [dB], dkpy's on the same envelope, both max violations [dB] (> 0: a
measured point above |W|), and the fit times. Ours fits the orders in one chain (each
starting from the one below): "ours t" is that order's share, "chain t" the cumulative time.

Run: .venv/bin/python benchmarks/bench_uncertainty.py [--no-dkpy] [--orders 1,2,3,4,5,6]
"""

from __future__ import annotations

import argparse
import time
import warnings

import numpy as np


def bench_frfs():
    from rsea_design.bench import run_experiment
    from rsea_design.identify.frf import sine_dwell_frf

    return [sine_dwell_frf(run_experiment("closed_loop_frf", amplitude_Nm=a))
            for a in (0.2, 0.4, 0.6, 0.8, 1.0)]


def motorbench_frfs():
    from pathlib import Path

    from rsea_design.identify.frf import periodic_frf
    from rsea_design.io import Log

    path = Path(__file__).resolve().parents[1] / \
        "data/real/frf/motorbench_flexible_coupling/MultisineTypeA_timeseries.csv"
    d = np.genfromtxt(path, delimiter=",", names=True)
    log = Log({"t": d["time_s"], "iq": d["iq_meas_A"], "theta": d["theta_motor_rad"]}, {}, str(path))
    return periodic_frf(log, "iq", "theta", 2500, lines=range(11, 251), drop_last=True,
                        skip_periods=1)


def dkpy_stats(w, env, order):
    import dkpy

    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ss = dkpy.fit_uncertainty_weight(env.reshape(-1, 1, 1).astype(complex), w, order)
    dt = time.perf_counter() - t0
    ex = 20 * np.log10(np.abs(np.asarray(ss(1j * w))).ravel() / env)
    return ex.mean(), ex.max(), -ex.min(), dt


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-dkpy", action="store_true", help="skip dkpy")
    ap.add_argument("--orders", default="1,2,3,4,5,6")
    args = ap.parse_args()
    orders = [int(x) for x in args.orders.split(",")]
    from rsea_design.uncertainty import fit_weights, uncertainty_envelope

    warnings.simplefilter("ignore")
    for name, frfs, nominal in (("bench G_RO, 5 amplitudes, nominal 1", bench_frfs(), 1),
                                ("motor bench (real), 18 periods, nominal mean", motorbench_frfs(),
                                 "mean")):
        env = uncertainty_envelope(frfs, nominal=nominal)
        w = np.asarray(env.w_rad_s)
        e = np.asarray(env.envelope)
        t0 = time.perf_counter()
        fits = fit_weights(env, orders=orders)
        chain = time.perf_counter() - t0
        print(f"\n== {name}: {len(w)} frequencies {w[0]:.3g}-{w[-1]:.3g} rad/s, envelope "
              f"{20 * np.log10(e.min()):.1f} to {20 * np.log10(e.max()):.1f} dB; chain {chain:.2f} s")
        print("order | ours mean  max  viol [dB] | ours t [s] chain t [s] | dkpy mean  max  viol [dB] "
              "| dkpy t [s]")
        cum = 0.0
        for n in orders:
            W = fits[n]
            cum = W.fit_time_s
            own = W.fit_time_s - (fits[n - 1].fit_time_s if n - 1 in fits else 0.0)
            line = (f"{n:5d} | {W.mean_excess_db:9.3f} {W.max_excess_db:5.2f} {W.max_violation_db:9.1e} "
                    f"| {own:10.2f} {cum:11.2f} |")
            if not args.no_dkpy and n <= 6:
                dm, dx, dv, dt = dkpy_stats(w, e, n)
                flag = "  (ours tighter)" if W.mean_excess_db <= dm else "  (dkpy tighter)"
                line += f" {dm:9.3f} {dx:5.2f} {dv:9.1e} | {dt:10.2f}{flag}"
            print(line)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
