"""Q(s) by optimization under the small-gain constraint, verified, discretized.

Robust stability of the Q loop [TMECH12]: with G = 1 + W Delta, ||Delta|| < 1, the loop is
stable if |W(jw) Q(jw)| < 1 for all w; a margin of M dB asks |W Q| <= 10^(-M/20).

:func:`synthesize_q` (CasADi + IPOPT, several starts) finds Q of order 2 to 4,

- stable by construction: the denominator is a cascade of sections ``s^2 + 2 zeta w s + w^2``
  (and ``s + w`` for odd orders) with ``w = exp(.)``, ``zeta = exp(.)`` > 0,
- unit DC gain and strictly proper: ``Q = a(0) (1 + c_1 s + ... + c_{n-1} s^{n-1}) / a(s)``,

minimizing the mean of |1 - Q(jw)|^2 over the human-motion band (default 0.1 to 30 rad/s,
i.e. keeping Q near 1 there and so pushing its -3 dB bandwidth out), subject to
|W Q| <= 10^(-M/20) on a log grid (and, when FRFs are given, |(G_i - 1) Q| <= 10^(-M/20)
at every measured point) and |Q| <= 10^(peak/20).

:func:`verify_q` checks a Q afterwards on a grid 10x denser and pointwise against the
measured uncertainty max_i |G_i - 1|. :func:`design_torque_controller` puts PID, Q,
verification and discretization into one :class:`TorqueController`.

>>> res = verify_q([2500.0], [1.0, 70.5, 2500.0], weight=([0.01, 0.0], [0.002, 1.0]))
>>> round(res.q_bandwidth_rad_s)     # the paper's Q: -3 dB at 50 rad/s (50.15)
50
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time

import casadi as ca
import control
import numpy as np
from scipy.optimize import brentq

from .. import progress
from ..analysis.discrete import sampled_loop_check
from ..analysis.plant import worm_plant
from ..bench.rig import default_rig
from ..controller.sos import scipy_sos
from ..diagnostics import warn
from ..errors import ConfigError, DesignWarning, SynthesisError, did_you_mean
from ..io import as_frfs
from ..models.worm import worm_amplification
from ..params import CrseaParams, load_params
from ..results import Result, timing_field
from ..solver import call_solver
from ..uncertainty.envelope import interp_envelope, nominal_key, uncertainty_envelope
from ..uncertainty.weight import weight_nominal
from .closed_loop import PidGains, frd_from_frf, g_do_star, g_ho, g_ho_star, g_ro, paper_q
from .discretize import DiscretePid, c2d, discretize_pid, max_mismatch_db, to_sos
from .pid import ipopt_options, pid_from_poles

#: the bench firmware (``default_rig("crsea")``): the defaults of the discrete controller's
#: sample time, derivative filter and acceleration low-pass, in one place
FIRMWARE_RIG = default_rig("crsea")

#: default frequency grid of the constraint [rad/s] (min, max, points)
DEFAULT_GRID = (1e-2, 1e4, 300)
#: default human-motion band [rad/s]
DEFAULT_BAND = (0.1, 30.0)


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


#: interior points per interval between two measured lines where W and |Q W| are checked
BETWEEN_LINES_POINTS = 16
#: how far |W| may fall below the envelope interpolated between the lines
#: (:func:`~rsea_design.uncertainty.interp_envelope`) before the design refuses W [dB]
WEIGHT_DIP_TOLERANCE_DB = 3.0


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


def _wmag(wtf, w):
    return np.abs(np.asarray(wtf(1j * np.asarray(w)), dtype=complex).reshape(-1))


def _q_resp(num, den, w):
    s = 1j * np.asarray(w, dtype=float)
    return np.polyval(num, s) / np.polyval(den, s)


def bandwidth_3db(num, den, w_lo: float = 1e-3, w_hi: float = 1e5) -> float:
    """First frequency [rad/s] where |H(jw)| drops below |H(0)|/sqrt(2) (inf if none up to w_hi)."""
    w = np.logspace(np.log10(w_lo), np.log10(w_hi), 4000)
    h0 = abs(np.polyval(num, 0.0) / np.polyval(den, 0.0))
    mag = np.abs(_q_resp(num, den, w)) / h0
    below = np.flatnonzero(mag < (1 - 1e-6) / math.sqrt(2))
    if len(below) == 0:
        return math.inf
    i = below[0]
    if i == 0:
        return float(w[0])
    f = lambda x: abs(_q_resp(num, den, [x])[0]) / h0 - 1 / math.sqrt(2)  # noqa: E731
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


# --------------------------------------------------------------------------- results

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


@dataclasses.dataclass(frozen=True)
class SolveStats(Result):
    """What the optimizer did."""

    kind = "solve_stats"
    #: the optimizer (ipopt)
    solver: str
    solve_time_s: float = timing_field()
    n_starts: int
    n_success: int
    #: its return status
    status: str
    objective: float
    grid_points: int
    rounds: int = 1


@dataclasses.dataclass(frozen=True)
class QDesign(Result):
    """An optimized Q(s) (descending powers of s) with its solve statistics.

    ``diagnostics``: the bounds active at the optimum (the |Q| peak cap, the passband
    ripple floor, a box bound on a pole, damping or numerator coefficient) and whether the
    lower order's optimum was kept (no better Q of this order found from it).
    """

    kind = "q_design"
    num: tuple[float, ...]
    den: tuple[float, ...]
    order: int
    margin_target_db: float
    stats: SolveStats
    diagnostics: tuple[str, ...] = ()


class QBoundWarning(UserWarning):
    """A bound of the Q synthesis (peak cap, ripple floor, box bound) is active at the optimum."""


@dataclasses.dataclass(frozen=True)
class DiscreteController(Result):
    """The Q filter and the PID at the controller's sample time."""

    kind = "discrete_controller"
    ts_s: float
    method: str
    q_num: tuple[float, ...]
    q_den: tuple[float, ...]
    #: Q(z) as second-order sections in SciPy's layout (b0, b1, b2, 1, a1, a2), one row a
    #: biquad (``scipy.signal.sosfilt`` runs them); a file of an earlier toolkit, which wrote the
    #: firmware's five numbers (b0, b1, b2, a1, a2), is read into this layout
    q_sos: tuple[tuple[float, ...], ...]
    #: largest |Q(z)| - |Q(s)| up to q_mismatch_up_to_rad_s [dB]
    q_max_mismatch_db: float
    q_mismatch_up_to_rad_s: float
    pid: DiscretePid
    #: the acceleration estimate's low-pass F(z) as one biquad (b0, b1, b2, a1, a2): Tustin of
    #: w^2/(s^2 + 2 zeta w s + w^2) (``(1, 0, 0, 0, 0)``: none; empty: a result from before)
    accel_sos: tuple[float, ...] = ()
    accel_filter_cutoff_rad_s: float = math.nan
    accel_filter_damping: float = math.nan
    #: c_I of the inertia term c_I I_E F(z) (1 - z^-1)^2/T^2 theta_M (1: [TMECH12] eq. 11)
    inertia_compensation: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "q_sos", scipy_sos(self.q_sos))


