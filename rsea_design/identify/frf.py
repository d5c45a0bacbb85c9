"""Frequency-response estimation from logs: sine dwell, Welch H1, periodic multisine.

Three estimators, each returning :class:`~rsea_design.io.Frf` objects
(w [rad/s], complex response output/input, coherence in [0, 1]):

- :func:`sine_dwell_frf`: one line per dwell frequency from the Fourier
  coefficients of input and output over the settled part of each dwell, as
  [TMECH12] measures its closed-loop FRFs. The "coherence" of a line is the
  product of the fractions of input and output variance that the fitted
  sinusoid explains (1 for a clean sinusoid; the value that the coherence
  of a single line with noise on both signals tends to).
- :func:`h1_frf`: Welch-averaged H1 = S_uy / S_uu with the magnitude-squared
  coherence |S_uy|^2 / (S_uu S_yy), for chirp or random excitation.
- :func:`periodic_frf`: one FRF per period of a periodic (multisine)
  excitation at its excited FFT lines, and :func:`mean_periodic_frf` the H1
  average over periods with its coherence.

:func:`frf_from_file_or_log` picks the right one for a file.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np
from scipy import signal

from ..errors import IdentificationError, InputError, UncertaintyError
from ..io import Frf, Log, read_frf, read_log
from ..results import Result

__all__ = ["sine_dwell_frf", "h1_frf", "periodic_frf", "mean_periodic_frf",
           "frf_from_file_or_log", "fit_sinusoid", "periodic_log", "period_frfs",
           "LoopController", "frf_controller", "missing_controller_keys", "CONTROLLER_KEYS"]


#: the controller a closed-loop log was measured with, as log metadata (:func:`frf_controller`):
#: the PID gains, c_I and the I_E of the inertia cancellation, the sample time and the filters
CONTROLLER_KEYS = ("pid_kp", "pid_ki", "pid_kd", "pid_inertia_compensation",
                   "pid_extended_inertia_kg_m2", "rig_sample_time_s",
                   "rig_derivative_filter_cutoff_rad_s", "rig_accel_filter_cutoff_rad_s",
                   "rig_accel_filter_damping")

#: log metadata copied into the FRF's metadata
_PASS_KEYS = ("amplitude_Nm", "experiment", "actuator", "seed", "rig_current_lag_s",
              "rig_delay_samples", "rig_sample_time_s") + tuple(
    k for k in CONTROLLER_KEYS if k != "rig_sample_time_s")


def _pass_metadata(log: Log, meta: dict) -> dict:
    for key in _PASS_KEYS:
        if key in log.metadata:
            meta[key] = str(log.metadata[key])
    return meta


def _name(log: Log) -> str:
    return log.source or "log"


def _float_list(log: Log, key: str) -> np.ndarray:
    if key not in log.metadata:
        raise InputError(f"{_name(log)}: metadata '{key}' missing; a sine-dwell log needs "
                         "input, output, dwell_w_rad_s, dwell_start_s, dwell_end_s")
    text = str(log.metadata[key]).replace(",", " ").split()
    try:
        vals = np.array([float(v) for v in text], dtype=float)
    except ValueError:
        raise InputError(f"{_name(log)}: metadata '{key}': found {log.metadata[key]!r}, "
                         "expected space-separated numbers") from None
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise InputError(f"{_name(log)}: metadata '{key}': found {log.metadata[key]!r}, "
                         "expected finite numbers")
    return vals


def fit_sinusoid(t: np.ndarray, x: np.ndarray, w: float, trend: bool = True) -> tuple[complex, float]:
    """Least-squares phasor X of ``x(t) ~ c0 [+ c1 t] + Re(X exp(j w t))`` and the explained fraction.

    Returns ``(X, fraction)`` where ``fraction`` is the share of the variance of
    ``x`` (after the offset and trend) that the sinusoid explains.

    >>> t = np.arange(1000) * 1e-3
    >>> X, q = fit_sinusoid(t, 1.0 + 2.0 * np.cos(2 * np.pi * 5 * t - 0.3), 2 * np.pi * 5)
    >>> round(abs(X), 9), round(float(np.angle(X)), 9), round(q, 9)
    (2.0, -0.3, 1.0)
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    tc = t - t.mean()
    base = [np.ones_like(tc)] + ([tc] if trend else [])
    cols = base + [np.cos(w * t), np.sin(w * t)]
    a = np.column_stack(cols)
    coef, *_ = np.linalg.lstsq(a, x, rcond=None)
    nb = len(base)
    phasor = complex(coef[nb], -coef[nb + 1])
    b = np.column_stack(base)
    cb, *_ = np.linalg.lstsq(b, x, rcond=None)
    var_detrended = float(np.sum((x - b @ cb) ** 2))
    resid = float(np.sum((x - a @ coef) ** 2))
    frac = 0.0 if var_detrended <= 0 else max(0.0, 1.0 - resid / var_detrended)
    return phasor, frac


