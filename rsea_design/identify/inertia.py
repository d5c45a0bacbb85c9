"""Extended inertia from an open-loop FRF, and the two-mass fit of a flexible drive [TMECH12 Fig. 8].

The open-loop response of motor + worm gear + worm wheel (spring disconnected)
from motor torque to motor angle is that of a rigid body,

    H(s) = 1 / (I_E s^2)            (optionally 1 / (I_E s^2 + b s)),

fitted in the frequency domain over the band where the coherence is high,
weighted in log magnitude: the residual of each line is
log|H_meas| - log|H_model| (natural log; the phase is not fitted, so a
transport delay does not bias the fit). A known current-loop lag tau (first
order) multiplies the model by 1/(1 + s tau). When the logged input is not a
torque (e.g. a current), ``input_gain`` (N m per unit of input, a torque
constant) converts the estimate; without it the result is per unit of input
and says so.

:func:`fit_two_mass` fits a rigid body times an anti-resonance / resonance
pair (the structure of a drive with a compliant coupling, e.g. an SEA with its
load) to the magnitude:

    H(s) = (1 / (J s^2)) (s^2/wz^2 + 2 zz s/wz + 1) / (s^2/wp^2 + 2 zp s/wp + 1)
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from ..errors import IdentificationError, InputError
from ..io import Frf, Log
from ..results import Result
from .frf import (_have_validator, frf_from_file_or_log, h1_frf, is_frf_file, mean_periodic_frf,
                  signals_and_period)

#: the input columns that are torques [N m] (input_gain 1 unless given)
TORQUE_INPUTS = ("tau_m", "tau_d", "tau_o")


@dataclasses.dataclass(frozen=True)
class InertiaFit(Result):
    """Extended inertia I_E from an open-loop FRF (rigid body 1/(I_E s^2 [+ b s])).

    ``IE_per_input_unit`` is 1 / (|H| w^2) in (unit of input) s^2/rad; with the
    ``input_gain`` G [N m per unit], ``IE_kg_m2 = G IE_per_input_unit``. When the
    gain is unknown (input not a torque and no gain given), ``IE_kg_m2`` is NaN
    and ``per_unit_note`` says so. ``rms_residual_db`` is the RMS of
    20 log10(|H_meas|/|H_model|) over the lines used; stderr from the Jacobian of
    the log residuals at the optimum, sigma^2 (J^T J)^-1.
    """

    kind = "inertia_fit"
    IE_kg_m2: float
    IE_per_input_unit: float
    stderr_IE_kg_m2: float
    stderr_IE_per_input_unit: float
    b_Nm_s_per_rad: float
    stderr_b_Nm_s_per_rad: float
    band_rad_s: tuple[float, float]
    n_lines: int
    coherence_min: float
    rms_residual_db: float
    input: str
    output: str
    input_gain: float
    input_gain_known: bool
    lag_s: float
    per_unit_note: str
    w_rad_s: tuple[float, ...]
    mag_db: tuple[float, ...]
    phase_deg: tuple[float, ...]
    coherence: tuple[float, ...]
    used: tuple[bool, ...]
    source: str = ""

    def model(self, w) -> np.ndarray:
        """The fitted response (per unit of input) at w [rad/s]."""
        s = 1j * np.asarray(w, float)
        b = 0.0 if not math.isfinite(self.b_Nm_s_per_rad) else self.b_Nm_s_per_rad / self.input_gain
        return 1.0 / ((self.IE_per_input_unit * s**2 + b * s) * (1 + s * self.lag_s))

    def summary(self) -> dict:
        """The CLI's JSON: IE, stderr, band_rad_s, and diagnostics."""
        known = self.input_gain_known
        out = {"IE": self.IE_kg_m2 if known else self.IE_per_input_unit,
               "stderr": self.stderr_IE_kg_m2 if known else self.stderr_IE_per_input_unit,
               "band_rad_s": list(self.band_rad_s),
               "units": {"IE": "kg m^2" if known else f"({self.input} unit) s^2/rad, per unit of input",
                         "band_rad_s": "rad/s"},
               "per_unit": not known, "input": self.input, "output": self.output,
               "input_gain": self.input_gain if known else None, "n_lines": self.n_lines,
               "rms_residual_db": self.rms_residual_db, "source": self.source}
        if math.isfinite(self.b_Nm_s_per_rad):
            out["b"] = self.b_Nm_s_per_rad
        if self.per_unit_note:
            out["note"] = self.per_unit_note
        return out


