"""A stable, minimum-phase rational W(s) that overbounds an uncertainty envelope.

Method (convex, CLARABEL; the cone programs in :mod:`.conic`)
--------------------------------------------------------------
Frequencies are normalized by ``w_ref`` and mapped onto ``y = (1 - x)/(1 + x)`` in
[-1, 1], ``x = (w/w_ref)^2`` (the bilinear map of the jw axis onto the unit circle,
``y = cos(theta)``; ``y = -tanh(ln(w/w_ref))``, so the log-frequency axis is compressed
towards both ends). ``w_ref`` is where the envelope crosses the middle of its dB range
(:func:`reference_frequency`): the rise of |W| then sits near y = 0, where a low-degree
P/R resolves it, instead of near an end, where it takes a denominator R at its floor (a
pole pair on the verge of the jw axis) and the interior-point solves turn inaccurate (on
the nominal bench's FRFs, whose envelope rises 36 dB between 200 and 252 rad/s, the
geometric mean 28 rad/s of the band put that rise at y = -0.96 to -0.975: 227 failed or
inaccurate solves in the chain of orders 1-6 and orders 4 and 5 stuck at order 3's fit;
at the crossing, 207 rad/s: 24). For a W(s) of order n,
``|W(jw)|^2 = P(y)/R(y)`` with P, R polynomials of degree n in y, written in the
Chebyshev basis (well conditioned; tested from 0.1 to 1e4 rad/s). P and R are kept
nonnegative on all of [-1, 1] (every frequency, 0 to infinity) *exactly* by the
Markov-Lukacs sum-of-squares parametrization (PSD Gram matrices):
``s0 + (1 - y^2) s1`` for even n, ``(1 + y) s0 + (1 - y) s1`` for odd n. The overbound
``P(y_k) >= l_k^2 R(y_k)`` at every measured frequency is linear in the coefficients.
Also linear / SOS: floors ``R >= 1e-7`` (mean of R = 1) and ``P >= 1e-4 min l^2`` (no
roots on the jw axis), a peak bound ``|W| <= 2 max l`` at every frequency (a proper weight with
a bounded high-frequency gain, as r_inf ~ 2 in [Skogestad & Postlethwaite 7.4]), and at 3
points between each pair of measured ones (where they are at least 0.01 decade apart:
``BETWEEN_ROWS_MIN_DECADES``) ``|W|`` at most the fit's level + 3 dB over the larger
neighbour (no resonance hidden between the points) and at least the envelope interpolated
there (:func:`~.envelope.interp_envelope`) less ``FIT_DIP_DB`` = 1 dB (no notch, issue 22).

1. Weighted log-Chebyshev fit: bisection (to 0.2 dB) on t with the linear feasibility
   problem ``l_k^2 R_k <= P_k <= (1 + t/rho_k) l_k^2 R_k`` (quasi-convex: minimal
   weighted max excess; rho_k the frequency weights), each posed as "maximize the
   slack", which is strictly feasible so the interior-point method converges.
2. Tightening of the weighted *mean* excess: Sanathanan-Koerner steps (linear objective
   ``sum rho_k (P_k - l_k^2 R_k) / (l_k^2 R_prev_k)``), then majorization-minimization of
   ``sum rho_k log(P_k / (l_k^2 R_k))`` (log P replaced by its tangent; -log u, u = R/R_prev,
   by ``c/2 (u - 1)^2 - (u - 1)``: a quadratic program, first with c = 1/4, a step four times
   longer, then c = 1, the majorizer for u >= 1), a step kept only when it lowers the
   weighted mean log excess (the exact step, -log R in exponential cones, one per point, gave
   the same mean on the motor bench at orders 3 and 4, 4.99 and 4.00 dB, each solve about
   twice as long: 4800 rows against 1940);
   the weighted max excess stays within ``max_excess_slack_db`` of step 1's. The mean
   also counts the excess between the points over the log-interpolated envelope (the 3
   inner points of an interval together weigh as one point, with the smaller weight of its
   ends): without it the tightening buys excess at the points with a resonance of |W|
   between them (on the nominal bench's FRFs order 4 put +6.1 dB at 264 rad/s between
   -3.4 and -0.5 dB at 252 and 317 rad/s, where |Q W| binds: the paper's Q's margin fell
   to 22.8 dB; with it 29.0 dB, the mean excess at the points 4.48 dB instead of 4.39).
3. Orders are fitted in turn from 1: order n starts from order n - 1 (padded, it is
   feasible); the descent starts from the better of it and step 1's solution, so order n
   is never looser.
4. Spectral factor: the roots of P and R in y map to x, then to s = +-j w_ref sqrt(x);
   the left-half-plane ones are the zeros and poles of W (stable, minimum phase); complex
   zeros get a damping of at least ``ZERO_DAMPING_MIN`` = 0.05 (which only raises |W|).
5. Final rescale of the gain so that ``|W(jw_k)| >= l_k`` holds at every measured
   frequency from the returned coefficients themselves (``max_violation_db <= 0``,
   ``<= -margin_db`` with a margin); its size is reported as ``rescale_db``.

Every solver answer is checked (overbound to 2e-2 relative, then repaired by raising
P; positivity and the peak bound on a 2001-point grid of [-1, 1]); a failed or
inaccurate solve is retried with two other row scalings, else treated as infeasible
(counted in ``solver_failures``): the fit can then be looser, never invalid.

Frequency weighting (default ``"small-gain"``): weight 1 where the envelope is
between -15 dB and 0 dB -- where the small-gain condition |Q W| < 1 binds for a
Q(s) with Q(0) = 1 rolling off -- decaying (Gaussian in dB distance, 5 dB) to 0.25
away from that band.
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Sequence

import numpy as np
from numpy.polynomial import chebyshev as C

from ..diagnostics import warn
from ..errors import InputError, UncertaintyError
from ..io import Frf
from ..limits import MAX_WEIGHT_MARGIN_DB, load_json_file
from ..results import Result, timing_column, timing_field
from ..units import db, from_db, power_db
from .conic import SolveLog, SosLayout, aff, solve
from .envelope import (UncertaintyEnvelope, UncertaintyWarning, ZeroUncertaintyWarning, _check_frf,
                       interp_envelope, nominal_from_key, uncertainty_envelope)

#: orders that fit_weight accepts
ORDERS = (1, 2, 3, 4, 5, 6)

#: weight of the excess between two measured points (over the log-interpolated envelope) in the
#: mean that the fit tightens: the 3 inner points of an interval together weigh as one point
BETWEEN_POINTS_WEIGHT = 1.0 / 3.0

#: default solver options (CLARABEL)
DEFAULT_SOLVER_OPTIONS = {"max_iter": 60}

#: at the 3 points between two measured lines |W| is at least the envelope interpolated there
#: (:func:`~.envelope.interp_envelope`) less this [dB]: no notch of W between the lines (issue 22)
FIT_DIP_DB = 1.0

#: the fit's rows between two lines (caps and the dip floor) only where the lines are at least
#: this far apart [decades]; the mean it tightens counts 3 points in every interval
BETWEEN_ROWS_MIN_DECADES = 0.01

#: curvature of the first try of each "qp" step, against the majorizer's (1): a longer step,
#: kept when it lowers the mean log excess (else the majorizer's step is taken)
QP_CURVATURE = 0.25

#: damping floor of W's complex zeros: no lightly damped notch between the lines (issue 22: the
#: README example's order-3 W had a zero pair at 94.8 rad/s with damping 8.6e-5, 40 dB below
#: the interpolated envelope)
ZERO_DAMPING_MIN = 0.05

#: a mean-excess descent stops when a step gains less than this [dB]
MEAN_STEP_TOLERANCE_DB = 1e-3

#: the bisection of step 1 stops at this width [dB] (its level only caps the tightening)
CHEBYSHEV_TOLERANCE_DB = 0.2


_INFEASIBLE = object()


class WeightFitWarning(UncertaintyWarning):
    """The fit needed a repair (root moved off the jw axis, far zero dropped, ...)."""


@dataclasses.dataclass(frozen=True)
class UncertaintyWeight(Result):
    """A fitted multiplicative-uncertainty weight W(s) and its fit statistics.

    Attributes
    ----------
    num, den : tuple of float
        W(s) = num(s)/den(s), descending powers of s (den monic).
    order : int
        Order n of W (number of poles).
    max_violation_db : float
        ``max_k 20 log10(l_k / |W(jw_k)|)`` over the measured frequencies: <= 0
        (<= -margin_db with a margin).
    mean_excess_db, max_excess_db : float
        Mean and max of ``20 log10(|W(jw_k)| / l_k)`` over the measured frequencies.
    w : tuple of float
        The measured frequencies [rad/s].
    envelope : tuple of float
        The envelope magnitude ``l_k = max_i |G_i/G_nom - 1|`` at each (not dB).
    pointwise : tuple of tuple of float
        Each experiment's ``|G_i/G_nom - 1|`` (for the figure).
    sources : tuple of str
        Each experiment's source.
    nominal : str
        The nominal model used.
    margin_db : float
        Safety margin put on top of the envelope.
    weighting : str
        The frequency weighting used.
    weights : tuple of float
        The weight rho_k of each frequency in the fit.
    w_ref_rad_s : float
        Frequency normalization [rad/s] (:func:`reference_frequency`).
    chebyshev_level_db : float
        Weighted max excess after the log-Chebyshev bisection (step 1).
    rescale_db : float
        Gain change of the final rescale (besides the margin); near 0 when the SDP is accurate.
    zeros, poles : tuple of complex
        Zeros and poles of W [rad/s], all in the open left half plane.
    fit_time_s : float
        Wall time of the fit (all orders 1..n of the chain).
    solver_failures : int
        Solver calls that failed or were inaccurate (retried, else treated as infeasible).
    solver_time_s, solver_calls : float, int
        Time inside CLARABEL and its number of calls (all orders 1..n of the chain).
    problem_size : (int, int)
        (variables, constraint rows) of the largest cone program of this order's fit.
    order_scan : tuple of tuple of float
        With ``order="auto"``: rows (order, mean_excess_db, max_excess_db, fit_time_s).
    diagnostics : tuple of str
        Every warning of the envelope and the fit.
    nominal_key : str
        The nominal the envelope was built with, as :func:`~.envelope.nominal_key` writes it
        (``"1"``, ``"mean"``, ...): the synthesis checks W against the envelope of the same
        nominal (:func:`weight_nominal`); ``""``: not recorded (a weight from before, or given
        as an envelope).
    """

    kind = "uncertainty_weight"

    num: tuple[float, ...]
    den: tuple[float, ...]
    order: int
    max_violation_db: float
    mean_excess_db: float
    max_excess_db: float
    w: tuple[float, ...]
    envelope: tuple[float, ...]
    pointwise: tuple[tuple[float, ...], ...] = ()
    sources: tuple[str, ...] = ()
    nominal: str = ""
    margin_db: float = 0.0
    weighting: str = ""
    weights: tuple[float, ...] = ()
    w_ref_rad_s: float = 1.0
    chebyshev_level_db: float = 0.0
    rescale_db: float = 0.0
    zeros: tuple[complex, ...] = ()
    poles: tuple[complex, ...] = ()
    fit_time_s: float = timing_field(0.0)
    solver_failures: int = 0
    order_scan: tuple[tuple[float, ...], ...] = timing_column(3, ())
    diagnostics: tuple[str, ...] = ()
    nominal_key: str = ""
    solver_time_s: float = timing_field(0.0)
    solver_calls: int = 0
    problem_size: tuple[int, ...] = ()

    def tf(self):
        """W(s) as a python-control system named ``W`` (input ``q``: the uncertainty's input,
        output ``w``: W(s) q; the multiplicative uncertainty is W Delta, |Delta| <= 1).

        >>> w = UncertaintyWeight((0.2, 0.0), (1.0, 50.0), 1, 0.0, 0.0, 0.0, (), ())
        >>> w.tf().name, w.tf().input_labels, w.tf().output_labels
        ('W', ['q'], ['w'])
        """
        import control

        return control.tf(list(self.num), list(self.den), inputs="q", outputs="w", name="W")

    def magnitude(self, w_rad_s) -> np.ndarray:
        """|W(jw)| at the given frequencies [rad/s]."""
        s = 1j * np.asarray(w_rad_s, dtype=float)
        return np.abs(np.polyval(self.num, s) / np.polyval(self.den, s))


# ----------------------------------------------------------------------------- weights


def frequency_weights(envelope: np.ndarray, weighting: Any = "small-gain") -> tuple[np.ndarray, str]:
    """Frequency weights rho_k in (0, 1] for the fit, and a description.

    Parameters
    ----------
    envelope : array
        Envelope magnitude at each frequency.
    weighting : "small-gain", "uniform", (lo_db, hi_db) or array
        ``"small-gain"``: the band (-15 dB, 0 dB); a tuple: another band in dB; an
        array: the weights themselves (positive, one per frequency).

    >>> rho, _ = frequency_weights(np.array([1e-3, 0.1, 0.5, 3.0]))
    >>> np.round(rho, 3).tolist()
    [0.25, 0.526, 1.0, 0.27]
    """
    env_db = db(envelope, floor=1e-300)
    if isinstance(weighting, str):
        key = weighting.strip().lower()
        if key == "uniform":
            return np.ones_like(env_db), "uniform"
        if key not in ("small-gain", "small_gain", "default"):
            raise UncertaintyError(f"weighting: found {weighting!r}; expected 'small-gain', "
                                   "'uniform', a band (lo_db, hi_db) or an array of weights")
        lo, hi = -15.0, 0.0
    else:
        arr = np.asarray(weighting, dtype=float).ravel()
        if arr.size == 2 and env_db.size != 2:
            lo, hi = sorted(float(v) for v in arr)
        else:
            if arr.size != env_db.size:
                raise UncertaintyError(f"weighting: {arr.size} weights for {env_db.size} frequencies; "
                                       "expected one positive weight per frequency or a band (lo_db, hi_db)")
            if not (np.isfinite(arr).all() and (arr > 0).all()):
                raise UncertaintyError("weighting: expected finite positive weights")
            return arr / arr.max(), "user weights"
    dist = np.where(env_db < lo, lo - env_db, np.where(env_db > hi, env_db - hi, 0.0))
    rho = 0.25 + 0.75 * np.exp(-(dist / 5.0) ** 2)
    return rho, f"band {lo:g} dB to {hi:g} dB (weight 1 inside, 0.25 far away)"


# ----------------------------------------------------------------------------- core fit


def reference_frequency(w: np.ndarray, env: np.ndarray) -> float:
    """The frequency normalization ``w_ref`` of the fit [rad/s].

    The geometric mean of the frequencies where the envelope crosses the middle of its
    range in dB (log-interpolated between the points), i.e. where |W| has to rise; the
    geometric mean of the band, ``sqrt(w_min w_max)``, for a flat envelope.

    >>> w = np.logspace(0, 3, 31)
    >>> round(reference_frequency(w, 1e-3 + (w / 1000) ** 2), 1)   # -60 to 0 dB, -30 dB here
    175.0
    >>> reference_frequency(w, np.ones(31))
    31.622776601683793
    """
    w = np.asarray(w, dtype=float)
    le = np.log(np.asarray(env, dtype=float))
    d = le - 0.5 * (le.min() + le.max())
    lw = np.log(w)
    k = np.nonzero((d[:-1] < 0) != (d[1:] < 0))[0]
    if not k.size or not np.ptp(le) > 0:
        return float(np.sqrt(w[0] * w[-1]))
    cross = lw[k] + (lw[k + 1] - lw[k]) * d[k] / (d[k] - d[k + 1])
    return float(np.exp(np.mean(cross)))


def _fit_data(w: np.ndarray, env: np.ndarray, rho: np.ndarray, n: int) -> SimpleNamespace:
    """The fixed rows of the fit of order n: values of P and R at the lines and between them."""
    w_ref = reference_frequency(w, env)      # the same at every order of a chain

    def vander(wv):
        x = (wv / w_ref) ** 2
        return C.chebvander((1 - x) / (1 + x), n)

    e2 = env ** 2
    lw = np.log(w)
    frac = np.array([0.25, 0.5, 0.75])       # 3 points between each pair of lines, log spaced
    wm = np.exp((lw[:-1, None] + frac[None, :] * np.diff(lw)[:, None]).ravel())
    Vm = vander(wm)
    # between the lines |W| may exceed the larger neighbour by at most the fit's level + 3 dB
    # (no resonance hides there) and may fall below the interpolated envelope by at most
    # FIT_DIP_DB (no notch hides there, issue 22)
    cm = 2.0 * np.repeat(np.maximum(e2[:-1], e2[1:]), len(frac))
    rhom = np.repeat(np.minimum(rho[:-1], rho[1:]), len(frac))
    e2i = interp_envelope(w, env, wm) ** 2
    # the rows between the lines: only in intervals wider than BETWEEN_ROWS_MIN_DECADES (on
    # dense lines, e.g. the motor bench's 1 Hz lines above 40 Hz, the lines themselves hold W)
    c = np.repeat(np.diff(np.log10(w)) >= BETWEEN_ROWS_MIN_DECADES, len(frac))
    V = vander(w)
    return SimpleNamespace(
        w_ref=w_ref, e2=e2, V=V, A=V / e2[:, None], rho=rho,
        Vm=Vm[c], Am=Vm[c] / cm[c, None], rhom=rhom[c], Aic=Vm[c] / e2i[c, None],
        Vi=Vm, Ai=Vm / e2i[:, None], rhoi=rhom * BETWEEN_POINTS_WEIGHT,
        Vg=C.chebvander(np.cos(np.linspace(0, np.pi, 2001)), n),
        # floors keep the roots of P and R off [-1, 1] (zeros and poles off the jw axis): R >=
        # 1e-7 (R has mean 1) bounds how lightly damped a pole can be, P >= 1e-4 min l^2 a notch
        delta_r=1e-7, delta_p=1e-4 * e2.min(), peak2=4.0 * e2.max(),
        row_norm=1.0 / np.abs(V / e2[:, None]).max(axis=1))


class _Fit:
    """The cone programs of one order: rows over x = [SOS certificates, extra scalars]."""

    def __init__(self, d: SimpleNamespace, n: int, options: dict, log: SolveLog):
        self.d, self.n, self.options, self.log = d, n, options, log
        self.lay = SosLayout(n, d.delta_p, d.delta_r)
        self.failures = 0

    def values(self, x) -> tuple[np.ndarray, np.ndarray]:
        """(p, r) coefficients of a solution x."""
        (Mp, cp_), (Mr, cr) = self.lay.p, self.lay.r
        k = self.lay.n_sos
        return Mp @ x[:k] + cp_, Mr @ x[:k] + cr

    def rows(self, nx: int, sc: np.ndarray, cap: tuple | None, t: float | None) -> tuple:
        """(eq, ineq) of the problem over nx variables; ``cap``: (line caps, mid caps) or None;
        ``t``: the Chebyshev level (then x[n_sos] is the slack)."""
        d, lay = self.d, self.lay
        e0 = np.eye(self.n + 1)[:1]
        r0, r0c = aff(e0, lay.r, nx)
        pr, prc = aff(d.peak2 * np.eye(self.n + 1), lay.r, nx)
        pp, ppc = aff(np.eye(self.n + 1), lay.p, nx)
        pm, pmc = aff(np.eye(self.n + 1), lay.m, nx)
        eq = (np.vstack([r0, pr - pp - pm]), np.concatenate([1.0 - r0c, -(prc - ppc - pmc)]))
        Ap, Apc = aff(d.A, lay.p, nx)
        Br, Brc = aff(d.V, lay.r, nx)
        Amp, Ampc = aff(d.Am, lay.p, nx)
        Vmr, Vmrc = aff(d.Vm, lay.r, nx)
        Aip, Aipc = aff(d.Aic, lay.p, nx)
        g, gc = sc[:, None] * (Ap - Br), sc * (Apc - Brc)
        lo = 10 ** (-FIT_DIP_DB / 10)
        M = [lo * Vmr - Aip]                               # between: P >= 10^(-dip/10) l_i^2 R
        c = [lo * Vmrc - Aipc]
        if t is None:
            M.append(-g)                                   # P_k >= l_k^2 R_k
            c.append(-gc)
        else:
            es = np.zeros((1, nx))
            es[0, lay.n_sos] = 1.0
            tsc = sc * t / d.rho
            M += [es - g, g - tsc[:, None] * Br + es, Amp - Vmr - (t / d.rhom)[:, None] * Vmr, es]
            c += [-gc, gc - tsc * Brc, Ampc - Vmrc - (t / d.rhom) * Vmrc, np.array([-1.0])]
        if cap is not None:
            M += [g - ((cap[0] - 1) * sc)[:, None] * Br, Amp - Vmr - (cap[1] - 1)[:, None] * Vmr]
            c += [gc - (cap[0] - 1) * sc * Brc, Ampc - Vmrc - (cap[1] - 1) * Vmrc]
        return eq, (np.vstack(M), -np.concatenate(c))

    def ratios(self, pv, rv, mid=False):
        d = self.d
        rk = (d.Vm if mid else d.V) @ rv
        if not (np.isfinite(rk).all() and (rk > 0).all()):
            return None
        return ((d.Am if mid else d.A) @ pv) / rk

    def repaired(self, x, cap_ratio):
        """(p, r) of the solver, P raised to meet the overbound; None if unusable."""
        d = self.d
        pv, rv = self.values(x)
        q = self.ratios(pv, rv)
        if q is None or not q.min() > 1 - 2e-2:
            return None
        k = 1.0 / min(q.min(), 1.0)
        qm = self.ratios(pv, rv, mid=True)
        if qm is None:
            return None
        # the solver's SOS certificates, checked on a dense grid of the whole interval
        pg, rg = d.Vg @ pv * k, d.Vg @ rv
        if not (rg.min() >= 0.5 * d.delta_r and pg.min() >= 0 and (pg <= 1.01 * d.peak2 * rg).all()):
            return None
        if cap_ratio is not None:
            if not ((q * k <= cap_ratio[0] * (1 + 1e-3)).all()
                    and (qm * k <= cap_ratio[1] * (1 + 1e-3)).all()):
                return None
        return pv * k, rv.copy()

    def solve_scaled(self, r_last, build, ok):
        """Solve with the rows scaled by 1/R_k of ``r_last``, else by 1, else by the row norm."""
        d = self.d
        for sc in (1.0 / (d.V @ r_last), np.ones(len(d.rho)), d.row_norm):
            st, x = solve(self.lay, options=self.options, log=self.log, **build(sc))
            if x is not None:
                got = ok(x)
                if got is _INFEASIBLE:
                    return None, "infeasible"
                if got is not None:
                    return got, st
            if st in ("infeasible", "unbounded"):
                return None, st
            self.failures += 1
        return None, "failed"

    def level_of(self, pv, rv):
        q, qm = self.ratios(pv, rv), self.ratios(pv, rv, mid=True)
        return float(max(np.max((q - 1) * self.d.rho), np.max((qm - 1) * self.d.rhom)))

    def chebyshev(self, p_best, r_best):
        """Step 1: bisection on the weighted max excess (to CHEBYSHEV_TOLERANCE_DB); feasibility as "maximize the
        slack", strictly feasible for any t, so the interior point method converges."""
        nx = self.lay.n_sos + 1
        q = np.zeros(nx)
        q[self.lay.n_sos] = -1.0
        u_hi, u_lo = float(np.log1p(self.level_of(p_best, r_best))), 0.0
        tol = np.log(10 ** (CHEBYSHEV_TOLERANCE_DB / 10))
        while u_hi - u_lo > tol:
            u = 0.5 * (u_lo + u_hi)
            t = float(np.expm1(u))

            def ok(x, t=t):
                if x[self.lay.n_sos] < -1e-7:
                    return _INFEASIBLE
                return self.repaired(x, (1 + t / self.d.rho, 1 + t / self.d.rhom))

            def build(sc, t=t):
                eq, ineq = self.rows(nx, sc, None, t)
                return dict(nx=nx, q=q, eq=eq, ineq=ineq)

            got, _ = self.solve_scaled(r_best, build, ok)
            if got is not None:
                p_best, r_best = got
                u_hi = min(u, float(np.log1p(self.level_of(p_best, r_best))))
            else:
                u_lo = u
        return p_best, r_best, self.level_of(p_best, r_best)

    def mean_log(self, pv, rv):
        """The weighted mean log excess at the lines and (over the interpolated envelope) between."""
        d = self.d
        q = self.ratios(pv, rv)
        rm_ = d.Vi @ rv
        if q is None or (q <= 0).any() or not (rm_ > 0).all():
            return np.inf
        qi = (d.Ai @ pv) / rm_
        if not (qi > 0).all():
            return np.inf
        return float((np.sum(d.rho * np.log(q)) + np.sum(d.rhoi * np.log(qi)))
                     / (d.rho.sum() + d.rhoi.sum()))

    def mean_step(self, pb, rb, cap, kind, curvature=1.0):
        """One Sanathanan-Koerner (``"sk"``: linear objective) or log-majorization (``"qp"``:
        log P by its tangent, -log R by a quadratic of curvature ``curvature``) step."""
        d, lay = self.d, self.lay
        nx = lay.n_sos
        Rp, Rm = d.V @ rb, d.Vi @ rb
        Ap, _ = aff(d.A, lay.p, nx)
        Aip, _ = aff(d.Ai, lay.p, nx)
        Br, Brc = aff(d.V, lay.r, nx)
        Vmr, Vmrc = aff(d.Vi, lay.r, nx)
        P = None
        if kind == "qp":   # the log majorizer with -log u replaced by c/2 (u - 1)^2 - (u - 1)
            q = (d.rho / np.maximum(d.A @ pb, 1e-300)) @ Ap \
                + (d.rhoi / np.maximum(d.Ai @ pb, 1e-300)) @ Aip
            U = np.vstack([Br / Rp[:, None], Vmr / Rm[:, None]])     # u = R / R_prev
            uc = np.concatenate([Brc / Rp, Vmrc / Rm])
            wt = np.concatenate([d.rho, d.rhoi])
            P = curvature * U.T @ (wt[:, None] * U)
            q = q + U.T @ (wt * (curvature * (uc - 1.0) - 1.0))
        else:              # SK: sum rho_k (P_k - l_k^2 R_k) / (l_k^2 R_prev_k), and between
            q = (d.rho / Rp) @ (Ap - Br) + (d.rhoi / Rm) @ (Aip - Vmr)

        def build(sc):
            eq, ineq = self.rows(nx, sc, cap, None)
            return dict(nx=nx, q=q, eq=eq, ineq=ineq, P=P)

        got, _ = self.solve_scaled(rb, build, lambda x: self.repaired(x, cap))
        return got

    def descend(self, pb, rb, kind, cap, iterations):
        """Mean-excess steps from (pb, rb), each kept only when it lowers the mean log excess."""
        fb = self.mean_log(pb, rb)
        for _ in range(iterations):
            # the "qp" surrogate with a quarter of its curvature first (steps 4 times longer:
            # on the motor bench order 4 in 5 solves instead of 20); the majorizer if rejected
            for curvature in ((QP_CURVATURE, 1.0) if kind == "qp" else (1.0,)):
                got = self.mean_step(pb, rb, cap, kind, curvature)
                f_new = self.mean_log(*got) if got is not None else np.inf
                if f_new < fb:
                    break
            if not f_new < fb:
                break
            gain = fb - f_new
            (pb, rb), fb = got, f_new
            if gain < np.log(10 ** (MEAN_STEP_TOLERANCE_DB / 10)):
                break
        return pb, rb, fb


