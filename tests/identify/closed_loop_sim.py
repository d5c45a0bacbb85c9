"""An independent closed-loop simulator of the cRSEA torque loop, for the drive-fit tests.

Written apart from the bench (``rsea_design.bench``: CasADi semi-implicit Euler at substeps)
and from the sampled-loop model the fit uses (python-control ``interconnect`` of
``controller.linear``), sharing no code with either:

- **plant**: the linear motor side with the knee fixed, ``J w' = i - a3 w - k/(N_W A) theta``,
  ``tau_O = N_S k / N_W theta``, and a first-order current loop ``lag i' = u_applied - i``,
  integrated *exactly* over each piece of a sample on which the applied command is constant
  (``scipy.linalg.expm`` of the augmented matrix): no integration error at all;
- **drive**: the command computed at sample k is applied from ``(k + delay) T`` (a
  fractional delay splits the sample into two held pieces);
- **controller**: the firmware's law written out here as difference equations (backward-Euler
  integral, first-order filtered derivative, acceleration biquad from ``scipy.signal.bilinear``,
  c_I I_E cancellation, feed-forward 1/(N_S N_W));
- **noise**: seeded white noise on the logged and fed-back output torque.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg
import scipy.signal

from rsea_design.bench.experiments import dwell_grid, sine_dwell_signal
from rsea_design.io import Log


def _pieces(a: np.ndarray, b: np.ndarray, t: float):
    n = a.shape[0]
    aug = np.zeros((n + 1, n + 1))
    aug[:n, :n], aug[:n, n:] = a, b
    e = scipy.linalg.expm(aug * t)
    return e[:n, :n], e[:n, n]


def simulate(params, j: float, amplification: float, pid, ts: float, delay_samples: float,
             lag_s: float, tau_d: np.ndarray, noise_Nm: float = 0.0, seed: int = 0,
             wd: float = 3000.0, wa: float = 785.0, za: float = 0.7, ci: float = 1.0,
             a3: float = 2e-5) -> np.ndarray:
    """The measured output torque per sample for the desired torque ``tau_d`` (one per sample)."""
    kp, ki, kd = pid
    ns, nw, k = params.n_spur, params.n_worm, params.spring_k_Nm_per_rad
    g = ns * k / nw
    kk = k / (nw * amplification)
    if lag_s > 0:
        a = np.array([[0, 1, 0], [-kk / j, -a3 / j, 1 / j], [0, 0, -1 / lag_s]])
        b = np.array([[0.0], [0.0], [1 / lag_s]])
    else:
        a = np.array([[0, 1], [-kk / j, -a3 / j]])
        b = np.array([[0.0], [1 / j]])
    m = int(math.floor(delay_samples))
    f = delay_samples - m
    ph_a, ga_a = _pieces(a, b, f * ts)            # the older command, for f T
    ph_b, ga_b = _pieces(a, b, (1 - f) * ts)      # the newer one, for the rest
    ad = math.exp(-wd * ts)
    bz, az = scipy.signal.bilinear([wa * wa], [1.0, 2 * za * wa, wa * wa], fs=1.0 / ts)
    rng = np.random.default_rng(seed)
    n = tau_d.size
    x = np.zeros(a.shape[0])
    u_hist = np.zeros(m + 2)            # u_hist[0] = u[k - m], u_hist[1] = u[k - m - 1]
    out = np.empty(n)
    e1 = integ = dterm = 0.0
    th1 = th2 = 0.0
    acc_in = np.zeros(3)
    acc_out = np.zeros(3)
    first = True
    cmds = [0.0] * (m + 2)
    for kk_ in range(n):
        tau_o = g * x[0] + noise_Nm * rng.standard_normal()
        th = tau_o / g
        if first:
            e1, th1, th2, first = tau_d[0] - tau_o, th, th, False
        e = tau_d[kk_] - tau_o
        integ += ki * ts * e
        dterm = ad * dterm + kd * (1 - ad) / ts * (e - e1)
        acc_in = np.array([(th - 2 * th1 + th2) / ts**2, acc_in[0], acc_in[1]])
        acc = (bz[0] * acc_in[0] + bz[1] * acc_in[1] + bz[2] * acc_in[2]
               - az[1] * acc_out[0] - az[2] * acc_out[1]) / az[0]
        acc_out = np.array([acc, acc_out[0], acc_out[1]])
        u = tau_d[kk_] / (ns * nw) + kp * e + integ + dterm + ci * params.extended_inertia_kg_m2 * acc
        e1, th2, th1 = e, th1, th
        cmds = [u] + cmds[:-1]          # cmds[i] = u[k - i]
        u_new, u_old = cmds[m], cmds[m + 1]
        x = ph_b @ (ph_a @ x + ga_a * u_old) + ga_b * u_new
        out[kk_] = tau_o
    return out


def frf_log(params, j, amplification, pid, ts, delay_samples, lag_s, amplitude_Nm=0.2,
            noise_Nm=2e-4, seed=0, **kw) -> Log:
    """A sine-dwell closed-loop log of :func:`simulate`, with the controller in its metadata."""
    w = dwell_grid()
    tau_d, st, en = sine_dwell_signal(w, amplitude_Nm, ts)
    tau_o = simulate(params, j, amplification, pid, ts, delay_samples, lag_s, tau_d, noise_Nm, seed,
                     **kw)
    t = np.arange(tau_d.size) * ts
    md = {"input": "tau_d", "output": "tau_o", "amplitude_Nm": repr(amplitude_Nm),
          "dwell_w_rad_s": " ".join(repr(float(v)) for v in w),
          "dwell_start_s": " ".join(repr(float(v)) for v in st),
          "dwell_end_s": " ".join(repr(float(v)) for v in en),
          "pid_kp": repr(pid[0]), "pid_ki": repr(pid[1]), "pid_kd": repr(pid[2]),
          "pid_inertia_compensation": repr(kw.get("ci", 1.0)),
          "pid_extended_inertia_kg_m2": repr(params.extended_inertia_kg_m2),
          "rig_sample_time_s": repr(ts), "rig_derivative_filter_cutoff_rad_s": repr(kw.get("wd", 3000.0)),
          "rig_accel_filter_cutoff_rad_s": repr(kw.get("wa", 785.0)),
          "rig_accel_filter_damping": repr(kw.get("za", 0.7))}
    return Log({"t": t, "tau_d": tau_d, "tau_o": tau_o}, md, f"independent:d{delay_samples}")
