"""The torque controller of [TMECH12]: PID + Q(s) (optimized by :mod:`.qsolve`, or the paper's),
verified (:func:`verify_q`: on a grid 10x denser than the constraint's, on the measured lines and
between them), discretized for the firmware: one :class:`TorqueController`.

>>> res = verify_q([2500.0], [1.0, 70.5, 2500.0], weight=([0.01, 0.0], [0.002, 1.0]))
>>> round(res.q_bandwidth_rad_s)     # the paper's Q: -3 dB at 50 rad/s (50.15)
50
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .. import LazyModule, units
from ..analysis.discrete import sampled_loop_check
from ..analysis.plant import worm_plant
from ..bench.rig import default_rig
from ..controller.sos import accel_biquad, scipy_sos, to_sos
from ..diagnostics import warn
from ..errors import ConfigError, DesignWarning, SynthesisError
from ..io import as_frfs
from ..models.worm import worm_amplification
from ..params import CrseaParams, load_params
from ..results import Result
from ..uncertainty.envelope import interp_envelope, nominal_key
from ..uncertainty.weight import weight_nominal
from .closed_loop import PidGains, frd_from_frf, g_do_star, g_ho, g_ho_star, g_ro, paper_q
from .discretize import DiscretePid, c2d, discretize_pid, max_mismatch_db
from .pid import pid_from_poles
from .qproblem import (DEFAULT_BAND, DEFAULT_GRID, bandwidth_3db, frd_bandwidth_3db,
                       measured_envelope, q_response, weight_mag, weight_tf)
from .qsolve import SolveStats, synthesize_q

control = LazyModule("control")   # python-control loads on first use

#: the bench firmware (``default_rig("crsea")``): the defaults of the discrete controller's
#: sample time, derivative filter and acceleration low-pass, in one place
FIRMWARE_RIG = default_rig("crsea")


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
    mw, mw_at, mf, mf_at = math.inf, math.nan, math.inf, math.nan
    if wtf is not None:
        prod = weight_mag(wtf, wd) * np.abs(qd)
        i = int(np.argmax(prod))
        mw, mw_at = float(-units.db(prod[i])), float(wd[i])
    cl_bw, cl_src = math.inf, "none"
    mb = mb_at = dip = dip_at = math.nan
    if frfs:
        fw, fm = measured_envelope(frfs, nominal, weight)
        prod = fm * np.abs(q_response(q_num, q_den, fw))
        i = int(np.argmax(prod))
        mf, mf_at = float(-units.db(prod[i])), float(fw[i])
        wb = between_lines(fw, wtf)
        eb = interp_envelope(fw, fm, wb)
        ub = np.maximum(eb, weight_mag(wtf, wb)) if wtf is not None else eb
        prod_b = ub * np.abs(q_response(q_num, q_den, wb))
        i = int(np.argmax(prod_b))
        mb, mb_at = float(-units.db(prod_b[i])), float(wb[i])
        if wtf is not None:
            below = units.db(eb / np.maximum(weight_mag(wtf, wb), 1e-300))
            i = int(np.argmax(below))
            dip, dip_at = float(below[i]), float(wb[i])
        bws = []
        for f in frfs:
            d = frd_from_frf(f)
            g, q = d.frdata[0, 0, :], q_response(q_num, q_den, d.omega)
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
                         q_peak_db=float(units.db(np.max(np.abs(qd)))), n_grid=n,
                         margin_between_lines_db=mb, margin_between_lines_at_rad_s=mb_at,
                         weight_dip_db=dip, weight_dip_at_rad_s=dip_at)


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
    """PID + Q(s): optimize Q (:func:`~rsea_design.synthesis.qsolve.synthesize_q`, or take the
    paper's), verify it, discretize both.

    ``pid`` defaults to the paper's pole placement (K_P = 5, p1 = p2 = 10 rad/s); ``ts``, the
    PID's derivative filter ``derivative_cutoff_rad_s`` (None: unfiltered) and the acceleration
    low-pass default to the bench firmware's; ``inertia_compensation``: c_I.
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
    if use_paper_q:
        q = paper_q()
        num, den = [float(v) for v in q.num[0][0]], [float(v) for v in q.den[0][0]]
        src, order_v, stats, diag = "paper: 2500/(s^2 + 70.5 s + 2500)", 2, None, ()
    else:
        qd = synthesize_q(cw, cf, order=order, margin_db=margin_db, band_rad_s=band_rad_s,
                          grid=grid, max_q_peak_db=max_q_peak_db, n_starts=n_starts,
                          objective=objective, passband_ripple_db=passband_ripple_db,
                          zeros=zeros, solver_options=solver_options, nominal=nominal)
        num, den, stats, src, order_v = list(qd.num), list(qd.den), qd.stats, "optimized", order
        diag = qd.diagnostics
    basis = constrain if (weight is not None and frfs) else "both"
    ver = verify_q(num, den, weight, frfs, grid=grid, basis=basis, nominal=nominal)
    _refuse_weight_dip(ver, weight_dip_tolerance_db)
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


def _refuse_weight_dip(ver: QVerification, tolerance_db: float) -> None:
    """SynthesisError when |W| falls more than ``tolerance_db`` below the interpolated envelope."""
    if ver.weight_dip_db > tolerance_db:
        raise SynthesisError(
            f"uncertainty weight: |W| falls {ver.weight_dip_db:.1f} dB below the envelope max_i "
            f"|G_i/G_nom - 1| interpolated between the measured lines (linear in log-magnitude "
            f"against log-frequency) at {ver.weight_dip_at_rad_s:.4g} rad/s, more than the tolerance "
            f"{tolerance_db:g} dB (synthesis.q_filter.weight_dip_tolerance_db): the "
            "small-gain check would trust a notch of W between the lines; refit W (rsea-design "
            "uncertainty) or measure more lines there")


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