def _fit_fixed_order(w: np.ndarray, env: np.ndarray, rho: np.ndarray, n: int,
                     solver_options: dict, mm_iterations: int, max_excess_slack_db: float | None,
                     start: tuple[np.ndarray, np.ndarray] | None = None,
                     log: SolveLog | None = None) -> dict:
    """Chebyshev coefficients (p, r) of |W|^2 = P/R for the normalized envelope ``env``.

    ``start``: a feasible (p, r) of a lower order (padded with zeros, it is feasible
    here too), so the fit of order n is never worse than that of order n - 1.
    """
    d = _fit_data(w, env, rho, n)
    fit = _Fit(d, n, solver_options, log if log is not None else SolveLog())
    # feasible start: the lower-order fit, or the constant weight W = max l
    if start is not None:
        p_start, r_start = np.zeros(n + 1), np.zeros(n + 1)
        p_start[: len(start[0])] = start[0]
        r_start[: len(start[1])] = start[1]
        p_best, r_best = p_start.copy(), r_start.copy()
    else:
        p_best, r_best = np.eye(n + 1)[0] * d.e2.max(), np.eye(n + 1)[0]
    p_best, r_best, level = fit.chebyshev(p_best, r_best)
    level_db = float(power_db(1 + level))
    if mm_iterations > 0:
        cap = None
        if max_excess_slack_db is not None and np.isfinite(max_excess_slack_db):
            cap = (10 ** (max_excess_slack_db / 10) * (1 + level / d.rho),
                   10 ** (max_excess_slack_db / 10) * (1 + level / d.rhom))
        # from the Chebyshev solution and from the lower-order fit: the better one; SK first
        # (fast, large steps), then the exact log majorizer from there
        # from the better (in the mean) of the Chebyshev solution and the lower-order fit; both
        # cost a third more solves on the bench's FRFs for 0.2 dB at order 3 and none at 4
        cands = [(p_best, r_best)] + ([(p_start, r_start)] if start is not None else [])
        pb, rb = min(cands, key=lambda c: fit.mean_log(*c))
        for kind in ("sk", "qp"):
            pb, rb, _ = fit.descend(pb, rb, kind, cap, mm_iterations)
        p_best, r_best = pb, rb
    return dict(p=p_best, r=r_best, w_ref=d.w_ref, level_db=level_db, solver_failures=fit.failures)


