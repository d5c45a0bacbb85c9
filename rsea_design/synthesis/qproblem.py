"""The Q problem, stated once (the "Ocp" of the Q filter): with G = 1 + W Delta, ||Delta|| < 1,
the Q loop is robustly stable if |W Q| < 1 [TMECH12]; a margin of M dB asks |W Q| <= 10^(-M/20),
and max_i |(G_i/G_nom - 1) Q| <= 10^(-M/20) on the measured lines. :class:`QProblem` holds W,
the FRFs, the margin, the |Q| peak cap, the passband floors, the objective and the grids.
Parameterized by :mod:`.qparam`, solved by :mod:`.qsolve`, checked by :mod:`.qfilter`'s ``verify_q``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from scipy.optimize import brentq

from .. import LazyModule, units
from ..errors import ConfigError, SynthesisError, did_you_mean
from ..io import as_frfs
from ..uncertainty.envelope import uncertainty_envelope

control = LazyModule("control")   # python-control loads on first use

#: default frequency grid of the constraint [rad/s] (min, max, points)
DEFAULT_GRID = (1e-2, 1e4, 300)
#: default human-motion band [rad/s]
DEFAULT_BAND = (0.1, 30.0)
#: accepted objectives of the Q problem
OBJECTIVES = ("bandwidth", "band")
#: relative frequencies r_k at which |Q(j w_b r_k)| >= -3 dB is imposed (bandwidth mode)
PASSBAND_FRACTIONS = np.logspace(-3, 0, 40)
#: the dense fractions on which the passband is verified (an order-4 optimum dipped below -3 dB
#: between the 40: 39.6 rad/s for w_b = 48.3); its dips become constraint points
PASSBAND_DENSE = np.logspace(-3, 0, 3000)
#: the verification grid is this many times denser than the constraint grid
DENSE_FACTOR = 10


# --------------------------------------------------------------------------- inputs

def weight_tf(weight) -> control.TransferFunction | None:
    """W(s) from (num, den), an object with ``num``/``den`` (UncertaintyWeight), a dict or a TF."""
    if weight is None:
        return None
    if isinstance(weight, control.TransferFunction):
        return weight
    if isinstance(weight, dict):
        if "num" not in weight or "den" not in weight:
            raise ConfigError(f"uncertainty weight: expected keys 'num' and 'den', found {sorted(weight)}")
        num, den = weight["num"], weight["den"]
    elif hasattr(weight, "num") and hasattr(weight, "den"):
        num, den = weight.num, weight.den
    else:
        num, den = weight
    num = np.atleast_1d(np.asarray(num, dtype=float))
    den = np.atleast_1d(np.asarray(den, dtype=float))
    if not (np.all(np.isfinite(num)) and np.all(np.isfinite(den))) or not np.any(den):
        raise ConfigError("uncertainty weight: num/den must be finite numbers, den not all zero")
    if len(np.trim_zeros(num, "f")) > len(np.trim_zeros(den, "f")):
        raise ConfigError(f"uncertainty weight: improper W(s) (num {list(num)}, den {list(den)}); "
                          "expected deg num <= deg den")
    wtf = control.tf(num, den)
    if np.any(np.real(wtf.poles()) >= 0):
        raise ConfigError(f"uncertainty weight: W(s) must be stable; poles {wtf.poles()}")
    return wtf


def measured_envelope(frfs, nominal=1, weight=None) -> tuple[np.ndarray, np.ndarray]:
    """(w, max_i |G_i/G_nom - 1|) of the FRFs: :func:`~rsea_design.uncertainty.uncertainty_envelope`.

    ``nominal``: as the uncertainty stage takes it (1, ``"mean"``, ...); the weight's own
    (:func:`~rsea_design.uncertainty.weight_nominal`) so that W is checked against the envelope
    it was fitted to. None (a measured nominal FRF, which a weight cannot rebuild): the
    envelope recorded in ``weight`` itself.
    """
    if nominal is None:
        w, env = np.asarray(getattr(weight, "w", ()), float), np.asarray(getattr(weight, "envelope", ()), float)
        if not w.size:
            raise SynthesisError("the weight's nominal is a measured FRF and the weight records no "
                                 "envelope: cannot check Q against the FRFs' uncertainty; give the "
                                 "weight JSON that 'rsea-design uncertainty --json' wrote")
        return w, env
    env = uncertainty_envelope(frfs, nominal=nominal, warn=False)
    return np.asarray(env.w_rad_s, dtype=float), np.asarray(env.envelope, dtype=float)


# --------------------------------------------------------------------------- responses

def weight_mag(wtf, w) -> np.ndarray:
    """|W(jw)| on the frequencies ``w`` [rad/s]."""
    return np.abs(np.asarray(wtf(1j * np.asarray(w)), dtype=complex).reshape(-1))


def q_response(num, den, w) -> np.ndarray:
    """Q(jw) of ``num/den`` (descending powers of s) on the frequencies ``w`` [rad/s]."""
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def bandwidth_3db(num, den, w_lo: float = 1e-3, w_hi: float = 1e5) -> float:
    """First frequency [rad/s] where |H(jw)| drops below |H(0)|/sqrt(2) (inf if none up to w_hi)."""
    w = np.logspace(np.log10(w_lo), np.log10(w_hi), 4000)
    h0 = abs(np.polyval(num, 0.0) / np.polyval(den, 0.0))
    mag = np.abs(q_response(num, den, w)) / h0
    below = np.flatnonzero(mag < (1 - 1e-6) / math.sqrt(2))
    if len(below) == 0:
        return math.inf
    i = below[0]
    if i == 0:
        return float(w[0])
    f = lambda x: abs(q_response(num, den, [x])[0]) / h0 - 1 / math.sqrt(2)  # noqa: E731
    return float(brentq(f, w[i - 1], w[i], xtol=1e-10))


def frd_bandwidth_3db(w: np.ndarray, h: np.ndarray) -> float:
    """First measured frequency where |h| falls below -3 dB (log-interpolated); inf if none."""
    mag = np.abs(h)
    below = np.flatnonzero(mag < 1 / math.sqrt(2))
    if len(below) == 0:
        return math.inf
    i = below[0]
    if i == 0:
        return float(w[0])
    l0, l1 = np.log(mag[i - 1]), np.log(mag[i])
    frac = (np.log(1 / math.sqrt(2)) - l0) / (l1 - l0)
    return float(np.exp(np.log(w[i - 1]) + frac * (np.log(w[i]) - np.log(w[i - 1]))))


# --------------------------------------------------------------------------- passband

def passband_violations(num, den, w_b: float, ripple: float) -> np.ndarray:
    """Fractions r (dense grid) at local minima of |Q(j w_b r)| below the passband floor
    (``ripple`` up to w_b/2, -3 dB above)."""
    r = PASSBAND_DENSE
    mag = np.abs(q_response(num, den, w_b * r)) / np.where(r <= 0.5, ripple, math.sqrt(0.5))
    loc = (mag < 1 - 1e-4) & (mag <= np.r_[np.inf, mag[:-1]]) & (mag <= np.r_[mag[1:], np.inf])
    return r[loc]


def passband_ok(num, den, w_b: float, ripple: float) -> bool:
    """Whether the passband floors hold up to ``w_b`` on the dense grid."""
    return passband_violations(num, den, w_b, ripple).size == 0


# --------------------------------------------------------------------------- the problem

def _check_feasible(wtf, frf_w, frf_m, level: float, margin_db: float) -> None:
    """SynthesisError when no unit-DC-gain Q can meet the margin."""
    if wtf is not None:
        w0 = abs(complex(np.asarray(wtf(0j)).reshape(-1)[0]))
        if w0 >= level:
            wg = np.logspace(-4, 4, 2000)
            above = wg[weight_mag(wtf, wg) >= level]
            upto = f" and stays above it up to {above[np.flatnonzero(np.diff(np.r_[above, np.inf]) > above * 0.01)[0]]:.3g} rad/s" if len(above) else ""
            raise SynthesisError(
                f"no Q can meet a {margin_db:g} dB margin: the uncertainty weight |W| is "
                f"{units.db(w0):.2f} dB at 0 rad/s (DC), above -{margin_db:g} dB{upto}; "
                f"every Q with Q(0) = 1 has |Q| -> 1 there, so the best margin any unit-DC-gain Q "
                f"can reach is {-units.db(w0):.2f} dB (approached as its bandwidth goes to 0)")
    if frf_w is not None and len(frf_w):
        m0 = float(frf_m[0])
        if m0 >= level:
            raise SynthesisError(
                f"no Q can meet a {margin_db:g} dB margin: the measured uncertainty max_i |G_i - 1| "
                f"is {units.db(m0):.2f} dB at the lowest measured frequency {frf_w[0]:.4g} rad/s, "
                f"above -{margin_db:g} dB; a unit-DC-gain Q is near 1 there unless its bandwidth is "
                f"far below {frf_w[0]:.4g} rad/s, so the best margin reachable with Q near 1 there is "
                f"{-units.db(m0):.2f} dB")


def _log_grid(grid, factor: int = 1) -> np.ndarray:
    return np.logspace(np.log10(grid[0]), np.log10(grid[1]), int(grid[2]) * factor)


@dataclasses.dataclass(frozen=True, eq=False)
class QProblem:
    """|W Q| and max_i |(G_i - 1) Q| <= ``level``, |Q| <= ``peak``, the ``objective``; built by
    :meth:`state`; frequencies normalized by ``w_ref``, where the uncertainty reaches ``level``."""

    weight: Any                 # as given: its nominal and recorded envelope
    wtf: control.TransferFunction | None
    frfs: list | None
    nominal: Any
    margin_db: float
    objective: str
    band_rad_s: tuple[float, float]
    grid: tuple[float, float, int]
    max_q_peak_db: float
    passband_ripple_db: float
    level: float                # 10^(-margin/20); peak 10^(peak/20); ripple 10^(-ripple/20)
    peak: float
    ripple: float
    w_ref: float
    nu_con: np.ndarray          # constraint points w/w_ref, log |W|^2 there (-700: |Q| peak points)
    logw2_con: np.ndarray
    nu_band: np.ndarray         # the band of the "band" objective / w_ref
    w_dense: np.ndarray         # the verification grid (DENSE_FACTOR x grid), |W| on it
    m_dense: np.ndarray | None

    @classmethod
    def state(cls, weight=None, frfs=None, *, margin_db: float = 15.0, objective: str = "bandwidth",
              band_rad_s: tuple[float, float] = DEFAULT_BAND,
              grid: tuple[float, float, int] = DEFAULT_GRID, max_q_peak_db: float = 1.0,
              passband_ripple_db: float = 1.0, nominal=1) -> "QProblem":
        """Validated inputs (ConfigError: found, expected); SynthesisError when no unit-DC-gain Q
        meets the margin."""
        if not (np.isfinite(margin_db) and 0 <= margin_db < 80):
            raise ConfigError(f"margin_db: found {margin_db}, expected a number in [0, 80) dB")
        if objective not in OBJECTIVES:
            raise ConfigError(f"Q objective: found {objective!r}, expected one of "
                              f"{', '.join(OBJECTIVES)}{did_you_mean(str(objective), OBJECTIVES)}")
        if not (0 < band_rad_s[0] < band_rad_s[1]):
            raise ConfigError(f"band_rad_s: found {band_rad_s}, expected 0 < low < high [rad/s]")
        if not (0 < grid[0] < grid[1]) or int(grid[2]) < 20:
            raise ConfigError(f"grid: found {grid}, expected (w_min > 0, w_max > w_min, points >= 20)")
        frfs = as_frfs(frfs)        # Frf or control.FRD
        if not (np.isfinite(max_q_peak_db) and max_q_peak_db >= 0):
            raise ConfigError(f"max_q_peak_db: found {max_q_peak_db}, expected a number >= 0 dB")
        if not (np.isfinite(passband_ripple_db) and 0 < passband_ripple_db <= 3.0103):
            raise ConfigError(f"passband_ripple_db: found {passband_ripple_db}, expected in (0, 3.01] dB")
        wtf = weight_tf(weight)
        if wtf is None and not frfs:
            raise ConfigError("synthesize_q: give an uncertainty weight, measured FRFs, or both")
        level = 10 ** (-margin_db / 20)
        frf_w, frf_m = measured_envelope(frfs, nominal, weight) if frfs else (None, None)
        _check_feasible(wtf, frf_w, frf_m, level, margin_db)
        wc = _log_grid(grid) if wtf is not None else np.zeros(0)
        mc = weight_mag(wtf, wc) if wtf is not None else np.zeros(0)
        if frfs:
            keep = frf_m > 0
            wc, mc = np.concatenate([wc, frf_w[keep]]), np.concatenate([mc, frf_m[keep]])
        above = wc[mc >= level]
        w_ref = float(np.min(above)) if len(above) else float(band_rad_s[1]) * 3
        active = mc > level * 1e-3     # points far below the level cannot bind
        wpk = np.logspace(np.log10(grid[0]), np.log10(grid[1]), 100)
        w_dense = _log_grid(grid, DENSE_FACTOR)
        return cls(weight=weight, wtf=wtf, frfs=frfs, nominal=nominal, margin_db=margin_db,
                   objective=objective, band_rad_s=band_rad_s, grid=grid,
                   max_q_peak_db=max_q_peak_db, passband_ripple_db=passband_ripple_db,
                   level=level, peak=10 ** (max_q_peak_db / 20),
                   ripple=10 ** (-passband_ripple_db / 20), w_ref=w_ref,
                   nu_con=np.concatenate([wc[active] / w_ref, wpk / w_ref]),
                   logw2_con=np.concatenate([2 * np.log(mc[active]), np.full(len(wpk), -700.0)]),
                   nu_band=np.logspace(np.log10(band_rad_s[0]), np.log10(band_rad_s[1]), 120) / w_ref,
                   w_dense=w_dense, m_dense=weight_mag(wtf, w_dense) if wtf is not None else None)