@dataclasses.dataclass(frozen=True)
class TwoMassFit(Result):
    """Rigid body times an anti-resonance/resonance pair, fitted to |H| (per unit of input)."""

    kind = "two_mass_fit"
    J_per_input_unit: float
    rigid_level_per_input_unit: float       # 1/J: |H| w^2 at low frequency
    fz_Hz: float
    zeta_z: float
    fp_Hz: float
    zeta_p: float
    stderr: dict[str, float]
    rms_residual_db: float
    band_rad_s: tuple[float, float]
    w_rad_s: tuple[float, ...]
    mag_db: tuple[float, ...]
    source: str = ""

    def model(self, w) -> np.ndarray:
        """The fitted response at w [rad/s]."""
        s = 1j * np.asarray(w, float)
        wz, wp = 2 * math.pi * self.fz_Hz, 2 * math.pi * self.fp_Hz
        num = s**2 / wz**2 + 2 * self.zeta_z * s / wz + 1
        den = s**2 / wp**2 + 2 * self.zeta_p * s / wp + 1
        return num / den / (self.J_per_input_unit * s**2)


def _band_mask(frf: Frf, band, coherence_min):
    w = np.asarray(frf.w_rad_s, float)
    m = np.isfinite(frf.response) & (np.abs(frf.response) > 0) & (w > 0)
    if band is not None:
        lo, hi = float(band[0]), float(band[1])
        if not lo < hi:
            raise InputError(f"band: found [{lo:g}, {hi:g}] rad/s, expected lo < hi")
        m &= (w >= lo) & (w <= hi)
    if frf.coherence is not None and coherence_min > 0:
        m &= np.asarray(frf.coherence, float) >= coherence_min
    return m


def fit_inertia(frf: Frf, band: tuple[float, float] | None = None, coherence_min: float = 0.8,
                input_gain: float | None = None, viscous: bool = False, lag_s: float = 0.0,
                input_name: str | None = None) -> InertiaFit:
    """Fit 1/(I_E s^2) (or 1/(I_E s^2 + b s)) to an FRF in log magnitude.

    Parameters
    ----------
    frf : Frf
        Response from the input (torque, or a current) to the motor angle [rad].
    band : (lo, hi), optional
        Lines to use [rad/s]; default all lines with coherence >= ``coherence_min``.
    coherence_min : float
        Lines with lower coherence are left out (ignored when the FRF has none).
    input_gain : float, optional
        N m per unit of the input; default 1 when the input is a torque column,
        else unknown (the result is then per unit of input).
    viscous : bool
        Fit 1/(I_E s^2 + b s) (b [N m s/rad]) instead of the pure rigid body.
    lag_s : float
        Known first-order current-loop lag between input and torque [s].
    input_name : str, optional
        Name of the input (default the FRF's metadata ``input``).

    Returns
    -------
    InertiaFit

    Examples
    --------
    >>> w = np.geomspace(10, 300, 30)
    >>> frf = Frf(w, 1 / (4.255e-4 * (1j * w) ** 2), np.ones(30), {"input": "tau_m"})
    >>> fit = fit_inertia(frf)
    >>> round(fit.IE_kg_m2, 10), fit.band_rad_s == (10.0, 300.0)
    (0.0004255, True)
    """
    from scipy.optimize import least_squares

    name = frf.source or "FRF"
    inp = input_name or str(frf.metadata.get("input", "")).strip() or "input"
    out = str(frf.metadata.get("output", "")).strip() or "output"
    if input_gain is None:
        known = inp in TORQUE_INPUTS
        gain = 1.0
    else:
        if not (math.isfinite(input_gain) and input_gain > 0):
            raise InputError(f"input_gain: found {input_gain!r}, expected a positive number "
                             "(N m per unit of the logged input)")
        known, gain = True, float(input_gain)
    m = _band_mask(frf, band, coherence_min)
    n = int(m.sum())
    if n < (3 if viscous else 2):
        coh = "" if frf.coherence is None else f" with coherence >= {coherence_min:g}"
        raise IdentificationError(f"{name}: {n} line(s){coh} in the band; missing excitation: the "
                                  "inertia fit needs at least 2 coherent lines (3 with viscous)")
    w = np.asarray(frf.w_rad_s, float)[m]
    h = np.asarray(frf.response)[m]
    lag_mag = np.sqrt(1 + (w * lag_s) ** 2)
    # log|H| = -log(I) - 2 log(w) - log|1 + j w tau|  (rigid body, linear in log I)
    y = np.log(np.abs(h)) + np.log(lag_mag)
    if not viscous:
        z = -y - 2 * np.log(w)                   # = log I per line
        log_i = float(np.mean(z))
        r = z - log_i
        s2 = float(np.sum(r**2)) / max(n - 1, 1)
        se_log = math.sqrt(s2 / n)
        ie_u = math.exp(log_i)
        se_u = ie_u * se_log
        b, se_b = float("nan"), float("nan")
        rms = float(np.sqrt(np.mean(r**2)))
    else:
        i0 = math.exp(float(np.mean(-y - 2 * np.log(w))))

        def resid(x):
            ii, bb = math.exp(x[0]), x[1]
            return y + np.log(np.abs(ii * (1j * w) ** 2 + bb * i0 * w.mean() * 1j * w))

        # |I s^2 + b s| is flat in b at b = 0: start inside b > 0 (the physical side)
        sol = least_squares(resid, [math.log(i0), 0.1], bounds=([-np.inf, 0.0], [np.inf, np.inf]),
                            method="trf", x_scale=[1.0, 0.1])
        r = sol.fun
        s2 = float(np.sum(r**2)) / max(n - 2, 1)
        cov = s2 * np.linalg.pinv(sol.jac.T @ sol.jac)
        ie_u = math.exp(sol.x[0])
        se_u = ie_u * math.sqrt(abs(cov[0, 0]))
        b = float(sol.x[1] * i0 * w.mean()) * gain
        se_b = float(math.sqrt(abs(cov[1, 1])) * i0 * w.mean()) * gain
        rms = float(np.sqrt(np.mean(r**2)))
    # a rigid body falls at 40 dB/decade: a response that does not (a closed-loop FRF, a
    # spring test) cannot give an inertia, however well a line fits it
    slope = float(np.polyfit(np.log10(w), 20 * np.log10(np.abs(frf.response[m])), 1)[0])
    if not -60.0 <= slope <= -20.0:
        raise IdentificationError(
            f"{frf.source or 'FRF'}: the response {inp} -> {out} falls at {-slope:.1f} dB/decade over "
            f"{w.min():.3g} to {w.max():.3g} rad/s; expected about 40 dB/decade (a rigid body "
            "1/(I_E s^2)): give an open-loop torque -> motor angle log or FRF")
    note = "" if known else (f"input '{inp}' is not a torque and no input_gain was given: IE is per "
                             f"unit of input ({inp} unit s^2/rad); give input_gain (N m per unit) for kg m^2")
    mags = 20 * np.log10(np.abs(frf.response))
    return InertiaFit(
        IE_kg_m2=ie_u * gain if known else float("nan"), IE_per_input_unit=ie_u,
        stderr_IE_kg_m2=se_u * gain if known else float("nan"), stderr_IE_per_input_unit=se_u,
        b_Nm_s_per_rad=b, stderr_b_Nm_s_per_rad=se_b,
        band_rad_s=(float(w.min()), float(w.max())), n_lines=n, coherence_min=float(coherence_min),
        rms_residual_db=rms * 20 / math.log(10), input=inp, output=out, input_gain=gain,
        input_gain_known=known, lag_s=float(lag_s), per_unit_note=note,
        w_rad_s=tuple(map(float, frf.w_rad_s)), mag_db=tuple(map(float, mags)),
        phase_deg=tuple(map(float, np.degrees(np.angle(frf.response)))),
        coherence=tuple(map(float, frf.coherence)) if frf.coherence is not None else (),
        used=tuple(bool(v) for v in m), source=frf.source)