def _roots_to_s(c: np.ndarray, w_ref: float, n: int, what: str, notes: list[str]) -> list[complex]:
    """Left-half-plane s-roots (rad/s) of the spectral factor of a Chebyshev polynomial in y."""
    c = np.array(c, dtype=float)
    scale = np.max(np.abs(c))
    while len(c) > 1 and abs(c[-1]) <= 1e-13 * scale:
        c = c[:-1]
    yr = C.chebroots(c) if len(c) > 1 else np.array([])
    out: list[complex] = []
    n_inf = 0
    for yv in yr:
        if abs(1 + yv) < 1e-14:
            n_inf += 1
            continue
        xv = (1 - yv) / (1 + yv)
        if abs(xv) > 1e12:      # |s| > 1e6 w_ref: a root at infinity for the measured band
            n_inf += 1
            continue
        if abs(np.imag(xv)) <= 1e-10 * max(1.0, abs(xv)) and np.real(xv) >= 0:
            # a root on the jw axis (x >= 0): reflected onto the negative real axis, which can
            # only raise |W| for a zero (x + x_r >= |x - x_r|); tiny x_r is the zero at s ~ 0
            xr = float(np.real(xv))
            if xr > 1e-8:
                notes.append(f"a {what} of W on the jw axis at {w_ref * np.sqrt(xr):.4g} rad/s was "
                             "moved onto the negative real axis")
            out.append(complex(-w_ref * max(np.sqrt(xr), 1e-8), 0.0))
            continue
        q = np.sqrt(complex(xv))
        s = 1j * q * w_ref
        if s.real > 0:
            s = -s
        if abs(s.real) < 1e-9 * abs(s):
            notes.append(f"a {what} of W near the jw axis at {abs(s):.4g} rad/s got damping 1e-9")
            s = complex(-1e-9 * abs(s), s.imag)
        out.append(s)
    # degree deficit in y: factors (1 + x), i.e. roots at s = -w_ref
    out += [complex(-w_ref, 0.0)] * (n - len(yr))
    if n_inf:
        notes.append(f"{n_inf} {what}(s) of W beyond 1e6 w_ref treated as at infinity")
    return out


