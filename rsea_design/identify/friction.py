"""Friction and inertia from a friction-test log (output free), [JMD11] eq. (2).

Model (motor side, spring disconnected)::

    I ddtheta = tau - tau_res,     tau_res = a1 + a2 sgn(dtheta) + a3 dtheta

``tau`` is the shaft torque: the logged command ``tau_m`` delayed by
``delay_s`` seconds and passed through a first-order current loop of
time constant ``lag_s`` (both known properties of the amplifier; both 0 by
default, or read from the log's ``rig_delay_samples`` x ``rig_sample_time_s``
and ``rig_current_lag_s`` metadata when present; a log of the simulated bench,
which declares ``rig_plant_substeps``, has its delay reduced by half a plant
substep, the lead of the bench's symplectic-Euler plant and substep current loop
over the exact model). The command is held between samples (zero-order hold).

Two estimators, both on CasADi / numpy:

- :func:`friction_regression`: speed and acceleration from the angle by a
  state-variable filter (kernel g, integration by parts), samples near zero speed
  (and within a kernel of it) excluded, linear least squares on
  g*tau = I g*ddtheta + a1 + a2 sgn(dtheta) + a3 g*dtheta, corrected for the
  angle noise in the filtered speed and acceleration columns (errors in
  variables), standard errors from a HAC (Newey-West) sandwich. Quick; the start
  of the next method.
- :func:`friction_simulation` (the estimate reported): simulation error (grey
  box). The log is cut into segments of motion; a Gauss-Newton solver (forward
  sensitivities of compiled CasADi functions, ``map`` over the segments) fits the
  parameters and each segment's initial state so that the simulated angle (RK4
  with substeps, sign smoothed as tanh(w/eps), eps shrunk in steps) matches
  the measured angle, with continuity between consecutive segments (multiple
  shooting). Standard errors from the Jacobian J of the residuals at the
  optimum restricted to the continuity constraints: the largest of
  sigma^2 (J^T J)^-1, the segment-cluster sandwich and a HAC (Newey-West)
  sandwich of the per-sample scores.

Both raise :class:`~rsea_design.errors.IdentificationError` naming the missing
excitation when the log cannot identify the model.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Mapping, Sequence

import casadi as ca
import numpy as np
import scipy.sparse as sp
from scipy import fft as sfft
from scipy.signal import lfilter, oaconvolve, savgol_coeffs, savgol_filter
from scipy.sparse.linalg import splu

from .. import jit, progress
from ..errors import IdentificationError, InputError
from ..io import Log
from ..models.friction import resistive_torque
from ..results import Result

#: parameter names, in the order of the parameter vector (a1, a2, a3, I)
PARAM_FIELDS = ("a1_Nm", "a2_Nm", "a3_Nm_s_per_rad", "IE_kg_m2")


@dataclasses.dataclass(frozen=True)
class FrictionFit(Result):
    """Friction law and inertia identified from a friction-test log.

    Attributes
    ----------
    a1_Nm, a2_Nm, a3_Nm_s_per_rad, IE_kg_m2 : float
        Bias, Coulomb, viscous term and the inertia (the extended inertia I_E
        when the log is of a geared drive on the motor side).
    stderr : dict
        Standard error of each of the four, same keys. For the simulation
        error, sqrt(statistical^2 + smoothing^2) of the two below.
    stderr_statistical : dict
        Simulation error: from the Jacobian J of the residuals at the optimum,
        the largest of sigma^2 (J^T J)^-1 (white residuals), the sandwich
        with the shooting segments as clusters and a HAC
        (Newey-West, Bartlett kernel, Andrews' AR(1) bandwidth, at least one
        segment) sandwich of the per-sample scores on the time grid (unlogged
        torque errors and model mismatch correlate the residuals along a
        chain of linked segments); both restricted to the continuity
        constraints.
    stderr_smoothing : dict
        Simulation error: change of the estimate over the last step of eps, an
        estimate of the error the smoothed sign still leaves.
    stderr_method : dict
        Simulation error: |simulation - regression|. The two estimators err
        differently when the model is not exact (filter and true sign against
        smoothed sign and integrator), so their disagreement measures the model
        error that no residual statistic shows.
    method : str
        ``"regression"`` or ``"simulation"``.
    rms_residual_Nm : float
        RMS of tau - I ddtheta - tau_res over the samples used (derivatives from
        the Savitzky-Golay filter, both methods), [N m].
    r2 : float
        Coefficient of determination of that torque fit.
    rms_angle_residual_rad : float
        Simulation error: RMS of simulated minus measured angle (NaN for the regression).
    fit_percent : float
        Simulation error: 100 (1 - |e| / |theta - segment mean|) (NaN for the regression).
    n_samples, n_samples_total : int
        Samples used by the fit, and in the log.
    speed_min_rad_s, speed_max_rad_s : float
        Lowest (most negative) and highest speed seen.
    n_positive, n_negative : int
        Samples in motion at positive / negative speed.
    speed_threshold_rad_s : float
        |speed| below which samples count as at rest (excluded from the regression).
    eps_rad_s : float
        Final smoothing width of the sign (simulation), 0 for the regression.
    lag_s, delay_s : float
        Current-loop lag and transport delay assumed between tau_m and the shaft [s].
    n_segments, iterations : int
        Shooting segments and Gauss-Newton iterations (simulation).
    solver_status : str
        Solver status of the last eps stage (simulation: ``"Solve_Succeeded"``,
        ``"Maximum_Iterations_Exceeded"``, ...), ``"lstsq"`` for the regression.
    start : FrictionFit or None
        The regression that started the simulation-error fit.
    fit_speed_rad_s, fit_torque_Nm : tuple of float
        Decimated data for the figure: speed and tau - I ddtheta (the resistive
        torque the data show), samples in motion.
    source : str
        The log's file.
    """

    kind = "friction_fit"
    a1_Nm: float
    a2_Nm: float
    a3_Nm_s_per_rad: float
    IE_kg_m2: float
    stderr: dict[str, float]
    method: str
    rms_residual_Nm: float
    r2: float
    rms_angle_residual_rad: float
    fit_percent: float
    n_samples: int
    n_samples_total: int
    speed_min_rad_s: float
    speed_max_rad_s: float
    n_positive: int
    n_negative: int
    speed_threshold_rad_s: float
    eps_rad_s: float
    lag_s: float
    delay_s: float
    n_segments: int = 0
    iterations: int = 0
    solver_status: str = ""
    start: FrictionFit | None = None
    stderr_statistical: dict[str, float] = dataclasses.field(default_factory=dict)
    stderr_smoothing: dict[str, float] = dataclasses.field(default_factory=dict)
    stderr_method: dict[str, float] = dataclasses.field(default_factory=dict)
    fit_speed_rad_s: tuple[float, ...] = ()
    fit_torque_Nm: tuple[float, ...] = ()
    source: str = ""

    @property
    def params(self) -> np.ndarray:
        """(a1, a2, a3, I) as an array."""
        return np.array([getattr(self, f) for f in PARAM_FIELDS])

    def resistive_torque(self, w):
        """The fitted tau_res(w) [N m] (true sign)."""
        return resistive_torque(np.asarray(w, dtype=float), self.a1_Nm, self.a2_Nm, self.a3_Nm_s_per_rad)

    def summary(self) -> dict[str, Any]:
        """The CLI's JSON: a1, a2, a3, IE, stderr (same keys), rms_residual, method, and diagnostics."""
        se = self.stderr
        return {"a1": self.a1_Nm, "a2": self.a2_Nm, "a3": self.a3_Nm_s_per_rad, "IE": self.IE_kg_m2,
                "stderr": {"a1": se["a1_Nm"], "a2": se["a2_Nm"], "a3": se["a3_Nm_s_per_rad"],
                           "IE": se["IE_kg_m2"]},
                "rms_residual": self.rms_residual_Nm, "method": self.method,
                "units": {"a1": "N m", "a2": "N m", "a3": "N m s/rad", "IE": "kg m^2",
                          "rms_residual": "N m"},
                "r2": self.r2, "rms_angle_residual_rad": self.rms_angle_residual_rad,
                "fit_percent": self.fit_percent, "n_samples": self.n_samples,
                "speed_range_rad_s": [self.speed_min_rad_s, self.speed_max_rad_s],
                "source": self.source}