@dataclasses.dataclass(frozen=True)
class TorqueController(Result):
    """PID + Q(s) torque controller of the cRSEA, verified and discretized."""

    kind = "torque_controller"
    q_num: tuple[float, ...]
    q_den: tuple[float, ...]
    #: order of Q(s) (number of poles)
    order: int
    #: where Q comes from: optimized, or the paper's 2500/(s^2 + 70.5 s + 2500)
    source: str
    pid: PidGains
    #: the robust-stability margin Q was designed to (synthesis.q_filter.margin_db) [dB]
    margin_target_db: float
    #: robust-stability margin: min over w of |W^-1/Q| (small gain: > 0 dB)
    margin_db: float
    #: the frequency of that minimum [rad/s]
    margin_at_rad_s: float
    verification: QVerification
    #: -3 dB bandwidth of Q (disturbance-rejection band) [rad/s]
    q_bandwidth_rad_s: float
    #: -3 dB bandwidth of tau_o/tau_d with Q [rad/s]
    closed_loop_bandwidth_rad_s: float
    discrete: DiscreteController
    stats: SolveStats | None = None
    weight_num: tuple[float, ...] = ()
    weight_den: tuple[float, ...] = ()
    diagnostics: tuple[str, ...] = ()
    #: the actuator the controller was designed for (its constants N_S, N_W, k, I_E go into the
    #: firmware; its worm geometry into the check of the sampled loop); None: not given
    params: CrseaParams | None = None
    #: the nominal of the uncertainty W was fitted with and the FRFs were checked against
    #: (:func:`~rsea_design.uncertainty.nominal_key`; "": no weight)
    weight_nominal_key: str = ""

    # --- LTI objects (python-control) for a notebook: Bode, margins, step responses

    def q_tf(self) -> control.TransferFunction:
        """Q(s) as a python-control transfer function (input ``e``, output ``q``).

        Examples
        --------
        >>> tc = design_torque_controller(([0.01, 0.0], [0.002, 1.0]), use_paper_q=True)
        >>> tc.q_tf().num[0][0].tolist(), tc.q_tf().den[0][0].tolist()
        ([2500.0], [1.0, 70.5, 2500.0])
        """
        return control.tf(list(self.q_num), list(self.q_den), inputs="e", outputs="q", name="Q")

    def q_z(self) -> control.TransferFunction:
        """Q(z) as the firmware runs it: a discrete transfer function with ``dt`` the sample time.

        Examples
        --------
        >>> tc = design_torque_controller(([0.01, 0.0], [0.002, 1.0]), use_paper_q=True, ts=1e-3)
        >>> tc.q_z().dt, round(float(tc.q_z().dcgain()), 12)
        (0.001, 1.0)
        """
        d = self.discrete
        return control.tf(list(d.q_num), list(d.q_den), d.ts_s, inputs="e", outputs="q", name="Q_z")

    def pid_tf(self, discrete: bool = False) -> control.TransferFunction:
        """C(s) = K_P + K_I/s + K_D s, the system ``PID`` (input ``e``, output ``u``; the same
        as ``self.pid.tf()``); ``discrete=True``: the firmware's C(z), ``PID_z``, at ``dt`` = the
        sample time (backward-Euler integral, filtered derivative).

        Examples
        --------
        >>> tc = design_torque_controller(([0.01, 0.0], [0.002, 1.0]), use_paper_q=True)
        >>> [round(float(v), 2) for v in tc.pid_tf().num[0][0]]    # K_D, K_P, K_I of [TMECH12]
        [0.25, 5.0, 25.08]
        """
        if discrete:
            d = self.discrete.pid
            return control.tf(list(d.num_z), list(d.den_z), d.ts_s, inputs="e", outputs="u",
                              name="PID_z")
        return self.pid.tf()

    def loop(self, params=None, mu: float | None = None) -> control.TransferFunction:
        """The closed torque loop of [TMECH12] as one named 1x2 system: inputs ``tau_d``
        (desired torque) and ``tau_h`` (human torque), output ``tau_o`` (output torque).

        ``tau_o = G*_DO tau_d + G*_HO tau_h`` with this PID and Q(s), the spur ratio of
        ``params`` (a :class:`~rsea_design.params.CrseaParams` or its name; default the set the
        design was made for, when it carries one) and the worm
        amplification A(phi, mu): ``mu=None`` takes A = N_W (the design's ideal worm, for which
        G_RO = 1); a friction ``mu`` >= 0 the true A of the worm. The sampled loop of the bench
        (delay, current lag, Q(z)) is :func:`rsea_design.analysis.discrete_loop`.

        Examples
        --------
        >>> tc = design_torque_controller(([0.01, 0.0], [0.002, 1.0]), use_paper_q=True)
        >>> g = tc.loop("kong2012_crsea", mu=0.1)
        >>> g.input_labels, g.output_labels
        (['tau_d', 'tau_h'], ['tau_o'])
        >>> round(float(abs(g(0.0)[0][0])), 9)      # tau_d -> tau_o: unit DC gain (integral action)
        1.0
        """
        if params is None:
            if self.params is None:
                raise ConfigError("loop: this design carries no parameter set; pass params, "
                                  "e.g. 'kong2012_crsea'")
            params = self.params
        pset = load_params(params) if isinstance(params, str) else params
        if not (hasattr(pset, "n_spur") and hasattr(pset, "n_worm")):
            raise ConfigError(f"loop: params {getattr(pset, 'name', pset)!r} is not a compact-RSEA "
                              "parameter set (n_spur, n_worm); expected e.g. 'kong2012_crsea'")
        if mu is None:
            amp = float(pset.n_worm)
        else:
            mu = float(mu)
            if not (np.isfinite(mu) and mu >= 0):
                raise ConfigError(f"loop: mu found {mu}, expected a friction coefficient >= 0")
            amp = float(worm_amplification(pset.worm_angle_rad, mu, pset.worm_radius_ratio))
        q = control.tf(list(self.q_num), list(self.q_den))
        gro = g_ro(self.pid, pset.n_spur, pset.n_worm, amp)
        gdo = g_do_star(gro, q)
        gho = g_ho_star(gro, g_ho(self.pid, pset.n_spur, pset.n_worm, amp), q, amp, pset.n_spur)
        return control.tf([[list(gdo.num[0][0]), list(gho.num[0][0])]],
                          [[list(gdo.den[0][0]), list(gho.den[0][0])]],
                          inputs=["tau_d", "tau_h"], outputs=["tau_o"], name="torque_loop")


# --------------------------------------------------------------------------- feasibility

def _check_feasible(wtf, frf_w, frf_m, level: float, margin_db: float) -> None:
    """SynthesisError when no unit-DC-gain Q can meet the margin."""
    if wtf is not None:
        w0 = abs(complex(np.asarray(wtf(0j)).reshape(-1)[0]))
        if w0 >= level:
            wg = np.logspace(-4, 4, 2000)
            above = wg[_wmag(wtf, wg) >= level]
            upto = f" and stays above it up to {above[np.flatnonzero(np.diff(np.r_[above, np.inf]) > above * 0.01)[0]]:.3g} rad/s" if len(above) else ""
            raise SynthesisError(
                f"no Q can meet a {margin_db:g} dB margin: the uncertainty weight |W| is "
                f"{20 * np.log10(w0):.2f} dB at 0 rad/s (DC), above -{margin_db:g} dB{upto}; "
                f"every Q with Q(0) = 1 has |Q| -> 1 there, so the best margin any unit-DC-gain Q "
                f"can reach is {-20 * np.log10(w0):.2f} dB (approached as its bandwidth goes to 0)")
    if frf_w is not None and len(frf_w):
        m0 = float(frf_m[0])
        if m0 >= level:
            raise SynthesisError(
                f"no Q can meet a {margin_db:g} dB margin: the measured uncertainty max_i |G_i - 1| "
                f"is {20 * np.log10(m0):.2f} dB at the lowest measured frequency {frf_w[0]:.4g} rad/s, "
                f"above -{margin_db:g} dB; a unit-DC-gain Q is near 1 there unless its bandwidth is "
                f"far below {frf_w[0]:.4g} rad/s, so the best margin reachable with Q near 1 there is "
                f"{-20 * np.log10(m0):.2f} dB")


# --------------------------------------------------------------------------- optimization

