"""Closed-loop algebra and PID design of the cRSEA loop [TMECH12]."""

from __future__ import annotations

import control
import numpy as np
import pytest

from rsea_design.errors import ConfigError, SynthesisError
from rsea_design.params import load_params
from rsea_design.synthesis.closed_loop import (PidGains, equivalent_plant, frd_from_frf, g_do_star,
                                               g_ho, g_ho_star, g_ro, loop_from_plant, paper_q,
                                               pid_response, response)
from rsea_design.synthesis.pid import motor_torque_response, optimize_pid, pid_from_poles, pid_poles

P = load_params("kong2012_crsea")


def test_pid_pole_placement_reproduces_paper():
    # [TMECH12]: K_P = 5, p1 = p2 = 10 rad/s -> K_D = 0.251, K_I = 25.1 (rounded);
    # closed form: K_D = (5 + 1/60)/20 = 0.250833, K_I = 100 K_D = 25.0833
    g = pid_from_poles(10.0, 10.0, kp=5.0)
    assert g.KD == pytest.approx((5 + 1 / 60) / 20, rel=1e-12)
    assert round(g.KD, 4) == 0.2508 and round(g.KI, 2) == 25.08
    assert round(g.KD, 3) == P.pid_kd and round(g.KI, 1) == P.pid_ki
    # the poles are where they were placed (roots of the characteristic polynomial), 1e-6 rel
    assert np.sort(pid_poles(g).real) == pytest.approx([-10, -10], rel=1e-6)
    # from K_D instead: same gains back
    g2 = pid_from_poles(10.0, 10.0, kd=g.KD)
    assert g2.KP == pytest.approx(5.0, abs=1e-12) and g2.KI == pytest.approx(g.KI, rel=1e-12)
    # distinct poles 5 and 20: K_I/K_D = 100, (K_P + 1/60)/K_D = 25
    g3 = pid_from_poles(5.0, 20.0, kp=2.0)
    assert g3.KI / g3.KD == pytest.approx(100.0) and (g3.KP + 1 / 60) / g3.KD == pytest.approx(25.0)


def test_pid_pole_placement_bad_input():
    with pytest.raises(ConfigError, match="exactly one of K_P"):
        pid_from_poles(10, 10)
    with pytest.raises(ConfigError, match="exactly one of K_P"):
        pid_from_poles(10, 10, kp=1, kd=1)
    with pytest.raises(ConfigError, match="p2 found -1"):
        pid_from_poles(10, -1, kp=5)
    with pytest.raises(ConfigError, match="K_D: found 0"):
        pid_from_poles(10, 10, kd=0.0)


def test_g_ro_closed_form_and_nominal_unity():
    pid = pid_from_poles(10, 10, kp=5.0)
    w = np.logspace(-1, 3, 50)
    # A = N_W: G_RO = 1 exactly ([TMECH12]); 1e-12
    assert np.max(np.abs(response(g_ro(pid, 6, 10), w) - 1)) < 1e-12
    # A = 3.5: the closed form at s = 10j written out by hand
    s = 10j
    num = pid.KD * s**2 + (pid.KP + 1 / 60) * s + pid.KI
    den = pid.KD * s**2 + (pid.KP + 1 / 21) * s + pid.KI
    assert response(g_ro(pid, 6, 10, 3.5), [10.0])[0] == pytest.approx(num / den, rel=1e-12)
    gh = response(g_ho(pid, 6, 10, 3.5), [10.0])[0]
    assert gh == pytest.approx((s / 21) / den, rel=1e-12)


def test_q_loop_formulas_tf_and_frd_agree():
    pid = pid_from_poles(10, 10, kp=5.0)
    a = 3.5
    gr, gh, q = g_ro(pid, 6, 10, a), g_ho(pid, 6, 10, a), paper_q()
    w = np.logspace(-1, 2.5, 30)
    s = 1j * w
    G, H, Q = response(gr, w), response(gh, w), response(q, w)
    # G*_DO = G_RO/(1 - Q + G_RO Q), G*_HO = (1-Q) G_HO/((1-Q+G_RO Q) A N_S)  [TMECH12]
    np.testing.assert_allclose(response(g_do_star(gr, q), w), G / (1 - Q + G * Q), rtol=1e-9)
    np.testing.assert_allclose(response(g_ho_star(gr, gh, q, a, 6), w),
                               (1 - Q) * H / ((1 - Q + G * Q) * a * 6), rtol=1e-7)
    # the same from FRD objects
    gf = control.frd(G, w)
    np.testing.assert_allclose(response(g_do_star(gf, q), w), G / (1 - Q + G * Q), rtol=1e-12)
    # with Q, the impedance |G*_HO| is lower than |G_HO| below 30 rad/s ([TMECH12] Fig. 11)
    low = w < 30
    assert np.all(np.abs(response(g_ho_star(gr, gh, q, a, 6), w))[low] < np.abs(H)[low])
    del s


def test_equivalent_plant_round_trip(synth_frfs):
    pid = pid_from_poles(10, 10, kp=5.0)
    f = synth_frfs[5]
    c0 = pid_response(pid, f.w_rad_s)
    p = equivalent_plant(f.response, c0, 6, 10)
    # G = P (1/60 + C0)/(1 + P C0) recovers the measured loop (algebraic identity), 1e-10
    np.testing.assert_allclose(loop_from_plant(p, c0, 6, 10), f.response, rtol=1e-10)
    # with the ideal loop G = 1 the plant is N_S N_W = 60 ... at every frequency
    np.testing.assert_allclose(equivalent_plant(np.ones(3), c0[:3], 6, 10), 60.0, rtol=1e-12)


