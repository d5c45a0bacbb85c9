"""Search the cRSEA bench values [TMECH12] does not print, against the figures it does print.

The paper prints no controller rate, derivative filter, current-loop bandwidth, encoder
resolution or spring constant. This script evaluates candidate sets of those on the paper's
NOMINAL model (ideal worm, A = N_W, mu = 0: the true plant inertia is the paper's I_E) and
prints, for the chosen set, each printed figure of [TMECH12] against the bench's:

1. the paper's PID (K_P 5, K_I 25.1, K_D 0.251) stable on the nominal sampled plant, with gain
   margin (linearized sampled loop, :func:`rsea_design.analysis.discrete.discrete_loop`; the
   margin is the factor on all three gains at which a pole leaves the unit circle);
2. at 1 N m, motor saturation starting near 180 rad/s (sine dwell on the nonlinear bench; the
   onset is the lowest dwell frequency whose settled segment has the command at the stall
   torque in at least 2 % of its samples);
3. the paper's Q(s) = 2500/(s^2 + 70.5 s + 2500) at a pointwise margin
   min_w -20 log10(|Q| max_i |G_i - 1|) of at least 15 dB against the bench's FRFs (0.2 to
   1.0 N m; the score wants 15 to 18 dB: a bench with about the paper's uncertainty);
4. torque-loop bandwidth about 2 Hz with the PID alone and about 20 Hz with Q (the toolkit's
   definition: lowest -3 dB frequency over the FRFs of G_i and of G_i/(1 - Q + G_i Q));
5. walking RMS torque error near 5.5 % of the RMS desired torque (3.5 % after an 8 rad/s
   first-order low-pass of both), on the shipped walk (GaitPrint, 3x slower: the papers'
   treadmill pace);
6. the open-loop multisine test identifying I_E = 4.255e-4 kg m^2 within two standard errors.

Pruning before simulating: the paper's K_D acts on tau_O = N_S k theta_M / N_W, a motor
velocity feedback of N_S k K_D / N_W; sampled at T it is stable only while about
K_D N_S k T / (N_W J) < 1.6 (data/logs/README.md), so candidates with the bound above 1.6
are dropped without any simulation, then those whose linear sampled loop is unstable.

Run: ``python benchmarks/search_crsea_rig.py`` (about 3 minutes on 2 cores; the table of 48 simulated sets);
``--quick`` simulates fewer candidates; ``--rig NAME`` prints the table for one named rig
(:func:`rsea_design.bench.default_rig`) instead of searching, and with it the Q optimization's
gain over the paper's Q at 15 dB on that rig's FRFs (W(s) fitted as the kong study does; the
paper's Q shape scaled in frequency to a 15 dB margin against the optimized Q of order 2 and 3).
``--rig crsea --json docs/_partials/tmech12_bench.json`` writes the numbers; ``make findings``
puts their rows (:func:`rsea_design.report.rig_figures.rig_rows`, which computes the verdicts)
into docs/findings.json and the data page's table.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import json
import math
import sys
import time
import warnings

import numpy as np

from rsea_design.analysis.discrete import discrete_loop
from rsea_design.bench import default_rig, run_experiment, simulate_torque_loop
from rsea_design.bench.experiments import FRF_AMPLITUDES_NM, dwell_grid, sine_dwell_signal
from rsea_design.params import load_params
from rsea_design.report.rig_figures import rig_rows
from rsea_design.synthesis.qproblem import frd_bandwidth_3db

PAPER_PID = (5.0, 25.1, 0.251)
PAPER_IE = 4.255e-4
PAPER = {"walk_pct": 5.5, "walk_filt_pct": 3.5, "sat_onset": 180.0, "margin": (15.0, 18.0),
         "bw_pid_hz": 2.0, "bw_q_hz": 20.0}

# the candidate values (each a physically plausible choice for an LM3S8962 controller, a Maxon
# RE40 with a servo amplifier, and an encoder on the motor and the small spur gear)
SAMPLE_TIMES = (1e-3, 5e-4, 2.5e-4, 2e-4, 1e-4)         # 1, 2, 4, 5, 10 kHz
DERIV_FILTERS = (300.0, 1000.0, 3000.0)                 # rad/s (accel-estimate filter: the same)
CURRENT_LAGS = (1e-4, 5e-5)                             # 1.6 kHz, 3.2 kHz current loop
#: 1024-line (today's rig), 4096-line, 16-bit; 4096 counts is simulated only in the table of the
#: 1 kHz rig: at T <= 0.25 ms its count steps through K_D saturate the command (measured: walking
#: error 80 to 100 %)
COUNTS = (4096.0, 16384.0, 65536.0)
SPRINGS = (10.0, 12.0)                                  # N m/rad (spring side)
TORQUE_NOISE = (0.005, 0.0)                             # N m in the controller's tau_O
#: count flicker, as a fraction of one encoder count (today's rig: 2e-4 rad at 4096 counts)
FLICKER_COUNTS = 0.13


def candidate(T, wd, lag, cpr, k, tn, params):
    """(rig, params) of one candidate on the nominal model (true mu = 0)."""
    base = default_rig("crsea_1khz")      # the earlier bench; every field the search varies is set
    rig = dataclasses.replace(
        base, sample_time_s=T, plant_substeps=max(1, int(round(T / 1e-4))), derivative_filter_cutoff_rad_s=wd,
        accel_filter_cutoff_rad_s=wd, current_lag_s=lag, encoder_counts_per_rev=cpr,
        output_encoder_counts_per_rev=cpr, angle_noise_std_rad=FLICKER_COUNTS * 2 * math.pi / cpr,
        torque_sensor_noise_std_Nm=tn, worm_mu_true=0.0)
    return rig, dataclasses.replace(params, spring_k_Nm_per_rad=k)


def pole_bound(params, T):
    """The closed-form sampled-loop number K_D N_S k T / (N_W J) at J = I_E."""
    return PAPER_PID[2] * params.n_spur * params.spring_k_Nm_per_rad * T / (params.n_worm
                                                                           * params.extended_inertia_kg_m2)


def max_pole(params, rig, g=1.0, mu=0.0):
    sys_ = discrete_loop(params, rig, tuple(g * x for x in PAPER_PID), mu=mu)
    return float(np.max(np.abs(np.linalg.eigvals(sys_.A))))


def gain_margin(params, rig, hi=8.0, mu=0.0):
    """Factor on (K_P, K_I, K_D) at which the linear sampled loop loses stability (<= hi)."""
    if max_pole(params, rig, 1.0, mu) >= 1.0:
        return 0.0
    if max_pole(params, rig, hi, mu) < 1.0:
        return hi
    lo, up = 1.0, hi
    for _ in range(10):
        mid = math.sqrt(lo * up)
        lo, up = (mid, up) if max_pole(params, rig, mid, mu) < 1.0 else (lo, mid)
    return lo


def paper_q_discrete(T):
    poles = np.roots([1, 70.5, 2500])
    den = np.real(np.poly(np.exp(poles * T)))
    num = np.array([1.0, 2.0, 1.0])
    return num * np.polyval(den, 1.0) / np.polyval(num, 1.0), den


def dwell(params, rig, amplitude, w=None, seed=0):
    """Sine dwell on the bench: (w, G(jw), saturated fraction per dwell)."""
    w = dwell_grid() if w is None else np.asarray(w, float)
    T = rig.sample_time_s
    sig, st, en = sine_dwell_signal(w, amplitude, T)
    log = simulate_torque_loop(params, rig, sig, seed=seed)
    t = log["t"]
    g, sat = [], []
    for wi, a, b in zip(w, st, en):
        m = (t >= a - 1e-9) & (t < b - 1e-9)
        e = np.exp(-1j * wi * t[m])
        g.append(np.sum(log["tau_o"][m] * e) / np.sum(log["tau_d"][m] * e))
        sat.append(float(np.mean(np.abs(log["tau_m"][m]) >= rig.torque_limit_Nm * (1 - 1e-9))))
    return w, np.array(g), np.array(sat)


def lowpass(x, wc, T):
    """First-order low-pass at wc [rad/s], exact discretization (ZOH), zero initial state."""
    a = math.exp(-wc * T)
    y = np.empty_like(x)
    acc = 0.0
    for i, v in enumerate(x):
        acc = a * acc + (1 - a) * v
        y[i] = acc
    return y


def walking_figures(params, rig):
    log = run_experiment("walking", params, rig)
    tau_d, tau_o = log["tau_d"], log["tau_o"]
    rd = float(np.sqrt(np.mean(tau_d**2)))
    err = float(np.sqrt(np.mean((tau_o - tau_d) ** 2)))
    T = rig.sample_time_s
    ef = lowpass(tau_o, 8.0, T) - lowpass(tau_d, 8.0, T)
    sat = float(np.mean(np.abs(log["tau_m"]) >= rig.torque_limit_Nm * (1 - 1e-9)))
    return {"walk_rms_Nm": err, "walk_pct": 100 * err / rd,
            "walk_filt_pct": 100 * float(np.sqrt(np.mean(ef**2))) / float(np.sqrt(np.mean(lowpass(tau_d, 8.0, T) ** 2))),
            "walk_sat": sat}


def inertia_figures(params, rig):
    """The open-loop multisine FRF fitted by 1/(J s^2) on the lines 30 to 200 rad/s (numpy FFT)."""
    log = run_experiment("inertia", params, rig)
    n = int(log.metadata["period_samples"])
    T = rig.sample_time_s
    th = log["theta_m"][n:]
    drift = np.mean(th[n:] - th[:-n]) / n
    th = (th - drift * np.arange(th.size)).reshape(-1, n)
    tau = log["tau_m"][n:].reshape(-1, n)
    U, Y = np.fft.rfft(tau, axis=1).mean(0), np.fft.rfft(th, axis=1).mean(0)
    w = 2 * np.pi * np.fft.rfftfreq(n, T)
    lines = (np.abs(U) > 0.1 * np.abs(U).max()) & (w > 30) & (w < 200)
    j = np.real(-U[lines] / (Y[lines] * w[lines] ** 2))
    return {"ie": float(np.mean(j)), "ie_se": float(np.std(j, ddof=1) / math.sqrt(j.size))}


def frf_figures(params, rig, amplitudes=FRF_AMPLITUDES_NM, keep=False):
    frfs, sat1 = {}, None
    for a in amplitudes:
        w, g, sat = dwell(params, rig, a)
        frfs[a] = g
        if a == max(amplitudes):
            sat1 = sat
    s = 1j * w
    q = 2500 / (s**2 + 70.5 * s + 2500)
    env = np.max([np.abs(g - 1) for g in frfs.values()], axis=0)
    pm = -20 * np.log10(np.abs(q) * env)
    i = int(np.argmin(pm))
    onset = w[np.argmax(sat1 >= 0.02)] if np.any(sat1 >= 0.02) else math.inf
    bw_pid = min(frd_bandwidth_3db(w, g) for g in frfs.values())
    bw_q = min(frd_bandwidth_3db(w, g / (1 - q + g * q)) for g in frfs.values())
    out = {"margin": float(pm[i]), "margin_at": float(w[i]), "env_at": float(env[i]),
           "q_at": float(np.abs(q[i])), "sat_onset": float(onset),
           "bw_pid": float(bw_pid), "bw_q": float(bw_q), "w_max": float(w[-1])}
    if keep:
        out["_frfs"] = (w, frfs)
    return out


def q_gain_figures(w, frfs, margin_db=15.0, orders=(2, 3)):
    """The Q optimization's gain over the paper's Q at ``margin_db`` on these FRFs.

    W(s) is fitted as the kong study does (nominal 1, order auto, no extra margin); every margin
    is the synthesis' verified one (dense grid on W and pointwise on the FRFs, the smaller). The
    paper's Q(s) = 2500/(s^2 + 70.5 s + 2500) is scaled in frequency, Q(s/a), until its margin is
    ``margin_db`` (bisection on log a; -3 dB bandwidth 50.15 a rad/s); the optimized Q of each
    order is :func:`rsea_design.synthesis.qfilter.design_torque_controller` at ``margin_db`` with
    the paper's PID.
    """
    import control

    from rsea_design.synthesis.closed_loop import PidGains
    from rsea_design.synthesis.qfilter import design_torque_controller, verify_q
    from rsea_design.synthesis.qproblem import bandwidth_3db
    from rsea_design.uncertainty import fit_weight

    data = [control.FRD(g, w) for g in frfs.values()]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        W = fit_weight(data, nominal=1, order="auto", margin_db=0.0)

        def paper_scaled(a):
            num, den = [2500.0 * a * a], [1.0, 70.5 * a, 2500.0 * a * a]
            return num, den, verify_q(num, den, W, data).margin_db

        m1 = paper_scaled(1.0)[2]
        lo, hi = (1.0, 16.0) if m1 > margin_db else (1.0 / 16.0, 1.0)
        for _ in range(40):
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if paper_scaled(mid)[2] > margin_db else (lo, mid)
        num, den, m_a = paper_scaled(lo)
        out = {"paper_q_margin_db": m1, "paper_q_bw": bandwidth_3db([2500.0], [1.0, 70.5, 2500.0]),
               "paper_scale": lo, "paper_scaled_margin_db": m_a,
               "paper_scaled_bw": bandwidth_3db(num, den), "w_order": int(W.order), "ours": {}}
        pid = PidGains(*PAPER_PID)
        for k in orders:
            c = design_torque_controller(W, data, pid, order=k, margin_db=margin_db)
            out["ours"][k] = {"bw": float(c.q_bandwidth_rad_s), "margin_db": float(c.margin_db),
                              "loop_bw": float(c.closed_loop_bandwidth_rad_s)}
    return out


def score(f):
    """Distance of a candidate's figures to the paper's (0 = every figure reproduced).

    A linear gain margin below 2 (6 dB) costs 10, a saturation onset at 1 N m outside
    140-230 rad/s (the command at the limit at low frequency: encoder or noise chatter
    through K_D) costs 5; then the walking error's relative distance to 5.5 % and the paper-Q
    margin's distance to 15-18 dB (per 10 dB).
    """
    lo, hi = PAPER["margin"]
    m = f["margin"]
    pen_m = 0.0 if lo <= m <= hi else min(abs(m - lo), abs(m - hi)) / 10.0
    return ((0.0 if f["gm"] >= 2.0 else 10.0) + (0.0 if 140 <= f["sat_onset"] <= 230 else 5.0)
            + abs(f["walk_pct"] - PAPER["walk_pct"]) / PAPER["walk_pct"] + pen_m)


def describe(rig, params):
    return (f"T = {rig.sample_time_s * 1e3:g} ms ({1 / rig.sample_time_s / 1e3:g} kHz), "
            f"w_d = w_a = {rig.derivative_filter_cutoff_rad_s:g} rad/s, current lag "
            f"{rig.current_lag_s * 1e6:g} us, {rig.encoder_counts_per_rev:g} counts/rev, "
            f"k = {params.spring_k_Nm_per_rad:g} N m/rad, torque noise {rig.torque_sensor_noise_std_Nm:g} N m")


def figure_table(rig, params, mu_nominal=0.0, keep_frfs=False):
    """Every figure of the chosen rig against the paper, as printed rows."""
    gm = gain_margin(params, rig, mu=mu_nominal)
    mp = max_pole(params, rig, 1.0, mu_nominal)
    f = {"gm": gm, "max_pole": mp}
    if mp < 1.0 or rig.worm_mu_true != mu_nominal:
        f.update(frf_figures(params, rig, keep=keep_frfs))
        f.update(walking_figures(params, rig))
    f.update(inertia_figures(params, rig))
    return f, rig_rows({"figures": f})["rows"]


def print_table(rows):
    """The figure rows (:func:`rsea_design.report.rig_figures.rig_rows`) as markdown."""
    print("| [TMECH12] figure | paper | bench | verdict | reason |\n|---|---|---|---|---|")
    for r in rows:
        print(" | ".join(["", r["label"], r["paper"], r["ours"], r["verdict"], r["reason"], ""]).strip())


def search(quick: bool):
    params = load_params("kong2012_crsea")
    t0 = time.time()
    # 1. closed-form pruning and the linear sampled loop (independent of encoder and noise)
    lin = []
    n_bound = 0
    for T, wd, lag, k in itertools.product(SAMPLE_TIMES, DERIV_FILTERS, CURRENT_LAGS, SPRINGS):
        rig, p = candidate(T, wd, lag, 4096.0, k, 0.005, params)
        b = pole_bound(p, T)
        if b >= 1.6:
            n_bound += 1
            continue
        gm = gain_margin(p, rig)
        lin.append((T, wd, lag, k, b, gm))
    print(f"# {len(SAMPLE_TIMES) * len(DERIV_FILTERS) * len(CURRENT_LAGS) * len(SPRINGS)} (T, w_d, lag, k) "
          f"sets; {n_bound} pruned by K_D N_S k T/(N_W J) >= 1.6; linear sampled loop of the rest:")
    print("| T [ms] | w_d [rad/s] | lag [us] | k | bound | gain margin |")
    for T, wd, lag, k, b, gm in lin:
        print(f"| {T * 1e3:g} | {wd:g} | {lag * 1e6:g} | {k:g} | {b:.2f} | x{gm:.2f} |")
    # every set with a linear gain margin of at least 2 (6 dB) is simulated, slowest first
    stable = [c for c in lin if c[5] >= 2.0]
    if quick:   # one filter per (T, k): the lowest derivative cutoff (least encoder chatter)
        keep = {}
        for c in stable:
            keep.setdefault((c[0], c[3]), c)
        stable = list(keep.values())
    if not stable:
        stable = sorted(lin, key=lambda c: -c[5])[:3]
    sims = []
    print(f"\n# simulated (walk, FRFs at 0.2 and 1.0 N m) [{time.time() - t0:.0f} s]:")
    print("| candidate | gain margin | sat onset [rad/s] | paper-Q margin [dB] | walk % | walk sat | score |")
    counts = (16384.0, 65536.0) if quick else COUNTS[1:]
    for T, wd, lag, k, b, gm in sorted(stable, key=lambda c: (-c[0], c[1], c[3])):
        for cpr, tn in itertools.product(counts, TORQUE_NOISE):
            rig, p = candidate(T, wd, lag, cpr, k, tn, params)
            f = {"gm": gm}
            f.update(frf_figures(p, rig, amplitudes=(0.2, 1.0)))
            f.update(walking_figures(p, rig))
            sc = score(f)
            sims.append((sc, rig, p))
            print(f"| {describe(rig, p)} | x{gm:.2f} | {f['sat_onset']:.0f} | {f['margin']:.2f} | "
                  f"{f['walk_pct']:.2f} | {100 * f['walk_sat']:.0f} % | {sc:.3f} |", flush=True)
    sims.sort(key=lambda s: (round(s[0], 2), -s[1].sample_time_s))
    sc, rig, p = sims[0]
    print(f"\n# chosen (lowest score; ties: slowest controller) [{time.time() - t0:.0f} s]: {describe(rig, p)}")
    f, rows = figure_table(rig, p)
    print_table(rows)
    print(f"\n[{time.time() - t0:.0f} s]")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="fewer candidates (the linear margin >= 2.5)")
    ap.add_argument("--rig", help="print the figure table of one named rig (default_rig NAME) and stop")
    ap.add_argument("--json", metavar="PATH", help="with --rig: also write the figures as JSON")
    a = ap.parse_args(argv)
    if a.json and not a.rig:
        ap.error("--json goes with --rig NAME")
    if a.rig:
        rig = default_rig(a.rig)
        params = load_params("kong2012_crsea")
        head = f"rig `{a.rig}`: {describe(rig, params)}, true worm mu {rig.worm_mu_true:g}"
        print(f"# {head}")
        f, rows = figure_table(rig, params, mu_nominal=0.0, keep_frfs=True)
        print_table(rows)
        g = None
        if "_frfs" in f:
            g = q_gain_figures(*f["_frfs"])
            print(f"\n# the Q optimization at 15 dB on this rig's FRFs (W(s) of order {g['w_order']}):")
            print_table(rig_rows({"figures": {k: v for k, v in f.items() if k != "_frfs"},
                                  "q_gain": g})["rows"][len(rows):])
        if a.json:
            doc = {"rig": a.rig, "head": head, "rig_spec": rig.to_dict() if hasattr(rig, "to_dict") else {},
                   "figures": {k: v for k, v in f.items() if not k.startswith("_")}, "q_gain": g}
            with open(a.json, "w", encoding="utf-8") as fh:
                json.dump(doc, fh, indent=1, default=float)
                fh.write("\n")
        return 0
    search(a.quick)
    return 0


if __name__ == "__main__":
    sys.exit(main())
