"""An independent friction-test simulator, for the calibration tests of the friction estimators.

Written apart from the bench (``rsea_design.bench``: semi-implicit Euler stick-slip at 10
substeps per sample, rounding encoder, white angle noise) and from the estimator's own
smoothed RK4 model, and sharing no code with either:

- **integrator**: the exact (closed-form) solution of ``I dw/dt = i(t) - a1 - a2 sgn(w) - a3 w``
  between events. Within a sample the shaft torque ``i(t)`` is the held, delayed command through
  an exact first-order current loop, ``i(t) = c + (i0 - c) exp(-t / lag)``, so that ``w(t)`` and
  ``theta(t)`` are sums of exponentials. Zero crossings of the speed are located by root finding
  (``scipy.optimize.brentq``) and start a stick phase when ``|i - a1| <= a2``; the breakaway
  time is solved in closed form. There is no integration step at all: the step is the event.
- **truth**: values unlike the papers' (1.509, 0.9572, 0.1414, 0.02) and the bench tests' sets.
- **noise**: an unlogged torque disturbance added to the command (a random walk of small,
  correlated current-loop error plus white ripple, both held per sample), white angle noise
  and a truncating (``floor``) encoder counter with another resolution than the bench's.
- **excitation**: a random-phase multisine on a slow square wave, seeded per log.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from rsea_design.io import Log


@dataclasses.dataclass(frozen=True)
class Truth:
    a1: float
    a2: float
    a3: float
    I: float

    @property
    def vector(self) -> np.ndarray:
        return np.array([self.a1, self.a2, self.a3, self.I])


#: truth sets unlike the papers' and unlike tests/identify/conftest.py TRUTHS
TRUTHS = {
    "C": Truth(a1=0.35, a2=0.45, a3=0.06, I=0.008),
    "D": Truth(a1=-0.25, a2=0.9, a3=0.25, I=0.045),
}


def _moving(theta0, w0, i0, c, s, p: Truth, lag, t_len):
    """Closed-form motion with sgn(w) = s held over [0, t_len]: functions w(t), theta(t)."""
    k = p.a3 / p.I
    f = (c - p.a1 - p.a2 * s) / p.I
    g = (i0 - c) / p.I
    if lag > 0:
        lam = 1.0 / lag
        b = g / (k - lam)
    else:
        lam, b = 0.0, 0.0
    a = f / k
    cc = w0 - a - b

    def w(t):
        return a + b * math.exp(-lam * t) + cc * math.exp(-k * t)

    def th(t):
        tb = (1 - math.exp(-lam * t)) / lam if lam > 0 else 0.0
        return theta0 + a * t + b * tb + cc * (1 - math.exp(-k * t)) / k

    return w, th


def _shaft(i0, c, lag, t):
    return c if lag <= 0 else c + (i0 - c) * math.exp(-t / lag)


def simulate(p: Truth, tau_cmd: np.ndarray, h: float, lag_s: float, delay_samples: int,
             disturbance: np.ndarray | None = None) -> np.ndarray:
    """Exact angle at every sample instant of a friction test (theta[0] = 0, at rest).

    ``tau_cmd[k]`` is held over [t_k, t_k+1) and reaches the shaft ``delay_samples`` samples late
    through the lag; ``disturbance[k]`` (unlogged) is added to the delayed command.
    """
    n = tau_cmd.size
    dist = np.zeros(n) if disturbance is None else disturbance
    c_all = np.concatenate([np.full(delay_samples, tau_cmd[0]), tau_cmd[: n - delay_samples]]) + dist
    theta, w, i = 0.0, 0.0, float(c_all[0])
    out = np.empty(n)
    grid = np.linspace(0.0, 1.0, 9)[1:]
    for kk in range(n):
        out[kk] = theta
        c = float(c_all[kk])
        t_left = h
        i0 = i
        guard = 0
        while t_left > 1e-15:
            guard += 1
            if guard > 64:
                raise RuntimeError(f"independent_sim: more than 64 events in sample {kk}")
            if w == 0.0:
                net = i0 - p.a1
                if abs(net) <= p.a2:
                    # stuck: breakaway when |i(t) - a1| reaches a2 (i(t) is monotone toward c)
                    target = None
                    if abs(c - p.a1) > p.a2:
                        lvl = p.a1 + p.a2 * math.copysign(1.0, c - p.a1)
                        if lag_s > 0:
                            ratio = (lvl - c) / (i0 - c)
                            target = -lag_s * math.log(ratio) if 0 < ratio <= 1 else 0.0
                        else:
                            target = 0.0
                    if target is None or target >= t_left:
                        i0 = _shaft(i0, c, lag_s, t_left)
                        t_left = 0.0
                        break
                    i0 = _shaft(i0, c, lag_s, target)
                    t_left -= target
                    net = i0 - p.a1
                s = math.copysign(1.0, net)
            else:
                s = math.copysign(1.0, w)
            wf, thf = _moving(theta, w, i0, c, s, p, lag_s, t_left)
            # first crossing of zero speed (sign change against s) within the interval left
            t_cross = None
            prev = 0.0
            for fr in grid:
                tt = fr * t_left
                if s * wf(tt) <= 0.0:
                    lo = prev
                    t_cross = lo if s * wf(lo) <= 0.0 else brentq(lambda x: wf(x), lo, tt, xtol=1e-14)
                    break
                prev = tt
            if t_cross is None:
                theta, w = thf(t_left), wf(t_left)
                i0 = _shaft(i0, c, lag_s, t_left)
                t_left = 0.0
            else:
                t_cross = max(t_cross, 1e-13)
                theta = thf(t_cross)
                w = 0.0
                i0 = _shaft(i0, c, lag_s, t_cross)
                t_left -= t_cross
        i = i0
    return out


def friction_log(truth: Truth, seed: int, duration_s: float = 10.0, h: float = 1e-3,
                 lag_s: float = 6e-4, delay_samples: int = 2, counts_per_rev: int = 10000,
                 angle_noise_rad: float = 1.5e-4, torque_noise_frac: float = 0.01,
                 drift_frac: float = 0.0) -> Log:
    """A friction-test log (t, tau_m, theta_m) of this simulator, with its truth in the metadata.

    ``torque_noise_frac`` scales the unlogged torque disturbance by a2: white ripple of that
    standard deviation (held per sample); ``drift_frac`` adds a slow correlated error (AR(1),
    time constant 50 ms) of ``drift_frac * a2``.
    """
    rng = np.random.default_rng(seed)
    n = int(round(duration_s / h))
    t = np.arange(n) * h
    amp = 0.9 * (abs(truth.a1) + truth.a2)
    freqs = (0.23, 0.61, 1.07, 1.73, 2.9)
    u = truth.a1 + sum(amp * np.sin(2 * np.pi * f * t + rng.uniform(0, 2 * np.pi)) for f in freqs) / 2.2
    u += 0.6 * truth.a2 * np.sign(np.sin(2 * np.pi * 0.11 * t + rng.uniform(0, 2 * np.pi)))
    sd = torque_noise_frac * truth.a2
    phi = math.exp(-h / 0.05)
    slow = np.zeros(n)
    e = rng.standard_normal(n) * drift_frac * truth.a2 * math.sqrt(1 - phi**2)
    for k in range(1, n):
        slow[k] = phi * slow[k - 1] + e[k]
    dist = slow + sd * rng.standard_normal(n)
    theta = simulate(truth, u, h, lag_s, delay_samples, dist)
    step = 2 * math.pi / counts_per_rev
    meas = step * np.floor((theta + angle_noise_rad * rng.standard_normal(n)) / step)
    meta = {"experiment": "friction", "simulator": "independent_sim (closed form, events)",
            "seed": str(seed), "rig_current_lag_s": repr(lag_s), "rig_delay_samples": str(delay_samples),
            "rig_sample_time_s": repr(h)}
    meta.update({"truth_a1_Nm": repr(truth.a1), "truth_a2_Nm": repr(truth.a2),
                 "truth_a3_Nm_s_per_rad": repr(truth.a3), "truth_IE_kg_m2": repr(truth.I)})
    return Log({"t": t, "tau_m": u, "theta_m": meas}, meta, f"independent_seed{seed}.csv")
