"""Synthesis benchmark: Q synthesis time per order, Monte Carlo samples per second, joint vs two-stage.

Run: ``.venv/bin/python benchmarks/bench_synthesis.py`` (prints tables; no asserts).
Uses the bench's shipped closed-loop FRF logs (data/logs/closed_loop_frf_*.csv).
"""

from __future__ import annotations

import glob
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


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
    print("Monte Carlo on the bench (paper PID + matched paper Q, sine 2 s + walking 4 s per sample)")
    print(f"{'workers':>7} {'samples':>7} {'stable':>6} {'wall [s]':>8} {'samples/s':>9}")
    q = (paper.discrete.q_num, paper.discrete.q_den)
    for workers, n in ((1, 20), (2, 40)):
        mc = monte_carlo(pid0, q, n_samples=n, seed=11, max_workers=workers)
        print(f"{workers:>7} {n:>7} {mc.n_stable:>6} {mc.wall_time_s:>8.2f} {mc.samples_per_s:>9.2f}")


if __name__ == "__main__":
    main()