# --------------------------------------------------------------------------- preprocessing

@dataclasses.dataclass
class _Prepared:
    t: np.ndarray
    h: float
    tau_cmd: np.ndarray
    tau_shaft: np.ndarray      # shaft torque at the sample instants
    theta: np.ndarray
    omega: np.ndarray
    alpha: np.ndarray
    window: int
    noise_rad: float
    threshold: float
    moving: np.ndarray         # regression mask
    omega_f: np.ndarray        # g * omega   (state-variable filter, kernel g)
    alpha_f: np.ndarray        # g * ddtheta
    tau_f: np.ndarray          # g * tau_shaft
    kernel_s: float            # half-width of g [s]
    lag_s: float
    delay: float
    source: str


def _meta_float(log: Log, key: str, default: float) -> float:
    if key not in log.metadata:
        return default
    try:
        return float(log.metadata[key])
    except ValueError:
        raise InputError(f"{log.source or 'log'}: metadata '{key}': found {log.metadata[key]!r}, "
                         "expected a number") from None


def shaft_torque(tau_cmd: np.ndarray, h: float, substeps: int, lag_s: float, delay_s: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Shaft torque from the logged command: ZOH, ``delay_s`` late, first-order lag ``lag_s``.

    Returns ``(mean, at_samples)``: the mean torque over each of the ``substeps``
    substeps of every sample (shape (N, substeps)), exact for the held command
    (the delay is resolved to a twentieth of a sample or finer), and the torque at
    the sample instants (N,). Before the log starts the command is taken as its
    first value, in steady state.

    >>> m, s = shaft_torque(np.array([0.0, 1.0, 1.0]), 1e-3, 2, 0.0, 1e-3)
    >>> m.tolist(), s.tolist()
    ([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]], [0.0, 0.0, 1.0])
    """
    tau_cmd = np.asarray(tau_cmd, dtype=float)
    n = tau_cmd.size
    m = int(substeps)
    r = max(1, math.ceil(20 / m))
    hf = h / (m * r)
    d = int(round(delay_s / hf))
    # the delay in whole substeps and the fine steps e < r left over: within substep g the
    # delayed command holds the value of substep g - ds - 1 for e fine steps (segment A), then
    # that of substep g - ds (segment B); before the log, the first command. Computed per
    # segment in closed form (the lag's exact response to a held input), without the fine grid.
    ds, e = divmod(d, r)
    g = np.arange(n * m) - ds
    u_b = tau_cmd[np.clip(g, 0, None) // m]
    u_a = tau_cmd[np.clip(g - 1, 0, None) // m]
    t_a, t_b = e * hf, (r - e) * hf
    if lag_s <= 0:
        mean = (t_a * u_a + t_b * u_b) / (t_a + t_b)
        start = (u_a if e > 0 else u_b)[::m]
        return mean.reshape(n, m), start.copy()
    a_a, a_b = math.exp(-t_a / lag_s), math.exp(-t_b / lag_s)
    # x at the start of each substep: x[g+1] = a_a a_b x[g] + a_b (1 - a_a) u_a + (1 - a_b) u_b
    beta = a_b * (1 - a_a) * u_a + (1 - a_b) * u_b
    x0 = tau_cmd[0]                      # in steady state at the first command
    nxt, _ = lfilter([1.0], [1.0, -a_a * a_b], beta, zi=[a_a * a_b * x0])
    x = np.concatenate([[x0], nxt[:-1]])
    # the segments' means: u + (x_start - u) lag/tau (1 - exp(-tau/lag)); x at the end of A
    x_mid = u_a + (x - u_a) * a_a
    f_a = lag_s * (1 - a_a) / t_a if t_a > 0 else 0.0
    f_b = lag_s * (1 - a_b) / t_b
    mean_a = u_a + (x - u_a) * f_a
    mean_b = u_b + (x_mid - u_b) * f_b
    mean = (t_a * mean_a + t_b * mean_b) / (t_a + t_b)
    return mean.reshape(n, m), x[::m].copy()


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) index pairs of the runs of True in mask."""
    m = np.concatenate([[False], mask.astype(bool), [False]])
    d = np.diff(m.astype(int))
    return list(zip(np.flatnonzero(d == 1), np.flatnonzero(d == -1)))


def _erode(mask: np.ndarray, r: int) -> np.ndarray:
    """Binary erosion by a window of 2 r + 1 samples, outside the array counted False (as
    ``scipy.ndimage.binary_erosion(..., border_value=0)``), in O(N) by a running count."""
    if r <= 0:
        return mask.copy()
    n = mask.size
    c = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(mask, out=c[1:])
    out = np.zeros(n, dtype=bool)
    if n >= 2 * r + 1:
        # sample k survives when all of k - r .. k + r are True (and inside the array)
        out[r:n - r] = (c[2 * r + 1:] - c[:n - 2 * r]) == 2 * r + 1
    return out


def _prepare(log: Log, window_s: float | None, polyorder: int, speed_threshold_rad_s: float | None,
             lag_s: float | None, delay_s: float | None) -> _Prepared:
    name = log.source or "log"
    log.require("t", "tau_m", "theta_m", purpose="friction identification")
    t = np.asarray(log["t"], dtype=float)
    tau = np.asarray(log["tau_m"], dtype=float)
    th = np.asarray(log["theta_m"], dtype=float)
    n = t.size
    if n < 100:
        raise IdentificationError(f"{name}: {n} samples; too few samples for friction identification "
                                  "(expected at least 100 samples, most of them in motion)")
    for col, v in (("t", t), ("tau_m", tau), ("theta_m", th)):
        if not np.all(np.isfinite(v)):
            raise InputError(f"{name}: column '{col}': non-finite values at line(s) "
                             f"{(np.flatnonzero(~np.isfinite(v))[:5] + 1).tolist()}; expected numbers")
    dt = np.diff(t)
    h = float(np.median(dt))
    if h <= 0 or np.max(np.abs(dt - h)) > 0.01 * h:
        raise InputError(f"{name}: column 't' is not uniformly sampled (steps {dt.min():g} to "
                         f"{dt.max():g} s); expected a constant step within 1 %")
    lag, delay = _lag_delay(log, h, lag_s, delay_s)
    tau_span = float(np.ptp(tau))
    if tau_span <= 1e-9 * max(1.0, float(np.max(np.abs(tau)))):
        raise IdentificationError(
            f"{name}: torque 'tau_m' is constant at {tau[0]:g} N m; missing excitation: the friction test "
            "needs a varying torque that turns the motor both ways and changes its speed")
    steps = np.abs(np.diff(th))
    steps = steps[steps > 1e-12 * max(1.0, float(np.max(np.abs(th))))]
    enc = float(steps.min()) if steps.size else 0.0
    if np.ptp(th) <= max(3 * enc, 1e-9):
        raise IdentificationError(
            f"{name}: the motor never moved ('theta_m' spans {np.ptp(th):.3g} rad); missing excitation: "
            "a torque that overcomes static friction in both directions")
    tmax = float(np.max(np.abs(tau)))
    sat_frac = float(np.mean(np.abs(tau) >= tmax * (1 - 1e-3)))
    if sat_frac > 0.5:
        raise IdentificationError(
            f"{name}: torque 'tau_m' saturated at +-{tmax:g} N m in {100 * sat_frac:.0f} % of the samples; "
            "missing excitation: a torque that varies inside its limits")

    if window_s is None:
        window_s = 0.025
    w = int(round(window_s / h)) | 1
    w = max(w, polyorder + 3 if (polyorder + 3) % 2 else polyorder + 4)
    if w >= n:
        raise IdentificationError(f"{name}: {n} samples; too few samples for a {w}-sample "
                                  "differentiating filter")
    omega = savgol_filter(th, w, polyorder, deriv=1, delta=h)
    alpha = savgol_filter(th, w, polyorder, deriv=2, delta=h)
    smooth = savgol_filter(th, w, polyorder)
    noise = max(float(np.std(th - smooth)), enc / math.sqrt(12.0) if enc else 0.0, 1e-12)
    w_noise = noise * float(np.linalg.norm(savgol_coeffs(w, polyorder, deriv=1, delta=h)))
    speed_scale = float(np.percentile(np.abs(omega), 99))
    if speed_threshold_rad_s is None:
        thr = max(0.05 * speed_scale, 5 * w_noise)
    else:
        thr = float(speed_threshold_rad_s)
    in_motion = np.abs(omega) > thr
    tau_mean, tau_shaft = shaft_torque(tau, h, 1, lag, delay)
    k_half, om_f, al_f, ta_f, moving = _svf_choice(th, tau_mean[:, 0], h, w, noise, in_motion)
    if k_half is None:
        k_half, om_f, al_f, ta_f = w // 2, omega, alpha, tau_shaft
    return _Prepared(t=t, h=h, tau_cmd=tau, tau_shaft=tau_shaft, theta=th, omega=omega, alpha=alpha,
                     window=w, noise_rad=noise, threshold=thr, moving=moving, omega_f=om_f,
                     alpha_f=al_f, tau_f=ta_f, kernel_s=k_half * h, lag_s=lag, delay=delay,
                     source=name)


