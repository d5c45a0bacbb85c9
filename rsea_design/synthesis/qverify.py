"""A Q(s) checked after its design: on a grid 10x denser than the constraint's, pointwise on the
measured FRFs, and between their lines.

>>> res = verify_q([2500.0], [1.0, 70.5, 2500.0], weight=([0.01, 0.0], [0.002, 1.0]))
>>> round(res.q_bandwidth_rad_s)     # the paper's Q: -3 dB at 50 rad/s (50.15)
50
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import units
from ..errors import ConfigError, SynthesisError
from ..io import as_frfs
from ..results import Result
from ..uncertainty.envelope import interp_envelope
from .closed_loop import frd_from_frf
from .qproblem import (DEFAULT_GRID, bandwidth_3db, frd_bandwidth_3db, measured_envelope,
                       q_response, weight_mag, weight_tf)

#: what the margin is taken against: the weight, the measured FRFs, or both (the smaller)
BASES = ("both", "weight", "frf")
#: interior points per interval between two measured lines where W and |Q W| are checked
BETWEEN_LINES_POINTS = 16
#: how far |W| may fall below the envelope interpolated between the lines
#: (:func:`~rsea_design.uncertainty.interp_envelope`) before the design refuses W [dB]
WEIGHT_DIP_TOLERANCE_DB = 3.0


@dataclasses.dataclass(frozen=True)
class QVerification(Result):
    """Margin of a Q checked on a dense grid (W) and pointwise on measured FRFs."""

    kind = "q_verification"
    margin_db: float
    margin_at_rad_s: float
    margin_w_db: float
    margin_w_at_rad_s: float
    #: the margin pointwise from the measured FRFs, min |1/((G_i - 1) Q)| [dB] (nan: no FRFs)
    margin_frf_db: float
    margin_frf_at_rad_s: float
    q_bandwidth_rad_s: float
    closed_loop_bandwidth_rad_s: float
    closed_loop_bandwidth_source: str
    #: peak of |Q| [dB] (capped by max_q_peak_db)
    q_peak_db: float
    n_grid: int
    #: between the measured lines (``BETWEEN_LINES_POINTS`` per interval, the envelope
    #: interpolated by :func:`~rsea_design.uncertainty.interp_envelope`): the smallest
    #: -20 log10(|Q| max(|W|, envelope)) and where (nan: no FRFs)
    margin_between_lines_db: float = math.nan
    margin_between_lines_at_rad_s: float = math.nan
    #: the most |W| falls below the interpolated envelope between the lines [dB] (> 0: below) and
    #: where (nan: no W or no FRFs)
    weight_dip_db: float = math.nan
    weight_dip_at_rad_s: float = math.nan


def between_lines(w: np.ndarray, wtf=None) -> np.ndarray:
    """``BETWEEN_LINES_POINTS`` log-spaced points strictly inside each interval of ``w``, and
    where W (``wtf``) has a notch inside the band (the minimum of |W| near each complex zero
    pair, w_n sqrt(1 - 2 zeta^2), and w_n itself): a grid alone misses a narrow notch."""
    w = np.asarray(w, dtype=float)
    lw = np.log(w)
    frac = np.arange(1, BETWEEN_LINES_POINTS + 1) / (BETWEEN_LINES_POINTS + 1)
    out = np.exp((lw[:-1, None] + frac[None, :] * np.diff(lw)[:, None]).ravel())
    if wtf is not None:
        z = np.asarray(wtf.zeros(), dtype=complex)
        z = z[(np.abs(z.imag) > 0) & (np.abs(z) > 0)]
        zeta = np.clip(-z.real / np.abs(z), 0.0, 1.0)
        wn = np.abs(z)
        cand = np.concatenate([wn, wn * np.sqrt(np.clip(1 - 2 * zeta ** 2, 0.0, 1.0))])
        out = np.sort(np.concatenate([out, cand[(cand > w[0]) & (cand < w[-1])]]))
    return out


def _worst(prod, w) -> tuple[float, float]:
    """The margin -20 log10 max |.| and where."""
    i = int(np.argmax(prod))
    return float(-units.db(prod[i])), float(w[i])


def _on_frfs(q_num, q_den, wtf, frfs, nominal, weight):
    """Margins on the measured lines and between them, the dip of W there, the closed-loop
    bandwidth from the FRFs."""
    fw, fm = measured_envelope(frfs, nominal, weight)
    mf, mf_at = _worst(fm * np.abs(q_response(q_num, q_den, fw)), fw)
    wb = between_lines(fw, wtf)
    eb = interp_envelope(fw, fm, wb)
    ub = np.maximum(eb, weight_mag(wtf, wb)) if wtf is not None else eb
    mb, mb_at = _worst(ub * np.abs(q_response(q_num, q_den, wb)), wb)
    dip = dip_at = math.nan
    if wtf is not None:
        below = units.db(eb / np.maximum(weight_mag(wtf, wb), 1e-300))
        i = int(np.argmax(below))
        dip, dip_at = float(below[i]), float(wb[i])
    bws = []
    for f in frfs:
        d = frd_from_frf(f)
        g = d.frdata[0, 0, :]
        q = q_response(q_num, q_den, d.omega)
        bws.append(frd_bandwidth_3db(d.omega, g / (1 - q + g * q)))
    cl_bw, cl_src = float(min(bws)), "measured FRFs: min over i of G_i/(1 - Q + G_i Q)"
    if not np.isfinite(cl_bw):
        cl_bw = float(max(np.max(f.w_rad_s) for f in frfs))
        cl_src += " (no -3 dB crossing up to the highest measured frequency: a lower bound)"
    return mf, mf_at, mb, mb_at, dip, dip_at, cl_bw, cl_src


def verify_q(q_num, q_den, weight=None, frfs=None, *, grid: tuple[float, float, int] = DEFAULT_GRID,
             density: int = 10, basis: str = "both", nominal=1) -> QVerification:
    """Margin of Q on a grid ``density`` times denser than ``grid`` and pointwise on FRFs.

    The margin is min_w -20 log10 |W Q| (= |W^-1/Q| in dB) for the weight and
    min_w -20 log10 |Q| max_i |G_i/G_nom - 1| on the measured lines (``nominal`` as in
    :func:`~rsea_design.synthesis.qproblem.measured_envelope`); ``margin_db`` is the one of
    ``basis`` (``"both"``: the smaller of those available). Between the lines (reported, not
    in ``margin_db``): the margin against the larger of |W| and the interpolated envelope,
    and how far |W| dips below that envelope (``weight_dip_db``).
    The closed-loop bandwidth is the lowest -3 dB frequency of G*_DO,i = G_i/(1 - Q + G_i Q)
    over the FRFs (or of G = 1 + W(s) when no FRFs are given).
    """
    wtf = weight_tf(weight)
    frfs = as_frfs(frfs)        # Frf or control.FRD
    q_num = np.asarray(q_num, dtype=float)
    q_den = np.asarray(q_den, dtype=float)
    if np.any(np.real(np.roots(q_den)) >= 0):
        raise SynthesisError(f"Q(s) is unstable: poles {np.roots(q_den)}")
    n = int(grid[2]) * density
    wd = np.logspace(np.log10(grid[0]), np.log10(grid[1]), n)
    qd = q_response(q_num, q_den, wd)
    mw, mw_at = _worst(weight_mag(wtf, wd) * np.abs(qd), wd) if wtf is not None else (math.inf, math.nan)
    mf, mf_at = math.inf, math.nan
    cl_bw, cl_src = math.inf, "none"
    mb = mb_at = dip = dip_at = math.nan
    if frfs:
        mf, mf_at, mb, mb_at, dip, dip_at, cl_bw, cl_src = _on_frfs(q_num, q_den, wtf, frfs,
                                                                   nominal, weight)
    elif wtf is not None:
        g = 1 + np.asarray(wtf(1j * wd), dtype=complex).reshape(-1)
        cl_bw = frd_bandwidth_3db(wd, g / (1 - qd + g * qd))
        cl_src = "G = 1 + W(s) (no FRFs given)"
        if not np.isfinite(cl_bw):
            cl_bw = float(wd[-1])
            cl_src += " (no -3 dB crossing on the grid: a lower bound)"
    if basis not in BASES:
        raise ConfigError(f"margin basis: found {basis!r}, expected one of {', '.join(BASES)}")
    if basis == "weight" or (basis == "both" and mw <= mf):
        m, at = mw, mw_at
    else:
        m, at = mf, mf_at
    return QVerification(margin_db=m, margin_at_rad_s=at, margin_w_db=mw, margin_w_at_rad_s=mw_at,
                         margin_frf_db=mf, margin_frf_at_rad_s=mf_at,
                         q_bandwidth_rad_s=bandwidth_3db(q_num, q_den),
                         closed_loop_bandwidth_rad_s=cl_bw, closed_loop_bandwidth_source=cl_src,
                         q_peak_db=float(units.db(np.max(np.abs(qd)))), n_grid=n,
                         margin_between_lines_db=mb, margin_between_lines_at_rad_s=mb_at,
                         weight_dip_db=dip, weight_dip_at_rad_s=dip_at)