def sine_dwell_frf(log: Log) -> Frf:
    """FRF of a sine-dwell log: Fourier coefficients of input and output per dwell.

    The log's metadata gives ``input`` and ``output`` (column names),
    ``dwell_w_rad_s``, ``dwell_start_s`` and ``dwell_end_s`` (space-separated
    lists of equal length: frequency and the settled segment of each dwell) and,
    optionally, ``amplitude_Nm`` (kept in the FRF's metadata).

    Parameters
    ----------
    log : Log
        The sine-dwell log.

    Returns
    -------
    Frf
        One line per dwell, sorted by frequency; ``coherence`` holds the
        sinusoid-fit quality (product of the explained-variance fractions of
        input and output, 1 for noise-free sinusoids).

    Examples
    --------
    >>> t = np.arange(0, 4, 1e-3)
    >>> u = np.sin(2 * np.pi * t)
    >>> y = 0.5 * np.sin(2 * np.pi * t - 0.2)
    >>> log = Log({"t": t, "tau_d": u, "tau_o": y}, {"input": "tau_d", "output": "tau_o",
    ...     "dwell_w_rad_s": "6.283185307179586", "dwell_start_s": "1", "dwell_end_s": "3"})
    >>> frf = sine_dwell_frf(log)
    >>> round(float(abs(frf.response[0])), 6), round(float(np.angle(frf.response[0])), 6)
    (0.5, -0.2)
    """
    for key in ("input", "output"):
        if key not in log.metadata:
            raise InputError(f"{_name(log)}: metadata '{key}' missing; a sine-dwell log names its "
                             "input and output columns (e.g. '# input: tau_d')")
    u_name, y_name = str(log.metadata["input"]).strip(), str(log.metadata["output"]).strip()
    log.require("t", u_name, y_name, purpose="a sine-dwell FRF")
    w = _float_list(log, "dwell_w_rad_s")
    t0 = _float_list(log, "dwell_start_s")
    t1 = _float_list(log, "dwell_end_s")
    if not (len(w) == len(t0) == len(t1)):
        raise InputError(f"{_name(log)}: metadata dwell_w_rad_s, dwell_start_s, dwell_end_s have "
                         f"{len(w)}, {len(t0)}, {len(t1)} entries; expected equal lengths")
    if np.any(w <= 0):
        raise InputError(f"{_name(log)}: metadata dwell_w_rad_s: found {w[w <= 0][0]}, expected > 0")
    t = np.asarray(log["t"], dtype=float)
    u = np.asarray(log[u_name], dtype=float)
    y = np.asarray(log[y_name], dtype=float)
    resp = np.empty(len(w), dtype=complex)
    qual = np.empty(len(w))
    for i, (wi, a, b) in enumerate(zip(w, t0, t1)):
        sel = (t >= a - 1e-9) & (t < b - 1e-9)
        n = int(sel.sum())
        if b <= a or n < 8:
            raise InputError(f"{_name(log)}: dwell {i} at {wi:g} rad/s: segment [{a:g}, {b:g}] s "
                             f"holds {n} samples; expected at least 8 (t covers {t[0]:g} to {t[-1]:g} s)")
        periods = (b - a) * wi / (2 * np.pi)
        if periods < 0.99:
            raise InputError(f"{_name(log)}: dwell {i} at {wi:g} rad/s: segment of {b - a:g} s is "
                             f"{periods:.2f} periods; expected at least one whole period")
        U, qu = fit_sinusoid(t[sel], u[sel], wi)
        Y, qy = fit_sinusoid(t[sel], y[sel], wi)
        if abs(U) == 0:
            raise IdentificationError(f"{_name(log)}: dwell {i} at {wi:g} rad/s: input '{u_name}' "
                                      "has no component at the dwell frequency")
        resp[i] = Y / U
        qual[i] = qu * qy
    order = np.argsort(w)
    meta = {"method": "sine_dwell", "input": u_name, "output": y_name}
    return Frf(w_rad_s=w[order], response=resp[order], coherence=qual[order],
               metadata=_pass_metadata(log, meta), source=log.source)


