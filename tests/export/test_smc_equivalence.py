"""The exported SMC step is the controller the SMC stage simulates and tunes.

The SMC stage's compiled closed loop (``rsea_design.smc.simulate``) runs on a 3 s walk-like
input with angle noise, encoder quantization, one sample of delay and a plant unlike the model
(inertia +15 %, Coulomb friction +10 %); the exported design's Python reference step (the same
CasADi Function, whose generated C test_c_vs_python compares) is fed the loop's measured angles
and contact flags and must give the loop's motor torque to rounding: the SmcDesign -> export
mapping (adapter) and the LoopSetup -> law mapping (simulate) give the law the same numbers.
"""

from __future__ import annotations

import numpy as np
import pytest

from rsea_design.bench import sim
from rsea_design.controller import Trajectory, run_reference
from rsea_design.export import load_design
from rsea_design.export.examples import paper_smc_results
from rsea_design.smc import simulate


@pytest.mark.parametrize("sign_width", [0.0, 0.3])
def test_step_equals_the_smc_stage_loop(sign_width):
    results = paper_smc_results()
    res = results["stages"]["smc"]["result"]
    T0 = res["sample_time_s"]       # the SMC stage's filter poles exp(-2 pi f T) (simulate.py)
    res.update(speed_filter_a=float(np.exp(-2 * np.pi * 50.0 * T0)),
               knee_accel_filter_a=float(np.exp(-2 * np.pi * 10.0 * T0)),
               sign_width_rad_s=sign_width)
    d = load_design(results)
    T, n = d.sample_time_s, 3000
    t = np.arange(n) * T
    knee = 0.5 * (1 - np.cos(2 * np.pi * t / 1.1))                 # 1.1 s strides, 0..1 rad
    stance = ((t % 1.1) < 0.66).astype(float)                       # 60 % stance
    tau_d = 2.0 * np.sin(2 * np.pi * t / 1.1) ** 2
    dtau = np.gradient(tau_d, T)
    ddtau = np.gradient(dtau, T)
    rng = np.random.default_rng(0)
    n_m, n_h = rng.standard_normal((2, n)) * 2e-4                  # the bench's angle noise
    inputs = np.vstack([knee, np.r_[knee[1:], knee[-1]], tau_d, dtau, ddtau, stance, n_m, n_h])
    model = (d.friction_a1_Nm, d.friction_a2_Nm, d.friction_a3_Nm_s_per_rad,
             d.smc_model_inertia_kg_m2, d.spring_k_Nm_per_rad)
    plant = (model[0], 1.1 * model[1], model[2], 1.15 * model[3], model[4])
    setup = simulate.LoopSetup(model=model, plant=plant, lam_per_s=d.smc_lambda_per_s,
                               gain_rad_s2=d.smc_k_rad_per_s2,
                               inertia_hat_kg_m2=d.smc_inertia_hat_kg_m2, sample_time_s=T,
                               encoder_counts_per_rev=4096.0, torque_limit_Nm=d.torque_limit_Nm,
                               delay_samples=1, speed_filter_hz=50.0, knee_accel_filter_hz=10.0,
                               sign_width_rad_s=sign_width, shape=d.phi_shape)
    x0 = simulate.initial_state(knee[0], tau_d[0], model[4], setup.delay_samples)
    layer = (d.phi_swing_rad_s, d.phi_stance_rad_s, d.phi_transition_s)
    y = simulate.TrialRunner(setup, inputs, x0, threads=1, jit=False).run([layer])[0]
    u_stage, th_m, phi_stage = y[1], y[2], y[4]
    q = 2 * np.pi / 4096.0
    meas_m = q * np.floor((th_m + n_m) / q + 0.5)
    meas_h = q * np.floor((knee + n_h) / q + 0.5)
    zeros = np.zeros(n)
    tr = Trajectory("walk", t, meas_m, meas_h, meas_m - meas_h, tau_d, dtau, ddtau, zeros,
                    stance.astype(int))
    u = run_reference(d, tr)
    assert np.ptp(u_stage) > 1.0 and np.ptp(phi_stage) > 0          # a real trajectory
    assert np.max(np.abs(u - u_stage)) <= 1e-12 * np.ptp(u_stage)


def test_torque_loop_step_equals_the_bench_firmware():
    """The exported torque loop is the bench's firmware law (rsea_design.bench.sim): fed the
    bench's measured motor angle and spring deflection, the reference step gives the bench's
    motor torque command, to rounding (K_P = 2, poles -10, -10 rad/s; paper Q at 1 ms, run as
    the design's second-order sections by both)."""
    from rsea_design.params import load_params

    from .conftest import synthesis_results

    results = synthesis_results(kp=2.0)
    d = load_design(results)
    syn = results["stages"]["synthesis"]["result"]
    p = load_params("kong2012_crsea")
    n = 3000
    t = np.arange(n) * d.sample_time_s
    tau_d = np.sin(2 * np.pi * t)                                   # [TMECH12] test signal
    from rsea_design.bench import default_rig

    # the design is at 1 ms with the 1 kHz firmware's filters (examples.paper_controller)
    log = sim.simulate_torque_loop(p, default_rig("crsea_1khz"), tau_d=tau_d,
                                   pid=(d.pid_kp, d.pid_ki_per_s, d.pid_kd_s),
                                   q=(syn["discrete"]["q_num"], syn["discrete"]["q_den"]))
    defl = log["tau_o"] / (d.n_spur * d.spring_k_Nm_per_rad)      # tau_O = N_S k x
    zeros = np.zeros(n)
    tr = Trajectory("bench", t, log["theta_m"], log["theta_h"], defl, tau_d, zeros, zeros, zeros,
                    -np.ones(n, dtype=int))
    u = run_reference(d, tr)
    assert np.ptp(log["tau_m"]) > 0.1
    err = np.abs(u - log["tau_m"])
    # the bench runs the exported law's Function (controller/torque_law.py) from the firmware's
    # initial state (e[-1] = e[0], no derivative kick): the same numbers from the first sample
    # (measured 2.2e-16 N m: the test rebuilds the deflection as tau_O / (N_S k), one rounding)
    assert np.max(err) <= 1e-12 * np.ptp(log["tau_m"]), (int(np.argmax(err)), float(np.max(err)))
