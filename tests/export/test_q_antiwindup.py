"""Anti-windup of the Q loop (torque_law: |r| <= R, Q fed tau_O - r with the clamped r).

With Q(1) = 1 the loop r = tau_D - Q (tau_O - r) has its mode at z = 1: while the motor is
at its limit, an unclamped q integrates without bound. R is the parameter set's
``output_torque_range_Nm`` (kong2012_crsea: 10 N m, [TMECH12]'s design range).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy import signal

from rsea_design.controller import torque_law
from rsea_design.controller.linear import torque_loop_linear
from rsea_design.export import load_design, render_files, verify, verify_files
from rsea_design.export.examples import paper_controller, paper_results, results_doc
from rsea_design.params import load_params


def _law_run(d, meas):
    """The law over rows (theta_M, deflection, tau_D): arrays of u, tau_O, r and q."""
    n = torque_law.n_sections(d)
    f, p = torque_law.law_function(n), torque_law.design_parameters(d)
    x = torque_law.initial_state(n)
    iq = len(torque_law.PID_STATE_NAMES)
    out = []
    for m in meas:
        q = x[iq]
        x, u, tau_o, r = f(x, m, p)
        x = x.full().ravel().tolist()
        out.append((float(u), float(tau_o), float(r), float(q)))
    return np.array(out).T


def test_design_carries_the_output_range_and_the_header_writes_it():
    d = load_design(paper_results())
    assert d.output_torque_range_Nm == load_params("kong2012_crsea").output_torque_range_Nm == 10.0
    assert torque_law.scalar_parameters(d)["output_torque_range_Nm"] == 10.0
    gains = render_files(d, "double")["rsea_gains.h"]
    assert "#define RSEA_OUTPUT_TORQUE_RANGE_NM 10.0 " in gains


def test_blocked_output_keeps_r_within_range_and_q_bounded():
    # output blocked (tau_O = 0, motor still) under tau_D = 8 N m for 2 s: the command sits at
    # its limit (K_P e = 40 N m against 2.29 N m), the loop is open
    d = load_design(paper_results())
    R, n = d.output_torque_range_Nm, int(round(2.0 / d.sample_time_s))
    meas = [(0.0, 0.0, 8.0)] * n
    u, tau_o, r, q = _law_run(d, meas)
    assert np.all(np.abs(u) == d.torque_limit_Nm)
    assert np.max(np.abs(r)) <= R
    # BIBO bound of the stable Q: |q| <= ||Q||_1 max |tau_O - r| = ||Q||_1 R (its impulse
    # response's l1 norm, by scipy, independent of the law)
    imp = signal.sosfilt(np.array([[*s[:3], 1.0, *s[3:]] for s in d.q_sos]),
                         np.r_[1.0, np.zeros(20000)])
    assert np.max(np.abs(q)) <= np.sum(np.abs(imp)) * R * (1 + 1e-9)
    # Q(1) = 1: q settles at Q(0 - R) = -R, r stays at R
    assert q[-1] == pytest.approx(-R, abs=1e-6) and r[-1] == R
    # the unclamped law (R = inf) winds up on the same input: r ramps far beyond R
    _, _, r_inf, _ = _law_run(dataclasses.replace(d, output_torque_range_Nm=math.inf), meas)
    assert np.max(np.abs(r_inf)) > 10 * R


def test_inside_the_range_the_law_is_the_unclamped_one_bit_for_bit():
    # where |tau_D - q| < R the clamp's selects return their operand: same numbers exactly
    d = load_design(paper_results())
    t = np.arange(2000) * d.sample_time_s
    defl = 0.9 * np.sin(2 * np.pi * t) / torque_law.scalar_parameters(d)["tau_o_gain_Nm_per_rad"]
    meas = list(zip(0.01 * np.sin(2 * np.pi * 3 * t), defl, np.sin(2 * np.pi * t)))
    a = _law_run(d, meas)
    b = _law_run(dataclasses.replace(d, output_torque_range_Nm=math.inf), meas)
    assert np.max(np.abs(a[2])) < d.output_torque_range_Nm
    assert np.array_equal(a, b)


def _design_4khz():
    tc = paper_controller(None, ts=2.5e-4)       # [TMECH12]'s PID (K_P = 5) and Q(s), at 4 kHz
    return load_design(results_doc("antiwindup-test", "0", actuator=tc.params, synthesis=tc))


@pytest.mark.slow
def test_recovery_after_saturation_on_the_closed_loop():
    # the closed loop of export --verify (cRSEA model, knee imposed): 1 s of the recorded walk
    # at full speed (the motor cannot follow: the command at its limit), then the knee held
    # for 1 s; tau_D = 1 N m throughout
    d = _design_4khz()
    ts, t_sat = d.sample_time_s, 1.0
    raw = np.genfromtxt(verify.WALK_FILE, delimiter=",", names=True)
    t = np.arange(int(round(2 * t_sat / ts))) * ts
    knee = np.deg2rad(np.interp(np.minimum(t, t_sat), raw["time"], raw["knee_flexion_rt_deg"]))
    n = t.size
    tau_d = np.ones(n)
    gain = torque_law.scalar_parameters(d)["tau_o_gain_Nm_per_rad"]
    after = t >= t_sat

    def run(design):
        tr = verify.closed_loop_trajectory(design, "sat", t, tau_d, knee, np.zeros(n),
                                           np.full(n, -1))
        u, _, r, _ = _law_run(design, np.c_[tr.motor_angle_rad, tr.spring_deflection_rad,
                                            tr.desired_torque_Nm])
        return u, gain * tr.spring_deflection_rad, r

    u, tau_o, r = run(d)
    assert np.mean(np.abs(u[~after]) >= d.torque_limit_Nm) > 0.3     # it does saturate
    assert np.max(np.abs(r)) <= d.output_torque_range_Nm
    err = np.abs(tau_o - tau_d)
    k_pk = np.nonzero(after)[0][0] + int(np.argmax(err[after]))   # the largest error after
    e_pk = err[k_pk]
    assert t[k_pk] - t_sat < 0.1          # comes right after the knee stops
    bad = np.nonzero(after & (err > 0.1))[0]
    t_end = t[bad[-1]] + ts               # |tau_O - tau_D| <= 0.1 N m from here on
    # the bound: the linear loop's slowest mode, [TMECH12]'s double PID pole p1 = p2 =
    # 10 rad/s (tau = 0.1 s; |z| = 0.9975 at 4 kHz), takes x tau with (1 + x) e^-x = 0.1/e_pk to
    # bring the peak error e_pk to 0.1 N m
    zmax = max(abs(np.linalg.eigvals(torque_loop_linear(d).A)))
    tau = -ts / math.log(zmax)
    assert tau == pytest.approx(0.1, rel=0.05)
    x = 1.0
    while (1 + x) * math.exp(-x) > 0.1 / e_pk:
        x += 1e-3
    print(f"peak {e_pk:.3g} N m at +{t[k_pk] - t_sat:.4f} s; recovered at +{t_end - t_sat:.4f} s;"
          f" bound {x * tau:.3f} s after the peak")
    assert 0 < t_end - t[k_pk] <= x * tau
    assert np.mean(np.abs(u[t >= t_end]) >= d.torque_limit_Nm) < 0.01
    # without the clamp the same walk leaves the loop wound up (r to ~100 N m): the command
    # stays at its limit through the 0.5 s after the knee stops (measured: 99-100 %; with the
    # clamp 0 % from +0.2 s) and the error is not back within 0.1 N m at the end (+1 s)
    u_inf, tau_o_inf, r_inf = run(dataclasses.replace(d, output_torque_range_Nm=math.inf))
    assert np.max(np.abs(r_inf)) > 5 * d.output_torque_range_Nm
    first = after & (t < t_sat + 0.5)
    assert np.mean(np.abs(u_inf[first]) >= d.torque_limit_Nm) > 0.9
    assert np.mean(np.abs(u[after & (t >= t_sat + 0.2) & (t < t_sat + 0.5)])
                   >= d.torque_limit_Nm) == 0.0
    assert np.max(np.abs(tau_o_inf[t >= 2 * t_sat - 0.1] - 1.0)) > 0.1


@pytest.mark.slow
def test_c_matches_python_on_the_full_speed_walk():
    # export --verify's machinery on the recorded walk at its own pace (slow_down = 1): the
    # command at its limit most of the time; before the clamp the Q loop wound up to
    # thousands of N m and the float C left the Python reference (kong2012_crsea's shipped
    # design, main at 98e4dc3: 0.016 of the range, measured; the lead's run: 0.0437)
    d = _design_4khz()
    tr = verify.walking_trajectory(d, slow_down=1.0)
    for precision, tol in (("float", 1e-3), ("double", 0.0)):
        rep = verify_files(d, render_files(d, precision), precision, [tr])
        (check,) = rep.trajectories
        assert check.range_Nm > 1.0
        assert check.relative_error <= tol, (precision, check.relative_error)
