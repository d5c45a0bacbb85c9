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
from scipy.optimize import least_squares

from ..diagnostics import warn
from ..errors import IdentificationError, InputError
from ..io import Frf, Log
from ..results import Result
from ..units import db, power_db
from .frf import frf_from_file_or_log

#: the input columns that are torques [N m] (input_gain 1 unless given)
TORQUE_INPUTS = ("tau_m", "tau_d", "tau_o")
#: bound on the RMS log-magnitude residual of the rigid-body fit [dB]: above it the fit warns
#: (a rigid body fitted where it holds leaves well under 1 dB: 0.05-0.3 dB on the bench logs)
RESIDUAL_BOUND_DB = 1.0
#: a departure of |H| w^2 from its low-frequency level by more than this [dB] is a mode
#: (anti-resonance or resonance of a compliant drive), not a rigid body
MODE_DB = 6.0
#: the automatic band keeps the lines, from the lowest up, whose |H| w^2 stays within this of
#: the low-frequency level [dB], and at most half the first mode's frequency
FLAT_DB = 0.5


class InertiaFitWarning(UserWarning):
    """The rigid-body fit is poor (residual above :data:`RESIDUAL_BOUND_DB`) or the band was cut."""


def _running_median(x: np.ndarray, k: int = 5) -> np.ndarray:
    h = k // 2
    return np.array([np.median(x[max(0, i - h):i + h + 1]) for i in range(x.size)])


def first_mode(w: np.ndarray, level_db: np.ndarray) -> tuple[int | None, float, int]:
    """The first mode of a rigid-body response, from 20 log10(|H| w^2) at increasing w.

    Returns ``(i_mode, l0_db, j_flat)``: the index of the first mode (the extreme of the
    first excursion of the smoothed level beyond :data:`MODE_DB` from its low-frequency
    value ``l0_db``, the median of the 5 lowest lines), None when there is none, and the
    last index up to which the level stays within :data:`FLAT_DB` of ``l0_db``.
    """
    d = _running_median(np.asarray(level_db, float))
    l0 = float(np.median(d[:min(5, d.size)]))
    dev = np.abs(d - l0)
    out = np.flatnonzero(dev > FLAT_DB)
    j_flat = int(out[0]) - 1 if out.size else d.size - 1
    big = np.flatnonzero(dev > MODE_DB)
    if not big.size:
        return None, l0, j_flat
    i0 = int(big[0])
    i1 = i0
    while i1 + 1 < d.size and dev[i1 + 1] > MODE_DB:
        i1 += 1
    raw = np.abs(np.asarray(level_db, float) - l0)     # the extreme of the unsmoothed level
    lo, hi = max(0, i0 - 2), min(d.size, i1 + 3)
    return lo + int(np.argmax(raw[lo:hi])), l0, j_flat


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
    #: effective (extended) inertia I_E [kg m^2]; NaN when the input gain is unknown
    IE_kg_m2: float
    #: 1/(|H| w^2) per unit of input: I_E when the input is a torque
    IE_per_input_unit: float
    stderr_IE_kg_m2: float
    stderr_IE_per_input_unit: float
    #: viscous term b of 1/(I_E s^2 + b s) [N m s/rad]; NaN: not fitted (fit_inertia's
    #: viscous=False, the default: a rigid body)
    b_Nm_s_per_rad: float
    stderr_b_Nm_s_per_rad: float
    band_rad_s: tuple[float, float]
    #: FRF lines the fit used
    n_lines: int
    #: lowest coherence a line needs to be used
    coherence_min: float
    #: RMS of 20 log10(|H_meas|/|H_model|) over the lines used [dB]
    rms_residual_db: float
    #: the log column of the input (a torque, or a command with input_gain)
    input: str
    #: the log column of the output (motor angle)
    output: str
    #: N m per unit of input (1 for a torque input)
    input_gain: float
    #: whether the input gain is known (else I_E is per unit of input)
    input_gain_known: bool
    #: the current-loop lag in the model [s]
    lag_s: float
    #: why I_E is per unit of input, when it is
    per_unit_note: str
    w_rad_s: tuple[float, ...]
    mag_db: tuple[float, ...]
    phase_deg: tuple[float, ...]
    coherence: tuple[float, ...]
    used: tuple[bool, ...]
    #: the log
    source: str = ""
    #: how the band was chosen
    band_source: str = "given"
    first_mode_rad_s: float = float("nan")
    diagnostics: tuple[str, ...] = ()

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
        mode = self.first_mode_rad_s if math.isfinite(self.first_mode_rad_s) else None
        out.update(band_source=self.band_source, first_mode_rad_s=mode, residual_bound_db=RESIDUAL_BOUND_DB,
                   diagnostics=list(self.diagnostics))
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
    input: str = ""
    output: str = ""
    input_gain: float = 1.0
    input_gain_known: bool = False
    band_source: str = "given"
    diagnostics: tuple[str, ...] = ()

    def model(self, w) -> np.ndarray:
        """The fitted response at w [rad/s]."""
        s = 1j * np.asarray(w, float)
        wz, wp = 2 * math.pi * self.fz_Hz, 2 * math.pi * self.fp_Hz
        num = s**2 / wz**2 + 2 * self.zeta_z * s / wz + 1
        den = s**2 / wp**2 + 2 * self.zeta_p * s / wp + 1
        return num / den / (self.J_per_input_unit * s**2)

    def summary(self) -> dict:
        """The CLI's JSON (``identify two-mass``): rigid level, J, the mode pair, stderr, diagnostics."""
        known, g, se = self.input_gain_known, self.input_gain, self.stderr
        unit = f"({self.input or 'input'} unit)"
        return {"rigid_level": self.rigid_level_per_input_unit,
                "J": self.J_per_input_unit * g if known else self.J_per_input_unit,
                "fz_Hz": self.fz_Hz, "zeta_z": self.zeta_z, "fp_Hz": self.fp_Hz, "zeta_p": self.zeta_p,
                "wz_rad_s": 2 * math.pi * self.fz_Hz, "wp_rad_s": 2 * math.pi * self.fp_Hz,
                "stderr": {"rigid_level": se["rigid_level_per_input_unit"],
                           "J": se["J_per_input_unit"] * (g if known else 1.0),
                           "fz_Hz": se["fz_Hz"], "zeta_z": se["zeta_z"], "fp_Hz": se["fp_Hz"],
                           "zeta_p": se["zeta_p"], "wz_rad_s": 2 * math.pi * se["fz_Hz"],
                           "wp_rad_s": 2 * math.pi * se["fp_Hz"]},
                "units": {"rigid_level": f"rad/s^2 per {unit}: |H| w^2 below the anti-resonance, 1/J",
                          "J": "kg m^2" if known else f"{unit} s^2/rad, per unit of input",
                          "fz_Hz": "Hz (anti-resonance)", "fp_Hz": "Hz (resonance)",
                          "zeta_z": "1", "zeta_p": "1", "band_rad_s": "rad/s"},
                "per_unit": not known, "input": self.input, "output": self.output,
                "input_gain": g if known else None, "band_rad_s": list(self.band_rad_s),
                "band_source": self.band_source, "n_lines": len(self.w_rad_s),
                "rms_residual_db": self.rms_residual_db, "residual_bound_db": RESIDUAL_BOUND_DB,
                "source": self.source, "diagnostics": list(self.diagnostics)}


