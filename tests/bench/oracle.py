"""An independent oracle of the bench's cRSEA torque loop: plant and law as a plain Python loop.

Written from the statements of the law (``rsea_design.controller.torque_law``, module
docstring), of the bench's sensors and plant (``rsea_design.bench.sim`` and ``rig``, module
docstrings) and of the cRSEA model ([TMECH12] eq. 2 as ``rsea_design.models.crsea`` states
it, with the worm amplification A(phi, mu) and true stick-slip of the motor friction),
without calling any of them. Per sample: angle noise then encoder quantization of both
encoders, the spring deflection with the torque-reading noise, the firmware's PID + Q step
(first-sample start without derivative kick, conditional integration, the acceleration
biquad of the double difference, Q as a cascade of DF2T sections on (tau_O - tau_D) + q),
the delay line, then ``plant_substeps`` plant steps, each with the current-loop lag and the
saturated, held command. The compiled simulation
(:func:`rsea_design.bench.sim.simulate_torque_loop`) must give the same numbers.
"""

from __future__ import annotations

import math

import numpy as np


def _sign(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def _quantize(x: float, counts_per_rev: float) -> float:
    step = 2 * math.pi / counts_per_rev
    return step * math.floor(x / step + 0.5)


def _biquad(c, s, x: float) -> float:
    b0, b1, b2, a1, a2 = c
    y = b0 * x + s[0]
    s[0] = b1 * x - a1 * y + s[1]
    s[1] = b2 * x - a2 * y
    return y


def torque_loop(params, rig, tau_d, theta_s, pid, q_sos=(), mu=None, ie_scale=1.0,
                noise=None) -> dict[str, np.ndarray]:
    """The closed loop; returns ``tau_o`` (measured), ``tau_m`` (command), ``theta_m``
    (measured) and ``r`` per sample.

    ``pid`` = (KP, KI, KD) (backward-Euler integrator, first-order derivative filter at the
    rig's cut-off); ``q_sos`` the Q(z) sections ``(b0, b1, b2, a1, a2)`` (empty: no Q loop);
    ``mu`` the plant's worm friction (default the rig's); ``noise`` the dict of
    ``rig.noise`` (``angle``, ``angle_out``, ``torque``), default none.
    """
    n = len(tau_d)
    T = rig.sample_time_s
    h = T / rig.plant_substeps
    nw, ns, k = params.n_worm, params.n_spur, params.spring_k_Nm_per_rad
    ie = params.extended_inertia_kg_m2
    kp, ki, kd = pid
    lim = rig.torque_limit_Nm
    # the controller's discrete filters (written from their definitions)
    a_d = math.exp(-rig.derivative_filter_cutoff_rad_s * T)
    wa, za = rig.accel_filter_cutoff_rad_s, rig.accel_filter_damping
    K = 2.0 / T
    a0 = K * K + 2 * za * wa * K + wa * wa
    accel = (wa * wa / a0, 2 * wa * wa / a0, wa * wa / a0, (2 * wa * wa - 2 * K * K) / a0,
             (K * K - 2 * za * wa * K + wa * wa) / a0)
    # the plant: A(phi, mu), effective inertia I_ww/(N_W A) + I_M, motor friction
    m = rig.worm_mu_true if mu is None else mu
    phi, rr = params.worm_angle_rad, params.worm_radius_ratio
    amp = rr * (math.sin(phi) + m * math.cos(phi)) / (math.cos(phi) + m * math.sin(phi))
    inertia = params.worm_wheel_inertia_kg_m2 / (nw * amp) + params.motor_inertia_kg_m2
    fa1, fa2, fa3 = (rig.motor_friction_a1_Nm, rig.motor_friction_a2_Nm,
                     rig.motor_friction_a3_Nm_s_per_rad)
    alpha = 1.0 - math.exp(-h / rig.current_lag_s) if rig.current_lag_s > 0 else 1.0
    zeros = np.zeros(n)
    nz = noise or {"angle": zeros, "angle_out": zeros, "torque": zeros}
    # state: plant at rest, spring relaxed; controller as after rsea_controller_init
    th_m, om_m, cur = theta_s[0] * nw, 0.0, 0.0
    buf = [0.0] * int(rig.delay_samples)
    started = False
    integ = deriv = e_prev = th1 = th2 = 0.0
    acc_s = [0.0, 0.0]
    q_s = [[0.0, 0.0] for _ in q_sos]
    q_out = 0.0
    out = {c: np.empty(n) for c in ("tau_o", "tau_m", "theta_m", "r")}
    for i in range(n):
        ths = float(theta_s[i])
        # sensors
        thm = _quantize(th_m + nz["angle"][i], rig.encoder_counts_per_rev)
        thsm = _quantize(ths + nz["angle_out"][i], rig.output_encoder_counts_per_rev)
        defl = (thm / nw - thsm) + nz["torque"][i] / (ns * k)
        # the firmware's step
        tau_o = ns * k * defl
        r = tau_d[i] - q_out
        e = r - tau_o
        if not started:
            started, e_prev, th1, th2 = True, e, thm, thm
        integ_new = integ + ki * T * e
        deriv = a_d * deriv + kd * (1 - a_d) / T * (e - e_prev)
        acc = _biquad(accel, acc_s, ((thm - th1) - (th1 - th2)) / (T * T))
        u_lin = r / (ns * nw) + kp * e + deriv + ie_scale * ie * acc
        u_new = u_lin + integ_new
        if not ((u_new > lim and e > 0) or (u_new < -lim and e < 0)):
            integ = integ_new
        u = min(max(u_lin + integ, -lim), lim)
        x = (tau_o - tau_d[i]) + q_out
        for c, s in zip(q_sos, q_s):
            x = _biquad(c, s, x)
        q_out = x if q_sos else 0.0
        e_prev, th2, th1 = e, th1, thm
        for c, v in zip(("tau_o", "tau_m", "theta_m", "r"), (tau_o, u, thm, r)):
            out[c][i] = v
        # delay line, then the plant under a zero-order hold of the saturated command
        if buf:
            u_apply = buf[0]
            buf = buf[1:] + [u]
        else:
            u_apply = u
        u_apply = min(max(u_apply, -lim), lim)
        for _ in range(int(rig.plant_substeps)):
            cur = cur + alpha * (u_apply - cur)
            net = cur - k * (th_m / nw - ths) / amp - fa1
            if om_m == 0 and abs(net) <= fa2:
                om_next = 0.0
            else:
                direction = _sign(net) if om_m == 0 else _sign(om_m)
                w_free = (om_m + h * (net - fa2 * direction) / inertia) / (1 + h * fa3 / inertia)
                om_next = 0.0 if w_free * direction < 0 else w_free
            th_m = th_m + h * om_next
            om_m = om_next
    return out
