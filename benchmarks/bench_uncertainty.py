"""Uncertainty weight W(s): tightness and fit time against dkpy 0.1.9, order by order.

Datasets: (1) the virtual bench's closed-loop G_RO FRFs (sine dwell, five amplitudes
0.2-1.0 N m, 24 lines), nominal 1 [TMECH12 Fig. 10a]; (2) the motor-bench multisine (real data,
data/real/frf/motorbench_flexible_coupling, 240 lines), period-by-period FRFs (first period, a
start-up transient, and the last skipped) relative to their mean. For each order: our mean/max
excess over the envelope [dB] and max violation [dB] (> 0: a measured point above |W|), dkpy's
on the same envelope; the wall time, the time inside the solver (CLARABEL for both), the
number of solver calls and the largest problem (variables x constraint rows, as the solver
gets it; dkpy's as cvxpy's size metrics count them); "peak": the largest |W| [dB] from a decade
below the lowest line to three above the highest (ours keeps |W| <= 2 max l, +6 dB over the
envelope's largest, at every frequency; dkpy has no such bound).

Order 1 is also solved by an independent search (:func:`order1_optimum`: scipy's Nelder-Mead
over the zero and the pole of k (s + z)/(s + p), the gain k the smallest that overbounds every
line), for the mean excess without constraints and under ours (|W| <= 2 max l everywhere, the
max excess at most 1 dB above our fit's): what any order-1 fit can reach, and whether ours reaches it.

Ours fits the orders in one chain (each starting from the one below): "t" is that order's
share, "chain" the cumulative time (what ``fit_weight(order=n)`` costs). dkpy fits each order
on its own. Each timing is the median of ``--repeat`` runs, ours and dkpy's interleaved in the
same process; the load (``os.getloadavg``) is printed before and after, since the machine may
be shared.

Run: .venv/bin/python benchmarks/bench_uncertainty.py [--no-dkpy] [--orders 1,2,3,4,5,6] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import statistics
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
    """dkpy's fit of one order: (mean, max, violation, peak [dB], wall, solver [s], calls, size)."""
    import cvxpy
    import dkpy

    calls = []
    solve = cvxpy.Problem.solve

    def recording(prob, *a, **k):
        out = solve(prob, *a, **k)
        m = prob.size_metrics
        st = prob.solver_stats
        calls.append(((st.solve_time or 0.0) + (st.setup_time or 0.0), m.num_scalar_variables,
                      m.num_scalar_eq_constr + m.num_scalar_leq_constr))
        return out

    cvxpy.Problem.solve = recording
    try:
        t0 = time.perf_counter()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ss = dkpy.fit_uncertainty_weight(env.reshape(-1, 1, 1).astype(complex), w, order)
        dt = time.perf_counter() - t0
    finally:
        cvxpy.Problem.solve = solve
    ex = 20 * np.log10(np.abs(np.asarray(ss(1j * w))).ravel() / env)
    big = max(calls, key=lambda c: c[2]) if calls else (0, 0, 0)
    wide = np.abs(np.asarray(ss(1j * peak_grid(w)))).ravel()
    return dict(mean=ex.mean(), max=ex.max(), viol=-ex.min(), t=dt, peak=20 * np.log10(wide.max()),
                solver=sum(c[0] for c in calls), calls=len(calls), size=(big[1], big[2]))


def peak_grid(w):
    """Where "peak" looks: a decade below the lowest line to three above the highest."""
    return np.logspace(np.log10(w[0]) - 1, np.log10(w[-1]) + 3, 800)


def order1_optimum(w, env, peak=None, max_db=None):
    """The least mean excess [dB] of any W = k (s + z)/(s + p) over ``env`` (k the smallest that
    overbounds every line; ``peak``: |W| <= peak at every frequency, i.e. k and k z / p;
    ``max_db``: the excess at most this at every line), and its (z, p) [rad/s]: a 120 x 120
    grid over (log z, log p), then Nelder-Mead from its 8 best feasible points."""
    from scipy.optimize import minimize

    def excess(z, p):                              # z, p: arrays (...,); excess (..., lines)
        h = np.abs((1j * w + z[..., None]) / (1j * w + p[..., None]))
        k = (env / h).max(axis=-1)
        ex = 20 * np.log10(k[..., None] * h / env)
        bad = np.zeros(k.shape, bool)
        if peak is not None:
            bad |= np.maximum(k, k * z / p) > peak
        if max_db is not None:
            bad |= ex.max(axis=-1) > max_db
        return np.where(bad, np.inf, ex.mean(axis=-1))

    lo, hi = np.log(w[0]), np.log(w[-1])
    zg, pg = np.meshgrid(np.linspace(lo - 18, hi + 5, 120), np.linspace(lo - 5, hi + 9, 120))
    grid = excess(np.exp(zg.ravel()), np.exp(pg.ravel()))
    starts = [(zg.ravel()[i], pg.ravel()[i]) for i in np.argsort(grid)[:8] if np.isfinite(grid[i])]
    f = lambda v: float(excess(np.exp(v[:1]), np.exp(v[1:]))[0])     # noqa: E731
    best = min((minimize(f, x0, method="Nelder-Mead",
                         options=dict(xatol=1e-10, fatol=1e-12, maxiter=20000)) for x0 in starts),
               key=lambda r: r.fun)
    return best.fun, tuple(np.exp(best.x))