def _damping_floor(z: complex) -> complex:
    """A zero of W with its damping raised to ``ZERO_DAMPING_MIN`` (same natural frequency).

    |(jw)^2 + 2 zeta w0 jw + w0^2| grows with zeta at every w, so |W| only rises: the
    overbound still holds, and the final rescale takes back what the rise costs elsewhere.

    >>> z = _damping_floor(complex(-1e-4, 100.0))
    >>> round(-z.real / abs(z), 6), round(abs(z), 6)
    (0.05, 100.0)
    """
    mag = abs(z)
    if mag == 0 or -z.real >= ZERO_DAMPING_MIN * mag:
        return z
    return complex(-ZERO_DAMPING_MIN * mag, np.copysign(mag * np.sqrt(1 - ZERO_DAMPING_MIN ** 2), z.imag))


def _poly_from_roots(roots: Sequence[complex]) -> np.ndarray:
    if not len(roots):
        return np.array([1.0])
    c = np.poly(np.asarray(roots, dtype=complex))
    return np.real(c)


def _stats(num, den, w, env) -> tuple[float, float, float]:
    s = 1j * w
    mag = np.abs(np.polyval(num, s) / np.polyval(den, s))
    ex = db(mag / env)
    return float(-ex.min()), float(ex.mean()), float(ex.max())