def inertia_frf(source: str | Path | Log | Frf, input: str | None = None, output: str | None = None,
                nperseg: int | None = None, period_samples: int | None = None,
                drop_last: bool = False, skip_periods: int | None = None) -> Frf:
    """The open-loop FRF of an inertia test: read from an FRF file, or estimated from a log.

    A log with ``period_samples`` (metadata or argument) is averaged over periods
    (first period skipped as a transient unless ``skip_periods`` says otherwise,
    drift removed); any other log by Welch H1. ``input``/``output`` default to
    ``tau_m`` and ``theta_m``.
    """
    if isinstance(source, Frf):
        return source
    if not isinstance(source, Log):
        path = Path(source)
        if not path.exists():
            raise InputError(f"{path}: no such file")
        if is_frf_file(path):
            return frf_from_file_or_log(path)
        from ..io import read_log

        source = read_log(path, validate=_have_validator())
    log = source
    u, y, period_samples = signals_and_period(log, input, output, period_samples)
    if period_samples:
        n_per = log.n_samples // int(period_samples)
        skip = (1 if n_per - int(drop_last) > 2 else 0) if skip_periods is None else int(skip_periods)
        frf = mean_periodic_frf(log, u, y, int(period_samples), drop_last=drop_last, skip_periods=skip,
                                detrend=True)
    else:
        frf = h1_frf(log, u, y, nperseg=nperseg)
    return frf