def _lag_delay(log: Log, h: float, lag_s: float | None, delay_s: float | None) -> tuple[float, float]:
    """The current lag and transport delay [s]: as given, else as the log's rig metadata state."""
    lag = _meta_float(log, "rig_current_lag_s", 0.0) if lag_s is None else float(lag_s)
    if delay_s is None:
        ts = _meta_float(log, "rig_sample_time_s", h)
        delay = _meta_float(log, "rig_delay_samples", 0.0) * ts
        if "rig_plant_substeps" in log.metadata:
            # a log of the simulated bench (rsea_design.bench): its plant, integrated by
            # symplectic Euler under a current loop updated once per substep, responds half a
            # plant substep earlier than the exact model (on a 10-substep bench log the
            # regression's I error changes sign between delays of 1 and 0.9 ms, and vanishes
            # at 0.95 ms); the log declares its substeps, so the delay is taken that much shorter
            sub = _meta_float(log, "rig_plant_substeps", 1.0)
            if sub >= 1:
                delay = max(delay - 0.5 * ts / sub, 0.0)
    else:
        delay = float(delay_s)
    if lag < 0 or delay < 0:
        raise InputError(f"lag_s, delay_s: found {lag:g}, {delay:g}; expected >= 0")
    return lag, delay


def _svf_choice(th, tau_mean, h: float, w: int, noise: float, in_motion):
    """The shortest state-variable filter whose acceleration noise stays below 1e-3 of the filtered
    acceleration's variance (errors-in-variables bias below ~0.1 %): (half-width (None: none
    leaves 10 samples in motion), omega, alpha, torque, samples used)."""
    n = th.size
    best = (None, None, None, None, np.zeros(n, bool))
    for k_half in _kernel_sizes(h, n):
        om_f, al_f, ta_f = _svf(th, tau_mean, h, k_half)
        mov = in_motion.copy()
        mov[:k_half + w] = False
        mov[n - k_half - w:] = False
        mov = _erode(mov, k_half + w // 2)
        if mov.sum() < 10:
            break
        noise_var = (noise * h * np.linalg.norm(_kernel(k_half, h)[2])) ** 2
        sig_var = float(np.var(al_f[mov]))
        best = (k_half, om_f, al_f, ta_f, mov)
        if sig_var > 0 and noise_var < 1e-3 * sig_var:
            break
    return best


def _kernel_sizes(h: float, n: int):
    """Candidate half-widths (samples) of the state-variable filter: 10 ms to 0.32 s."""
    out = []
    for sec in (0.01, 0.015, 0.02, 0.03, 0.04, 0.06, 0.08, 0.12, 0.16, 0.24, 0.32):
        k = max(int(round(sec / h)), 4)
        if 2 * k + 1 < n // 4 and (not out or k > out[-1]):
            out.append(k)
    return out or [max(min(n // 10, 4), 2)]


def _kernel(k_half: int, h: float):
    """g, g', g'' of g(t) = c (1 - (t/T)^2)^4 on |t| < T = k_half h, at t = j h, j = -K..K,
    and g at the midpoints (j + 1/2) h (for the held torque); c makes the integral of g 1."""
    big_t = k_half * h
    c = 315.0 / (256.0 * big_t)

    def parts(tt):
        x = tt / big_t
        inside = np.abs(x) < 1
        s = np.where(inside, 1 - x**2, 0.0)
        g = c * s**4
        g1 = c * (-8 * tt / big_t**2) * s**3
        g2 = c * (-8 / big_t**2 * s**3 + 48 * tt**2 / big_t**4 * s**2)
        return g, g1, g2

    tj = np.arange(-k_half, k_half + 1) * h
    g, g1, g2 = parts(tj)
    gm, _, _ = parts(np.arange(-k_half - 1, k_half + 1) * h + h / 2)
    # make the sampled kernels satisfy the moments of the continuous ones exactly, so that
    # constants and ramps (large angle offsets) pass without error:
    # sum g h = 1, sum g' t h = -1, sum g'' h = 0, sum g'' t^2 h = 2
    g = g / (g.sum() * h)
    gm = gm / (gm.sum() * h)
    g1 = g1 * (-1.0 / (np.sum(g1 * tj) * h))
    m = np.array([[g2.sum() * h, g.sum() * h], [np.sum(g2 * tj**2) * h, np.sum(g * tj**2) * h]])
    ab = np.linalg.solve(m, [0.0, 2.0])
    g2 = ab[0] * g2 + ab[1] * g
    return g, g1, g2, gm


def _svf(theta: np.ndarray, tau_mean: np.ndarray, h: float, k_half: int):
    """(g*omega, g*ddtheta, g*tau) at every sample, by integration by parts:
    g*omega = g'*theta and g*ddtheta = g''*theta (g and g' vanish at the ends of its support).

    Sample j of theta is at t_j; the held torque's mean over [t_j, t_j+1] at t_j + h/2.
    """
    g, g1, g2, gm = _kernel(k_half, h)
    # (g' * theta)(t_k) = sum_j g'(t_k - t_j) theta_j h, a convolution sum_j a[k-j] b[j]
    # (overlap-add FFT: O(N log K) instead of the direct O(N K); equal to rounding)
    om = oaconvolve(theta, g1, mode="same") * h
    al = oaconvolve(theta, g2, mode="same") * h
    # torque: sum_j g(t_k - t_j - h/2) tau_j h; offsets t_k - t_j - h/2 = (k - j - 1/2) h
    # gm[i] is g at (i - K - 1) h + h/2 = (i - K - 1/2) h, i = 0..2K+1, so k - j = i - K
    full = oaconvolve(tau_mean, gm) * h                       # index m = j + i
    ta = full[k_half: k_half + theta.size]
    return om, al, ta


def _check_excitation(pre: _Prepared, min_samples: int) -> None:
    name = pre.source
    pos = int(np.sum(pre.moving & (pre.omega > 0)))
    neg = int(np.sum(pre.moving & (pre.omega < 0)))
    lo, hi = float(pre.omega.min()), float(pre.omega.max())
    min_dir = max(20, int(0.02 * (pos + neg)))
    if pos < min_dir or neg < min_dir:
        which = "positive" if pos >= neg else "negative"
        other = "negative" if which == "positive" else "positive"
        raise IdentificationError(
            f"{name}: the motor turned in the {which} direction only (speed {lo:.3g} to {hi:.3g} rad/s; "
            f"{min(pos, neg)} samples in motion at {other} speed, expected at least {min_dir}); "
            "missing excitation: motion in both directions, without which the Coulomb term a2 "
            "cannot be told from the bias a1")
    if pos + neg < min_samples:
        raise IdentificationError(
            f"{name}: only {pos + neg} samples in motion (|speed| > {pre.threshold:.3g} rad/s, away from "
            f"stops); too few samples in motion, expected at least {min_samples}: drive the motor "
            "longer or with more torque")


def _regressor(pre: _Prepared, mask: np.ndarray) -> np.ndarray:
    # sgn(omega) is constant over the kernel's support at the samples of the mask, so g*sgn = sgn
    return np.column_stack([np.ones(int(mask.sum())), np.sign(pre.omega[mask]), pre.omega_f[mask],
                            pre.alpha_f[mask]])


def hac_bandwidth(scores: np.ndarray, idx: np.ndarray, floor: int) -> int:
    """Andrews' (1991) AR(1) plug-in bandwidth (Bartlett kernel) of score series, in samples.

    ``scores`` (T, k) on the time grid, ``idx`` the samples that carry a score. Per column an
    AR(1) coefficient rho from consecutive used samples; alpha(1) = sum 4 rho^2 s^4 /
    ((1-rho)^6 (1+rho)^2) / sum s^4 / (1-rho)^4 and L = 1.1447 (alpha(1) T)^(1/3), clipped to
    [floor, T/4].
    """
    t_len = idx.size
    consec = idx[1:][np.diff(idx) == 1]
    num = den = 0.0
    for j in range(scores.shape[1]):
        x, y = scores[consec - 1, j], scores[consec, j]
        sxx = float(x @ x)
        if sxx <= 0:
            continue
        rho = min(max(float(x @ y) / sxx, -0.99), 0.999)
        s2 = float(np.mean((y - rho * x) ** 2))
        num += 4 * rho**2 * s2**2 / ((1 - rho) ** 6 * (1 + rho) ** 2)
        den += s2**2 / (1 - rho) ** 4
    if den <= 0:
        return int(floor)
    band = 1.1447 * ((num / den) * t_len) ** (1.0 / 3.0)
    return int(min(max(math.ceil(band), floor), max(t_len // 4, floor)))


def _hac_meat(scores: np.ndarray, idx: np.ndarray, floor: int) -> tuple[np.ndarray, int]:
    """Newey-West sum_l (1 - |l|/(L+1)) Gamma(l) of the score series (zeros where unused).

    In the frequency domain: with X = F_a conj(F_b) the cross-spectrum on an FFT of length
    M >= T + L (no wrap-around at lags up to L), sum_{|l| <= L} w_l cc_ab[l] equals
    (1/M) sum_f X(f) K(f) with K the Fejer kernel, the DFT of the Bartlett weights:
    K(f) = (1/(L+1)) (sin(pi f (L+1)/M) / sin(pi f/M))^2, K(0) = L + 1. One FFT of the scores
    and one weighted inner product per pair of columns.
    """
    band = hac_bandwidth(scores, idx, floor)
    t_len, k = scores.shape
    m = sfft.next_fast_len(t_len + band + 1, real=True)
    f = sfft.rfft(scores, m, axis=0)
    fr = np.arange(f.shape[0], dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        ker = (np.sin(np.pi * fr * (band + 1) / m) / np.sin(np.pi * fr / m)) ** 2 / (band + 1)
    ker[0] = band + 1.0
    # the half spectrum stands for both halves: weight 2 except at f = 0 (and f = M/2)
    ker[1:] *= 2.0
    if m % 2 == 0:
        ker[-1] /= 2.0
    fw = f * ker[:, None]
    meat = np.real(fw.T @ np.conj(f)) / m
    meat = 0.5 * (meat + meat.T)
    n = idx.size
    return meat * n / max(n - k, 1), band


_TERM_HINT = {
    0: "bias a1 (it needs motion both ways at several speeds)",
    1: "Coulomb term a2 (it needs motion in both directions)",
    2: "viscous term a3 (it needs several speed levels in each direction)",
    3: "inertia I (it needs changes of speed: the speed was nearly constant)",
}


def _lstsq(pre: _Prepared, mask: np.ndarray):
    a = _regressor(pre, mask)
    y = pre.tau_f[mask]
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    an = a / scale
    u, s, vt = np.linalg.svd(an, full_matrices=False)
    if s[-1] <= 1e-7 * s[0]:
        worst = int(np.argmax(np.abs(vt[-1])))
        raise IdentificationError(f"{pre.source}: the log cannot identify the {_TERM_HINT[worst]}; "
                                  "missing excitation")
    cov_n = (vt.T / s**2) @ vt
    vif = np.diag(cov_n)
    if np.max(vif) > 1e5:
        worst = int(np.argmax(vif))
        raise IdentificationError(f"{pre.source}: the log hardly identifies the {_TERM_HINT[worst]} "
                                  f"(variance inflation {vif[worst]:.3g}); missing excitation")
    # errors in variables: the angle noise (white, std noise_rad) reaches the filtered speed and
    # acceleration columns with variances (sigma h |g'|)^2 and (sigma h |g''|)^2 (uncorrelated:
    # g' is odd, g'' even) and biases I and a3 toward zero by about their share of the columns'
    # variance; corrected by subtracting N times that noise covariance from A^T A
    k_half = int(round(pre.kernel_s / pre.h))
    _, g1, g2, _ = _kernel(k_half, pre.h)
    nv = np.zeros(4)
    nv[2] = (pre.noise_rad * pre.h * float(np.linalg.norm(g1))) ** 2
    nv[3] = (pre.noise_rad * pre.h * float(np.linalg.norm(g2))) ** 2
    sig_n = len(y) * nv / scale**2
    gram = an.T @ an - np.diag(sig_n)
    if np.min(np.linalg.eigvalsh(gram)) > 0.5 * s[-1] ** 2:
        cov_n = np.linalg.inv(gram)
        coef_n = cov_n @ (an.T @ y)
    else:                       # noise as large as the signal: no correction (the vif check bites)
        sig_n = np.zeros(4)
        coef_n = vt.T @ ((u.T @ y) / s)
    coef = coef_n / scale
    r = y - a @ coef
    dof = max(len(y) - 4, 1)
    s2 = float(r @ r) / dof
    cov_white = s2 * cov_n
    # filtered residuals are correlated over at least a kernel width, and an unlogged torque
    # error (current-loop ripple, drift) or a model error correlates them further: a HAC
    # (Newey-West, Bartlett kernel) covariance of the scores on the time grid (gaps count as
    # time), bandwidth by Andrews' AR(1) plug-in rule, at least one kernel width; the larger of
    # it and the white-residual covariance is reported
    idx = np.flatnonzero(mask)
    scores = np.zeros((pre.t.size, 4))
    scores[idx] = an * r[:, None] + (sig_n / len(y)) * coef_n      # the corrected estimating equation
    blk = max(2 * int(round(pre.kernel_s / pre.h)) + 1, 1)
    meat, _ = _hac_meat(scores, idx, blk)
    cov_robust = cov_n @ meat @ cov_n
    var = np.maximum(np.diag(cov_white), np.diag(cov_robust))
    cov = np.diag(var) / np.outer(scale, scale)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(r @ r) / ss_tot if ss_tot > 0 else float("nan")
    se = np.sqrt(np.diag(cov))
    if not coef[3] > 3 * se[3]:
        raise IdentificationError(
            f"{pre.source}: the log hardly identifies the {_TERM_HINT[3]}; the regression gives "
            f"I = {coef[3]:.3g} +- {se[3]:.2g} kg m^2; missing excitation")
    # (a1, a2, a3, I)
    return coef, se, float(np.sqrt(np.mean(r**2))), r2


def _torque_residual(pre: _Prepared, params: np.ndarray, mask: np.ndarray):
    a = _regressor(pre, mask)
    y = pre.tau_f[mask]
    r = y - a @ params
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(r @ r) / ss_tot if ss_tot > 0 else float("nan")
    return float(np.sqrt(np.mean(r**2))), r2


def _fit_data(pre: _Prepared, inertia: float, max_points: int = 2000):
    idx = np.flatnonzero(pre.moving)
    if idx.size > max_points:
        idx = idx[np.linspace(0, idx.size - 1, max_points).astype(int)]
    return (tuple(float(v) for v in pre.omega_f[idx]),
            tuple(float(v) for v in pre.tau_f[idx] - inertia * pre.alpha_f[idx]))


def _min_samples(min_samples_in_motion: int | None, pre: _Prepared) -> int:
    return int(min_samples_in_motion) if min_samples_in_motion is not None else max(200, 4 * pre.window)


def friction_regression(log: Log, window_s: float | None = None, polyorder: int = 3,
                        speed_threshold_rad_s: float | None = None, lag_s: float | None = None,
                        delay_s: float | None = None,
                        min_samples_in_motion: int | None = None) -> FrictionFit:
    """Friction law and inertia by linear regression on filtered derivatives.

    Parameters
    ----------
    log : Log
        Friction test with columns ``t`` [s], ``tau_m`` [N m], ``theta_m`` [rad].
    window_s : float, optional
        Savitzky-Golay window [s] (default 25 ms, at least ``polyorder + 3`` samples).
    polyorder : int
        Savitzky-Golay polynomial order.
    speed_threshold_rad_s : float, optional
        Samples with |speed| below this are excluded (and half a window around them);
        default the larger of 5 % of the 99th-percentile speed and 5 times the speed noise.
    lag_s, delay_s : float, optional
        Current-loop lag and transport delay of the command [s] (default: the log's
        ``rig_current_lag_s`` and ``rig_delay_samples`` x ``rig_sample_time_s``
        metadata, else 0).
    min_samples_in_motion : int, optional
        Fewest samples in motion accepted (default max(200, 4 windows)).

    Returns
    -------
    FrictionFit
        ``method == "regression"``.

    Raises
    ------
    IdentificationError
        The log misses an excitation (one direction only, never moved, torque
        constant or saturated, too few samples in motion, no speed change).
    """
    pre = _prepare(log, window_s, polyorder, speed_threshold_rad_s, lag_s, delay_s)
    _check_excitation(pre, _min_samples(min_samples_in_motion, pre))
    coef, se, rms, r2 = _lstsq(pre, pre.moving)
    return _make_fit(pre, coef, se, "regression", rms, r2)


def _make_fit(pre: _Prepared, coef, se, method, rms, r2, **extra) -> FrictionFit:
    speed, torque = _fit_data(pre, float(coef[3]))
    return FrictionFit(
        a1_Nm=float(coef[0]), a2_Nm=float(coef[1]), a3_Nm_s_per_rad=float(coef[2]),
        IE_kg_m2=float(coef[3]), stderr={f: float(s) for f, s in zip(PARAM_FIELDS, se)},
        method=method, rms_residual_Nm=rms, r2=r2,
        rms_angle_residual_rad=extra.pop("rms_angle", float("nan")),
        fit_percent=extra.pop("fit_percent", float("nan")),
        n_samples=int(extra.pop("n_samples", int(pre.moving.sum()))),
        n_samples_total=int(pre.t.size),
        speed_min_rad_s=float(pre.omega.min()), speed_max_rad_s=float(pre.omega.max()),
        n_positive=int(np.sum(pre.moving & (pre.omega > 0))),
        n_negative=int(np.sum(pre.moving & (pre.omega < 0))),
        speed_threshold_rad_s=float(pre.threshold), eps_rad_s=float(extra.pop("eps", 0.0)),
        lag_s=float(pre.lag_s), delay_s=float(pre.delay),
        solver_status=str(extra.pop("status", "lstsq")),
        fit_speed_rad_s=speed, fit_torque_Nm=torque, source=pre.source, **extra)


# --------------------------------------------------------------------------- simulation error

def sample_step_function(h: float, substeps: int) -> ca.Function:
    """One sample of the smoothed model, RK4 with ``substeps`` substeps.

    ``F(x[2], u[substeps], p[4], eps) -> x_next[2]``: x = (theta, omega), u the
    mean shaft torque over each substep, p = (a1, a2, a3, I), the sign smoothed
    as tanh(omega/eps).
    """
    x = ca.SX.sym("x", 2)
    u = ca.SX.sym("u", substeps)
    p = ca.SX.sym("p", 4)
    eps = ca.SX.sym("eps")
    hs = h / substeps

    def f(xx, uu):
        tau_res = p[0] + p[1] * ca.tanh(xx[1] / eps) + p[2] * xx[1]
        return ca.vertcat(xx[1], (uu - tau_res) / p[3])

    xk = x
    for j in range(substeps):
        k1 = f(xk, u[j])
        k2 = f(xk + hs / 2 * k1, u[j])
        k3 = f(xk + hs / 2 * k2, u[j])
        k4 = f(xk + hs * k3, u[j])
        xk = xk + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("friction_sample", [x, u, p, eps], [xk], ["x", "u", "p", "eps"], ["x_next"])


def simulate_smooth(params: Sequence[float], tau_m: np.ndarray, h: float, x0: Sequence[float],
                    eps: float, substeps: int = 2, lag_s: float = 0.0, delay_s: float = 0.0
                    ) -> np.ndarray:
    """Simulate the estimator's own smoothed model: angle at every sample (theta[0] = x0[0]).

    This is the model :func:`friction_simulation` fits (same integrator, same
    input handling), used for parity tests.

    >>> th = simulate_smooth([0.0, 0.0, 0.0, 2.0], np.ones(3), 1.0, [0.0, 0.0], 0.1, 1)
    >>> [round(v, 12) for v in th.tolist()]   # I = 2 under 1 N m: theta = t^2 / 4
    [0.0, 0.25, 1.0]
    """
    tau_m = np.asarray(tau_m, dtype=float)
    u, _ = shaft_torque(tau_m, h, substeps, lag_s, delay_s)
    step = sample_step_function(h, substeps).mapaccum(tau_m.size - 1)
    xs = np.array(step(ca.DM(x0), u[:-1].T, ca.DM(params), eps))
    return np.concatenate([[x0[0]], xs[0]])


_S0 = np.hstack([np.eye(2), np.zeros((2, 4))]).flatten(order="F")
_ROW0 = np.array([2 + 2 * c for c in range(6)])      # rows of z that hold dtheta/d(x0, p)


@functools.lru_cache(maxsize=16)
def _sample_functions(h: float, substeps: int) -> tuple[ca.Function, ca.Function]:
    """(plain, with sensitivities) one sample of the smoothed model, compiled when a C compiler is
    available (CasADi JIT, about 1 s once per process; else CasADi's virtual machine).

    ``plain(x[2], u[substeps], p[4], eps) -> x_next``; ``sens(z[14], u, p, eps) -> z_next`` where
    z = (x, vec(S)) and S = dx/d(x0, p) (2 x 6, column-major) is propagated by the chain rule
    (forward sensitivities: 6 directions, no second derivatives).
    """
    step = sample_step_function(h, substeps)
    x = ca.SX.sym("x", 2)
    sm = ca.SX.sym("S", 2, 6)
    u = ca.SX.sym("u", substeps)
    p = ca.SX.sym("p", 4)
    eps = ca.SX.sym("eps")
    xn = step(x, u, p, eps)
    sn = ca.mtimes(ca.jacobian(xn, x), sm) + ca.horzcat(ca.SX.zeros(2, 2), ca.jacobian(xn, p))
    z = ca.vertcat(x, ca.vec(sm))
    out = []
    for name, ins, res in (("friction_step", [x, u, p, eps], [xn]),
                           ("friction_sens_step", [z, u, p, eps], [ca.vertcat(xn, ca.vec(sn))])):
        try:
            f = jit.function(name + "_jit", ins, res, flags=["-O2"])  # Ctrl-C: KeyboardInterrupt
            f(*[np.zeros(i.shape) + 0.5 for i in ins])              # compiles (or raises) here
        except Exception:  # noqa: BLE001 - no compiler: the virtual machine is as exact, slower
            f = ca.Function(name, ins, res)
        out.append(f)
    return out[0], out[1]


def _segment_functions(h: float, substeps: int, seg_len: int) -> tuple[ca.Function, ca.Function]:
    """(plain, with sensitivities) simulation of one shooting segment of ``seg_len`` steps:
    ``plain(x0[2], u[substeps, L], p, eps) -> (theta[1, L], x_end[2])``,
    ``sens(z0[14], u, p, eps) -> (rows[7, L], z_end[14])``: the angle and its 6 sensitivities
    after each step, and the state after the last step (:func:`_sample_functions`)."""
    plain, sens = _sample_functions(float(h), int(substeps))
    out = []
    for f, nz, rows in ((plain, 2, [0]), (sens, 14, [0] + list(_ROW0))):
        acc = f.mapaccum(seg_len)
        ins = [ca.MX.sym(f"in{i}", *f.size_in(i)) if i else ca.MX.sym("z0", nz) for i in range(4)]
        ins[1] = ca.MX.sym("u", substeps, seg_len)
        traj = acc(*ins)
        # only what the fit reads: the angle (and its sensitivities) after each step, and the
        # whole state after the last step (continuity); halves the data handed to numpy
        out.append(ca.Function(f.name() + "_segment", ins, [traj[rows, :], traj[:, -1]]))
    return out[0], out[1]


def _solve_kkt(hmat: np.ndarray, cmat: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Solve [[H, C^T], [C, 0]] x = rhs (sparse LU: H is block-arrow, C banded), lstsq if singular."""
    nc = cmat.shape[0]
    kkt = sp.bmat([[sp.csc_matrix(hmat), sp.csc_matrix(cmat.T)],
                   [sp.csc_matrix(cmat), None if nc == 0 else sp.csc_matrix((nc, nc))]], format="csc")
    if nc == 0:
        kkt = sp.csc_matrix(hmat)
    try:
        x = splu(kkt).solve(np.asarray(rhs, dtype=float))
    except RuntimeError:                # exactly singular: no factor (no warnings filter needed)
        x = np.full(rhs.shape, np.nan)
    if not np.all(np.isfinite(x)):
        dense = kkt.toarray()
        x = np.linalg.lstsq(dense, rhs, rcond=None)[0]
    return x


class _ShootingProblem:
    """Multiple-shooting least squares of the simulation-error fit, solved by Gauss-Newton.

    Variables z = (q[4], d[n_seg, 2]): p = p_scale q, x0_s = x_guess_s + x_scale d_s.
    Residuals (theta_sim - theta_meas) / sigma; continuity (x_end_{s-1} - x0_s) / x_scale = 0
    for the linked segments. Each iteration solves the equality-constrained Gauss-Newton
    (Levenberg-Marquardt damped) step from its KKT system, with a backtracking line search on
    the l1 merit function; the Jacobian comes from forward sensitivities of the segments, all
    segments at once (CasADi ``map`` over ``mapaccum``).
    """

    def __init__(self, funs, n_seg, seg_len, u_flat, theta_meas, sigma, p_scale, x_guess, x_scale,
                 link_b):
        plain, sens = funs
        self.plain = plain.map(n_seg)
        self.sens = sens.map(n_seg)
        self.n_seg, self.L = n_seg, seg_len
        self.u = ca.DM(u_flat)
        self.meas = theta_meas
        self.sigma = sigma
        self.p_scale, self.x_guess, self.x_scale = p_scale, x_guess, x_scale
        self.link = link_b
        self.nv = 4 + 2 * n_seg

    def _x0(self, z):
        return self.x_guess + self.x_scale[:, None] * z[4:].reshape(self.n_seg, 2).T

    def merit_parts(self, z, eps):
        """(cost, continuity gaps) without sensitivities."""
        x0 = self._x0(z)
        rows, xe = self.plain(ca.DM(x0), self.u, ca.DM(self.p_scale * z[:4]), eps)
        rows = np.array(rows).reshape(self.n_seg, self.L)
        xe = np.array(xe)                                                     # (2, n_seg)
        th = np.concatenate([x0[0][:, None], rows[:, : self.L - 1]], axis=1)
        r = (th - self.meas) / self.sigma
        b = self.link
        gap = ((xe[:, b - 1] - x0[:, b]) / self.x_scale[:, None]).T.ravel() if b.size else np.zeros(0)
        return 0.5 * float(np.sum(r * r)), gap

    def evaluate(self, z, eps):
        n, L = self.n_seg, self.L
        x0 = self._x0(z)
        z0 = np.vstack([x0, np.repeat(_S0[:, None], n, axis=1)])
        rows, ze = self.sens(ca.DM(z0), self.u, ca.DM(self.p_scale * z[:4]), eps)
        rows = np.array(rows).reshape(7, n, L)
        ze = np.array(ze)                                                     # (14, n)
        th = np.concatenate([x0[0][:, None], rows[0, :, : L - 1]], axis=1)
        r = (th - self.meas) / self.sigma                                    # (n, L)
        dth = np.empty((n, L, 6))
        dth[:, 0, :] = _S0.reshape(2, 6, order="F")[0]
        dth[:, 1:, :] = rows[1:, :, : L - 1].transpose(1, 2, 0)
        jd = dth[:, :, :2] * (self.x_scale / self.sigma)
        jq = dth[:, :, 2:] * (self.p_scale / self.sigma)
        nv = self.nv
        hmat = np.zeros((nv, nv))
        hmat[:4, :4] = np.einsum("slk,slm->km", jq, jq)
        hqd = np.einsum("slk,slm->skm", jq, jd)                           # (n, 4, 2)
        hmat[:4, 4:] = hqd.transpose(1, 0, 2).reshape(4, 2 * n)
        hmat[4:, :4] = hmat[:4, 4:].T
        hdd = np.einsum("slk,slm->skm", jd, jd)
        for s in range(n):
            hmat[4 + 2 * s: 6 + 2 * s, 4 + 2 * s: 6 + 2 * s] = hdd[s]
        grad = np.concatenate([np.einsum("slk,sl->k", jq, r), np.einsum("slk,sl->sk", jd, r).ravel()])
        b = self.link
        cmat = np.zeros((2 * b.size, nv))
        gap = np.zeros(2 * b.size)
        if b.size:
            x_end = ze[0:2, b - 1]
            s_end = ze[2:, b - 1].reshape(2, 6, b.size, order="F")
            gap = ((x_end - x0[:, b]) / self.x_scale[:, None]).T.ravel()
            for i, bb in enumerate(b):
                rows = slice(2 * i, 2 * i + 2)
                se = s_end[:, :, i]
                cmat[rows, :4] = se[:, 2:] * self.p_scale / self.x_scale[:, None]
                cmat[rows, 4 + 2 * (bb - 1): 6 + 2 * (bb - 1)] = se[:, :2] * self.x_scale / self.x_scale[:, None]
                cmat[rows, 4 + 2 * bb: 6 + 2 * bb] = -np.eye(2)
        return {"r": r, "Jq": jq, "Jd": jd, "H": hmat, "g": grad, "C": cmat, "c": gap,
                "cost": 0.5 * float(np.sum(r * r))}

    def solve(self, z, eps, max_iter, tol):
        """Gauss-Newton from z at this eps: (z, iterations, status)."""
        mu, nu = 0.0, 1.0
        nc = 2 * self.link.size
        ev = self.evaluate(z, eps)
        for it in range(1, max_iter + 1):
            hmat, g, cmat, c = ev["H"], ev["g"], ev["C"], ev["c"]
            dscale = np.maximum(np.diag(hmat), 1e-12 * max(float(np.max(np.diag(hmat))), 1e-300))
            accepted = False
            for _ in range(12):
                sol = _solve_kkt(hmat + mu * np.diag(dscale), cmat, -np.concatenate([g, c]))
                dz, lam = sol[: self.nv], sol[self.nv:]
                nu = max(nu, 1.1 * float(np.max(np.abs(lam))) if lam.size else 0.0)
                m0 = ev["cost"] + nu * float(np.sum(np.abs(c)))
                pred = -(g @ dz + 0.5 * dz @ hmat @ dz) + nu * float(np.sum(np.abs(c)))
                if (pred <= tol * max(m0, 1.0)
                        and (float(np.max(np.abs(c))) if nc else 0.0) < 1e-6):
                    self.last = ev                 # the model predicts no further decrease
                    return z, it - 1, "Solve_Succeeded"
                alpha = 1.0
                while alpha > 0.03:
                    zn = z + alpha * dz
                    if zn[3] > 0:
                        cost, gap = self.merit_parts(zn, eps)
                        m1 = cost + nu * float(np.sum(np.abs(gap)))
                        if np.isfinite(m1) and m1 <= m0 - 1e-4 * alpha * max(pred, 0.0):
                            accepted = True
                            break
                    alpha *= 0.5
                if accepted:
                    break
                mu = max(10.0 * mu, 1e-6)
            if not accepted:
                self.last = ev
                gap_ok = (float(np.max(np.abs(c))) if nc else 0.0) < 1e-6
                # no decrease left to find within the merit function's round-off: converged
                return z, it, ("Solve_Succeeded" if gap_ok and pred <= 1e-7 * max(m0, 1.0)
                               else "Search_Direction_Becomes_Too_Small")
            step = float(np.max(np.abs(alpha * dz)))
            z = zn
            mu = (0.0 if mu < 1e-9 else mu / 10.0) if alpha == 1.0 else mu
            ev = self.evaluate(z, eps)
            small_gap = float(np.max(np.abs(ev["c"]))) if nc else 0.0
            if (step < 1e-8 or m0 - m1 <= tol * max(m1, 1.0)) and small_gap < 1e-6:
                self.last = ev
                return z, it, "Solve_Succeeded"
        self.last = ev
        return z, max_iter, "Maximum_Iterations_Exceeded"


def _segments(pre: _Prepared, seg_len: int, rest_s: float):
    """Segments of L samples over the runs of motion; rests longer than rest_s cut the runs."""
    n = pre.t.size
    at_rest = np.abs(pre.omega) <= pre.threshold
    rest = np.zeros(n, bool)
    min_rest = max(int(round(rest_s / pre.h)), 1)
    for a, b in _runs(at_rest):
        if b - a >= min_rest:
            rest[a:b] = True
    active = ~rest
    active[: pre.window // 2] = False
    active[n - pre.window // 2:] = False
    starts, linked = [], []
    for a, b in _runs(active):
        k = (b - a) // seg_len
        for j in range(k):
            starts.append(a + j * seg_len)
            linked.append(j > 0)        # continuity with the previous segment
    return np.array(starts, dtype=int), np.array(linked, dtype=bool)


def _gauss_newton_options(solver_options: Mapping[str, Any] | None) -> dict:
    """The Gauss-Newton solver's options: the defaults updated by ``solver_options``."""
    opts = {"max_iter": 300, "tol": 1e-9}
    if solver_options:
        unknown = set(solver_options) - set(opts)
        if unknown:
            raise InputError(f"solver_options: found {sorted(unknown)}, expected keys among "
                             f"{sorted(opts)} (the Gauss-Newton solver's options)")
        opts.update({k: solver_options[k] for k in opts if k in solver_options})
    return opts


def _start_params(pre: _Prepared, start: FrictionFit) -> np.ndarray:
    """The simulation fit's initial parameters: the start fit's, with a_2 > 0 and a_3 >= 0."""
    p0 = start.params.copy()
    if not (p0[3] > 0):
        raise IdentificationError(f"{pre.source}: the regression gives a non-positive inertia "
                                  f"{p0[3]:.3g} kg m^2; missing excitation: changes of speed")
    p0[1] = max(p0[1], 1e-6 * max(abs(p0[0]), 1e-12))
    p0[2] = max(p0[2], 0.0)
    return p0


def _eps_substeps(p0, h: float, speed_scale: float, eps_schedule, substeps):
    """The smoothing widths [rad/s] and the RK4 substeps (see :func:`friction_simulation`)."""
    if eps_schedule is None:
        eps_schedule = [speed_scale * f for f in (0.1, 0.03, 0.01, 0.003)]
    eps_schedule = [float(e) for e in eps_schedule]
    if not eps_schedule or min(eps_schedule) <= 0:
        raise InputError(f"eps_schedule: found {eps_schedule}, expected positive widths [rad/s]")
    if substeps is None:
        need = h * abs(p0[1]) / (p0[3] * min(eps_schedule))
        substeps = int(min(max(math.ceil(need), 1), 20))
        eps_floor = h * abs(p0[1]) / (p0[3] * substeps)
        eps_schedule = [max(e, eps_floor) for e in eps_schedule]
    return eps_schedule, int(substeps)


def _continuation(problem: _ShootingProblem, z, eps_schedule, opts, p_scale, bar, source: str):
    """The stages of eps in turn, each from the last: (z, iterations, status, each stage's p)."""
    iters = 0
    stage_params = []
    status = ""
    for j, eps in enumerate(eps_schedule):
        final = j == len(eps_schedule) - 1
        # an intermediate stage only warm-starts the next one: a looser tolerance suffices
        tol_j = float(opts["tol"]) if final else max(float(opts["tol"]), 1e-6)
        z, it, status = problem.solve(z, eps, int(opts["max_iter"]), tol_j)
        iters += it
        bar.update()
        if status != "Solve_Succeeded":
            near = (len(stage_params) > 0
                    and np.all(np.abs(p_scale * z[:4] - stage_params[-1])
                               <= 0.1 * np.abs(stage_params[-1])))
            if final and not near or not np.all(np.isfinite(z)):
                raise IdentificationError(
                    f"{source}: the simulation-error fit failed at eps = {eps:.3g} rad/s ({status}); "
                    "the log may miss excitation or the model may not fit (check the torque column "
                    "and the assumed lag/delay)")
        stage_params.append(p_scale * z[:4])
    bar.close()
    return z, iters, status, stage_params


def _simulation_stderr(problem: _ShootingProblem, z, eps: float, sigma: float, p_scale, idx,
                       n_t: int):
    """Statistical standard errors of the four parameters at the optimum z (the Jacobian
    restricted to the continuity constraints), and the angle residuals [rad]."""
    n_seg, seg_len = idx.shape
    ev = problem.evaluate(z, eps)
    hmat, cmat = ev["H"], ev["C"]
    nv = hmat.shape[0]
    nc = cmat.shape[0]
    rhs = np.zeros((nv + nc, 4))
    rhs[:4, :4] = np.eye(4)
    sol_k = _solve_kkt(hmat, cmat, rhs)
    rs = ev["r"].ravel()                                           # residuals as the fit scales them
    rv = rs * sigma                                                # [rad]
    dof = max(rv.size - (nv - nc), 1)
    s2 = float(rs @ rs) / dof
    cov_white = s2 * sol_k[:4, :4]
    mp = sol_k[:nv, :4]
    # per-sample influence J M: (n_seg, L, 4)
    b = (np.einsum("slk,km->slm", ev["Jq"], mp[:4])
         + np.einsum("slk,skm->slm", ev["Jd"], mp[4:].reshape(n_seg, 2, 4))).reshape(-1, 4)
    # residuals of a smoothed model on a sticking, quantized rig with unlogged torque errors are
    # correlated, and the continuity constraints chain the segments of a run of motion into one
    # trajectory: a HAC (Newey-West) covariance of the per-sample scores on the time grid, the
    # bandwidth by Andrews' AR(1) rule (at least one segment), in place of M J^T J M
    scores = np.zeros((n_t, 4))
    np.add.at(scores, idx.ravel(), b * rs[:, None])
    meat, _ = _hac_meat(scores, np.unique(idx.ravel()), seg_len)
    # and the cluster sandwich with the segments as clusters (all lags within a segment at full
    # weight, where the Bartlett kernel tapers them); the largest of the three is reported
    contrib = np.einsum("sjk,sj->sk", b.reshape(n_seg, seg_len, 4), rs.reshape(n_seg, seg_len))
    cov_cluster = contrib.T @ contrib * (n_seg / max(n_seg - 1, 1))
    var_q = np.max(np.abs([np.diag(cov_white), np.diag(meat), np.diag(cov_cluster)]), axis=0)
    return p_scale * np.sqrt(var_q), rv


def friction_simulation(log: Log, start: FrictionFit | None = None,
                        eps_schedule: Sequence[float] | None = None, substeps: int | None = None,
                        segment_s: float = 0.25, rest_s: float = 0.05, window_s: float | None = None,
                        polyorder: int = 3, speed_threshold_rad_s: float | None = None,
                        lag_s: float | None = None, delay_s: float | None = None,
                        min_samples_in_motion: int | None = None,
                        solver_options: Mapping[str, Any] | None = None) -> FrictionFit:
    """Friction law and inertia by simulation error (grey box, multiple shooting, Gauss-Newton).

    Parameters
    ----------
    log : Log
        Friction test with columns ``t``, ``tau_m``, ``theta_m``.
    start : FrictionFit, optional
        Initial guess; default :func:`friction_regression` on the same log.
    eps_schedule : sequence of float, optional
        Smoothing widths of the sign [rad/s], solved in turn, each warm-started
        from the last; default (0.1, 0.03, 0.01, 0.003) times the 99th-percentile speed.
    substeps : int, optional
        RK4 substeps per sample; default the fewest that keep the step stable
        for the smallest eps (h a2 / (I eps) <= 1 per substep), capped at 20
        (the smallest eps is then raised to fit and reported).
    segment_s : float
        Length of a shooting segment [s].
    rest_s : float
        Rests (|speed| below the threshold) longer than this are left out; the
        smoothed model cannot stick, so segments are cut there.
    window_s, polyorder, speed_threshold_rad_s, lag_s, delay_s, min_samples_in_motion
        As in :func:`friction_regression`.
    solver_options : mapping, optional
        Options of the Gauss-Newton solver: ``max_iter`` (default 300 per eps stage) and
        ``tol`` (default 1e-9, relative decrease of the merit function, at most 1e-6 for
        the stages before the last); other keys are
        refused. Each step solves the equality-constrained Gauss-Newton problem (its KKT
        system, Levenberg-Marquardt damping when a step fails), with a backtracking line
        search on the l1 merit function. If the last eps stage stops at ``max_iter``, its
        last iterate is kept when within 10 % of the previous
        stage's estimate (``solver_status`` says so), else the fit fails.

    Returns
    -------
    FrictionFit
        ``method == "simulation"``, with the regression in ``start``.
    """
    opts = _gauss_newton_options(solver_options)
    pre = _prepare(log, window_s, polyorder, speed_threshold_rad_s, lag_s, delay_s)
    _check_excitation(pre, _min_samples(min_samples_in_motion, pre))
    if start is None:
        coef, se, rms, r2 = _lstsq(pre, pre.moving)
        start = _make_fit(pre, coef, se, "regression", rms, r2)
    p0 = _start_params(pre, start)
    h = pre.h
    speed_scale = float(np.percentile(np.abs(pre.omega), 99))
    eps_schedule, substeps = _eps_substeps(p0, h, speed_scale, eps_schedule, substeps)
    seg_len = max(int(round(segment_s / h)), 10)
    starts, linked = _segments(pre, seg_len, rest_s)
    if starts.size == 0:
        raise IdentificationError(f"{pre.source}: no stretch of motion of {seg_len} samples "
                                  f"({segment_s:g} s); too few samples in motion for the simulation-error fit")
    n_seg = starts.size
    idx = starts[:, None] + np.arange(seg_len)[None, :]          # (n_seg, L)
    u_sub, _ = shaft_torque(pre.tau_cmd, h, substeps, pre.lag_s, pre.delay)
    theta_meas = pre.theta[idx]                                    # (n_seg, L)

    # progress: compiling the segment functions, then each continuation stage of eps
    bar = progress.task(f"friction fit (simulation error) {pre.source}".rstrip(),
                        total=len(eps_schedule) + 1, unit="step")
    seg_fun = _segment_functions(h, substeps, seg_len)
    bar.update()
    sigma = max(pre.noise_rad, 1e-9)
    p_scale = np.abs(p0).copy()
    tau_scale = max(float(np.std(pre.tau_shaft)), 1e-12)
    p_scale[:2] = np.maximum(p_scale[:2], 0.1 * tau_scale)
    p_scale[2] = max(p_scale[2], 0.1 * tau_scale / max(speed_scale, 1e-12))
    x_guess = np.vstack([pre.theta[starts], pre.omega[starts]])
    x_scale = np.array([sigma, max(speed_scale * 1e-2, 1e-9)])
    # inputs of the L-1 steps of each segment (the last sample's step feeds the next segment)
    u_flat = u_sub[idx].transpose(2, 0, 1).reshape(substeps, n_seg * seg_len)
    problem = _ShootingProblem(seg_fun, n_seg, seg_len, u_flat, theta_meas, sigma, p_scale, x_guess,
                               x_scale, np.flatnonzero(linked))
    z = np.concatenate([p0 / p_scale, np.zeros(2 * n_seg)])
    z, iters, status, stage_params = _continuation(problem, z, eps_schedule, opts, p_scale, bar,
                                                   pre.source)
    params = stage_params[-1]
    se_stat, rv = _simulation_stderr(problem, z, eps_schedule[-1], sigma, p_scale, idx, pre.t.size)
    # the smoothed sign is an approximation: the change of the estimate over the last eps step
    # bounds what smoothing still costs; it is added to the statistical error in quadrature
    se_smooth = (np.abs(stage_params[-1] - stage_params[-2]) if len(stage_params) > 1
                 else np.zeros(4))
    # the two estimators err differently when the model is not exact (the regression: filter and
    # true sign; this one: smoothed sign and integrator); their disagreement is a third term
    se_method = np.abs(stage_params[-1] - start.params)
    se = np.sqrt(se_stat**2 + se_smooth**2 + se_method**2)
    rms_angle = float(np.sqrt(np.mean(rv**2)))
    dev = theta_meas - theta_meas.mean(axis=1, keepdims=True)
    fit_pct = float(100.0 * (1.0 - np.linalg.norm(rv) / max(np.linalg.norm(dev), 1e-300)))
    rms, r2 = _torque_residual(pre, params, pre.moving)
    return _make_fit(pre, params, se, "simulation", rms, r2, rms_angle=rms_angle, fit_percent=fit_pct,
                     n_samples=int(rv.size), eps=eps_schedule[-1], status=status,
                     n_segments=int(n_seg), iterations=iters, start=start,
                     **{f"stderr_{k}": dict(zip(PARAM_FIELDS, map(float, v))) for k, v in
                        (("statistical", se_stat), ("smoothing", se_smooth), ("method", se_method))})


def identify_friction(log: Log, method: str = "simulation", **options) -> FrictionFit:
    """Friction and inertia from a friction-test log by ``"simulation"`` (default) or ``"regression"``.

    Options are those of :func:`friction_simulation` / :func:`friction_regression`.
    """
    if method == "simulation":
        return friction_simulation(log, **options)
    if method == "regression":
        return friction_regression(log, **options)
    raise InputError(f"method: found {method!r}, expected 'regression' or 'simulation'")