def _single_order(w, env, rho, n, margin_db, solver_options, mm_iterations, max_excess_slack_db,
                  start=None):
    t0 = time.perf_counter()
    notes: list[str] = []
    scale = env.max()
    log = SolveLog()
    fit = _fit_fixed_order(w, env / scale, rho, n, solver_options, mm_iterations,
                           max_excess_slack_db, start, log=log)
    p, r, w_ref, level_db = fit["p"], fit["r"], fit["w_ref"], fit["level_db"]
    zeros = [_damping_floor(z) for z in _roots_to_s(p, w_ref, n, "zero", notes)]
    poles = _roots_to_s(r, w_ref, n, "pole", notes)
    num = _poly_from_roots(zeros)
    den = _poly_from_roots(poles)
    # SDP gain: match |W|^2 to scale^2 P/R in the log-mean over the measured points
    x = (w / w_ref) ** 2
    y = (1 - x) / (1 + x)
    target = np.log(scale ** 2 * C.chebval(y, p) / C.chebval(y, r)) / 2
    s = 1j * w
    raw = np.log(np.abs(np.polyval(num, s) / np.polyval(den, s)))
    k_sdp = float(np.exp(np.mean(target - raw)))
    num = num * k_sdp
    ratio = np.abs(np.polyval(num, s) / np.polyval(den, s)) / env
    k_fix = from_db(margin_db) / ratio.min()
    num_f = num * k_fix
    for _ in range(60):
        viol, _, _ = _stats(num_f, den, w, env)
        if viol <= -margin_db:
            break
        num_f = num_f * from_db(viol + margin_db) * (1 + 1e-12)
    viol, mean_ex, max_ex = _stats(num_f, den, w, env)
    rescale_db = float(db(k_fix) - margin_db)
    return dict(num=num_f, den=den, zeros=[complex(z) for z in zeros], poles=[complex(q) for q in poles],
                viol=viol, mean=mean_ex, max=max_ex, level_db=level_db, w_ref=w_ref,
                rescale_db=rescale_db, notes=notes, time=time.perf_counter() - t0, p=p, r=r,
                solver_failures=fit["solver_failures"], solver_time=log.time_s,
                solver_calls=log.calls, size=log.size)