def test_frd_from_frf_bad_input():
    from rsea_design.errors import InputError
    from rsea_design.io import Frf

    with pytest.raises(InputError, match="positive and increasing"):
        frd_from_frf(Frf(np.array([2.0, 1.0]), np.array([1 + 0j, 1 + 0j]), source="x.csv"))
    with pytest.raises(SynthesisError, match="KD: found 0"):
        g_ro(PidGains(1.0, 1.0, 0.0), 6, 10)


def test_pid_optimization_meets_its_constraints():
    # a tight noise gain (|C(j300)| <= 20) excludes the K_D the 4 kHz ideal-worm bench needs, so
    # the constraints are checked on the 1 kHz bench with worm friction, where such a PID runs
    from rsea_design.bench import default_rig

    rig = default_rig("crsea_1khz")
    t = np.arange(1000) * 1e-3
    tau = 3.0 * np.sin(2 * np.pi * t)
    d = optimize_pid(tau, t, P, rig=rig, min_damping=0.8, hf_gain_limit=20.0,
                     hf_frequency_rad_s=300.0, max_natural_frequency_rad_s=150.0)
    g = d.pid
    # constraints hold at the solution (IPOPT tolerance 1e-6)
    assert d.damping >= 0.8 - 1e-6
    c = abs(g.KP + g.KI / 300j + g.KD * 300j)
    assert c <= 20.0 * (1 + 1e-6) and d.hf_gain == pytest.approx(c)
    assert d.motor_torque_rms_Nm <= P.motor_continuous_torque_Nm * (1 + 1e-6)
    assert g.KP >= -1e-9
    # the poles of the designed loop have the reported natural frequency and damping
    poles = pid_poles(g)
    assert np.abs(poles) == pytest.approx([d.natural_frequency_rad_s] * 2, rel=1e-6)
    # the motor torque RMS from the CasADi (Parseval) expression equals the FFT one
    tm = motor_torque_response(tau, t, g, P, 0.0, 0.8)
    assert d.motor_torque_rms_Nm == pytest.approx(float(np.sqrt(np.mean(tm**2))), rel=1e-9)
    # a tighter high-frequency gain bound gives a slower (or equal) loop
    d2 = optimize_pid(tau, t, P, rig=rig, min_damping=0.8, hf_gain_limit=5.0,
                      hf_frequency_rad_s=300.0, max_natural_frequency_rad_s=150.0)
    assert d2.bandwidth_rad_s <= d.bandwidth_rad_s + 1e-6
    assert type(d).from_json(d.to_json()) == d


def test_pid_optimization_infeasible_torque():
    t = np.arange(1000) * 1e-3
    # 30 N m amplitude: the feedforward alone needs 30/(N_S A)/sqrt 2 > 0.181 N m RMS
    with pytest.raises(SynthesisError, match="RMS motor torque <= 0.181 N m"):
        optimize_pid(30.0 * np.sin(2 * np.pi * t), t, P)
    with pytest.raises(ConfigError, match="min_damping"):
        optimize_pid(np.sin(t), t, P, min_damping=-1)


def test_pid_optimization_is_stable_on_the_sampled_loop_with_a_gain_margin():
    # The continuous model has G_RO = 1 for any gains, so alone it would pick a PID whose
    # sampled loop is unstable. The verified design keeps the linearized sampled loop of the
    # bench firmware (analysis.discrete_check at the rig's mu: the shipped 4 kHz ideal worm)
    # stable with the gains as designed and scaled by 1/1.25 and 1.25. On the ideal worm the
    # derivative term is the loop's only damping: the design holds K_D at the sampled loop's
    # floor (the paper's K_D = 0.251 s is stable there; K_D 0.1 s is not, |z| 1.011).
    from rsea_design.analysis import discrete_check
    from rsea_design.bench import default_rig

    t = np.arange(1000) * 1e-3
    d = optimize_pid(np.sin(2 * np.pi * t), t, P)
    rig = default_rig("crsea")
    assert d.discrete_max_pole_abs < 1.0 and d.discrete_check_mu == rig.worm_mu_true
    for f in (1.0, 0.8, 1.25):
        g = PidGains(KP=f * d.pid.KP, KI=f * d.pid.KI, KD=f * d.pid.KD)
        mu = rig.worm_mu_true
        c = discrete_check(P, rig, g, mu_range=(mu, mu), n_mu=1, nominal_mu=mu)
        assert c.nominal_max_pole_abs < 1.0, f
    assert d.pid.KD >= 0.15
    # without the sampled-loop check (the continuous optimum) the loop is unstable there
    from rsea_design.synthesis.pid import optimize_pid_continuous

    d0 = optimize_pid_continuous(np.sin(2 * np.pi * t), t, P)
    mu = rig.worm_mu_true
    c0 = discrete_check(P, rig, d0.pid, mu_range=(mu, mu), n_mu=1, nominal_mu=mu)
    assert c0.nominal_max_pole_abs > 1.0
    assert d.natural_frequency_cap_rad_s < d0.natural_frequency_rad_s