def _input_gain(inp: str, input_gain: float | None) -> tuple[bool, float]:
    """(known, N m per unit of the input): given, else 1 and known for a torque input."""
    if input_gain is None:
        return inp in TORQUE_INPUTS, 1.0
    if not (math.isfinite(input_gain) and input_gain > 0):
        raise InputError(f"input_gain: found {input_gain!r}, expected a positive number "
                         "(N m per unit of the logged input)")
    return True, float(input_gain)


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


def _automatic_band(frf: Frf, m, lag_s: float, need: int, name: str, inp: str, out: str,
                    diagnostics: list[str]):
    """The rigid-body band of :func:`fit_inertia` (its ``band`` docs): the lines of ``m`` kept, the
    band's source and the first mode [rad/s] (nan: none); a note on a mode to ``diagnostics``."""
    idx = np.flatnonzero(m)
    wa = np.asarray(frf.w_rad_s, float)[idx]
    order = np.argsort(wa)
    idx, wa = idx[order], wa[order]
    ga = db(np.asarray(frf.response)[idx] * wa**2) + power_db(1 + (wa * lag_s) ** 2)
    i_mode, _, j_flat = first_mode(wa, ga)
    if i_mode is None:
        return m, "coherent lines (no mode found)", float("nan")
    mode_w = float(wa[i_mode])
    kind = "anti-resonance" if ga[i_mode] < np.median(ga[:min(5, ga.size)]) else "resonance"
    at = f"{'an' if kind[0] == 'a' else 'a'} {kind}"
    keep = (np.arange(wa.size) <= j_flat) & (wa <= mode_w / 2)
    if int(keep.sum()) < need:
        raise IdentificationError(
            f"{name}: the response {inp} -> {out} has {at} at {mode_w:.4g} rad/s "
            f"({mode_w / (2 * math.pi):.4g} Hz) and {int(keep.sum())} coherent line(s) below it "
            f"where |H| w^2 is flat within {FLAT_DB:g} dB; a rigid body needs at least {need}: "
            "excite lower frequencies, give --band, or fit the two-mass model "
            "(rsea-design identify two-mass)")
    m = np.zeros_like(m)
    m[idx[keep]] = True
    diagnostics.append(
        f"{name}: |H| w^2 of {inp} -> {out} departs by more than {MODE_DB:g} dB from a rigid "
        f"body at {at} near {mode_w:.4g} rad/s ({mode_w / (2 * math.pi):.4g} Hz): a compliant "
        f"drive; the rigid body is fitted at {float(wa[keep].min()):.4g} to "
        f"{float(wa[keep].max()):.4g} rad/s ({int(m.sum())} lines) only; for the modes use "
        "'rsea-design identify two-mass'")
    return m, (f"automatic: below the first {kind} at {mode_w:.4g} rad/s, where |H| w^2 "
               f"is within {FLAT_DB:g} dB of its low-frequency level"), mode_w