def _as_envelope(frfs_or_envelope, nominal) -> UncertaintyEnvelope:
    if isinstance(frfs_or_envelope, UncertaintyEnvelope):
        return frfs_or_envelope
    is_frf = lambda f: isinstance(f, Frf) or hasattr(f, "frdata")   # noqa: E731 - or a control.FRD
    if is_frf(frfs_or_envelope) or (
            isinstance(frfs_or_envelope, (list, tuple)) and frfs_or_envelope
            and all(is_frf(f) for f in frfs_or_envelope)):
        return uncertainty_envelope(frfs_or_envelope, nominal=nominal)
    if isinstance(frfs_or_envelope, tuple) and len(frfs_or_envelope) == 2:
        w = np.asarray(frfs_or_envelope[0], dtype=float).ravel()
        e = np.asarray(frfs_or_envelope[1], dtype=float).ravel()
        if w.size != e.size:
            raise UncertaintyError(f"envelope: {w.size} frequencies but {e.size} values")
        if not np.isfinite(e).all() or (e < 0).any():
            raise UncertaintyError("envelope: expected finite nonnegative magnitudes")
        # reuse the frequency checks
        _check_frf(Frf(w, e.astype(complex) + 1.0), "envelope")
        return UncertaintyEnvelope(tuple(map(float, w)), tuple(map(float, e)), (tuple(map(float, e)),),
                                   ("envelope",), "given envelope", nominal_key="")
    raise UncertaintyError(f"expected a list of Frf or control.FRD, an UncertaintyEnvelope or (w, envelope); found "
                           f"{type(frfs_or_envelope).__name__}")


#: a mean excess of W over the envelope above this [dB] is no useful fit (warned): the bench's
#: FRFs give 12.0, 8.4, 4.5 dB at orders 2, 3, 4, the motor bench's periods 7.8 dB at order 2
MEAN_EXCESS_BOUND_DB = 20.0