def _signals(log: Log, input: str, output: str, purpose: str):
    log.require("t", input, output, purpose=purpose)
    t = np.asarray(log["t"], dtype=float)
    if len(t) < 16:
        raise InputError(f"{_name(log)}: {len(t)} samples; expected at least 16 for {purpose}")
    dt = np.diff(t)
    h = float(np.median(dt))
    if h <= 0 or np.max(np.abs(dt - h)) > 0.01 * h:
        raise InputError(f"{_name(log)}: column 't' is not uniformly sampled (steps {dt.min():g} to "
                         f"{dt.max():g} s); expected a constant step within 1 %")
    return h, np.asarray(log[input], dtype=float), np.asarray(log[output], dtype=float)


def h1_frf(log: Log, input: str, output: str, nperseg: int | None = None,
           band: tuple[float, float] | None = None, detrend: str = "linear") -> Frf:
    """Welch-averaged H1 estimate S_uy/S_uu with magnitude-squared coherence.

    Parameters
    ----------
    log : Log
        Log with ``t`` and the two columns.
    input, output : str
        Column names of the input u and output y.
    nperseg : int, optional
        Samples per Welch segment (Hann window, 50 % overlap); default an eighth
        of the record (at least 64 samples), i.e. about 15 averages.
    band : (lo, hi), optional
        Keep only lines with lo <= w <= hi [rad/s].
    detrend : {"linear", "constant", False}
        Per-segment detrending (``"linear"`` suits angle outputs that drift).

    Returns
    -------
    Frf
        Lines above 0 rad/s, response y/u and coherence.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> t = np.arange(20000) * 1e-3
    >>> u = rng.standard_normal(t.size)
    >>> log = Log({"t": t, "u": u, "y": 3.0 * u})
    >>> frf = h1_frf(log, "u", "y")
    >>> bool(np.allclose(frf.response, 3.0)), bool(np.allclose(frf.coherence, 1.0))
    (True, True)
    """
    h, u, y = _signals(log, input, output, "an H1 FRF")
    n = len(u)
    if nperseg is None:
        nperseg = max(64, n // 8)
    nperseg = int(min(nperseg, n))
    if nperseg < 8:
        raise InputError(f"nperseg: found {nperseg}, expected at least 8 samples per segment")
    if (n - nperseg) // (nperseg // 2) + 1 < 2:
        raise IdentificationError(
            f"{_name(log)}: {n} samples give one Welch segment of {nperseg}; too short for an H1 "
            "FRF, whose coherence needs at least 2 averaged segments (one segment gives coherence 1 "
            "whatever the data): give a longer record or a smaller --nperseg")
    fs = 1.0 / h
    kw = dict(fs=fs, window="hann", nperseg=nperseg, detrend=detrend)
    f, puu = signal.welch(u, **kw)
    _, pyy = signal.welch(y, **kw)
    _, puy = signal.csd(u, y, **kw)
    w = 2 * np.pi * f
    keep = (w > 0) & (puu > 0)
    if band is not None:
        lo, hi = float(band[0]), float(band[1])
        if not lo < hi:
            raise InputError(f"band: found [{lo:g}, {hi:g}] rad/s, expected lo < hi")
        keep &= (w >= lo) & (w <= hi)
    if not np.any(keep):
        raise IdentificationError(f"{_name(log)}: no frequency line with input power in the band; "
                                  f"input '{input}' carries no excitation there")
    resp = puy[keep] / puu[keep]
    coh = np.clip(np.abs(puy[keep]) ** 2 / (puu[keep] * np.maximum(pyy[keep], 1e-300)), 0.0, 1.0)
    meta = {"method": "h1_welch", "input": input, "output": output, "nperseg": str(nperseg),
            "averages": str(max(1, (n - nperseg) // (nperseg // 2) + 1))}
    return Frf(w_rad_s=w[keep], response=resp, coherence=coh, metadata=_pass_metadata(log, meta),
               source=log.source)


def _period_spectra(log: Log, input: str, output: str, period_samples: int,
                    lines: Sequence[int] | None, drop_last: bool, skip_periods: int,
                    detrend: bool = False):
    h, u, y = _signals(log, input, output, "a periodic FRF")
    n = int(period_samples)
    if n < 4:
        raise InputError(f"period_samples: found {period_samples}, expected at least 4")
    n_per = len(u) // n
    if drop_last:
        n_per -= 1
    first = int(skip_periods)
    held = (f"{_name(log)}: {len(u)} samples hold {len(u) // n} whole period(s) of {n} samples"
            f"{' (the last dropped)' if drop_last else ''}, skipping {first}")
    if n_per - first < 1:
        raise IdentificationError(f"{held}; expected at least one")
    if detrend and n_per - first < 2 and (n_per * n >= y.size):
        # one period and no sample after it: its drift cannot be told from its periodic part
        # (a one-sample step is no estimate of it; FRFs 9x to 238x off were seen that way)
        raise IdentificationError(
            f"{held}: too short for a periodic FRF with drift removal, which needs at least 2 "
            "periods (the drift of a period is read from the start of the next); give the whole "
            "record, not one period")
    idx = slice(first * n, n_per * n)
    yp = y[idx].reshape(-1, n).copy()
    if detrend:
        # periodic response + drift (a free double integrator turns on): the drift over a period
        # is y[start of next period] - y[start]; the periodic part cancels in that difference
        nxt = np.array([y[(first + p + 1) * n] if (first + p + 1) * n < y.size else np.nan
                        for p in range(yp.shape[0])])
        slope = (nxt - yp[:, 0]) / n
        if np.isnan(slope[-1]):
            # the record ends with this period: take the drift of the period before (constant
            # speed), or the last step when there is only one period
            slope[-1] = slope[-2] if slope.size > 1 else yp[-1, -1] - yp[-1, -2]
        yp -= slope[:, None] * np.arange(n)[None, :]
    U = np.fft.rfft(u[idx].reshape(-1, n), axis=1)
    Y = np.fft.rfft(yp, axis=1)
    if lines is None:
        power = np.mean(np.abs(U) ** 2, axis=0)
        power[0] = 0.0
        lines = np.flatnonzero(power > 1e-2 * power.max()) if power.max() > 0 else np.array([], int)
    lines = np.asarray(lines, dtype=int)
    if lines.size == 0:
        raise IdentificationError(f"{_name(log)}: input '{input}' excites no FFT line; expected a "
                                  "periodic multisine with period_samples per period")
    if lines.min() < 1 or lines.max() >= U.shape[1]:
        raise InputError(f"lines: found {lines.min()} to {lines.max()}, expected FFT lines 1 to "
                         f"{U.shape[1] - 1} of a {n}-sample period")
    w = 2 * np.pi * lines / (n * h)
    return w, U[:, lines], Y[:, lines], first


def periodic_frf(log: Log, input: str, output: str, period_samples: int,
                 lines: Sequence[int] | None = None, drop_last: bool = False,
                 skip_periods: int = 0, detrend: bool = False) -> list[Frf]:
    """One FRF per period of a periodic excitation, at the excited FFT lines.

    Parameters
    ----------
    log : Log
        Log with ``t`` and the two columns, sampled uniformly.
    input, output : str
        Column names of input u and output y.
    period_samples : int
        Samples per period of the excitation.
    lines : sequence of int, optional
        FFT line indices (line l is at l / (period_samples dt) Hz); default the lines
        where the input's mean power exceeds 1 % of its largest line.
    drop_last : bool
        Drop the last whole period (e.g. a record whose last sample is corrupt).
    skip_periods : int
        Periods to skip at the start (transient).
    detrend : bool
        Remove from each period of the output the drift y[start of next period] -
        y[start], spread linearly (exact for a periodic response plus a constant-speed
        drift, e.g. the angle of a free shaft).

    Returns
    -------
    list of Frf
        Per period, Y_p/U_p at the lines; every one carries the across-period
        coherence (|mean conj(U) Y|^2 / (mean |U|^2 mean |Y|^2), 1 for one period)
        and metadata ``period`` (index in the record).

    Examples
    --------
    >>> t = np.arange(4000) * 1e-3
    >>> u = sum(np.cos(2 * np.pi * k * t + k) for k in (5, 10, 20))
    >>> frfs = periodic_frf(Log({"t": t, "u": u, "y": 2 * u}), "u", "y", 1000)
    >>> len(frfs), frfs[0].w_rad_s.round(3).tolist(), bool(np.allclose(frfs[0].response, 2))
    (4, [31.416, 62.832, 125.664], True)
    """
    w, U, Y, first = _period_spectra(log, input, output, period_samples, lines, drop_last,
                                     skip_periods, detrend)
    coh = _period_coherence(U, Y)
    out = []
    for p in range(U.shape[0]):
        meta = {"method": "periodic", "input": input, "output": output,
                "period": str(first + p), "period_samples": str(int(period_samples))}
        out.append(Frf(w_rad_s=w.copy(), response=Y[p] / U[p], coherence=coh.copy(), metadata=meta,
                       source=log.source))
    return out


def _period_coherence(U: np.ndarray, Y: np.ndarray) -> np.ndarray:
    suu = np.mean(np.abs(U) ** 2, axis=0)
    syy = np.mean(np.abs(Y) ** 2, axis=0)
    suy = np.mean(np.conj(U) * Y, axis=0)
    return np.clip(np.abs(suy) ** 2 / np.maximum(suu * syy, 1e-300), 0.0, 1.0)


def mean_periodic_frf(log: Log, input: str, output: str, period_samples: int,
                      lines: Sequence[int] | None = None, drop_last: bool = False,
                      skip_periods: int = 0, detrend: bool = False) -> Frf:
    """The H1 average over periods, sum conj(U_p) Y_p / sum |U_p|^2, with its coherence.

    Same arguments as :func:`periodic_frf`; metadata ``periods`` holds the count and
    ``rel_std`` the across-period relative standard deviation of |H| (median over lines).
    """
    w, U, Y, _ = _period_spectra(log, input, output, period_samples, lines, drop_last, skip_periods,
                                 detrend)
    resp = np.sum(np.conj(U) * Y, axis=0) / np.sum(np.abs(U) ** 2, axis=0)
    per = Y / U
    rel = float(np.median(np.std(np.abs(per), axis=0) / np.abs(resp))) if U.shape[0] > 1 else 0.0
    meta = {"method": "periodic_mean", "input": input, "output": output,
            "periods": str(U.shape[0]), "period_samples": str(int(period_samples)),
            "rel_std": f"{rel:.6g}"}
    return Frf(w_rad_s=w, response=resp, coherence=_period_coherence(U, Y),
               metadata=_pass_metadata(log, meta), source=log.source)


def drop_last_from(log: Log, drop_last: bool = False) -> bool:
    """``drop_last`` or the log's ``drop_last_period`` metadata (true/yes/1), e.g. a motorbench import."""
    if drop_last:
        return True
    val = str(log.metadata.get("drop_last_period", "")).strip().lower()
    if val in ("", "false", "no", "0"):
        return False
    if val in ("true", "yes", "1"):
        return True
    raise InputError(f"{_name(log)}: metadata 'drop_last_period': found {val!r}, expected true or false")


def excited_lines(log: Log, period_samples: int) -> np.ndarray | None:
    """FFT line indices of the log's ``excited_lines_hz`` metadata, or None when it has none.

    The metadata is a list of frequencies [Hz] (``13 17 21``, commas allowed) or a range
    ``a..b`` stepped by ``excited_line_spacing_hz`` (default one line, 1/period). Line l of
    a period of N samples at step dt is at l / (N dt) Hz; a frequency that is not on a line
    is refused.
    """
    text = str(log.metadata.get("excited_lines_hz", "")).strip()
    if not text:
        return None
    h = float(np.median(np.diff(np.asarray(log["t"], float)))) if "t" in log.columns else None
    if not h or h <= 0:
        return None
    df = 1.0 / (int(period_samples) * h)
    bad = (f"{_name(log)}: metadata 'excited_lines_hz': found {text!r}, expected frequencies [Hz] "
           "('13 17 21') or a range 'a..b' (step excited_line_spacing_hz)")
    try:
        if ".." in text:
            a, b = (float(v) for v in text.split(".."))
            step = float(log.metadata.get("excited_line_spacing_hz", df))
            if not step > 0:
                raise ValueError
            f = np.arange(a, b + step / 2, step)
        else:
            f = np.array([float(v) for v in text.replace(",", " ").split()])
    except ValueError:
        raise InputError(bad) from None
    if f.size == 0 or not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise InputError(bad)
    lines = f / df
    off = np.abs(lines - np.round(lines))
    if np.any(off > 1e-3):
        k = int(np.argmax(off))
        raise InputError(f"{_name(log)}: metadata 'excited_lines_hz': {f[k]:g} Hz is not on an FFT line "
                         f"of the {int(period_samples)}-sample period (spacing {df:g} Hz)")
    return np.round(lines).astype(int)


def periods_used(log: Log, period_samples: int, drop_last: bool) -> tuple[int, int]:
    """(whole periods after the dropped one, periods skipped as a transient: 1 when more than 2)."""
    n_per = log.n_samples // int(period_samples) - int(drop_last)
    return n_per, 1 if n_per > 2 else 0


def signals_and_period(log: Log, input: str | None = None, output: str | None = None,
                       period_samples: int | None = None) -> tuple[str, str, int | None]:
    """Input and output column names and the period (samples) of a log, from its metadata.

    Explicit arguments win; otherwise ``input``/``output`` metadata (default ``tau_m`` ->
    ``theta_m``) and ``period_samples`` metadata (None for a non-periodic log).
    """
    u = input or str(log.metadata.get("input", "tau_m")).strip()
    y = output or str(log.metadata.get("output", "theta_m")).strip()
    if period_samples is None and "period_samples" in log.metadata:
        try:
            period_samples = int(float(log.metadata["period_samples"]))
        except ValueError:
            raise InputError(f"{_name(log)}: metadata 'period_samples': found "
                             f"{log.metadata['period_samples']!r}, expected an integer") from None
    return u, y, period_samples


def is_frf_file(path: str | Path) -> bool:
    """True when the file holds an FRF (``w`` with ``re``/``im`` or ``mag_db``/``phase_deg``)."""
    cols = read_log(path, validate=False).columns
    return "w" in cols and (("re" in cols and "im" in cols) or ("mag_db" in cols and "phase_deg" in cols))


def frf_from_file_or_log(path: str | Path | Log, input: str | None = None, output: str | None = None,
                         nperseg: int | None = None, band: tuple[float, float] | None = None,
                         period_samples: int | None = None, drop_last: bool = False) -> Frf:
    """An FRF from an FRF file, or estimated from a log by the method its content calls for.

    - an FRF file (columns ``w``, ``re``, ``im`` ...) is read as it is;
    - a log with ``dwell_w_rad_s`` metadata: :func:`sine_dwell_frf`;
    - ``period_samples`` given (or in the metadata): :func:`mean_periodic_frf` (drift
      removed; the first period skipped as a transient when there are more than two);
    - otherwise :func:`h1_frf`. ``input``/``output`` default to the metadata's
      ``input``/``output``, else ``tau_m`` and ``theta_m`` (the open-loop test).
    """
    if isinstance(path, Log):
        log = path
    else:
        path = Path(path)
        if not path.exists():
            raise InputError(f"{path}: no such file")
        if is_frf_file(path):
            return read_frf(path)
        log = read_log(path)
    if "dwell_w_rad_s" in log.metadata:
        return sine_dwell_frf(log)
    u, y, period_samples = signals_and_period(log, input, output, period_samples)
    drop_last = drop_last_from(log, drop_last)
    if period_samples is not None:
        if int(period_samples) < 4:
            raise InputError(f"{_name(log)}: period_samples: found {period_samples}, expected at "
                             "least 4 samples per period")
        n_per, skip = periods_used(log, int(period_samples), drop_last)
        if n_per - skip < 2:
            raise IdentificationError(
                f"{_name(log)}: {log.n_samples} samples hold {n_per} whole period(s) of "
                f"{int(period_samples)} samples{' after dropping the last' if drop_last else ''}; "
                "too short for a periodic FRF, which needs at least 2 periods (its coherence and "
                "drift removal compare periods; one period gives coherence 1 whatever the data): "
                "give the whole record")
        frf = mean_periodic_frf(log, u, y, int(period_samples), drop_last=drop_last,
                                skip_periods=skip, detrend=True,
                                lines=excited_lines(log, int(period_samples)))
        if drop_last:   # said in the FRF file 'rsea-design frf' writes
            frf = Frf(frf.w_rad_s, frf.response, frf.coherence,
                      {**frf.metadata, "last_period_dropped": "true"}, frf.source)
        if band is not None:
            keep = (frf.w_rad_s >= band[0]) & (frf.w_rad_s <= band[1])
            frf = Frf(frf.w_rad_s[keep], frf.response[keep], frf.coherence[keep], frf.metadata,
                      frf.source)
        return frf
    return h1_frf(log, u, y, nperseg=nperseg, band=band)


def periodic_log(path: str | Path) -> Log | None:
    """The log at ``path`` when it is a periodic log (period_samples metadata), else None."""
    p = Path(path)
    if not p.is_file() or p.suffix.lower() == ".mat" or is_frf_file(p):
        return None
    log = read_log(p)
    return log if "period_samples" in log.metadata and "dwell_w_rad_s" not in log.metadata else None


def period_frfs(path: str | Path, log: Log | None = None) -> list[Frf]:
    """One FRF per period of a periodic log (transient period skipped, drift removed): the
    period-to-period scatter ``rsea-design uncertainty --periods`` overbounds."""
    log = log if log is not None else periodic_log(path)
    if log is None:
        raise UncertaintyError(f"{path}: --periods needs a periodic log (metadata period_samples, "
                               "e.g. a motorbench import); found an FRF file or a log without it")
    u, y, n = signals_and_period(log)
    drop = drop_last_from(log)
    n_per, skip = periods_used(log, int(n), drop)
    if n_per - skip < 2:
        raise UncertaintyError(f"{path}: {n_per} whole period(s) of {int(n)} samples"
                               f"{' after dropping the last' if drop else ''}; a period-to-period "
                               "envelope needs at least 2")
    return periodic_frf(log, u, y, int(n), drop_last=drop, skip_periods=skip, detrend=True,
                        lines=excited_lines(log, int(n)))


# --------------------------------------------------------------------------- the loop's controller

@dataclasses.dataclass(frozen=True)
class LoopController(Result):
    """The torque controller a closed loop runs: the firmware law of
    :mod:`rsea_design.controller.design` (backward-Euler integral, first-order filtered
    derivative, inertia cancellation ``c_I I_E F(z) (1 - z^-1)^2 / T^2 theta_M`` with the
    acceleration biquad F(z), feed-forward ``r/(N_S N_W)``), no Q loop.

    The controller a closed-loop FRF was measured with (:func:`frf_controller`, or stated in a
    study's ``identify.frf.measured_with``), or the one a design will flash: an FRF describes
    the loop of its own controller (:mod:`rsea_design.synthesis.reloop`).
    ``derivative_filter_cutoff_rad_s`` 0: unfiltered backward difference;
    ``accel_filter_cutoff_rad_s`` 0: no low-pass. ``source`` says where the values come from.
    """

    kind = "loop_controller"
    kp: float
    ki_per_s: float
    kd_s: float
    sample_time_s: float
    derivative_filter_cutoff_rad_s: float
    accel_filter_cutoff_rad_s: float
    accel_filter_damping: float
    inertia_compensation: float
    extended_inertia_kg_m2: float
    source: str = ""

    #: relative difference below which two values are the same controller: the 12 significant
    #: digits log metadata is written with (:func:`rsea_design.bench.rig.meta_float`)
    SAME_RTOL = 1e-11

    def differences(self, other: "LoopController") -> list[str]:
        """The fields (other than ``source``) in which ``other`` differs, ``name a -> b``."""
        out = []
        for f in dataclasses.fields(self):
            if f.name == "source":
                continue
            a, b = float(getattr(self, f.name)), float(getattr(other, f.name))
            if not (a == b or abs(a - b) <= self.SAME_RTOL * max(abs(a), abs(b))):
                out.append(f"{f.name} {a:.6g} -> {b:.6g}")
        return out

    def describe(self) -> str:
        """One line: the gains, c_I, T and the filters."""
        return (f"K_P {self.kp:.6g}, K_I {self.ki_per_s:.6g} 1/s, K_D {self.kd_s:.6g} s, "
                f"c_I {self.inertia_compensation:g} (I_E {self.extended_inertia_kg_m2:.5g} kg m^2), "
                f"T {self.sample_time_s:g} s, derivative filter "
                f"{self.derivative_filter_cutoff_rad_s:g} rad/s, acceleration filter "
                f"{self.accel_filter_cutoff_rad_s:g} rad/s (damping {self.accel_filter_damping:g})")


#: LoopController field of each CONTROLLER_KEYS metadata key
_CONTROLLER_FIELDS = {"pid_kp": "kp", "pid_ki": "ki_per_s", "pid_kd": "kd_s",
                      "pid_inertia_compensation": "inertia_compensation",
                      "pid_extended_inertia_kg_m2": "extended_inertia_kg_m2",
                      "rig_sample_time_s": "sample_time_s",
                      "rig_derivative_filter_cutoff_rad_s": "derivative_filter_cutoff_rad_s",
                      "rig_accel_filter_cutoff_rad_s": "accel_filter_cutoff_rad_s",
                      "rig_accel_filter_damping": "accel_filter_damping"}


def missing_controller_keys(metadata: Mapping[str, str]) -> list[str]:
    """The :data:`CONTROLLER_KEYS` a log's or FRF's metadata lacks."""
    return [k for k in CONTROLLER_KEYS if k not in metadata]


def frf_controller(frf) -> LoopController | None:
    """The controller an FRF (or log) records in its metadata, or None when it records not all
    of :data:`CONTROLLER_KEYS` (:func:`missing_controller_keys` names them).

    >>> md = {"pid_kp": "5.0", "pid_ki": "25.1", "pid_kd": "0.251", "pid_inertia_compensation":
    ...       "1.0", "pid_extended_inertia_kg_m2": "0.0004255", "rig_sample_time_s": "0.00025",
    ...       "rig_derivative_filter_cutoff_rad_s": "3000.0",
    ...       "rig_accel_filter_cutoff_rad_s": "3000.0", "rig_accel_filter_damping": "0.7"}
    >>> c = frf_controller(Frf(np.array([1.0, 2.0]), np.ones(2, complex), metadata=md, source="a.csv"))
    >>> c.kd_s, c.sample_time_s, c.source
    (0.251, 0.00025, 'a.csv: log metadata')
    """
    md = frf.metadata
    if missing_controller_keys(md):
        return None
    vals = {}
    for key, field in _CONTROLLER_FIELDS.items():
        text = str(md[key]).strip()
        try:
            v = float(text)
        except ValueError:
            v = math.nan
        if not math.isfinite(v) or (v < 0 and key != "pid_kp"):
            raise InputError(f"{frf.source or 'FRF'}: metadata '{key}': found {text!r}, expected "
                             "a finite number >= 0")
        vals[field] = v
    if vals["sample_time_s"] <= 0:
        raise InputError(f"{frf.source or 'FRF'}: metadata 'rig_sample_time_s': found "
                         f"{md['rig_sample_time_s']!r}, expected a sample time > 0 [s]")
    return LoopController(**vals, source=f"{frf.source or 'FRF'}: log metadata")