def identify_inertia(source: str | Path | Log | Frf, input_gain: float | None = None,
                     band: tuple[float, float] | None = None, coherence_min: float = 0.8,
                     viscous: bool = False, lag_s: float | None = None, input: str | None = None,
                     output: str | None = None, period_samples: int | None = None,
                     drop_last: bool = False) -> InertiaFit:
    """I_E from an open-loop log (FRF estimated first) or an FRF file; see :func:`fit_inertia`.

    ``lag_s`` defaults to the log's ``rig_current_lag_s`` metadata, else 0.
    """
    frf = inertia_frf(source, input=input, output=output, period_samples=period_samples,
                      drop_last=drop_last)
    if lag_s is None:
        try:
            lag_s = float(frf.metadata.get("rig_current_lag_s", 0.0))
        except ValueError:
            lag_s = 0.0
        if isinstance(source, Log) and "rig_current_lag_s" in source.metadata:
            lag_s = float(source.metadata["rig_current_lag_s"])
    return fit_inertia(frf, band=band, coherence_min=coherence_min, input_gain=input_gain,
                       viscous=viscous, lag_s=float(lag_s))


def rigid_body_level(frf: Frf, band_rad_s: tuple[float, float]) -> float:
    """Mean of |H| w^2 over the band (the rigid-body level 1/J, per unit of input)."""
    m = _band_mask(frf, band_rad_s, 0.0)
    if not m.any():
        raise IdentificationError(f"{frf.source or 'FRF'}: no line in [{band_rad_s[0]:g}, {band_rad_s[1]:g}] rad/s")
    return float(np.mean(np.abs(frf.response[m]) * frf.w_rad_s[m] ** 2))


def fit_two_mass(frf: Frf, band_rad_s: tuple[float, float], coherence_min: float = 0.0) -> TwoMassFit:
    """Fit (1/(J s^2)) (anti-resonance)/(resonance) to |H| in log magnitude over the band.

    Starting values: 1/J the level of |H| w^2 at the lowest lines, the anti-resonance
    and resonance at the minimum and maximum of |H| w^2, damping ratios 0.1.
    """
    from scipy.optimize import least_squares

    m = _band_mask(frf, band_rad_s, coherence_min)
    if m.sum() < 8:
        raise IdentificationError(f"{frf.source or 'FRF'}: {int(m.sum())} lines in the band; the two-mass "
                                  "fit needs at least 8")
    w = np.asarray(frf.w_rad_s, float)[m]
    h = np.abs(np.asarray(frf.response)[m])
    g = h * w**2
    k = max(3, w.size // 20)
    lvl0 = float(np.mean(g[:k]))
    wz0, wp0 = float(w[np.argmin(g)]), float(w[np.argmax(g)])
    if wz0 >= wp0:
        raise IdentificationError(f"{frf.source or 'FRF'}: the minimum of |H| w^2 ({wz0:.3g} rad/s) is not "
                                  f"below its maximum ({wp0:.3g} rad/s); no anti-resonance/resonance pair")

    def model(x):
        lvl, wz, zz, wp, zp = math.exp(x[0]), math.exp(x[1]), math.exp(x[2]), math.exp(x[3]), math.exp(x[4])
        s = 1j * w
        return lvl * (s**2 / wz**2 + 2 * zz * s / wz + 1) / (s**2 / wp**2 + 2 * zp * s / wp + 1) / s**2

    def resid(x):
        return np.log(np.abs(model(x))) - np.log(h)

    best = None
    for z0 in (0.03, 0.1, 0.3):
        x0 = np.log([lvl0, wz0, z0, wp0, z0])
        sol = least_squares(resid, x0, method="lm")
        if best is None or sol.cost < best.cost:
            best = sol
    x = best.x
    r = best.fun
    n = r.size
    s2 = float(np.sum(r**2)) / max(n - 5, 1)
    cov = s2 * np.linalg.pinv(best.jac.T @ best.jac)
    se_log = np.sqrt(np.abs(np.diag(cov)))
    vals = np.exp(x)
    lvl, wz, zz, wp, zp = vals
    se = vals * se_log        # delta method on the log parameters
    return TwoMassFit(
        J_per_input_unit=float(1 / lvl), rigid_level_per_input_unit=float(lvl),
        fz_Hz=float(wz / (2 * math.pi)), zeta_z=float(zz), fp_Hz=float(wp / (2 * math.pi)), zeta_p=float(zp),
        stderr={"rigid_level_per_input_unit": float(se[0]), "fz_Hz": float(se[1] / (2 * math.pi)),
                "zeta_z": float(se[2]), "fp_Hz": float(se[3] / (2 * math.pi)), "zeta_p": float(se[4]),
                "J_per_input_unit": float(se[0] / lvl**2)},
        rms_residual_db=float(np.sqrt(np.mean(r**2)) * 20 / math.log(10)),
        band_rad_s=(float(w.min()), float(w.max())), w_rad_s=tuple(map(float, w)),
        mag_db=tuple(map(float, 20 * np.log10(h))), source=frf.source)