def ours(env, orders):
    """One chain of our fits: per order (mean, max, violation, peak, share, chain, solver, calls, size)."""
    from rsea_design.uncertainty import fit_weights

    t0 = time.perf_counter()
    fits = fit_weights(env, orders=orders)
    out, prev_t, prev_s, prev_c = {}, 0.0, 0.0, 0
    for n in sorted(fits):
        W = fits[n]
        st, sc = getattr(W, "solver_time_s", float("nan")), getattr(W, "solver_calls", 0)
        peak = 20 * np.log10(W.magnitude(peak_grid(np.asarray(env.w_rad_s))).max())
        out[n] = dict(mean=W.mean_excess_db, max=W.max_excess_db, viol=W.max_violation_db, peak=peak,
                      t=W.fit_time_s - prev_t, chain=W.fit_time_s, solver=st - prev_s,
                      calls=sc - prev_c, size=tuple(getattr(W, "problem_size", ()) or (0, 0)))
        prev_t, prev_s, prev_c = W.fit_time_s, st, sc
    out["wall"] = time.perf_counter() - t0
    return out


def _med(runs, n, key):
    return statistics.median(r[n][key] for r in runs)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-dkpy", action="store_true", help="skip dkpy")
    ap.add_argument("--orders", default="1,2,3,4,5,6")
    ap.add_argument("--repeat", type=int, default=3, help="runs of each timing (median)")
    ap.add_argument("--data", default="bench,motor", help="bench, motor or both")
    args = ap.parse_args()
    orders = [int(x) for x in args.orders.split(",")]
    from rsea_design.uncertainty import uncertainty_envelope

    warnings.simplefilter("ignore")
    sets = {"bench": ("bench G_RO, 5 amplitudes, nominal 1", bench_frfs, 1),
            "motor": ("motor bench (real), 18 periods, nominal mean", motorbench_frfs, "mean")}
    print(f"load average before: {' '.join(f'{v:.2f}' for v in os.getloadavg())} "
          f"({os.cpu_count()} cores); medians of {args.repeat} runs")
    for key in args.data.split(","):
        name, make, nominal = sets[key]
        env = uncertainty_envelope(make(), nominal=nominal)
        w = np.asarray(env.w_rad_s)
        e = np.asarray(env.envelope)
        mine, theirs = [], []
        for _ in range(args.repeat):
            mine.append(ours(env, orders))
            if not args.no_dkpy:
                theirs.append({n: dkpy_stats(w, e, n) for n in orders})
        print(f"\n== {name}: {len(w)} frequencies {w[0]:.3g}-{w[-1]:.3g} rad/s, envelope "
              f"{20 * np.log10(e.min()):.1f} to {20 * np.log10(e.max()):.1f} dB; chain "
              f"{statistics.median(r['wall'] for r in mine):.2f} s")
        print("order | ours mean   max   viol  peak | t [s] chain solver calls  vars x rows "
              "| dkpy mean   max   viol  peak | t [s] solver calls  vars x rows | faster tighter")
        for n in orders:
            m = mine[0][n]
            line = (f"{n:5d} | {m['mean']:9.3f} {m['max']:5.2f} {m['viol']:6.1e} {m['peak']:5.1f} | "
                    f"{_med(mine, n, 't'):5.2f} {_med(mine, n, 'chain'):5.2f} "
                    f"{_med(mine, n, 'solver'):6.2f} {m['calls']:5d} {m['size'][0]:5d} x {m['size'][1]:4d} |")
            if theirs:
                d = theirs[0][n]
                dt = _med(theirs, n, "t")
                line += (f" {d['mean']:9.3f} {d['max']:5.2f} {d['viol']:6.1e} {d['peak']:5.1f} | {dt:5.2f} "
                         f"{_med(theirs, n, 'solver'):6.2f} {d['calls']:5d} {d['size'][0]:5d} x "
                         f"{d['size'][1]:4d} | {'yes' if _med(mine, n, 't') <= dt else 'NO':>6} "
                         f"{'yes' if m['mean'] <= d['mean'] else 'NO':>7}")
            print(line)
        if 1 in orders:
            free, (zf, pf) = order1_optimum(w, e)
            cap = mine[0][1]["max"] + 1.0
            bound, (zb, pb) = order1_optimum(w, e, peak=2 * e.max(), max_db=cap)
            print(f"order 1, any fit (Nelder-Mead, independent): least mean excess {free:.3f} dB "
                  f"(z {zf:.3g}, p {pf:.3g} rad/s); under ours' constraints (|W| <= 2 max l, max "
                  f"excess <= {cap:.2f} dB) {bound:.3f} dB (z {zb:.3g}, p {pb:.3g} rad/s)")
    print(f"\nload average after: {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