def _rigid_fit(w, y):
    """1/(I s^2) to y = log|H| + log|lag| per line: (I, stderr, b, stderr b (nan), rms in log)."""
    n = w.size
    z = -y - 2 * np.log(w)                   # = log I per line
    log_i = float(np.mean(z))
    r = z - log_i
    s2 = float(np.sum(r**2)) / max(n - 1, 1)
    ie_u = math.exp(log_i)
    return ie_u, ie_u * math.sqrt(s2 / n), float("nan"), float("nan"), float(np.sqrt(np.mean(r**2)))


def _viscous_fit(w, y):
    """1/(I s^2 + b s) to y (as :func:`_rigid_fit`; b per unit of input)."""
    i0 = math.exp(float(np.mean(-y - 2 * np.log(w))))

    def resid(x):
        ii, bb = math.exp(x[0]), x[1]
        return y + np.log(np.abs(ii * (1j * w) ** 2 + bb * i0 * w.mean() * 1j * w))

    # |I s^2 + b s| is flat in b at b = 0: start inside b > 0 (the physical side)
    sol = least_squares(resid, [math.log(i0), 0.1], bounds=([-np.inf, 0.0], [np.inf, np.inf]),
                        method="trf", x_scale=[1.0, 0.1])
    r = sol.fun
    s2 = float(np.sum(r**2)) / max(w.size - 2, 1)
    cov = s2 * np.linalg.pinv(sol.jac.T @ sol.jac)
    ie_u = math.exp(sol.x[0])
    return (ie_u, ie_u * math.sqrt(abs(cov[0, 0])), float(sol.x[1] * i0 * w.mean()),
            float(math.sqrt(abs(cov[1, 1])) * i0 * w.mean()), float(np.sqrt(np.mean(r**2))))


