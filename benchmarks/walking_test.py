"""[TMECH12]'s walking test with a person on the bench, and what makes its error (prints tables).

The first table: the walking test (``rsea_design.analysis.walking``) with the PID alone, the
paper's Q and an optimized order-3 Q at 15 dB (``design_torque_controller`` on the shipped
FRF logs, as in the README), on a 60 s walk at the treadmill pace, the worm self-locking
(mu = 1.4 tan(6 deg)) with its two directions: Figs. 14, 15, 16 and 11 beside the paper's.
The second: the same PID and PID + paper's Q with the error sources switched one by one
(ideal worm; the paper's one-A worm at the same mu; the two-direction worm; the worm wheel's
inertia scaled so that the reflected inertia I_ww/(N_W A) + I_M equals the I_E the controller
cancels; a stiff strap; a softer person), which says term by term where the Q loop's effect
comes from.
Run: ``.venv/bin/python benchmarks/walking_test.py [DURATION_S]``.
"""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

import numpy as np

from rsea_design.analysis.walking import walking_test
from rsea_design.bench.person import load_person
from rsea_design.identify import frf_from_file_or_log
from rsea_design.models.worm import lock_friction, worm_amplification
from rsea_design.params import load_params
from rsea_design.synthesis import design_torque_controller, pid_from_poles
from rsea_design.synthesis.closed_loop import paper_q
from rsea_design.synthesis.discretize import c2d
from rsea_design.uncertainty import fit_weight

ROOT = Path(__file__).resolve().parent.parent


def controllers(ts: float):
    frfs = [frf_from_file_or_log(p) for p in sorted((ROOT / "data" / "logs").glob("closed_loop_frf_*.csv"))]
    ctl = design_torque_controller(fit_weight(frfs, order=3), frfs, pid_from_poles(10.0, 10.0, kp=5.0),
                                   order=3, margin_db=15.0, n_starts=2)
    pq = paper_q()
    pn, pd = list(pq.num[0][0]), list(pq.den[0][0])
    return ({"PID": None, "PID + paper's Q": (c2d(np.asarray(pn), np.asarray(pd), ts, "matched"), (pn, pd)),
             "PID + optimized Q": ((list(ctl.discrete.q_num), list(ctl.discrete.q_den)),
                                   (list(ctl.q_num), list(ctl.q_den)))}, ctl)


def _fmt(v, f="{:.3g}"):
    return "above" if v is None else f.format(v)


def main(duration_s: float = 60.0) -> None:
    p = load_params("kong2012_crsea")
    ctl_set, ctl = controllers(p.sample_time_s)
    print(f"optimized Q: order 3, -3 dB bandwidth {ctl.q_bandwidth_rad_s:.1f} rad/s at a "
          f"{ctl.margin_db:.2f} dB margin")
    r = walking_test(p, ctl_set, duration_s=duration_s)
    print(f"walk {r.duration_s:.0f} s, {r.slow_down:g}x slower; worm mu {r.worm_friction_mu:.3f} "
          f"(locks above {r.worm_lock_friction:.4f}), two directions: {r.directional_worm}")
    print("| controller | RMS error % | after 8 rad/s LP % | |E/tau_D| -3 dB [rad/s] | -20 dB [rad/s] "
          "| at 1 rad/s [dB] | |G*_HO| at 1 / 10 / 30 rad/s [dB] | saturated % | knee off record [rad] |")
    print("|---|---|---|---|---|---|---|---|---|")
    for x in r.runs:
        z = np.interp([1.0, 10.0, 30.0], x.impedance_w_rad_s, x.impedance_db)
        print(f"| {x.controller} | {x.rms_error_pct:.3f} | {x.rms_error_lowpass_pct:.3f} | "
              f"{_fmt(x.sensitivity_bandwidth_rad_s)} (data to {x.sensitivity_top_rad_s:.3g}) | "
              f"{_fmt(x.sensitivity_minus_20db_rad_s)} | {_fmt(x.sensitivity_at_1_rad_s_db, '{:.1f}')} | "
              f"{z[0]:.1f} / {z[1]:.1f} / {z[2]:.1f} | {100 * x.saturated_fraction:.1f} | "
              f"{x.max_knee_deviation_rad:.3f} |")
    print(f"paper: {r.paper}")
    print()
    print("| error source switched | PID % | PID + paper's Q % | PID + optimized Q % |")
    print("|---|---|---|---|")
    mu = 1.4 * lock_friction(p.worm_angle_rad)
    cases = [("ideal worm (mu = 0)", dict(mu=0.0, directional=False)),
             (f"paper's one-A worm, mu = {mu:.3f}", dict(mu=mu, directional=False)),
             (f"two-direction worm, mu = {mu:.3f} (the test)", dict(mu=mu, directional=True)),
             ("the test, strap 10x stiffer", dict(mu=mu, directional=True,
                                                   person=load_person(strap_stiffness_Nm_per_rad=3000.0))),
             ("the test, person's impedance x 1/4", dict(mu=mu, directional=True, person=load_person(
                 knee_stiffness_Nm_per_rad=5.0, stance_knee_stiffness_Nm_per_rad=150.0)))]
    a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
    matched = dataclasses.replace(p, worm_wheel_inertia_kg_m2=(p.extended_inertia_kg_m2 - p.motor_inertia_kg_m2)
                                  * p.n_worm * a)
    cases.insert(3, (f"the test, I_ww scaled so that I_ww/(N_W A) + I_M = I_E (A = {a:.3g})",
                     dict(mu=mu, directional=True, params=matched)))
    for label, kw in cases:
        rr = walking_test(kw.pop("params", p), ctl_set, duration_s=min(duration_s, 30.0), **kw)
        print(f"| {label} | " + " | ".join(f"{x.rms_error_pct:.3f}" for x in rr.runs) + " |")
    print()
    print("| worm mu (two directions; lubricant, temperature) | PID % | PID + paper's Q % | PID + optimized Q % |")
    print("|---|---|---|---|")
    for m in (0.5 * lock_friction(p.worm_angle_rad), 1.05 * lock_friction(p.worm_angle_rad), 0.2, 0.3):
        rr = walking_test(p, ctl_set, duration_s=min(duration_s, 30.0), mu=m, directional=True)
        print(f"| {m:.3f} | " + " | ".join(f"{x.rms_error_pct:.3f}" for x in rr.runs) + " |")


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 60.0)
