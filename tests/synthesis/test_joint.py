"""Joint PID + Q design on the data, and the count of unstable poles it adds on the data."""

from __future__ import annotations

import numpy as np
import pytest

from rsea_design.errors import ConfigError
from rsea_design.synthesis.closed_loop import PidGains
from rsea_design.synthesis.joint import (JointDesign, joint_design, pid_basis,
                                         pole_count_change)


def _bench_model(pid, w):
    """The nominal bench's linear firmware loop tau_D -> tau_O (analysis.discrete, python-control
    state space): its frequency response at w [rad/s] and its closed-loop poles outside |z| = 1."""
    from rsea_design.analysis.discrete import discrete_loop
    from rsea_design.bench.rig import default_rig
    from rsea_design.params import load_params

    rig = default_rig("crsea")
    sys = discrete_loop(load_params("kong2012_crsea"), rig, pid)
    z = np.exp(1j * w * rig.sample_time_s)
    A, B, C, D = (np.asarray(m) for m in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(A.shape[0])
    g = np.array([(C @ np.linalg.solve(zi * eye - A, B) + D)[0, 0] for zi in z])
    return g, int(np.sum(np.abs(np.linalg.eigvals(A)) > 1))


def test_pole_count_change_closed_form():
    # P = 1/(s (s+1)^2), C0 = 1 (stable: K < 2); C = K gives s^3 + 2 s^2 + s + K, with 0 roots in
    # the right half-plane for K < 2 and 2 for K > 2 (Routh)
    w = np.logspace(-2, 2, 2000)
    p = 1.0 / ((1j * w) * (1j * w + 1) ** 2)
    assert pole_count_change((1 + 1.5 * p) / (1 + p)) == 0
    assert pole_count_change((1 + 4.0 * p) / (1 + p)) == 2


def test_pole_count_change_against_bench_model_poles():
    # The failure mode of issue 16: on the nominal 4 kHz bench the inertia cancellation makes the
    # equivalent plant P = G/(1/60 + C0 - G C0) unstable (a pole pair at |z| = 1.0084), so the
    # absolute count of L = P C0 is -1 over 0..pi/T (two counter-clockwise encirclements) for
    # the paper's PID, whose closed loop is stable. The count relative to the measured loop C0
    # gives the number of unstable closed-loop poles of the python-control model for each PID.
    from rsea_design.bench.rig import default_rig

    rig = default_rig("crsea")
    ts, wd = rig.sample_time_s, rig.derivative_filter_cutoff_rad_s
    w = np.logspace(-1, np.log10(np.pi / ts), 1500)
    pid0 = PidGains(5.0, 25.1, 0.251)
    g0, n0 = _bench_model(pid0, w)
    one, d, i = pid_basis(w, ts, wd)
    c0 = pid0.KP * one + pid0.KD * d + pid0.KI * i
    assert n0 == 0
    counts = []
    for pid in (PidGains(2.5, 12.55, 0.251), PidGains(10.0, 50.2, 0.251), PidGains(5.0, 25.1, 0.2),
                PidGains(5.0, 25.1, 0.753), PidGains(50.0, 25.1, 0.251), PidGains(5.0, 25.1, 0.12)):
        c = pid.KP * one + pid.KD * d + pid.KI * i
        counts.append((pole_count_change(1 + g0 * (c - c0) / (1 / 60 + c0)), _bench_model(pid, w[:1])[1]))
    assert [a for a, _ in counts] == [b for _, b in counts] == [0, 0, 0, 2, 2, 2]


def test_pid_basis_limits():
    # the firmware PID tends to the continuous one as w T -> 0 (backward Euler), 1e-3 rel
    w = np.array([0.5, 1.0])
    one, d, i = pid_basis(w, ts=1e-5, derivative_cutoff_rad_s=1e6)
    np.testing.assert_allclose(d, 1j * w, rtol=1e-3)
    np.testing.assert_allclose(i, 1 / (1j * w), rtol=1e-3)



def test_joint_design_on_bench(bench_frfs):
    pid0 = PidGains(5.0, 25.1, 0.251)
    j = joint_design(bench_frfs, pid0, order=2, margin_db=15.0)
    # the margin holds pointwise against the re-predicted uncertainty (P_i/60 - 1)/(1 + P_i C)
    assert j.margin_db >= 15.0 - 1e-4
    assert j.inner_stable_on_data and j.min_modulus >= 0.5 - 1e-6
    assert j.pole_count_change == (0,) * len(bench_frfs)
    # the data stop at 400 rad/s; above them the paper's PID loop of the bench's linear model
    # peaks near 2140 rad/s at |G| = 26: the design's change of gains is small enough there
    # (tail limit 40), and the model's closed loop with the design's PID is stable
    w = np.logspace(np.log10(400.0), np.log10(np.pi / 2.5e-4), 400)
    g0, _ = _bench_model(pid0, w)
    assert j.tail_gain_limit_high > np.max(np.abs(g0)) > 20
    assert _bench_model(j.pid, w[:1])[1] == 0
    # the two-stage design is a feasible start, so the joint bandwidth is at least as wide
    assert j.q_bandwidth_rad_s >= j.two_stage_q_bandwidth_rad_s * (1 - 1e-3)
    # the trust region: gains within a factor 2 of C0, K_D not raised
    assert 2.5 - 1e-6 <= j.pid.KP <= 10 + 1e-6 and j.pid.KD <= 0.251 * (1 + 1e-6)
    assert JointDesign.from_json(j.to_json()) == j
    with pytest.raises(ConfigError, match="needs the measured FRFs"):
        joint_design([], pid0)
