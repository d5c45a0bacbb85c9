"""An independent oracle of the SMC stage's closed loop: plant and law as a plain Python loop.

Written from the law's statement (``rsea_design.controller.smc_law``, module docstring) and
the plant's (``rsea_design.models.rsea.stick_slip_step``, ``backlash_step``), without calling
either: per sample, noise + encoder quantization, the firmware's sliding-mode step (first-sample
start, stance from the contact flag, ramp state of the layer, filtered differences, rational
tanh, clamp), the delay line, then ``substeps`` plant steps with the current-loop lag. The
compiled trial (``rsea_design.smc.simulate``) must give the same numbers; the benchmark
(``benchmarks/bench_smc.py``) times it as the plain-Python baseline.

Inputs and state are laid out as ``rsea_design.smc.simulate.INPUT_NAMES`` /
``STATE_NAMES`` (plant, then controller, then the delay line).
"""

from __future__ import annotations

import math

import numpy as np

#: tanh clamp of the firmware's rational tanh (159/32: exact in float and double)
TANH_CLAMP = 4.96875


def _sign(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def _tanh_rational(x: float) -> float:
    if x > TANH_CLAMP:
        return 1.0
    if x < -TANH_CLAMP:
        return -1.0
    x2 = x * x
    return (x * (135135.0 + x2 * (17325.0 + x2 * (378.0 + x2)))
            / (135135.0 + x2 * (62370.0 + x2 * (3150.0 + x2 * 28.0))))


def _clamp(x: float, lo: float, hi: float) -> float:
    return hi if x > hi else (lo if x < lo else x)


def loop_trial(setup, inputs: np.ndarray, x0: np.ndarray, layer, law: str = "sat") -> np.ndarray:
    """The closed loop of a ``LoopSetup``; returns outputs (5, N): tau_o, u, theta_m, S, Phi."""
    if law not in ("sat", "sgn"):
        raise ValueError(f"oracle: law {law!r}; expected 'sat' or 'sgn'")
    T, n = setup.sample_time_s, int(setup.substeps)
    h = T / n
    q = 2 * np.pi / setup.encoder_counts_per_rev
    q_m = 2 * np.pi / (setup.motor_encoder_counts_per_rev or setup.encoder_counts_per_rev)
    a_w = math.exp(-2 * np.pi * setup.speed_filter_hz * T)
    a_acc = math.exp(-2 * np.pi * setup.knee_accel_filter_hz * T)
    alpha = 1.0 - math.exp(-h / setup.current_lag_s) if setup.current_lag_s > 0 else 1.0
    a1, a2, a3, inertia, k_hat = setup.model
    pa1, pa2, pa3, p_inertia, pk = setup.plant
    lam, gain, i_hat, lim = (setup.lam_per_s, setup.gain_rad_s2, setup.inertia_hat_kg_m2,
                             setup.torque_limit_Nm)
    inv_width = 1.0 / setup.sign_width_rad_s if setup.sign_width_rad_s > 0 else 0.0
    smooth = setup.shape == "smoothstep"
    phi_sw, phi_st, tr = (float(v) for v in layer)
    ramp_step = T / tr if tr > 0 else 1.0
    th_m, om_m, tau_act, th_o, om_o = map(float, x0[:5])
    started, th_m1, thh1, om, omh, alh, dtd, stance_prev, ramp = map(float, x0[5:14])
    nd = int(setup.delay_samples)
    buf = [float(v) for v in x0[14:]]
    bl = setup.backlash_rad > 0
    gap, j_o, k_c, c_c = (0.5 * setup.backlash_rad, setup.output_inertia_kg_m2,
                          setup.gear_stiffness_Nm_per_rad, setup.gear_damping_Nm_s_per_rad)
    W = np.asarray(inputs, dtype=float).T.tolist()
    out = np.empty((5, len(W)))
    for i, (th_h0, th_h1, tau_d, dtau_d, ddtau_d, contact, n_m, n_h) in enumerate(W):
        # sensors
        th = q_m * math.floor((th_m + n_m) / q_m + 0.5)
        thh = q * math.floor((th_h0 + n_h) / q + 0.5)
        # the firmware's step
        stance = 1.0 if contact > 0 else 0.0
        if started < 0.5:
            th_m1, thh1, stance_prev, ramp = th, thh, stance, 1.0
        if stance != stance_prev:
            ramp = 0.0
        r = ramp
        s_tr = (r * r * (3.0 - r) - r * r * r) if smooth else r      # 3 r^2 - 2 r^3
        w_st = stance * s_tr + (1.0 - stance) * (1.0 - s_tr)
        phi = phi_sw + (phi_st - phi_sw) * w_st
        ramp = min(ramp + ramp_step, 1.0)
        om_n = a_w * om + (1.0 - a_w) * (th - th_m1) * (1.0 / T)
        omh_n = a_w * omh + (1.0 - a_w) * (thh - thh1) * (1.0 / T)
        alh = a_acc * alh + (1.0 - a_acc) * (omh_n - omh) * (1.0 / T)
        dtd = a_w * dtd + (1.0 - a_w) * dtau_d
        om, omh = om_n, omh_n
        thmd = tau_d * (1.0 / k_hat) + thh
        dthmd = dtd * (1.0 / k_hat) + omh
        ddthmd = ddtau_d * (1.0 / k_hat) + alh
        e = th - thmd
        de = om - dthmd
        s = de + lam * e
        sg = _tanh_rational(om * inv_width) if inv_width > 0 else _sign(om)
        tau_res = a1 + a2 * sg + a3 * om
        fh = (k_hat * (thh - th) - tau_res) * (1.0 / inertia) - ddthmd + lam * de
        sw = _sign(s) if law == "sgn" else _clamp(s / phi, -1.0, 1.0)
        u = _clamp(i_hat * (-fh - gain * sw), -lim, lim)
        started, th_m1, thh1, stance_prev = 1.0, th, thh, stance
        # delay line, then the plant under a zero-order hold
        if nd == 0:
            u_apply = u
        else:
            u_apply = buf[0]
            buf = buf[1:] + [u]
        out[:, i] = (pk * ((th_o if bl else th_m) - th_h0), u, th_m, s, phi)
        for j in range(n):
            tau_act = tau_act + alpha * (u_apply - tau_act)
            th_h = th_h0 + (th_h1 - th_h0) * (j + 1) / n
            if bl:
                d = th_m - th_o
                tau_c = (k_c * (d - gap * _sign(d)) + c_c * (om_m - om_o)) if abs(d) > gap else 0.0
                net = tau_act - tau_c - pa1
            else:
                net = tau_act + pk * (th_h - th_m) - pa1
            at_rest = om_m == 0
            if at_rest and abs(net) <= setup.static_friction_ratio * pa2:
                om_next = 0.0
            else:
                direction = _sign(net) if at_rest else _sign(om_m)
                w_free = (om_m + h * (net - pa2 * direction) / p_inertia) / (1 + h * pa3 / p_inertia)
                om_next = 0.0 if w_free * direction < 0 else w_free
            th_m = th_m + h * om_next
            om_m = om_next
            if bl:
                om_o = om_o + h * (tau_c - pk * (th_o - th_h)) / j_o
                th_o = th_o + h * om_o
    return out