def fit_inertia(frf: Frf, band: tuple[float, float] | None = None, coherence_min: float = 0.8,
                input_gain: float | None = None, viscous: bool = False, lag_s: float = 0.0,
                input_name: str | None = None) -> InertiaFit:
    """Fit 1/(I_E s^2) (or 1/(I_E s^2 + b s)) to an FRF in log magnitude.

    Parameters
    ----------
    frf : Frf
        Response from the input (torque, or a current) to the motor angle [rad].
    band : (lo, hi), optional
        Lines to use [rad/s]. Default: the rigid-body band, found from the lines with
        coherence >= ``coherence_min``: all of them when |H| w^2 shows no mode (no
        departure beyond :data:`MODE_DB` from its low-frequency level); else the lines
        from the lowest up that stay within :data:`FLAT_DB` of that level and below half
        the first mode (anti-resonance or resonance; a warning says so).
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
    name = frf.source or "FRF"
    inp = input_name or str(frf.metadata.get("input", "")).strip() or "input"
    out = str(frf.metadata.get("output", "")).strip() or "output"
    known, gain = _input_gain(inp, input_gain)
    m = _band_mask(frf, band, coherence_min)
    n = int(m.sum())
    if n < (3 if viscous else 2):
        coh = "" if frf.coherence is None else f" with coherence >= {coherence_min:g}"
        raise IdentificationError(f"{name}: {n} line(s){coh} in the band; missing excitation: the "
                                  "inertia fit needs at least 2 coherent lines (3 with viscous)")
    # a rigid body falls at 40 dB/decade: a response that does not (a closed-loop FRF, a
    # spring test) cannot give an inertia, however well a line fits it
    wm = np.asarray(frf.w_rad_s, float)[m]
    slope = float(np.polyfit(np.log10(wm), db(frf.response[m]), 1)[0])
    if not -60.0 <= slope <= -20.0:
        raise IdentificationError(
            f"{frf.source or 'FRF'}: the response {inp} -> {out} falls at {-slope:.1f} dB/decade over "
            f"{wm.min():.3g} to {wm.max():.3g} rad/s; expected about 40 dB/decade (a rigid body "
            "1/(I_E s^2)): give an open-loop torque -> motor angle log or FRF")
    diagnostics: list[str] = []
    band_source, mode_w = "given", float("nan")
    if band is None:
        m, band_source, mode_w = _automatic_band(frf, m, lag_s, 3 if viscous else 2, name, inp, out, diagnostics)
        n = int(m.sum())
    w = np.asarray(frf.w_rad_s, float)[m]
    h = np.asarray(frf.response)[m]
    # log|H| = -log(I) - 2 log(w) - log|1 + j w tau|  (rigid body, linear in log I)
    y = np.log(np.abs(h)) + np.log(np.sqrt(1 + (w * lag_s) ** 2))
    ie_u, se_u, b, se_b, rms = (_viscous_fit if viscous else _rigid_fit)(w, y)
    b, se_b = b * gain, se_b * gain
    note = "" if known else (f"input '{inp}' is not a torque and no input_gain was given: IE is per "
                             f"unit of input ({inp} unit s^2/rad); give input_gain (N m per unit) for kg m^2")
    rms_db = rms * 20 / math.log(10)
    if rms_db > RESIDUAL_BOUND_DB:
        diagnostics.append(
            f"{name}: rms residual {rms_db:.3g} dB of the rigid-body fit over {w.min():.4g} to "
            f"{w.max():.4g} rad/s exceeds {RESIDUAL_BOUND_DB:g} dB: the response is not 1/(IE s^2) "
            "there and IE (with its stderr) is not to be trusted; give --band where |H| w^2 is flat")
    for d in diagnostics:
        warn(d, InertiaFitWarning)
    return InertiaFit(
        IE_kg_m2=ie_u * gain if known else float("nan"), IE_per_input_unit=ie_u,
        stderr_IE_kg_m2=se_u * gain if known else float("nan"), stderr_IE_per_input_unit=se_u,
        b_Nm_s_per_rad=b, stderr_b_Nm_s_per_rad=se_b,
        band_rad_s=(float(w.min()), float(w.max())), n_lines=n, coherence_min=float(coherence_min),
        rms_residual_db=rms_db, input=inp, output=out, input_gain=gain,
        input_gain_known=known, lag_s=float(lag_s), per_unit_note=note,
        w_rad_s=tuple(map(float, frf.w_rad_s)), mag_db=tuple(map(float, db(frf.response))),
        phase_deg=tuple(map(float, np.degrees(np.angle(frf.response)))),
        coherence=tuple(map(float, frf.coherence)) if frf.coherence is not None else (),
        used=tuple(bool(v) for v in m), source=frf.source, band_source=band_source,
        first_mode_rad_s=mode_w, diagnostics=tuple(diagnostics))


def inertia_frf(source: str | Path | Log | Frf, input: str | None = None, output: str | None = None,
                nperseg: int | None = None, period_samples: int | None = None,
                drop_last: bool = False) -> Frf:
    """The open-loop FRF of an inertia test: an Frf as it is, else read from an FRF file or
    estimated from a log (:func:`~rsea_design.identify.frf.frf_from_file_or_log`: a periodic
    log averaged over its periods, any other by Welch H1; ``input``/``output`` default to
    ``tau_m`` and ``theta_m``)."""
    if isinstance(source, Frf):
        return source
    return frf_from_file_or_log(source, input=input, output=output, nperseg=nperseg,
                                period_samples=period_samples, drop_last=drop_last)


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


def two_mass_band(frf: Frf, coherence_min: float = 0.8) -> tuple[float, float]:
    """The band of a two-mass fit: the coherent lines up to twice the first resonance.

    The first resonance is the maximum of |H| w^2 after its first anti-resonance (found as
    in :func:`first_mode`); a response with no anti-resonance is refused.
    """
    name = frf.source or "FRF"
    m = _band_mask(frf, None, coherence_min)
    w = np.asarray(frf.w_rad_s, float)[m]
    if w.size < 8:
        raise IdentificationError(f"{name}: {w.size} line(s) with coherence >= {coherence_min:g}; the "
                                  "two-mass fit needs at least 8")
    order = np.argsort(w)
    w = w[order]
    g = db(np.asarray(frf.response)[m][order] * w**2)
    i_mode, l0, _ = first_mode(w, g)
    if i_mode is None or g[i_mode] > l0:
        what = ("no mode: |H| w^2 stays within "
                f"{MODE_DB:g} dB of its low-frequency level (a rigid body: use 'identify inertia')"
                if i_mode is None else f"a resonance at {w[i_mode]:.4g} rad/s before any anti-resonance")
        raise IdentificationError(f"{name}: {what}; expected an anti-resonance followed by a resonance "
                                  "(the motor side of a compliant drive)")
    i_p = i_mode + int(np.argmax(_running_median(g)[i_mode:]))
    if i_p == i_mode:
        raise IdentificationError(f"{name}: an anti-resonance at {w[i_mode]:.4g} rad/s and no resonance "
                                  "above it among the coherent lines; expected the pair")
    return float(w[0]), float(min(w[-1], 2 * w[i_p]))


def identify_two_mass(source: str | Path | Log | Frf, band: tuple[float, float] | None = None,
                      coherence_min: float = 0.8, input_gain: float | None = None,
                      input: str | None = None, output: str | None = None) -> TwoMassFit:
    """The two-mass fit (:func:`fit_two_mass`) of an open-loop log or FRF file.

    ``band`` defaults to :func:`two_mass_band` (coherent lines up to twice the first resonance).
    ``input_gain`` (N m per unit of input; default 1 for a torque input) gives J in kg m^2.
    """
    frf = inertia_frf(source, input=input, output=output)
    inp = input or str(frf.metadata.get("input", "")).strip() or "input"
    out = str(frf.metadata.get("output", "")).strip() or output or "output"
    known, gain = _input_gain(inp, input_gain)
    src = "given"
    if band is None:
        band = two_mass_band(frf, coherence_min)
        src = "automatic: the coherent lines up to twice the first resonance"
    fit = fit_two_mass(frf, band, coherence_min=coherence_min)
    return dataclasses.replace(fit, input=inp, output=out, input_gain=gain, input_gain_known=known,
                               band_source=src)


def fit_two_mass(frf: Frf, band_rad_s: tuple[float, float], coherence_min: float = 0.0) -> TwoMassFit:
    """Fit (1/(J s^2)) (anti-resonance)/(resonance) to |H| in log magnitude over the band.

    Starting values: 1/J the level of |H| w^2 at the lowest lines, the anti-resonance
    and resonance at the minimum and maximum of |H| w^2, damping ratios 0.1. An RMS
    residual above :data:`RESIDUAL_BOUND_DB` is reported in ``diagnostics`` (and warned).
    """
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
    rms_db = float(np.sqrt(np.mean(r**2)) * 20 / math.log(10))
    diagnostics = []
    if rms_db > RESIDUAL_BOUND_DB:
        diagnostics.append(f"{frf.source or 'FRF'}: rms residual {rms_db:.3g} dB of the two-mass fit over "
                           f"{w.min():.4g} to {w.max():.4g} rad/s exceeds {RESIDUAL_BOUND_DB:g} dB: the "
                           "response is not one anti-resonance/resonance pair there (another mode, "
                           "noise); narrow the band")
    for d in diagnostics:
        warn(d, InertiaFitWarning)
    return TwoMassFit(
        J_per_input_unit=float(1 / lvl), rigid_level_per_input_unit=float(lvl),
        fz_Hz=float(wz / (2 * math.pi)), zeta_z=float(zz), fp_Hz=float(wp / (2 * math.pi)), zeta_p=float(zp),
        stderr={"rigid_level_per_input_unit": float(se[0]), "fz_Hz": float(se[1] / (2 * math.pi)),
                "zeta_z": float(se[2]), "fp_Hz": float(se[3] / (2 * math.pi)), "zeta_p": float(se[4]),
                "J_per_input_unit": float(se[0] / lvl**2)},
        rms_residual_db=rms_db,
        band_rad_s=(float(w.min()), float(w.max())), w_rad_s=tuple(map(float, w)),
        mag_db=tuple(map(float, db(h))), source=frf.source,
        input=str(frf.metadata.get("input", "")), output=str(frf.metadata.get("output", "")),
        diagnostics=tuple(diagnostics))