def _fit_orders(order, _orders) -> list[int]:
    """The orders :func:`fit_weight` fits (``order``; ``_orders``: those of :func:`fit_weights`)."""
    if isinstance(order, str):
        if order.strip().lower() != "auto":
            raise UncertaintyError(f"order: found {order!r}; expected an integer 1 to 6 or 'auto'")
        orders = list(ORDERS)
    else:
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order not in ORDERS:
            raise UncertaintyError(f"order: found {order!r}; expected an integer 1 to 6 or 'auto'")
        orders = [int(order)]
    return orders if _orders is None else sorted(set(int(n) for n in _orders))


def _weight_margin(margin_db) -> float:
    """The weight's safety margin [dB], checked: finite, 0 to MAX_WEIGHT_MARGIN_DB."""
    try:
        margin_db = float(margin_db)
    except (TypeError, ValueError):
        raise UncertaintyError(f"margin_db: found {margin_db!r}; expected a number of dB") from None
    if not np.isfinite(margin_db) or margin_db < 0:
        raise UncertaintyError(f"margin_db: found {margin_db}; expected a finite number >= 0 dB")
    if margin_db > MAX_WEIGHT_MARGIN_DB:
        raise UncertaintyError(f"margin_db: found {margin_db:g}; expected at most "
                               f"{MAX_WEIGHT_MARGIN_DB:g} dB (rsea_design.limits."
                               "MAX_WEIGHT_MARGIN_DB)")
    return margin_db


def _weight_of_order(n: int, fits: dict, diagnostics: list[str], env_res, w, env, rho, wdesc,
                     margin_db: float, scan) -> UncertaintyWeight:
    """The W of order n from the chain of fits (times, calls summed up to n), its notes warned."""
    f = fits[n]
    diag = list(diagnostics)
    notes = list(f["notes"])
    for z in f["zeros"]:
        if any(abs(z - q) <= 1e-9 * max(abs(q), 1.0) for q in f["poles"]):
            notes.append(f"W of order {n} has a cancelling pole-zero pair at {z:.4g} rad/s: "
                         f"no better than order {n - 1} on these data")
            break
    if f["mean"] > MEAN_EXCESS_BOUND_DB:
        notes.append(f"W of order {n}: mean excess {f['mean']:.3g} dB over the envelope (above "
                     f"{MEAN_EXCESS_BOUND_DB:g} dB): |W| lies far above most measured points, so it "
                     "bounds a few of them and none of the rest; the envelope has points near zero "
                     f"(smallest {float(env.min()):.3g}, largest {float(env.max()):.3g}; e.g. FRFs that "
                     "equal their nominal, or a nominal taken from too few FRFs): no useful weight")
    for note in notes:
        diag.append(note)
        warn(note, WeightFitWarning)
    bad = [z for z in f["zeros"] + f["poles"] if not z.real < 0]
    if bad:  # cannot happen by construction; a guard, not a validation
        raise UncertaintyError(f"the fitted W has roots {bad} outside the open left half plane")
    upto = lambda key: sum(fits[k][key] for k in range(1, n + 1))  # noqa: E731 - orders 1 to n
    return UncertaintyWeight(
        num=tuple(float(c) for c in f["num"]), den=tuple(float(c) for c in f["den"]), order=n,
        max_violation_db=f["viol"], mean_excess_db=f["mean"], max_excess_db=f["max"],
        w=tuple(float(v) for v in w), envelope=tuple(float(v) for v in env),
        pointwise=env_res.pointwise, sources=env_res.sources, nominal=env_res.nominal,
        margin_db=margin_db, weighting=wdesc, weights=tuple(float(v) for v in rho),
        w_ref_rad_s=f["w_ref"], chebyshev_level_db=f["level_db"], rescale_db=f["rescale_db"],
        zeros=tuple(f["zeros"]), poles=tuple(f["poles"]),
        fit_time_s=float(upto("time")), solver_failures=int(upto("solver_failures")),
        solver_time_s=float(upto("solver_time")), solver_calls=int(upto("solver_calls")),
        problem_size=tuple(int(v) for v in f["size"]),
        order_scan=scan, diagnostics=tuple(diag), nominal_key=env_res.nominal_key)


def fit_weight(frfs_or_envelope, nominal: Any = 1, order: int | str = "auto", margin_db: float = 0.0,
               weighting: Any = "small-gain", solver_options: dict | None = None,
               mm_iterations: int = 25, max_excess_slack_db: float | None = 6.0,
               auto_tolerance_db: float = 0.5, _orders: Sequence[int] | None = None):
    """Fit a stable, minimum-phase W(s) with |W(jw_k)| >= envelope at every measured w_k.

    Parameters
    ----------
    frfs_or_envelope : list of Frf or control.FRD, UncertaintyEnvelope or (w, envelope)
        Measured FRFs (the envelope is built with ``nominal``), or an envelope.
    nominal : 1, number, "mean", control.TransferFunction, (num, den) or Frf
        Nominal model (see :func:`uncertainty_envelope`); default 1 [TMECH12].
    order : int 1..6 or "auto"
        Order of W; ``"auto"``: the lowest order whose mean excess is within
        ``auto_tolerance_db`` (0.5 dB) of order 6.
    margin_db : float
        Safety margin: W bounds the envelope raised by this many dB.
    weighting : "small-gain", "uniform", (lo_db, hi_db) or array
        Frequency weighting of the fit (see :func:`frequency_weights`).
    solver_options : dict, optional
        CLARABEL options (default :data:`DEFAULT_SOLVER_OPTIONS`).
    mm_iterations : int
        Iterations of each mean-excess tightening (SK, then log majorization; 0:
        log-Chebyshev only).
    max_excess_slack_db : float or None
        In the tightening, the weighted excess may exceed the Chebyshev level by at
        most this much (None: no cap).
    auto_tolerance_db : float
        Tolerance of the automatic order choice.

    Returns
    -------
    UncertaintyWeight

    Raises
    ------
    UncertaintyError
        Bad FRFs (see :func:`uncertainty_envelope`), a bad order or margin, an
        envelope at or above 0 dB at the lowest frequency.

    Examples
    --------
    >>> w = np.logspace(0, 3, 40)
    >>> env = np.abs(1j * w / 100 / (1j * w / 300 + 1))
    >>> W = fit_weight((w, env), order=1)
    >>> W.order, W.max_violation_db <= 0, W.mean_excess_db < 0.5
    (1, True, True)
    """
    orders = _fit_orders(order, _orders)
    margin_db = _weight_margin(margin_db)
    opts = dict(DEFAULT_SOLVER_OPTIONS if solver_options is None else solver_options)

    env_res = _as_envelope(frfs_or_envelope, nominal)
    diagnostics = list(env_res.diagnostics)
    w = np.asarray(env_res.w_rad_s, dtype=float)
    env = np.asarray(env_res.envelope, dtype=float)
    if env[0] >= 1.0:
        raise UncertaintyError(
            f"envelope is {db(env[0]):.2f} dB at the lowest frequency {w[0]:g} rad/s "
            f"(nominal: {env_res.nominal}); expected below 0 dB: the small-gain condition "
            "|Q(jw) W(jw)| < 1 with Q(0) = 1 then fails at low frequency, so no Q(s) can meet any "
            "margin. Check the nominal model (e.g. its DC gain) or the measurement")
    if (env <= 0).any():
        floor = 1e-6 * env.max()
        msg = (f"the envelope is 0 at {int(np.sum(env <= 0))} frequencies; floored at "
               f"{floor:.3g} (1e-6 of its maximum) for the fit")
        diagnostics.append(msg)
        warn(msg, ZeroUncertaintyWarning)
        env = np.maximum(env, floor)
    rho, wdesc = frequency_weights(env, weighting)

    # orders fitted in turn, each starting from the one below (never worse than it)
    fits = {}
    start = None
    for n in range(1, max(orders) + 1):
        fits[n] = _single_order(w, env, rho, n, margin_db, opts, int(mm_iterations),
                                max_excess_slack_db, start)
        start = (fits[n]["p"], fits[n]["r"])
    scan = tuple((float(n), fits[n]["mean"], fits[n]["max"], fits[n]["time"]) for n in orders) \
        if len(orders) > 1 else ()

    def build(n: int) -> UncertaintyWeight:
        return _weight_of_order(n, fits, diagnostics, env_res, w, env, rho, wdesc, margin_db, scan)

    if _orders is not None:
        return {n: build(n) for n in orders}
    if len(orders) == 1:
        return build(orders[0])
    ref = fits[max(orders)]["mean"]
    return build(min(n for n in orders if fits[n]["mean"] <= ref + auto_tolerance_db))


