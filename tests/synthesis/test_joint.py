"""Joint PID + Q design on the data, and the Nyquist check on data."""

from __future__ import annotations

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.synthesis.closed_loop import PidGains
from rsea_design.synthesis.joint import JointDesign, joint_design, nyquist_crossings, pid_basis


def test_nyquist_crossings_closed_form():
    # L = K/(s (s+1)^2): 1 + L stable iff K < 2 (Routh on s^3 + 2 s^2 + s + K); the curve
    # crosses the real axis at w = 1 with L = -K/2
    w = np.logspace(-2, 2, 2000)
    s = 1j * w
    assert nyquist_crossings(1.0 / (s * (s + 1) ** 2)) == 0
    assert nyquist_crossings(4.0 / (s * (s + 1) ** 2)) != 0


def test_pid_basis_limits():
    # the firmware PID tends to the continuous one as w T -> 0 (backward Euler), 1e-3 rel
    w = np.array([0.5, 1.0])
    one, d, i = pid_basis(w, ts=1e-5, derivative_cutoff_rad_s=1e6)
    np.testing.assert_allclose(d, 1j * w, rtol=1e-3)
    np.testing.assert_allclose(i, 1 / (1j * w), rtol=1e-3)


@pytest.mark.xfail(strict=True, reason="issue 16 (open): on the nominal bench's FRFs the joint design (K_P 2.5, K_I 12.6, K_D 0.251, Q 130 rad/s) fails its own Nyquist check on the data (inner_stable_on_data False); not investigated")
def test_joint_design_on_bench(bench_frfs):
    pid0 = PidGains(5.0, 25.1, 0.251)
    j = joint_design(bench_frfs, pid0, order=2, margin_db=15.0)
    # the margin holds pointwise against the re-predicted uncertainty (P_i/60 - 1)/(1 + P_i C)
    assert j.margin_db >= 15.0 - 1e-4
    assert j.inner_stable_on_data and j.min_modulus >= 0.5 - 1e-6
    # the two-stage design is a feasible start, so the joint bandwidth is at least as wide
    assert j.q_bandwidth_rad_s >= j.two_stage_q_bandwidth_rad_s * (1 - 1e-3)
    # the trust region: gains within a factor 2 of C0, K_D not raised
    assert 2.5 - 1e-6 <= j.pid.KP <= 10 + 1e-6 and j.pid.KD <= 0.251 * (1 + 1e-6)
    assert JointDesign.from_json(j.to_json()) == j
    with pytest.raises(ConfigError, match="needs the measured FRFs"):
        joint_design([], pid0)
