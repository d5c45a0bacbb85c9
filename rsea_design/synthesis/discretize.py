"""Discretization of Q(s) and the PID at the controller's sample time.

:func:`c2d_matched` is pole-zero matching exactly as MATLAB's
``c2d(sys, T, 'matched')``: finite poles and zeros map by z = exp(sT); of the
n - m zeros at infinity, all but one go to z = -1 (so the result is strictly
proper when the continuous one is); the gain matches the DC gain, or, when the
system has net integrators (l poles at s = 0), the low-frequency asymptote:
``lim s^l H(s) = lim ((z-1)/T)^l H(z)``. (python-control's ``matched`` leaves
out the z = -1 zeros and fails on poles at s = 0, so it is not used.)

Golden value (MATLAB): ``c2d(tf(11,[1 1 0]), 0.1, 'matched')`` is
``0.052339 (z+1) / ((z-1)(z-0.9048))``:

>>> num, den = c2d_matched([11.0], [1.0, 1.0, 0.0], 0.1)
>>> [round(c, 6) for c in num], [round(c, 4) for c in den]
([0.052339, 0.052339], [1.0, -1.9048, 0.9048])

Tustin (optionally prewarped) and ZOH use python-control's ``sample_system``. The biquads
(b0, b1, b2, a1, a2), a0 = 1, of a discrete filter for Direct Form II transposed are
:func:`rsea_design.controller.sos.to_sos`'s (CMSIS-DSP's ``arm_biquad_cascade_df2T`` wants
a1, a2 negated).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import LazyModule
from ..errors import ConfigError, SynthesisError, did_you_mean
from ..results import Result
from ..units import db

control = LazyModule("control")   # python-control loads on first use


#: accepted discretization methods
METHODS = ("matched", "tustin", "zoh")


def _poly(c) -> np.ndarray:
    c = np.atleast_1d(np.asarray(c, dtype=float))
    nz = np.flatnonzero(c)
    if len(nz) == 0:
        raise SynthesisError("transfer function: the coefficients are all zero")
    return c[nz[0]:]


def c2d_matched(num, den, ts: float, tol: float = 1e-10) -> tuple[list[float], list[float]]:
    """Pole-zero matched discretization, as MATLAB ``c2d(..., 'matched')``.

    Parameters
    ----------
    num, den : sequence of float
        Continuous numerator and denominator, descending powers of s.
    ts : float
        Sample time [s].
    tol : float
        Zeros with |s| T > 50 (numerically at infinity) count as zeros at infinity;
        roots with |s| below ``tol * (1 + max|root|)`` count as s = 0.

    Returns
    -------
    num_z, den_z : list of float
        Descending powers of z, den_z[0] = 1.
    """
    if not (np.isfinite(ts) and ts > 0):
        raise ConfigError(f"sample time: found {ts}, expected a positive number [s]")
    b, a = _poly(num), _poly(den)
    m, n = len(b) - 1, len(a) - 1
    if m > n:
        raise SynthesisError(f"c2d matched: improper system (numerator degree {m} > denominator {n})")
    zs, ps = np.roots(b), np.roots(a)
    far = np.abs(zs) * ts > 50.0      # exp() would overflow: such zeros act as zeros at infinity
    if np.any(far):
        b = np.real(np.poly(zs[~far])) * (b[0] * np.prod(-zs[far]))
        zs = zs[~far]
        m = len(zs)
    scale = 1.0 + max([0.0, *np.abs(zs), *np.abs(ps)])
    z0 = np.abs(zs) < tol * scale
    p0 = np.abs(ps) < tol * scale
    l_int = int(p0.sum() - z0.sum())
    zd = list(np.exp(zs * ts))
    pd = list(np.exp(ps * ts))
    zd += [-1.0] * max(n - m - 1, 0)
    # continuous low-frequency gain of s^l H(s) (roots at s = 0 removed)
    kc = b[0] / a[0] * np.prod(-zs[~z0]) / np.prod(-ps[~p0])
    # discrete: ((z-1)/T)^l H(z) at z = 1 with unit gain (z = 1 roots cancel into T^-l)
    zdn = np.exp(zs[~z0] * ts)
    pdn = np.exp(ps[~p0] * ts)
    kd1 = np.prod(1.0 - zdn) * 2.0 ** max(n - m - 1, 0) / np.prod(1.0 - pdn) * ts ** (-l_int)
    if abs(kd1) == 0 or not np.isfinite(kd1):
        raise SynthesisError("c2d matched: cannot match the gain (a discrete pole or zero at z = 1 "
                             "that is not at s = 0)")
    k = np.real_if_close(kc / kd1)
    num_z = np.real(k * np.poly(zd)) if zd else np.array([np.real(k)])
    den_z = np.real(np.poly(pd))
    return [float(c) for c in num_z], [float(c) for c in den_z]


def c2d(num, den, ts: float, method: str = "matched",
        prewarp_rad_s: float | None = None) -> tuple[list[float], list[float]]:
    """Discretize ``num/den`` by ``matched``, ``tustin`` (optional prewarp) or ``zoh``.

    Returns descending powers of z, normalized to den_z[0] = 1.
    """
    if method not in METHODS:
        raise ConfigError(f"discretization method: found {method!r}, expected one of "
                          f"{', '.join(METHODS)}{did_you_mean(str(method), METHODS)}")
    if method == "matched":
        return c2d_matched(num, den, ts)
    if not (np.isfinite(ts) and ts > 0):
        raise ConfigError(f"sample time: found {ts}, expected a positive number [s]")
    kw = {}
    if method == "tustin" and prewarp_rad_s is not None:
        kw["prewarp_frequency"] = float(prewarp_rad_s)
    sysd = control.sample_system(control.tf(list(num), list(den)), ts, method=method, **kw)
    nz = np.asarray(sysd.num[0][0], dtype=float)
    dz = np.asarray(sysd.den[0][0], dtype=float)
    return [float(c) for c in nz / dz[0]], [float(c) for c in dz / dz[0]]


def freq_response_z(num_z, den_z, ts: float, w_rad_s) -> np.ndarray:
    """H(exp(j w T)) of a discrete filter (descending powers of z)."""
    z = np.exp(1j * np.asarray(w_rad_s, dtype=float) * ts)
    return np.polyval(num_z, z) / np.polyval(den_z, z)


def max_mismatch_db(num, den, num_z, den_z, ts: float, w_max_rad_s: float | None = None,
                    n: int = 400) -> float:
    """Largest |20 log10 |H_d| - 20 log10 |H_c|| [dB] on a log grid up to ``w_max`` (default
    a tenth of the Nyquist frequency pi/T)."""
    wmax = 0.1 * np.pi / ts if w_max_rad_s is None else w_max_rad_s
    w = np.logspace(np.log10(wmax) - 4, np.log10(wmax), n)
    hc = np.polyval(num, 1j * w) / np.polyval(den, 1j * w)
    hd = freq_response_z(num_z, den_z, ts, w)
    return float(np.max(np.abs(db(np.abs(hd) / np.abs(hc)))))


@dataclasses.dataclass(frozen=True)
class DiscretePid(Result):
    """Discrete PID at sample time ``ts_s``: backward-Euler integral, filtered derivative.

    ``i[k] = i[k-1] + T e[k]``, ``d[k] = a_d d[k-1] + (1 - a_d)(e[k] - e[k-1])/T`` with
    ``a_d = exp(-w_d T)`` (``a_d = 0``: no filter), ``u[k] = KP e[k] + KI i[k] + KD d[k]``;
    as one filter ``C(z) = (q0 + q1 z^-1 + q2 z^-2) / (1 - (1 + a_d) z^-1 + a_d z^-2)``
    (``num_z``/``den_z``, descending powers of z). Without the filter this is the velocity
    form ``u[k] = u[k-1] + q0 e[k] + q1 e[k-1] + q2 e[k-2]``.
    """

    kind = "discrete_pid"
    ts_s: float
    KP: float
    KI_Ts: float
    KD_over_Ts: float
    q0: float
    q1: float
    q2: float
    num_z: tuple[float, ...]
    den_z: tuple[float, ...]
    d_filter_cutoff_rad_s: float = 0.0
    d_alpha: float = 0.0
    #: the filtered derivative's input gain K_D (1 - a_d) / T: ``D[k] = a_d D[k-1] + d_b
    #: (e[k] - e[k-1])`` is the firmware's derivative term in N m (NaN: a result from before)
    d_b: float = math.nan


def discretize_pid(pid, ts: float, derivative_cutoff_rad_s: float | None = None) -> DiscretePid:
    """Discrete PID of ``pid`` (a :class:`PidGains`) at ``ts`` [s], optional derivative filter.

    >>> from rsea_design.synthesis.closed_loop import PidGains
    >>> d = discretize_pid(PidGains(5.0, 25.0, 0.25), 0.001)
    >>> round(d.q0, 6), round(d.q1, 6), round(d.q2, 6)
    (255.025, -505.0, 250.0)
    """
    if not (np.isfinite(ts) and ts > 0):
        raise ConfigError(f"sample time: found {ts}, expected a positive number [s]")
    wd = 0.0 if derivative_cutoff_rad_s is None else float(derivative_cutoff_rad_s)
    if not (np.isfinite(wd) and wd >= 0):
        raise ConfigError(f"derivative filter cut-off: found {wd}, expected >= 0 rad/s (0: none)")
    al = float(np.exp(-wd * ts)) if wd > 0 else 0.0
    ki, kd = pid.KI * ts, pid.KD / ts
    kdf = kd * (1 - al)
    q0 = pid.KP + ki + kdf
    q1 = -pid.KP * (1 + al) - ki * al - 2 * kdf
    q2 = pid.KP * al + kdf
    return DiscretePid(ts_s=float(ts), KP=float(pid.KP), KI_Ts=float(ki), KD_over_Ts=float(kd),
                       q0=float(q0), q1=float(q1), q2=float(q2), num_z=(q0, q1, q2),
                       den_z=(1.0, -(1.0 + al), al), d_filter_cutoff_rad_s=wd, d_alpha=al,
                       d_b=float(kdf))