def fit_weights(frfs_or_envelope, nominal: Any = 1, orders: Sequence[int] = ORDERS,
                **options) -> dict[int, UncertaintyWeight]:
    """W(s) at each of several orders from one chain of fits (see :func:`fit_weight`).

    Orders are fitted in turn from 1 to ``max(orders)``, each starting from the one
    below, so the result at each order is what ``fit_weight(..., order=n)`` returns.

    >>> w = np.logspace(0, 2, 20)
    >>> sorted(fit_weights((w, 0.01 * w), orders=(1, 2)))
    [1, 2]
    """
    orders = list(orders)
    if not orders or any(isinstance(n, bool) or n not in ORDERS for n in orders):
        raise UncertaintyError(f"orders: found {orders!r}; expected integers 1 to 6")
    return fit_weight(frfs_or_envelope, nominal=nominal, order=max(orders), _orders=orders,
                      **options)


def weight_nominal(weight) -> Any:
    """The nominal a weight's envelope was built with (what :func:`uncertainty_envelope` takes).

    From its ``nominal_key``; a weight that records none (from before the key, hand-written,
    a bare (num, den)) was fitted against 1 unless its description says the FRFs' mean. None:
    a measured nominal FRF, which the weight cannot rebuild (check against its own recorded
    envelope instead).

    >>> weight_nominal(([1.0], [1.0, 1.0])), weight_nominal(UncertaintyWeight(
    ...     num=(1.0,), den=(1.0,), order=0, max_violation_db=0.0, mean_excess_db=0.0,
    ...     max_excess_db=0.0, w=(), envelope=(), nominal_key="mean"))
    (1.0, 'mean')
    """
    key = getattr(weight, "nominal_key", "")
    if not key and isinstance(weight, dict):
        key = weight.get("nominal_key", "") or ""
    if key:
        return nominal_from_key(key)
    desc = getattr(weight, "nominal", "")
    return "mean" if desc == "mean of the experiments" else 1.0


_REQUIRED = ("num", "den", "order", "max_violation_db", "mean_excess_db", "max_excess_db", "w",
             "envelope")


def load_weight(path) -> UncertaintyWeight:
    """Read a weight JSON (what ``rsea-design uncertainty --json`` prints).

    Raises
    ------
    InputError
        Unreadable file, not JSON, missing or malformed keys (named).

    A file with only ``num`` and ``den`` (a hand-written weight) is accepted: the fit
    statistics are then NaN and ``w``/``envelope`` empty.
    """
    p = Path(path)
    if not p.exists():
        raise InputError(f"{p}: cannot read the weight file (no such file)")
    # regular file, bounded size, UTF-8, bounded nesting: else one InputError naming the file
    data = load_json_file(p, "a weight JSON (the output of 'rsea-design uncertainty --json')")
    if not isinstance(data, dict):
        raise InputError(f"{p}: expected a JSON object with keys {', '.join(_REQUIRED)}")
    missing = [k for k in ("num", "den") if k not in data]
    if missing:
        raise InputError(f"{p}: missing key(s) {', '.join(missing)}; expected the output of "
                         "'rsea-design uncertainty --json' (or at least num and den)")
    data = {k: v for k, v in data.items() if k in {f.name for f in dataclasses.fields(UncertaintyWeight)}}
    if any(k not in data for k in _REQUIRED):
        # a hand-written weight {num, den}: no fit statistics
        den = data["den"] if isinstance(data["den"], list) else []
        data.setdefault("order", max(len(den) - 1, 0))
        for k in ("max_violation_db", "mean_excess_db", "max_excess_db"):
            data.setdefault(k, None)
        data.setdefault("w", [])
        data.setdefault("envelope", [])
        data.setdefault("diagnostics", [f"{p}: a weight without fit statistics (only num, den)"])
    try:
        weight = UncertaintyWeight.from_dict(data)
    except (TypeError, ValueError, KeyError, AttributeError, IndexError, OverflowError,
            ZeroDivisionError) as err:
        raise InputError(f"{p}: malformed weight: {err}") from None
    if not weight.den or not any(weight.den) or not weight.num:
        raise InputError(f"{p}: 'den' and 'num' must be nonempty coefficient lists")
    for key in ("num", "den"):
        if not all(np.isfinite(c) for c in getattr(weight, key)):
            raise InputError(f"{p}: key '{key}': found {list(getattr(weight, key))!r}, expected "
                             "finite coefficients")
    return weight
