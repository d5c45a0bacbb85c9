"""The bench's compiled torque loop equals the independent plain-Python oracle (tests/bench/oracle.py).

The compiled simulation runs the exported law's Function (``controller/torque_law.py``) between
its sensor and plant blocks; the oracle is written from the statements alone. Both run with
angle noise and encoder quantization, a torque-reading noise, a plant unlike the controller's
model (worm friction mu > 0: effective inertia and spring term through A(phi, mu) != N_W, an
I_E error in the inertia cancellation), stick-slip motor friction, a moving knee and, in the
second case, one sample of delay and a two-section Q(z).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rsea_design.bench import default_rig, simulate_torque_loop
from rsea_design.bench.rig import noise
from rsea_design.params import load_params
from rsea_design.controller.sos import to_sos
from rsea_design.synthesis.discretize import c2d

from .oracle import torque_loop


def _paper_q_squared(ts):
    # Q(s) = 2500/(s^2 + 70.5 s + 2500) [TMECH12], squared (4th order: two sections), matched
    num, den = c2d([2500.0 ** 2], np.polymul([1, 70.5, 2500], [1, 70.5, 2500]).tolist(), ts)
    return num, den


@pytest.mark.parametrize("case", ["pid", "pid+q"])
def test_compiled_torque_loop_equals_the_independent_oracle(case):
    p = load_params("kong2012_crsea")
    rig = default_rig("crsea")                      # 4 kHz, 16-bit encoders with count flicker
    rig = dataclasses.replace(rig, torque_sensor_noise_std_Nm=0.003, motor_friction_a2_Nm=0.01)
    q, mu, ie_scale = None, 0.08, 0.9
    if case == "pid+q":
        rig = dataclasses.replace(rig, delay_samples=1)
        q = _paper_q_squared(rig.sample_time_s)
    n, T = 4000, rig.sample_time_s                  # 1 s
    t = np.arange(n) * T
    tau_d = 0.8 * np.sin(2 * np.pi * 1.5 * t) + 0.3 * (t > 0.5)
    theta_s = p.n_spur * 0.1 * np.sin(2 * np.pi * 0.9 * t)   # knee +-0.1 rad
    pid = (p.pid_kp, p.pid_ki, p.pid_kd)            # [TMECH12] K_P = 5, poles at -10 rad/s
    seed = 7
    log = simulate_torque_loop(p, rig, tau_d, theta_s=theta_s, pid=pid, q=q, mu=mu,
                               ie_scale=ie_scale, seed=seed)
    sos = () if q is None else tuple(to_sos(*q))
    assert len(sos) == (0 if q is None else 2)
    ref = torque_loop(p, rig, tau_d, theta_s, pid, sos, mu=mu, ie_scale=ie_scale,
                      noise=noise(rig, n, seed))
    assert np.ptp(log["tau_m"]) > 1.0 and np.std(np.diff(log["theta_m"])) > 0   # a real run
    # it tracks: RMS error well below the RMS desired torque
    assert np.sqrt(np.mean((log["tau_o"] - tau_d) ** 2)) < 0.5 * np.sqrt(np.mean(tau_d ** 2))
    # same numbers to rounding: 1e-9 N m, 1e-9 rad (a rounding difference that moved an
    # encoder count would show as 2 pi / 65536 = 9.6e-5 rad, times N_S k / N_W = 7.2 in tau_O)
    for col in ("tau_o", "tau_m", "theta_m", "r"):
        np.testing.assert_allclose(log[col], ref[col], rtol=0, atol=1e-9, err_msg=col)
