"""SOS factoring, matched c2d of the paper's Q, and the discrete closed-loop check."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.signal

from rsea_design.controller import Trajectory, controller_init, controller_step
from rsea_design.controller.smc_law import TANH_CLAMP, law_function, tanh_rational
from rsea_design.export import check_sos, discrete_closed_loop, load_design, tf_to_sos
from rsea_design.export.examples import matched_second_order

from .conftest import synthesis_results


def _impulse_sos(sos, n=200):
    x = np.zeros(n)
    x[0] = 1.0
    for b0, b1, b2, a1, a2 in sos:
        x = scipy.signal.lfilter([b0, b1, b2], [1.0, a1, a2], x)
    return x


@pytest.mark.parametrize("zeros,poles", [
    ([-1.0], [0.96 + 0.03j, 0.96 - 0.03j]),                          # matched 2nd order Q
    ([-1.0, -1.0, -1.0], [0.9, 0.8 + 0.1j, 0.8 - 0.1j, 0.5]),          # matched 4th order
    ([], [0.5, 0.2, -0.3]),                                           # all-pole, odd order
    ([0.3 + 0.4j, 0.3 - 0.4j], [0.7, 0.6, 0.2 + 0.1j, 0.2 - 0.1j]),   # complex zeros
])
def test_sos_keep_the_delay(zeros, poles):
    num = 0.01 * np.real(np.poly(zeros)) if zeros else np.array([0.01])
    den = np.real(np.poly(poles))
    sos = tf_to_sos(num, den)
    # the reference: lfilter on the z^-1 form with the n - m leading zeros of the delay
    b = np.concatenate([np.zeros(len(den) - len(num)), num])
    ref = scipy.signal.lfilter(b, den, np.r_[1.0, np.zeros(199)])
    assert np.max(np.abs(_impulse_sos(sos) - ref)) < 1e-12 * max(1.0, np.max(np.abs(ref)))
    assert check_sos(sos, num, den) < 1e-9


def test_matched_paper_q_agrees_with_the_synthesis_c2d():
    from rsea_design.synthesis.discretize import c2d_matched

    num, den = matched_second_order(2500.0, 70.5, 1e-3)
    n2, d2 = c2d_matched([2500.0], [1.0, 70.5, 2500.0], 1e-3)
    assert np.allclose(num, n2, rtol=1e-12) and np.allclose(den, d2, rtol=1e-12)
    # unit DC gain ([TMECH12]: Q(0) = 1)
    assert sum(num) / sum(den) == pytest.approx(1.0, abs=1e-12)


def _linear_closed_loop_growth(design, n, amp=1e-12):
    """Run the Python step on the ZOH-sampled linear cRSEA (knee fixed, A = N_W) and return
    the per-sample growth rate of |tau_O| between the last two thirds of the run (no clamp
    is reached: tiny pulse, limit lifted)."""
    d = dataclasses.replace(design, torque_limit_Nm=1e9)      # no clamp: the linear loop
    k_eff = d.spring_k_Nm_per_rad / (d.n_worm * d.n_worm)
    ac = np.array([[0.0, 1.0], [-k_eff / d.extended_inertia_kg_m2, 0.0]])
    bc = np.array([[0.0], [1.0 / d.extended_inertia_kg_m2]])
    sysd = scipy.signal.cont2discrete((ac, bc, np.array([[1.0, 0.0]]), np.zeros((1, 1))),
                                      d.sample_time_s, method="zoh")
    A, B = sysd[0], sysd[1]
    x = np.zeros(2)
    st = controller_init(d)
    out = np.empty(n)
    for k in range(n):
        th = x[0]
        defl = th / d.n_worm
        u = controller_step(d, st, th, 0.0, defl, amp if k < 5 else 0.0)
        out[k] = d.n_spur * d.spring_k_Nm_per_rad * defl
        x = A @ x + B[:, 0] * u
    w = n // 3
    a = np.max(np.abs(out[n - 2 * w:n - w])) + 1e-300
    b = np.max(np.abs(out[n - w:])) + 1e-300
    return (b / a) ** (1 / w)


@pytest.mark.parametrize("kp", [None, 2.0])
def test_closed_loop_poles_match_a_simulation_of_the_step(kp):
    # independent of python-control: the largest pole modulus of the interconnection equals
    # the growth (or decay) rate of the Python step closing the loop on the sampled plant
    d = load_design(synthesis_results(kp=kp))
    sys = discrete_closed_loop(d)
    pmax = float(np.max(np.abs(np.linalg.eigvals(sys.A))))
    # unstable: 150 samples (growth 1.136^150 stays far below any overflow); stable: 3000
    rate = _linear_closed_loop_growth(d, n=150 if kp is None else 3000)
    assert rate == pytest.approx(pmax, abs=3e-3)
    assert (pmax > 1) == (kp is None)        # the paper's K_P = 5 unstable, K_P = 2 stable


def test_tanh_approximation():
    # the stated bound against numpy's tanh (clamp at |x| = 159/32, exact in float)
    x = np.linspace(-10, 10, 4001)
    err = np.max(np.abs([tanh_rational(v) - np.tanh(v) for v in x]))
    assert err < 1e-4
    assert float(np.float32(TANH_CLAMP)) == TANH_CLAMP
    # and the law's Coulomb sign is that function: a2 tanh_r(w / width) in tau_res, read off
    # u = I_hat (-f_hat - K sat(S/Phi)) with everything else zero (K = 0, a1 = a3 = 0, k tiny)
    f = law_function()
    width, a2, inertia = 0.3, 0.9572, 0.02
    p = [1e-3, 1.0, 1.0, 0.1, 1.0, 0.0, 0.0, 0.0, a2, 0.0, inertia, 1e-12, 1.0, 0.0, 0.0,
         1.0 / width, 0.0, 1e9, 1.0 / 1e-3, 1e-3 / 0.1, 1.0 / 1e-12, 1.0 / inertia,
         1.0, 1.0 / 1e-3, 1.0 / 1e-3, 0.0]     # 1 - a, (1 - a)/T, (1 - a_acc)/T, Phi_ST - Phi_SW
    for w in (0.05, 0.7, 1.6, 3.0):
        x = [1.0, -w * 1e-3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]      # om = (th - th_m1)/T = w
        _, u, _, _ = f(x, [0.0] * 6 + [0], p)
        assert float(u) == pytest.approx(a2 / inertia * tanh_rational(w / width), rel=1e-12)


def test_trajectory_rounding_to_float():
    n = 4
    v = np.full(n, 0.1)
    tr = Trajectory("x", np.arange(n) * 1e-3, v, v, v, v, v, v, v, np.zeros(n, dtype=int))
    r = tr.rounded("float")
    assert r.motor_angle_rad[0] == float(np.float32(0.1)) != 0.1
    assert tr.rounded("double") is tr