def _ipopt_opts(options):
    return ipopt_options(options, max_iter=800, tol=1e-8)


def _sections(order: int):
    """Kinds of the denominator sections: 1 (s + w) or 2 (s^2 + 2 zeta w s + w^2)."""
    return ([1] if order % 2 else []) + [2] * (order // 2)


def _q_from_x(x: np.ndarray, order: int, w_ref: float) -> tuple[list[float], list[float]]:
    """Coefficients (descending powers of s, physical units) from the decision vector."""
    den = np.array([1.0])
    i = 0
    for kind in _sections(order):
        if kind == 1:
            w = np.exp(x[i]) * w_ref
            den = np.polymul(den, [1.0, w])
            i += 1
        else:
            w, z = np.exp(x[i]) * w_ref, np.exp(x[i + 1])
            den = np.polymul(den, [1.0, 2 * z * w, w * w])
            i += 2
    c = np.where(np.abs(x[i:]) < 1e-7, 0.0, x[i:])   # solver round-off: no zeros at |s| ~ 1e7 w_ref
    a0 = den[-1]
    # b(s) = a0 (1 + sum c_k (s/w_ref)^k)
    num = np.trim_zeros(np.array([a0 * c[k - 1] / w_ref**k for k in range(order - 1, 0, -1)] + [a0]), "f")
    return [float(v) for v in num], [float(v) for v in den]


def _q_eval(x, order, nu):
    """Real/imag parts of a(j nu), b(j nu) and log|a|^2 (CasADi; nu numeric or symbolic)."""
    nsec = _sections(order)
    one = nu * 0 + 1
    are, aim = one, nu * 0
    loga2 = 0
    a0 = 1
    i = 0
    for kind in nsec:
        if kind == 1:
            w = ca.exp(x[i])
            sr, si = w * one, nu
            a0 = a0 * w
            i += 1
        else:
            w, z = ca.exp(x[i]), ca.exp(x[i + 1])
            sr, si = w**2 - nu**2, 2 * z * w * nu
            a0 = a0 * w**2
            i += 2
        loga2 = loga2 + ca.log(sr**2 + si**2)
        are, aim = are * sr - aim * si, are * si + aim * sr
    c = x[i:]
    bre, bim = one, nu * 0
    for k in range(1, order):
        p = nu**k
        r = k % 4          # (j nu)^k = j^k nu^k
        if r == 1:
            bim = bim + c[k - 1] * p
        elif r == 2:
            bre = bre - c[k - 1] * p
        elif r == 3:
            bim = bim - c[k - 1] * p
        else:
            bre = bre + c[k - 1] * p
    return are, aim, loga2, a0 * bre, a0 * bim


#: relative frequencies r_k at which |Q(j w_b r_k)| >= -3 dB is imposed (bandwidth mode)
_PASSBAND_FRACTIONS = np.logspace(-3, 0, 40)
#: the dense fractions on which the passband is verified (between the 40 points an optimum of
#: order 4 could dip below -3 dB and come back: a -3 dB bandwidth of 39.6 rad/s was seen for
#: w_b = 48.3); the local minima that break the floor are added to the constraint points
_PASSBAND_DENSE = np.logspace(-3, 0, 3000)


def _passband_floor(r, ripple: float) -> np.ndarray:
    return np.where(np.asarray(r) <= 0.5, ripple, math.sqrt(0.5))


def _passband_violations(num, den, w_b: float, ripple: float) -> np.ndarray:
    """Fractions r (dense grid) at local minima of |Q(j w_b r)| below the passband floor."""
    r = _PASSBAND_DENSE
    mag = np.abs(_q_resp(num, den, w_b * r)) / _passband_floor(r, ripple)
    loc = (mag < 1 - 1e-4) & (mag <= np.r_[np.inf, mag[:-1]]) & (mag <= np.r_[mag[1:], np.inf])
    return r[loc]


def _x_from_den(den, order: int, w_ref: float) -> list[float]:
    """Section parameters (log w/w_ref, log zeta) of an all-pole denominator; c = 0."""
    roots = np.roots(np.asarray(den, dtype=float))
    cplx = sorted([r for r in roots if r.imag > 1e-9], key=abs)
    real = sorted([-r.real for r in roots if abs(r.imag) <= 1e-9])
    x = []
    for kind in _sections(order):
        if kind == 1:
            x.append(math.log(real.pop(0) / w_ref))
        else:
            if cplx:
                r = cplx.pop(0)
                wn, z = abs(r), -r.real / abs(r)
            else:
                r1, r2 = real.pop(0), real.pop(0)
                wn, z = math.sqrt(r1 * r2), (r1 + r2) / (2 * math.sqrt(r1 * r2))
            x += [math.log(wn / w_ref), math.log(min(max(z, 0.0501), 4.99))]
    return x + [0.0] * (order - 1)


#: the new real pole of an order-(n-1) Q embedded in order n: this many times the largest
#: pole magnitude (even -> odd order), or, merged with the real pole w1 into one section
#: (odd -> even), at this many times w1 (damping (1 + r)/(2 sqrt r) = 4.79 < 5, the bound)
_FAR_POLE_RATIO = 90.0


def _embed_lower(lower, order: int, w_ref: float) -> tuple[list[float], list[float], list[float]] | None:
    """An order-``order`` Q equal to the order-(n-1) ``lower`` times a far real pole.

    Returns ``(x, num, den)``: the decision vector (section parameters and numerator
    coefficients c, without the bandwidth variable) and the embedded Q's coefficients,
    or None when the lower Q does not fit the section bounds.
    """
    den_l = np.asarray(lower.den, float)
    num_l = np.asarray(lower.num, float)
    a0 = den_l[-1]
    b = num_l[::-1] / a0                          # ascending: 1 + b1 s + ...
    c = [float(b[k] * w_ref**k) if k < b.size else 0.0 for k in range(1, order)]
    roots = np.roots(den_l)
    x: list[float] = []
    if order % 2:                                  # even lower order: its quadratics, plus s + p
        p = min(_FAR_POLE_RATIO * float(np.max(np.abs(roots))), 0.99e3 * w_ref)
        quads = []
        cplx = [r for r in roots if r.imag > 1e-12 * abs(r)]
        real = sorted(float(-r.real) for r in roots if abs(r.imag) <= 1e-12 * abs(r))
        for r in cplx:
            quads.append((abs(r), -r.real / abs(r)))
        while len(real) >= 2:
            r1, r2 = real.pop(0), real.pop(0)
            quads.append((math.sqrt(r1 * r2), (r1 + r2) / (2 * math.sqrt(r1 * r2))))
        x.append(math.log(p / w_ref))
        extra = [1.0, p]
    else:                                          # odd lower order: merge its real pole with p
        real_idx = [i for i, r in enumerate(roots) if abs(r.imag) <= 1e-9 * max(abs(r), 1.0)]
        if not real_idx:
            return None
        best = None
        for i in real_idx:
            w1 = float(-roots[i].real)
            rest = np.real(np.poly(np.delete(roots, i)))
            quads_i, ok = [], True
            rr = np.roots(rest)
            cplx = [r for r in rr if r.imag > 1e-12 * abs(r)]
            real = sorted(float(-r.real) for r in rr if abs(r.imag) <= 1e-12 * abs(r))
            for r in cplx:
                quads_i.append((abs(r), -r.real / abs(r)))
            while len(real) >= 2:
                r1, r2 = real.pop(0), real.pop(0)
                quads_i.append((math.sqrt(r1 * r2), (r1 + r2) / (2 * math.sqrt(r1 * r2))))
            ok = all(0.05 <= z <= 5.0 for _, z in quads_i)
            if ok and (best is None or w1 > best[0]):
                best = (w1, quads_i)
        if best is None:
            return None
        w1, quads = best
        p = _FAR_POLE_RATIO * w1
        quads.append((math.sqrt(w1 * p), (w1 + p) / (2 * math.sqrt(w1 * p))))
        extra = [1.0, p]
    for wn, z in quads:
        if not (1e-3 <= wn / w_ref <= 1e3 and 0.05 <= z <= 5.0):
            return None
        x += [math.log(wn / w_ref), math.log(z)]
    den = np.polymul(den_l, extra)
    num = num_l * extra[1]
    return x + c, [float(v) for v in num], [float(v) for v in den]


def _passband_ok(num, den, w_b: float, ripple: float) -> bool:
    return _passband_violations(num, den, w_b, ripple).size == 0


def _active_bounds(x, lbx, ubx, order, num, den, peak_db, ripple_db, w_b, objective, grid) -> list[str]:
    """What bounds the optimum touches: box bounds of x, the |Q| peak cap, the ripple floor."""
    notes = []
    names = []
    for k, kind in enumerate(_sections(order)):
        names.append(f"pole frequency of section {k + 1} (bounds 1e-3 to 1e3 x w_ref)")
        if kind == 2:
            names.append(f"damping ratio of section {k + 1} (bounds 0.05 to 5)")
    names += [f"numerator coefficient c{k} (bounds +-1e3)" for k in range(1, order)]
    for i, name in enumerate(names):
        lo, hi = lbx[i], ubx[i]
        if lo == hi:
            continue
        tol = 1e-4 * max(1.0, hi - lo)
        if x[i] <= lo + tol:
            notes.append(f"the {name} is at its lower bound")
        elif x[i] >= hi - tol:
            notes.append(f"the {name} is at its upper bound")
    wd = np.logspace(np.log10(grid[0]), np.log10(grid[1]), int(grid[2]) * 10)
    mag_db = 20 * np.log10(np.abs(_q_resp(num, den, wd)))
    i = int(np.argmax(mag_db))
    if mag_db[i] >= peak_db - 0.01:
        notes.append(f"the peak cap on |Q| is active: {mag_db[i]:.3f} dB at {wd[i]:.4g} rad/s against "
                     f"max_q_peak_db {peak_db:g} dB (a higher cap trades peaking for bandwidth)")
    if objective == "bandwidth" and np.isfinite(w_b):
        r = _PASSBAND_FRACTIONS[_PASSBAND_FRACTIONS <= 0.5]
        low = 20 * np.log10(np.abs(_q_resp(num, den, w_b * r)))
        j = int(np.argmin(low))
        if low[j] <= -ripple_db + 0.01:
            notes.append(f"the passband ripple floor is active: |Q| = {low[j]:.3f} dB at "
                         f"{w_b * r[j]:.4g} rad/s (-{ripple_db:g} dB allowed up to half the bandwidth)")
    return notes


def _build_solver(order, nu_con, logw2_con, nu_band, level, peak, objective, options,
                  ripple=10 ** (-1 / 20), fractions=_PASSBAND_FRACTIONS):
    nx = sum(_sections(order)) + (order - 1)
    x = ca.SX.sym("x", nx + (1 if objective == "bandwidth" else 0))
    xq = x[:nx]
    _, _, loga2, bre, bim = _q_eval(xq, order, ca.DM(nu_con))
    logq2 = ca.log(bre**2 + bim**2 + 1e-300) - loga2
    g = [ca.DM(logw2_con) + logq2 - 2 * math.log(level), logq2 - 2 * math.log(peak)]
    if objective == "bandwidth":
        fractions = np.asarray(fractions, dtype=float)
        nub = ca.exp(x[nx]) * ca.DM(fractions)
        _, _, loga2_p, bre_p, bim_p = _q_eval(xq, order, nub)
        # 1e-3 (0.009 dB) above the floors: an optimum that sits on a -3 dB shelf (order 4 does)
        # must not dip below it between the constraint points
        floor = np.where(fractions <= 0.5, 2 * math.log(ripple), math.log(0.5)) + 2 * math.log(1 + 1e-3)
        g.append(ca.DM(floor) - (ca.log(bre_p**2 + bim_p**2 + 1e-300) - loga2_p))
        f = -x[nx]
    else:
        are_b, aim_b, loga2_b, bre_b, bim_b = _q_eval(xq, order, ca.DM(nu_band))
        s2 = ((are_b - bre_b) ** 2 + (aim_b - bim_b) ** 2) / ca.exp(loga2_b)
        f = ca.log(ca.sum1(s2) / len(nu_band))
    g = ca.vertcat(*g)
    solver = ca.nlpsol("qfilter", "ipopt", {"x": x, "f": f, "g": g}, _ipopt_opts(options))
    return solver, nx, g.shape[0]


#: results of :func:`synthesize_q` in this process, by a digest of all its inputs: an order n
#: solves order n-1 first (monotone), so a loop over the orders reuses each lower optimum
_MEMO: dict[str, QDesign] = {}


def _memo_key(wtf, frfs, *rest) -> str | None:
    h = hashlib.sha256()
    if wtf is not None:
        h.update(np.asarray(wtf.num[0][0], float).tobytes() + b"|" + np.asarray(wtf.den[0][0], float).tobytes())
    h.update(b"#")
    for f in frfs or ():
        try:
            h.update(np.asarray(f.w_rad_s, float).tobytes() + np.asarray(f.response, complex).tobytes())
        except (AttributeError, TypeError, ValueError):
            return None
        h.update(b";")
    for v in rest:
        if isinstance(v, QDesign):
            v = (v.num, v.den, v.order, v.stats.objective)
        elif isinstance(v, dict):
            v = sorted((str(k), repr(x)) for k, x in v.items())
        h.update(repr(v).encode() + b",")
    return h.hexdigest()


#: accepted objectives of :func:`synthesize_q`
OBJECTIVES = ("bandwidth", "band")


def synthesize_q(weight=None, frfs=None, *, order: int = 2, margin_db: float = 15.0,
                 objective: str = "bandwidth", band_rad_s: tuple[float, float] = DEFAULT_BAND,
                 grid: tuple[float, float, int] = DEFAULT_GRID, max_q_peak_db: float = 1.0,
                 passband_ripple_db: float = 1.0, zeros: bool = False,
                 n_starts: int = 4, max_refinements: int = 3, solver_options: dict | None = None,
                 lower: QDesign | None = None, monotone: bool = True, nominal=1) -> QDesign:
    """Optimize Q(s) of ``order`` (2..4) under |W Q| <= 10^(-margin/20) (CasADi + IPOPT).

    Monotone in the order (``monotone``, default): an order n > 2 also starts from the
    order n-1 optimum (``lower``, else solved first with the same arguments) embedded as an
    order-n Q with one more, far real pole (feasible: |Q| only drops), and keeps that
    embedded Q when no start does better, so the objective of order n is never worse than
    that of order n-1 (the far pole costs at most ~1e-4 of the bandwidth).

    Parameters
    ----------
    weight : (num, den) or UncertaintyWeight or dict or TransferFunction, optional
        The uncertainty weight W(s). At least one of ``weight`` and ``frfs``.
    frfs : list of Frf or control.FRD, optional
        Measured closed-loop FRFs of the PID loop; the envelope max_i |G_i - 1| at each
        measured frequency adds the constraint max_i |(G_i - 1) Q| <= level there.
    order : int
        Order of Q, 2 to 4.
    margin_db : float
        Robust-stability margin [dB] (|W^-1/Q| >= margin).
    objective : {"bandwidth", "band"}
        ``"bandwidth"`` (default): maximize w_b such that |Q(jw)| >= -3 dB for all
        w <= w_b and >= -``passband_ripple_db`` for w <= w_b/2 (imposed at w_b r_k, r_k
        log-spaced in [1e-3, 1]), i.e. the -3 dB bandwidth with a flat passband (without
        the ripple bound the optimum sags by 3 dB over the whole band). ``"band"``: minimize the mean of |1 - Q(jw)|^2 over ``band_rad_s``
        (this keeps Q near 1 in the band but, with a free numerator, may trade the -3 dB
        bandwidth for a smaller low-frequency |1 - Q|).
    band_rad_s : (float, float)
        Human-motion band of the ``"band"`` objective.
    grid : (float, float, int)
        Log grid (w_min, w_max [rad/s], points) of the W constraint.
    max_q_peak_db : float
        Bound on |Q| [dB] on the grid (no resonant Q).
    passband_ripple_db : float
        Lowest |Q| [-dB] allowed up to half the bandwidth (``"bandwidth"`` objective).
    zeros : bool
        Free numerator (zeros of Q; relative degree 1). Default False: all-pole Q like
        the paper's, which IPOPT solves reliably; with zeros the problem is badly
        conditioned (near pole-zero cancellations) and converges less often.
    n_starts : int
        Number of starting points.
    lower, monotone : QDesign, bool
        See above; ``monotone=False`` solves this order from its own starts only.
    max_refinements : int
        Exchange rounds: after a solve, the local maxima of |W Q| on the 10x denser
        verification grid that exceed the level are added as constraint points and the
        best solution is re-solved from there (at most this many times).
    solver_options : dict, optional
        CasADi ``nlpsol`` options merged over quiet IPOPT defaults.
    nominal : 1, "mean", ... or None
        The nominal of the FRFs' uncertainty max_i |G_i/G_nom - 1| (:func:`measured_envelope`):
        the one W was fitted against (:func:`~rsea_design.uncertainty.weight_nominal`).

    Raises
    ------
    SynthesisError
        When no unit-DC-gain Q can meet the margin (says where and the best reachable
        margin), or when no start converges to a feasible Q.
    """
    if isinstance(order, bool) or not isinstance(order, int) or not 2 <= order <= 4:
        raise ConfigError(f"Q order: found {order!r}, expected an integer 2, 3 or 4")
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
    if isinstance(n_starts, bool) or not isinstance(n_starts, int) or n_starts < 1:
        raise ConfigError(f"n_starts: found {n_starts!r}, expected an integer >= 1")
    if not (np.isfinite(max_q_peak_db) and max_q_peak_db >= 0):
        raise ConfigError(f"max_q_peak_db: found {max_q_peak_db}, expected a number >= 0 dB")
    wtf = weight_tf(weight)
    if wtf is None and not frfs:
        raise ConfigError("synthesize_q: give an uncertainty weight, measured FRFs, or both")
    key = _memo_key(wtf, frfs, order, margin_db, objective, band_rad_s, grid, max_q_peak_db,
                    passband_ripple_db, zeros, n_starts, max_refinements, solver_options, lower,
                    monotone, nominal, getattr(weight, "envelope", None) if nominal is None else None)
    if key is not None and key in _MEMO:
        hit = _MEMO[key]
        if monotone and order > 2 and lower is None:
            # the order n-1 design this one started from (a memo hit too): its warnings come
            # first, as when it was computed, so a second run warns as the first did
            synthesize_q(weight, frfs, order=order - 1, margin_db=margin_db, objective=objective,
                         band_rad_s=band_rad_s, grid=grid, max_q_peak_db=max_q_peak_db,
                         passband_ripple_db=passband_ripple_db, zeros=zeros, n_starts=n_starts,
                         max_refinements=max_refinements, solver_options=solver_options,
                         nominal=nominal)
        for d in hit.diagnostics:
            warn(d, QBoundWarning)
        return hit
    level = 10 ** (-margin_db / 20)
    frf_w, frf_m = measured_envelope(frfs, nominal, weight) if frfs else (None, None)
    _check_feasible(wtf, frf_w, frf_m, level, margin_db)

    if wtf is not None:
        wc = np.logspace(np.log10(grid[0]), np.log10(grid[1]), int(grid[2]))
        mc = _wmag(wtf, wc)
    else:
        wc, mc = np.zeros(0), np.zeros(0)
    if frfs:
        ew, em = frf_w, frf_m
        keep = em > 0
        wc = np.concatenate([wc, ew[keep]])
        mc = np.concatenate([mc, em[keep]])
    # reference frequency: where the uncertainty first reaches the margin level
    above = wc[mc >= level]
    w_ref = float(np.min(above)) if len(above) else float(band_rad_s[1]) * 3
    active = mc > level * 1e-3     # points far below the level cannot bind
    nu_w = wc[active] / w_ref
    logw2 = 2 * np.log(mc[active])
    wpk = np.logspace(np.log10(grid[0]), np.log10(grid[1]), 100)
    nu_all = np.concatenate([nu_w, wpk / w_ref])
    logw2_all = np.concatenate([logw2, np.full(len(wpk), -700.0)])
    nu_band = np.logspace(np.log10(band_rad_s[0]), np.log10(band_rad_s[1]), 120) / w_ref
    peak = 10 ** (max_q_peak_db / 20)
    if not (np.isfinite(passband_ripple_db) and 0 < passband_ripple_db <= 3.0103):
        raise ConfigError(f"passband_ripple_db: found {passband_ripple_db}, expected in (0, 3.01] dB")
    nsec = _sections(order)
    nx = sum(nsec) + (order - 1)
    lbx, ubx = [], []
    for kind in nsec:
        lbx += [math.log(1e-3)] + ([math.log(0.05)] if kind == 2 else [])
        ubx += [math.log(1e3)] + ([math.log(5.0)] if kind == 2 else [])
    lim = 1e3 if zeros else 0.0
    lbx += [-lim] * (order - 1)
    ubx += [lim] * (order - 1)
    if objective == "bandwidth":
        lbx.append(math.log(1e-4))
        ubx.append(math.log(1e3))
    rng = np.random.default_rng(12345)
    starts = []
    for j in range(n_starts):
        scales = [0.5, 1.0, 0.3, 1.5, 0.7, 1.2] if objective == "bandwidth" else [0.2, 0.35, 0.5, 0.8, 0.1, 1.0]
        scale = scales[j % 6] * (1 + 0.1 * (j // 6))
        x0 = []
        for kind in nsec:
            x0 += [math.log(scale)] + ([math.log([0.7, 1.0, 0.5][j % 3])] if kind == 2 else [])
        x0 += list(0.1 * rng.standard_normal(order - 1)) if (j % 2 and zeros) else [0.0] * (order - 1)
        if objective == "bandwidth":
            x0.append(math.log(0.3 * scale))
        starts.append(x0)
    emb = None
    if monotone and order > 2:
        if lower is None:
            lower = synthesize_q(weight, frfs, order=order - 1, margin_db=margin_db,
                                 objective=objective, band_rad_s=band_rad_s, grid=grid,
                                 max_q_peak_db=max_q_peak_db, passband_ripple_db=passband_ripple_db,
                                 zeros=zeros, n_starts=n_starts, max_refinements=max_refinements,
                                 solver_options=solver_options, nominal=nominal)
        if lower.order != order - 1:
            raise ConfigError(f"lower: an order-{lower.order} Q given for order {order}; expected "
                              f"order {order - 1}")
        emb = _embed_lower(lower, order, w_ref)
        if emb is not None:
            x_emb = list(emb[0])
            if objective == "bandwidth":
                wb = float(lower.stats.objective)
                ripple = 10 ** (-passband_ripple_db / 20)
                if not _passband_ok(emb[1], emb[2], wb, ripple):
                    lo, hi = 0.0, wb          # the largest w_b whose passband floors hold
                    for _ in range(50):
                        mid = 0.5 * (lo + hi)
                        lo, hi = (mid, hi) if _passband_ok(emb[1], emb[2], mid, ripple) else (lo, mid)
                    wb = lo
                emb = (emb[0], emb[1], emb[2], wb)
                x_emb.append(math.log(wb / w_ref))
            else:
                emb = (emb[0], emb[1], emb[2], float(lower.stats.objective))
            x_emb = [min(max(v, lo), hi) for v, lo, hi in zip(x_emb, lbx, ubx)]
            starts.insert(0, x_emb)
    if objective == "band" and not zeros:
        # |1 - Q|^2 has a plateau (Q ~ 0 in the band) that IPOPT walks into from poor starts;
        # start from the bandwidth-optimal Q instead (feasible, near the useful region)
        try:
            bw_q = synthesize_q(weight, frfs, order=order, margin_db=margin_db, grid=grid,
                                max_q_peak_db=max_q_peak_db, passband_ripple_db=passband_ripple_db,
                                n_starts=n_starts, max_refinements=max_refinements,
                                solver_options=solver_options, nominal=nominal)
            starts.insert(0, _x_from_den(bw_q.den, order, w_ref))
        except SynthesisError:
            pass
    # exchange rounds: solve on the grid, check |W Q| on the 10x denser verification grid,
    # add the violating local maxima to the constraint points, solve again
    wdense = np.logspace(np.log10(grid[0]), np.log10(grid[1]), int(grid[2]) * 10)
    mdense = _wmag(wtf, wdense) if wtf is not None else None
    best, n_ok, status, rounds = None, 0, "", 0
    fractions = _PASSBAND_FRACTIONS.copy()
    kept, best_x = None, None
    t0 = time.perf_counter()
    for rounds in range(1, max_refinements + 2):
        opts = dict(solver_options or {})
        if objective == "band" and rounds == 1:
            # the exact Hessian of log mean |1 - Q|^2 is indefinite far from the optimum and
            # IPOPT then walks to a flat Q ~ 0; L-BFGS converges reliably from the starts (the
            # exchange rounds start at the optimum, where L-BFGS's first step is too long)
            opts = {"ipopt.hessian_approximation": "limited-memory", **opts}
        if rounds > 1:
            opts = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-4, **opts}
        solver, nx, ng = _build_solver(order, nu_all, logw2_all, nu_band, level, peak, objective,
                                       opts, 10 ** (-passband_ripple_db / 20), fractions)
        best, n_round = None, 0
        # progress: the multi-start solves of the first round (an exchange round is one solve)
        round_starts = (progress.iterate(starts, f"Q synthesis, order {order}", unit="start")
                        if rounds == 1 else [list(best_x)])
        for x0 in round_starts:
            sol = call_solver(solver, x0=x0, lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
            st = solver.stats()
            status = st["return_status"]
            g = np.asarray(sol["g"]).ravel()
            ok = st["success"] or status == "Solved_To_Acceptable_Level"
            if ok and np.max(g) <= 1e-6:
                n_round += 1
                if best is None or float(sol["f"]) < best[1]:
                    best = (np.asarray(sol["x"]).ravel()[:nx], float(sol["f"]), status)
                    best_x = np.asarray(sol["x"]).ravel()
        if rounds == 1:
            n_ok = n_round
        if best is None:
            best, best_x = kept if kept is not None else (None, None)
            break
        kept = (best, best_x)
        num_c, den_c = _q_from_x(best[0], order, w_ref)
        qmag = np.abs(_q_resp(num_c, den_c, wdense))
        new_w, new_l = [], []
        if mdense is not None:
            prod = mdense * qmag
            viol = np.flatnonzero((prod > level * (1 + 1e-4)) & (prod >= np.r_[0, prod[:-1]])
                                  & (prod >= np.r_[prod[1:], 0]))
            new_w.append(wdense[viol])
            new_l.append(2 * np.log(mdense[viol]))
        vpk = np.flatnonzero((qmag > peak * (1 + 1e-4)) & (qmag >= np.r_[0, qmag[:-1]])
                             & (qmag >= np.r_[qmag[1:], 0]))
        new_w.append(wdense[vpk])
        new_l.append(np.full(len(vpk), -700.0))
        new_w, new_l = np.concatenate(new_w), np.concatenate(new_l)
        new_r = (_passband_violations(num_c, den_c, float(np.exp(best_x[nx]) * w_ref),
                                      10 ** (-passband_ripple_db / 20))
                 if objective == "bandwidth" else np.zeros(0))
        if len(new_w) == 0 and len(new_r) == 0:
            break
        fractions = np.concatenate([fractions, new_r])
        nu_all = np.concatenate([nu_all, new_w / w_ref])
        logw2_all = np.concatenate([logw2_all, new_l])
    elapsed = time.perf_counter() - t0
    from_lower = best is None and emb is not None
    if from_lower:
        # no start converged: the lower order's optimum, embedded, is feasible (|Q| only drops)
        x_e = list(emb[0]) + ([math.log(emb[3] / w_ref)] if objective == "bandwidth" else [])
        best_x = np.asarray(x_e)
        best = (best_x[:nx], -math.log(emb[3] / w_ref) if objective == "bandwidth"
                else math.log(emb[3]), status)
    if best is None:
        raise SynthesisError(
            f"Q synthesis (order {order}, margin {margin_db:g} dB): none of {n_starts} starts "
            f"converged to a Q meeting the margin (last IPOPT status: {status}); try a lower "
            f"margin, another order or more starts")
    num, den = _q_from_x(best[0], order, w_ref)
    obj = float(np.exp(-best[1]) * w_ref) if objective == "bandwidth" else float(np.exp(best[1]))
    status_out, x_out = best[2], list(best[0])
    w_b = float(np.exp(best_x[nx]) * w_ref) if objective == "bandwidth" else math.nan
    diagnostics = []
    if objective == "bandwidth":
        bad_r = _passband_violations(num, den, w_b, 10 ** (-passband_ripple_db / 20))
        if bad_r.size:
            diagnostics.append(
                f"order {order}: after {rounds} exchange round(s) |Q| still dips below the passband "
                f"floor at {bad_r.size} point(s) below w_b = {w_b:.4g} rad/s (first at "
                f"{w_b * bad_r[0]:.4g} rad/s); its -3 dB bandwidth is {bandwidth_3db(num, den):.4g} rad/s")
    if emb is not None:
        if objective == "bandwidth":
            new_v, low_v = bandwidth_3db(num, den), bandwidth_3db(emb[1], emb[2])
            worse = new_v < low_v
        else:
            new_v, low_v = obj, emb[3]
            worse = new_v > low_v
        if worse or from_lower:
            diagnostics.append(
                f"order {order}: none of {n_starts} starts converged to a feasible Q; the "
                f"order-{order - 1} optimum is kept, with a far real pole added" if from_lower else
                f"order {order}: no start did better than the order-{order - 1} optimum "
                f"({'-3 dB bandwidth' if objective == 'bandwidth' else 'objective'} {new_v:.6g} "
                f"against {low_v:.6g}); that Q is kept, with a far real pole added")
            num, den, obj = emb[1], emb[2], emb[3]
            status_out, x_out, w_b = "lower order kept", list(emb[0]), emb[3]
    notes = _active_bounds(x_out, lbx, ubx, order, num, den, max_q_peak_db, passband_ripple_db,
                           w_b, objective, grid)
    if notes:
        diagnostics.append(f"order {order}: bound(s) active at the optimum: " + "; ".join(notes))
    for d in diagnostics:
        warn(d, QBoundWarning)
    stats = SolveStats(solver="ipopt", solve_time_s=elapsed, n_starts=n_starts, n_success=n_ok,
                       status=status_out, objective=obj, grid_points=ng, rounds=rounds)
    out = QDesign(num=tuple(num), den=tuple(den), order=order, margin_target_db=float(margin_db),
                  stats=stats, diagnostics=tuple(diagnostics))
    if key is not None:
        if len(_MEMO) >= 32:
            _MEMO.pop(next(iter(_MEMO)))
        _MEMO[key] = out
    return out


# --------------------------------------------------------------------------- verification

#: what the margin is taken against: the weight, the measured FRFs, or both (the smaller)
BASES = ("both", "weight", "frf")


def verify_q(q_num, q_den, weight=None, frfs=None, *, grid: tuple[float, float, int] = DEFAULT_GRID,
             density: int = 10, basis: str = "both", nominal=1) -> QVerification:
    """Margin of Q on a grid ``density`` times denser than ``grid`` and pointwise on FRFs.

    The margin is min_w -20 log10 |W Q| (= |W^-1/Q| in dB) for the weight and
    min_w -20 log10 |Q| max_i |G_i/G_nom - 1| on the measured lines (``nominal`` as in
    :func:`measured_envelope`); ``margin_db`` is the one of ``basis`` (``"both"``: the smaller
    of those available). Between the lines (reported, not in ``margin_db``): the margin
    against the larger of |W| and the interpolated envelope, and how far |W| dips below that
    envelope (``weight_dip_db``).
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
    qd = _q_resp(q_num, q_den, wd)
    mw, mw_at = math.inf, math.nan
    if wtf is not None:
        prod = _wmag(wtf, wd) * np.abs(qd)
        i = int(np.argmax(prod))
        mw, mw_at = float(-20 * np.log10(prod[i])), float(wd[i])
    mf, mf_at = math.inf, math.nan
    cl_bw, cl_src = math.inf, "none"
    mb = mb_at = dip = dip_at = math.nan
    if frfs:
        fw, fm = measured_envelope(frfs, nominal, weight)
        prod = fm * np.abs(_q_resp(q_num, q_den, fw))
        i = int(np.argmax(prod))
        mf, mf_at = float(-20 * np.log10(prod[i])), float(fw[i])
        wb = between_lines(fw, wtf)
        eb = interp_envelope(fw, fm, wb)
        ub = np.maximum(eb, _wmag(wtf, wb)) if wtf is not None else eb
        prod_b = ub * np.abs(_q_resp(q_num, q_den, wb))
        i = int(np.argmax(prod_b))
        mb, mb_at = float(-20 * np.log10(prod_b[i])), float(wb[i])
        if wtf is not None:
            below = 20 * np.log10(eb / np.maximum(_wmag(wtf, wb), 1e-300))
            i = int(np.argmax(below))
            dip, dip_at = float(below[i]), float(wb[i])
        bws = []
        for f in frfs:
            d = frd_from_frf(f)
            g = d.frdata[0, 0, :]
            q = _q_resp(q_num, q_den, d.omega)
            bws.append(frd_bandwidth_3db(d.omega, g / (1 - q + g * q)))
        cl_bw, cl_src = float(min(bws)), "measured FRFs: min over i of G_i/(1 - Q + G_i Q)"
        if not np.isfinite(cl_bw):
            cl_bw = float(max(np.max(f.w_rad_s) for f in frfs))
            cl_src += " (no -3 dB crossing up to the highest measured frequency: a lower bound)"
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
                         q_peak_db=float(20 * np.log10(np.max(np.abs(qd)))), n_grid=n,
                         margin_between_lines_db=mb, margin_between_lines_at_rad_s=mb_at,
                         weight_dip_db=dip, weight_dip_at_rad_s=dip_at)


# --------------------------------------------------------------------------- whole design

def accel_biquad(cutoff_rad_s: float, damping: float, ts: float) -> tuple[float, ...]:
    """Tustin of w^2 / (s^2 + 2 zeta w s + w^2) as (b0, b1, b2, a1, a2), no prewarping: the
    acceleration low-pass of the bench firmware (as :func:`rsea_design.bench.sim.accel_filter_coefficients`);
    ``(1, 0, 0, 0, 0)`` for a cut-off of 0 (no filter).

    >>> b = accel_biquad(300.0, 0.7, 1e-3)
    >>> round((b[0] + b[1] + b[2]) / (1 + b[3] + b[4]), 12)     # unit DC gain
    1.0
    """
    if not (np.isfinite(cutoff_rad_s) and 0.0 <= cutoff_rad_s < math.pi / ts):
        raise ConfigError(f"acceleration filter cut-off: found {cutoff_rad_s:g} rad/s, expected 0 "
                          f"(no filter) up to the Nyquist frequency pi/T = {math.pi / ts:.0f} rad/s")
    if cutoff_rad_s == 0.0:
        return (1.0, 0.0, 0.0, 0.0, 0.0)
    if not (np.isfinite(damping) and 0.0 < damping <= 10.0):
        raise ConfigError(f"acceleration filter damping: found {damping:g}, expected (0, 10]")
    wa, k = float(cutoff_rad_s), 2.0 / ts
    a = (k * k + 2 * damping * wa * k + wa * wa, 2 * wa * wa - 2 * k * k,
         k * k - 2 * damping * wa * k + wa * wa)
    b = wa * wa
    return (b / a[0], 2 * b / a[0], b / a[0], a[1] / a[0], a[2] / a[0])


def discretize_controller(q_num, q_den, pid: PidGains, ts: float = FIRMWARE_RIG.sample_time_s,
                          method: str = "matched", prewarp_rad_s: float | None = None,
                          derivative_cutoff_rad_s: float | None = None,
                          accel_filter_cutoff_rad_s: float | None = None,
                          accel_filter_damping: float | None = None,
                          inertia_compensation: float = 1.0) -> DiscreteController:
    """The firmware controller at ``ts``: Q(z) by ``method`` (with SOS and its mismatch), the
    backward-Euler PID with its derivative filter, the acceleration biquad (default the bench
    firmware's, :data:`FIRMWARE_RIG`) and the inertia-compensation gain c_I."""
    if not (np.isfinite(inertia_compensation) and 0.0 <= inertia_compensation <= 2.0):
        raise ConfigError(f"inertia compensation c_I: found {inertia_compensation}, expected "
                          "[0, 2] (1: the paper's cancellation, 0: none)")
    nz, dz = c2d(q_num, q_den, ts, method, prewarp_rad_s)
    wmax = 0.1 * math.pi / ts
    wa = FIRMWARE_RIG.accel_filter_cutoff_rad_s if accel_filter_cutoff_rad_s is None \
        else float(accel_filter_cutoff_rad_s)
    za = FIRMWARE_RIG.accel_filter_damping if accel_filter_damping is None \
        else float(accel_filter_damping)
    return DiscreteController(ts_s=float(ts), method=method, q_num=tuple(nz), q_den=tuple(dz),
                              q_sos=scipy_sos(to_sos(nz, dz)),
                              q_max_mismatch_db=max_mismatch_db(q_num, q_den, nz, dz, ts, wmax),
                              q_mismatch_up_to_rad_s=float(wmax),
                              pid=discretize_pid(pid, ts, derivative_cutoff_rad_s),
                              accel_sos=accel_biquad(wa, za, ts), accel_filter_cutoff_rad_s=wa,
                              accel_filter_damping=za,
                              inertia_compensation=float(inertia_compensation))


def design_torque_controller(weight=None, frfs=None, pid: PidGains | None = None, *,
                             order: int = 2, margin_db: float = 15.0, use_paper_q: bool = False,
                             ts: float = FIRMWARE_RIG.sample_time_s, method: str = "matched",
                             prewarp_rad_s: float | None = None,
                             band_rad_s: tuple[float, float] = DEFAULT_BAND,
                             grid: tuple[float, float, int] = DEFAULT_GRID,
                             max_q_peak_db: float = 1.0, passband_ripple_db: float = 1.0,
                             zeros: bool = False, n_starts: int = 4, constrain: str = "both",
                             derivative_cutoff_rad_s: float | None = FIRMWARE_RIG.derivative_filter_cutoff_rad_s,
                             objective: str = "bandwidth",
                             solver_options: dict | None = None,
                             params: "CrseaParams | str | None" = None,
                             accel_filter_cutoff_rad_s: float | None = None,
                             accel_filter_damping: float | None = None,
                             inertia_compensation: float = 1.0,
                             weight_dip_tolerance_db: float = WEIGHT_DIP_TOLERANCE_DB,
                             warn_loop: bool = True) -> TorqueController:
    """PID + Q(s): optimize Q (or take the paper's), verify it, discretize both.

    ``pid`` defaults to the paper's pole placement (K_P = 5, p1 = p2 = 10 rad/s).
    ``derivative_cutoff_rad_s``: first-order filter of the discrete PID's derivative
    (default the bench firmware's, 3000 rad/s; None: unfiltered backward difference);
    ``ts``: the sample time (default the bench firmware's, 0.25 ms);
    ``accel_filter_cutoff_rad_s``, ``accel_filter_damping``: the acceleration estimate's
    low-pass (default the bench firmware's); ``inertia_compensation``: c_I.
    ``params``: the actuator (a :class:`~rsea_design.params.CrseaParams`, or its name or file),
    carried by the result so that the export and the sampled-loop check need nothing else.
    ``constrain``: impose the margin against the ``"weight"``, the measured ``"frf"``
    points, or ``"both"`` (whichever are given); ``margin_db`` is verified on the same.
    The FRFs' uncertainty is taken against the nominal W was fitted with
    (:func:`~rsea_design.uncertainty.weight_nominal`). A W that falls below the envelope
    interpolated between the lines by more than ``weight_dip_tolerance_db`` is refused
    (SynthesisError naming where and by how much).

    ``warn_loop``: check the sampled loop of the result on the parameter set's drive (default
    ``kong2012_crsea``) at its nominal worm friction and warn (a
    :class:`~rsea_design.errors.DesignWarning` pointing at the caller's line) when it is
    unstable or below the default margin targets (:data:`~rsea_design.analysis.margins.DEFAULT_TARGETS`),
    as the study's discrete check does; the study checks its own plant and passes False.
    """
    if constrain not in BASES:
        raise ConfigError(f"constrain: found {constrain!r}, expected one of {', '.join(BASES)}")
    if params is not None:
        params = load_params(params)
        if params.kind != "crsea_params":
            raise ConfigError(f"params: '{params.name}' is a {params.kind} set; the torque loop of "
                              "[TMECH12] is designed for a compact RSEA (model: crsea), e.g. "
                              "kong2012_crsea")
    frfs = as_frfs(frfs)        # Frf or control.FRD
    if constrain == "weight" and weight is None:
        raise ConfigError("constrain='weight' needs an uncertainty weight")
    if constrain == "frf" and not frfs:
        raise ConfigError("constrain='frf' needs measured FRFs (--frf)")
    cw = weight if constrain in ("both", "weight") else None
    cf = frfs if constrain in ("both", "frf") else None
    nominal = weight_nominal(weight) if weight is not None else 1.0
    pid = pid if pid is not None else pid_from_poles(10.0, 10.0, kp=5.0)
    stats = None
    diag: tuple[str, ...] = ()
    if use_paper_q:
        q = paper_q()
        num, den = [float(v) for v in q.num[0][0]], [float(v) for v in q.den[0][0]]
        src, order_v = "paper: 2500/(s^2 + 70.5 s + 2500)", 2
    else:
        qd = synthesize_q(cw, cf, order=order, margin_db=margin_db, band_rad_s=band_rad_s,
                          grid=grid, max_q_peak_db=max_q_peak_db, n_starts=n_starts,
                          objective=objective, passband_ripple_db=passband_ripple_db,
                          zeros=zeros,
                          solver_options=solver_options, nominal=nominal)
        num, den, stats, src, order_v = list(qd.num), list(qd.den), qd.stats, "optimized", order
        diag = qd.diagnostics
    basis = constrain if (weight is not None and frfs) else "both"
    ver = verify_q(num, den, weight, frfs, grid=grid, basis=basis, nominal=nominal)
    if ver.weight_dip_db > weight_dip_tolerance_db:
        raise SynthesisError(
            f"uncertainty weight: |W| falls {ver.weight_dip_db:.1f} dB below the envelope max_i "
            f"|G_i/G_nom - 1| interpolated between the measured lines (linear in log-magnitude "
            f"against log-frequency) at {ver.weight_dip_at_rad_s:.4g} rad/s, more than the tolerance "
            f"{weight_dip_tolerance_db:g} dB (synthesis.q_filter.weight_dip_tolerance_db): the "
            "small-gain check would trust a notch of W between the lines; refit W (rsea-design "
            "uncertainty) or measure more lines there")
    disc = discretize_controller(num, den, pid, ts, method, prewarp_rad_s, derivative_cutoff_rad_s,
                                 accel_filter_cutoff_rad_s, accel_filter_damping,
                                 inertia_compensation)
    wtf = weight_tf(weight)
    ctl = TorqueController(
        q_num=tuple(num), q_den=tuple(den), order=order_v, source=src, pid=pid,
        margin_target_db=float(margin_db), margin_db=ver.margin_db,
        margin_at_rad_s=ver.margin_at_rad_s, verification=ver,
        q_bandwidth_rad_s=ver.q_bandwidth_rad_s,
        closed_loop_bandwidth_rad_s=ver.closed_loop_bandwidth_rad_s, discrete=disc, stats=stats,
        weight_num=tuple(float(v) for v in wtf.num[0][0]) if wtf is not None else (),
        weight_den=tuple(float(v) for v in wtf.den[0][0]) if wtf is not None else (),
        diagnostics=tuple(diag), params=params,
        weight_nominal_key=("" if weight is None else
                            getattr(weight, "nominal_key", "") or nominal_key(nominal or 1.0)))
    if warn_loop:
        msg = sampled_loop_problem(ctl)
        if msg:
            warn(msg, DesignWarning)   # the caller's line
    return ctl


def sampled_loop_problem(ctl: TorqueController) -> str | None:
    """What is wrong with the sampled loop of ``ctl`` on its parameter set's drive (default
    ``kong2012_crsea``) at the nominal worm friction: unstable, or margins below the default
    targets; None when nothing is."""
    params = ctl.params if ctl.params is not None else load_params("kong2012_crsea")
    plant = worm_plant(params)
    mu = plant.worm_friction_mu
    chk = sampled_loop_check(params, ctl, plant, mu_range=(mu, mu), n_mu=1)
    where = (f"on the drive of '{params.name}' ({params.drive.summary()})"
             + ("" if ctl.params is not None else " (no params given: the shipped cRSEA's)"))
    if not chk.nominal_stable:
        return (f"the sampled torque loop is UNSTABLE {where}: max |z| = "
                f"{chk.nominal_max_pole_abs:.4f} at worm friction mu = {mu:g}, T = {chk.ts_s:g} s, "
                f"K_P {ctl.pid.KP:.4g}, K_I {ctl.pid.KI:.4g}, K_D {ctl.pid.KD:.4g}, c_I "
                f"{ctl.discrete.inertia_compensation:g}; export refuses it: lower K_P and K_D "
                "(optimize_pid designs for the sampled loop), lower c_I or sample faster")
    if chk.margin_shortfalls:
        return f"the sampled torque loop {where}: " + "; ".join(chk.margin_shortfalls)
    return None
