"""PID gains of the cRSEA torque loop: by pole placement [TMECH12] and by optimization.

The closed-loop characteristic polynomial of the PID loop (A = N_W) is
``K_D s^2 + (K_P + 1/(N_S N_W)) s + K_I``; with poles at -p1, -p2::

    (K_P + 1/(N_S N_W)) / K_D = p1 + p2,     K_I / K_D = p1 p2

>>> g = pid_from_poles(10.0, 10.0, kp=5.0)      # [TMECH12]: K_D = 0.251, K_I = 25.1
>>> round(g.KD, 4), round(g.KI, 2)
(0.2508, 25.08)
"""

from __future__ import annotations

import dataclasses
import dataclasses as _dc
import time

import casadi as ca
import numpy as np

from ..analysis.discrete import discrete_check, loop_margins_at
from ..analysis.margins import shortfalls
from ..bench import default_rig
from ..errors import ConfigError, SynthesisError
from ..models import crsea as _crsea
from ..models.worm import worm_amplification
from ..results import Result, timing_field
from ..solver import call_solver
from .closed_loop import PidGains

N_SPUR_DEFAULT = 6.0
N_WORM_DEFAULT = 10.0


def pid_from_poles(p1: float, p2: float, kp: float | None = None, kd: float | None = None,
                   n_spur: float = N_SPUR_DEFAULT, n_worm: float = N_WORM_DEFAULT) -> PidGains:
    """PID gains placing the closed-loop poles at -p1, -p2 [rad/s], given K_P or K_D.

    Parameters
    ----------
    p1, p2 : float
        Pole magnitudes [rad/s] (the poles are -p1, -p2; both > 0).
    kp, kd : float, optional
        Exactly one of them.
    n_spur, n_worm : float
        Gear ratios N_S and N_W.
    """
    for name, v in (("p1", p1), ("p2", p2)):
        if not (np.isfinite(v) and v > 0):
            raise ConfigError(f"pid poles: {name} found {v}, expected a positive number [rad/s]")
    if (kp is None) == (kd is None):
        raise ConfigError("pid poles: give exactly one of K_P (--kp) and K_D")
    ff = 1.0 / (n_spur * n_worm)
    if kp is not None:
        if not np.isfinite(kp) or kp + ff <= 0:
            raise ConfigError(f"K_P: found {kp}, expected K_P + 1/(N_S N_W) > 0")
        kd_v = (kp + ff) / (p1 + p2)
        kp_v = float(kp)
    else:
        if not (np.isfinite(kd) and kd > 0):
            raise ConfigError(f"K_D: found {kd}, expected a positive number [s]")
        kd_v = float(kd)
        kp_v = kd_v * (p1 + p2) - ff
    return PidGains(KP=float(kp_v), KI=float(kd_v * p1 * p2), KD=float(kd_v))


def pid_poles(pid: PidGains, n_spur: float = N_SPUR_DEFAULT, n_worm: float = N_WORM_DEFAULT,
              amplification: float | None = None) -> np.ndarray:
    """Closed-loop poles (roots of K_D s^2 + (K_P + 1/(N_S A)) s + K_I)."""
    a = n_worm if amplification is None else amplification
    return np.roots([pid.KD, pid.KP + 1.0 / (n_spur * a), pid.KI])


@dataclasses.dataclass(frozen=True)
class PidDesign(Result):
    """Optimized PID: gains, closed-loop natural frequency and damping, active limits."""

    kind = "pid_design"
    pid: PidGains
    natural_frequency_rad_s: float
    damping: float
    bandwidth_rad_s: float
    motor_torque_rms_Nm: float
    motor_torque_limit_Nm: float
    hf_gain: float
    hf_gain_limit: float
    hf_frequency_rad_s: float
    solve_time_s: float = timing_field()
    solver_status: str
    #: largest |z| of the linearized sampled loop (bench firmware) at ``discrete_check_mu``
    discrete_max_pole_abs: float = float("nan")
    discrete_check_mu: float = float("nan")
    #: the natural-frequency bound in force (lowered until the sampled loop is stable)
    natural_frequency_cap_rad_s: float = float("nan")


def ipopt_options(options: dict | None = None, max_iter: int = 500, tol: float = 1e-9) -> dict:
    """CasADi ``nlpsol`` options for a silent IPOPT (``options`` override the defaults).

    >>> ipopt_options({"ipopt.tol": 1e-6})["ipopt.tol"], ipopt_options()["ipopt.sb"]
    (1e-06, 'yes')
    """
    opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
            "ipopt.max_iter": max_iter, "ipopt.tol": tol}
    if options:
        opts.update(options)
    return opts


def motor_torque_response(tau_d: np.ndarray, t: np.ndarray, pid, params, mu: float = 0.0,
                          ie_scale: float = 1.0, symbolic=None):
    """Periodic steady-state motor torque [N m] for a periodic desired torque (knee fixed).

    Parameters
    ----------
    tau_d, t : ndarray
        One period of the desired torque [N m], uniformly sampled at times t [s].
    pid : PidGains
        Gains (ignored when ``symbolic`` is given).
    params : CrseaParams
        The actuator.
    mu : float
        Worm friction of the plant (A = A(phi, mu)).
    ie_scale : float
        Controller's I_E estimate / true I_E.
    symbolic : tuple of casadi.SX, optional
        (KP, KI, KD) symbols.

    Notes
    -----
    The model: ``I_E s^2 theta_M = tau_M - tau_O/(N_S A)``, ``theta_M = N_W tau_O/(N_S k)``,
    the controller ``tau_M = ie_scale I_E s^2 theta_M + r/(N_S N_W) + C (r - tau_O)`` with
    ``r = tau_d``. With ``ie_scale = 1`` and A = N_W the torque does not depend on the PID;
    an inertia estimate error (``ie_scale != 1``) or A != N_W makes it depend on it.
    ``symbolic`` = (KP, KI, KD) CasADi symbols: returns a CasADi expression of the RMS torque.
    """
    a = float(worm_amplification(params.worm_angle_rad, mu, params.worm_radius_ratio))
    n = len(tau_d)
    T = float(t[-1] - t[0]) * n / (n - 1)
    spec = np.fft.rfft(tau_d)
    k = np.arange(len(spec))
    w = 2 * np.pi * k / T
    beta = params.n_worm / (params.n_spur * params.spring_k_Nm_per_rad)
    ie = params.extended_inertia_kg_m2
    ff = 1.0 / (params.n_spur * params.n_worm)
    # everything times s (s = jw): C s = KD s^2 + KP s + KI
    # G = (ff s + Cs) / ((1-ie_scale) ie beta s^3 + s/(N_S A) + Cs); tau_M = (ie beta s^2 + 1/(N_S A)) G tau_d
    if symbolic is None:
        KP, KI, KD = pid.KP, pid.KI, pid.KD
        s = 1j * w
        cs = KD * s**2 + KP * s + KI
        g = (ff * s + cs) / ((1 - ie_scale) * ie * beta * s**3 + s / (params.n_spur * a) + cs)
        h = (ie * beta * s**2 + 1 / (params.n_spur * a)) * g
        return np.fft.irfft(h * spec, n=n)
    KP, KI, KD = symbolic
    # real/imag parts of the polynomials at s = jw
    w2, w3 = w**2, w**3
    cs_re = KI - KD * w2
    cs_im = KP * w
    num_re, num_im = cs_re, cs_im + ff * w
    den_re = cs_re
    den_im = cs_im + w / (params.n_spur * a) - (1 - ie_scale) * ie * beta * w3
    m_re = 1 / (params.n_spur * a) - ie * beta * w2
    # h = m * num / den ; |h spec|^2 summed (Parseval) gives the RMS
    mag2 = (m_re**2) * (num_re**2 + num_im**2) / (den_re**2 + den_im**2)
    wts = np.full(len(spec), 2.0)
    wts[0] = 1.0
    if n % 2 == 0:
        wts[-1] = 1.0
    ms = ca.sum1(ca.DM(wts * np.abs(spec) ** 2) * mag2) / n**2
    return ca.sqrt(ms)


#: default bound on |C(j w_hf)|, the PID's noise gain from torque error to motor torque at
#: w_hf = 314 rad/s: 100 admits the paper's own PID ([TMECH12]: K_P 5, K_I 25.1, K_D 0.251 gives
#: |C(j314)| = 78.8) with about 2 dB to spare; 50 excluded it, and with it every K_D >= 0.2 s
#: that the 4 kHz ideal-worm bench needs
HF_GAIN_LIMIT = 100.0


def _no_stable_pid(p, rig, mu_v: float, gain_margin: float, top: float, floors, margin_targets,
                   inertia_compensation: float) -> SynthesisError:
    """The error of :func:`optimize_pid` when no bound on the grid gives a stable loop: the ways out."""
    dr = getattr(p, "drive", None)
    assumed = [k for k in ("delay_samples", "current_lag_s") if dr is not None
               and dr.is_assumed(k) and getattr(dr, k) == getattr(rig, k)]
    stated = (f" ({' and '.join(assumed)} assumed, not stated: the conservative defaults; "
              "state the drive's measured delay and lag: drive.delay_samples and "
              "drive.current_lag_s in the parameter set's drive: section, "
              "actuator.drive.delay_samples in a study, --delay-samples/--current-lag for "
              "synthesize)") if assumed else ""
    return SynthesisError(
        f"optimize_pid: the sampled loop (T = {p.sample_time_s:g} s, worm mu = {mu_v:g}) with "
        f"the gains x{gain_margin:g} is unstable for every bound on the closed-loop poles from "
        f"{top:.4g} down to 1 rad/s, also with K_D held at least {floors[0]:.3g} to "
        f"{floors[-1]:.3g} s{' or short of the margin targets' if margin_targets is not None else ''}"
        f" on the drive (delay {rig.delay_samples:g} samples, current lag "
        f"{rig.current_lag_s:g} s{stated}); expected |z| < 1: lower c_I (inertia_compensation "
        f"{inertia_compensation:g}; synthesis.pid.inertia_compensation: optimize chooses it), "
        "lower the margin targets (synthesis.margins), lower the gain margin, raise the "
        "high-frequency gain limit, lower the firmware's acceleration-filter cut-off "
        f"({rig.accel_filter_cutoff_rad_s:.4g} rad/s; "
        "synthesis.discretization.accel_filter_cutoff_rad_s), or sample faster")


def optimize_pid(tau_d: np.ndarray, t: np.ndarray, params, *, rig=None,
                 verify_mu: float | None = None, also_mu: tuple[float, ...] = (),
                 inertia_compensation: float = 1.0, gain_margin: float = 1.25,
                 max_backoff_steps: int = 6, margin_targets=None, **options) -> PidDesign:
    """PID maximizing the closed-loop bandwidth under limits, verified on the sampled loop.

    Solves :func:`optimize_pid_continuous` (all ``options`` go there), then checks the linearized
    sampled loop of the firmware (:func:`rsea_design.analysis.discrete_check` on ``rig``, default
    ``default_rig("crsea")``: the rig's sample time, derivative and acceleration filters are the
    firmware's, so a study passes :func:`rsea_design.analysis.discrete.bench_rig` with its own; the
    inertia term scaled by the firmware's c_I ``inertia_compensation``) at worm friction
    ``verify_mu``, default the rig's. The continuous model cannot see the sample time, so the design
    must keep the sampled loop stable with all three gains as designed and scaled by
    1/``gain_margin`` and ``gain_margin`` (default 1.25, about 2 dB; the paper's PID has only about
    1.09 on the bench: unstable at 1.1); when it does not, the natural-frequency bound is lowered
    along a log grid down to 1 rad/s to the widest design that does, then refined by bisection (in
    log w_n). The gains as designed must also keep the loop stable at each worm friction of
    ``also_mu`` (the plant's range, which the export checks too). ``margin_targets`` (a
    :class:`~rsea_design.analysis.margins.MarginTargets`): the loop with the gains as designed must
    also reach them at ``verify_mu`` and ``also_mu`` (the margins of the loop broken at the motor
    command, on the rig's drive: its delay and current lag), or the bound is lowered as for an
    unstable one. Raises SynthesisError when no bound on the grid gives a stable loop.
    """
    rig = rig if rig is not None else default_rig("crsea")
    # the firmware's rate bounds the design
    p = params if params.sample_time_s == rig.sample_time_s else params.replace(
        sample_time_s=float(rig.sample_time_s))
    mu_v = float(rig.worm_mu_true if verify_mu is None else verify_mu)
    mu_more = tuple(dict.fromkeys(float(m) for m in also_mu if float(m) != mu_v))

    def pole_abs(pid, mu=mu_v):
        return float(discrete_check(p, rig, pid, mu_range=(mu, mu), n_mu=1, nominal_mu=mu,
                                    ie_scale=inertia_compensation).nominal_max_pole_abs)

    def check(design):  # largest |z| with the gains as designed and scaled by 1/margin, margin,
        g = design.pid  # and with the gains as designed at the other worm frictions
        m = max([pole_abs(PidGains(KP=f * g.KP, KI=f * g.KI, KD=f * g.KD))
                 for f in (1.0, 1.0 / gain_margin, gain_margin)]
                + [pole_abs(g, mu) for mu in mu_more])
        if m < 1.0 and margin_targets is not None:   # a margin short of its target: as unstable
            for mu in (mu_v, *mu_more):
                lm = loop_margins_at(p, rig, g, mu=mu, ie_scale=inertia_compensation)
                if shortfalls(lm, margin_targets):
                    return 1.0 + 1e-6
        return m

    def done(design, _m, cap):   # the design with its sampled-loop check
        return _dc.replace(design, discrete_max_pole_abs=pole_abs(design.pid), discrete_check_mu=mu_v,
                           natural_frequency_cap_rad_s=float(cap))

    def solve(wn, **kw):
        return optimize_pid_continuous(tau_d, t, p, max_natural_frequency_rad_s=float(wn), **kw,
                                       **options)

    cap = options.pop("max_natural_frequency_rad_s", None)
    cap = 0.1 * np.pi / p.sample_time_s if cap is None else float(cap)
    design = solve(cap)
    if not gain_margin >= 1:
        raise ConfigError(f"gain_margin: found {gain_margin}, expected >= 1")
    if (m := check(design)) < 1.0:
        return done(design, m, cap)
    # the widest stable design on a log grid of natural-frequency bounds, from the continuous
    # optimum down to 1 rad/s: stability need not hold at the low end (on an ideal worm whose
    # inertia the firmware cancels, a small K_D leaves the sampled loop undamped), so the grid
    # is scanned rather than bisected from 1 rad/s up; when no bound works, the same scan with
    # a rising floor on K_D (the derivative term is then the loop's only damping)
    top = min(cap, design.natural_frequency_rad_s)
    grid = np.geomspace(top, 1.0, 10)

    def scan(kd_floor, quick=False):
        if quick:
            # a floor that leaves even the slowest poles unstable is passed over with one solve
            try:
                if not check(solve(grid[-1], min_kd_s=kd_floor)) < 1.0:
                    return None, top
            except SynthesisError:
                return None, top
        above = top
        for wn in grid[1:]:
            try:
                d = solve(wn, min_kd_s=kd_floor)
            except SynthesisError:          # no PID meets the limits with this floor
                return None, above
            m_d = check(d)
            if m_d < 1.0:
                return (d, m_d, float(wn)), above
            above = float(wn)
        return None, above

    best, above = scan(options.pop("min_kd_s", None))
    # under margin targets (a drive with delay), a lower ceiling on K_D: the continuous optimum
    # leaves K_D free up to its crossover bound, and the derivative's high-frequency gain is
    # what a sample of delay turns into instability
    for kd_cap in np.geomspace(design.pid.KD / 2, design.pid.KD / 100, 6) \
            if best is None and margin_targets is not None else ():
        options["max_kd_s"] = float(kd_cap)
        best, above = scan(None)
        if best is not None:
            break
        options.pop("max_kd_s")
    floors = np.geomspace(max(design.pid.KD, 1e-3) * 1.5, 2.0, 6)
    for kd_floor in floors if best is None else ():
        best, above = scan(float(kd_floor), quick=True)
        if best is not None:
            options["min_kd_s"] = float(kd_floor)
            break
    if best is None:
        raise _no_stable_pid(p, rig, mu_v, gain_margin, top, floors, margin_targets, inertia_compensation)
    # refine between the widest stable bound and the unstable one above it
    lo, hi = best[2], above
    for _ in range(max_backoff_steps):
        mid = float(np.sqrt(lo * hi))
        d_mid = solve(mid)
        m_mid = check(d_mid)
        if m_mid < 1.0:
            lo, best = mid, (d_mid, m_mid, mid)
        else:
            hi = mid
    return done(*best)


def optimize_pid_continuous(tau_d: np.ndarray, t: np.ndarray, params, *, min_damping: float = 0.7,
                 motor_torque_limit_Nm: float | None = None, hf_gain_limit: float = HF_GAIN_LIMIT,
                 hf_frequency_rad_s: float = 314.0, mu: float = 0.0, ie_scale: float = 0.8,
                 max_natural_frequency_rad_s: float | None = None,
                 derivative_crossover_fraction: float = 0.5,
                 min_kd_s: float | None = None, max_kd_s: float | None = None,
                 solver_options: dict | None = None) -> PidDesign:
    """PID maximizing the closed-loop bandwidth under limits (CasADi + IPOPT).

    Decision variables: natural frequency w_n, damping zeta and K_D of the closed-loop
    polynomial ``K_D (s^2 + 2 zeta w_n s + w_n^2)``, so ``K_P = 2 zeta w_n K_D - 1/(N_S N_W)``
    and ``K_I = w_n^2 K_D``. Maximize the -3 dB bandwidth of w_n^2/(s^2 + 2 zeta w_n s + w_n^2)
    (the rejection bandwidth of G_HO, whose poles these are), up to
    ``max_natural_frequency_rad_s`` (default a tenth of the Nyquist frequency of the
    parameter set's sample time: the nominal model has G_RO = 1 for any gains, so
    nothing inside it bounds the poles), subject to zeta >= ``min_damping``, K_P >= 0,
    ``|C(j w_hf)| <= hf_gain_limit`` (noise amplification from torque sensing to motor
    torque at ``hf_frequency_rad_s``), and the RMS motor torque for the periodic desired
    torque ``tau_d(t)`` (model of :func:`motor_torque_response` at ``mu``, ``ie_scale``)
    within the motor's continuous torque (default from the parameter set, 0.181 N m),
    and the derivative term's crossover ``K_D N_S k / (N_W I_eff(mu))`` (a motor-speed
    feedback on the spring) at most ``derivative_crossover_fraction`` of the Nyquist
    frequency pi/T: above it the sampled loop goes unstable whatever the continuous model
    says (the paper's K_D = 0.251 crosses at 4244 rad/s > pi/T = 3142 rad/s with an ideal
    worm).

    Parameters
    ----------
    tau_d, t : ndarray
        One period of the desired torque [N m] and its uniform time [s].
    params : CrseaParams
        The actuator's parameter set.
    solver_options : dict, optional
        CasADi nlpsol options (merged over quiet IPOPT defaults).
    """
    p = params
    tau_d = np.asarray(tau_d, dtype=float)
    t = np.asarray(t, dtype=float)
    if tau_d.shape != t.shape or tau_d.ndim != 1 or len(t) < 8:
        raise ConfigError("optimize_pid: tau_d and t must be 1-D of equal length >= 8")
    if not (0 < min_damping < 10):
        raise ConfigError(f"min_damping: found {min_damping}, expected in (0, 10)")
    wmax = (0.1 * np.pi / p.sample_time_s if max_natural_frequency_rad_s is None
            else float(max_natural_frequency_rad_s))
    lim = p.motor_continuous_torque_Nm if motor_torque_limit_Nm is None else motor_torque_limit_Nm
    ff = 1.0 / (p.n_spur * p.n_worm)
    x = ca.SX.sym("x", 3)  # log w_n, zeta, log K_D
    wn, zeta, kd = ca.exp(x[0]), x[1], ca.exp(x[2])
    kp = 2 * zeta * wn * kd - ff
    ki = wn**2 * kd
    wh = hf_frequency_rad_s
    hf2 = kp**2 + (kd * wh - ki / wh) ** 2
    rms = motor_torque_response(tau_d, t, None, p, mu, ie_scale, symbolic=(kp, ki, kd))
    if not 0 < derivative_crossover_fraction <= 1:
        raise ConfigError(f"derivative_crossover_fraction: found {derivative_crossover_fraction}, "
                          "expected in (0, 1]")
    i_eff = float(_crsea.effective_inertia(_crsea.param_vector(p, mu=mu)))
    w_d_max = derivative_crossover_fraction * np.pi / p.sample_time_s
    w_d = kd * p.n_spur * p.spring_k_Nm_per_rad / (p.n_worm * i_eff)
    g = ca.vertcat(zeta - min_damping, kp, hf_gain_limit**2 - hf2, lim - rms,
                   np.log(wmax) - x[0], np.log(w_d_max) - ca.log(w_d))
    bw = wn * ca.sqrt(1 - 2 * zeta**2 + ca.sqrt(4 * zeta**4 - 4 * zeta**2 + 2))
    solver = ca.nlpsol("pid", "ipopt", {"x": x, "f": -ca.log(bw), "g": g},
                       ipopt_options(solver_options))
    best = None
    t0 = time.perf_counter()
    for x0 in ([np.log(10.0), 1.0, np.log(0.25)], [np.log(30.0), 0.8, np.log(0.1)],
               [np.log(5.0), 1.5, np.log(1.0)]):
        kd_lo = np.log(1e-6 if min_kd_s is None else float(min_kd_s))
        x0 = [x0[0], x0[1], max(x0[2], kd_lo)]
        kd_hi = np.log(1e3 if max_kd_s is None else float(max_kd_s))
        x0 = [x0[0], x0[1], min(x0[2], kd_hi)]
        sol = call_solver(solver, x0=x0, lbx=[np.log(0.1), 0.0, kd_lo], ubx=[np.log(1e4), 10.0, kd_hi],
                     lbg=0, ubg=np.inf)
        st = solver.stats()
        if st["success"] and (best is None or float(sol["f"]) < float(best[0]["f"])):
            best = (sol, st["return_status"])
    elapsed = time.perf_counter() - t0
    if best is None:
        raise SynthesisError(
            f"optimize_pid: no PID meets damping >= {min_damping}, |C(j{wh:g})| <= {hf_gain_limit:g} "
            f"and RMS motor torque <= {lim:g} N m for the given trajectory (IPOPT: {st['return_status']})")
    xs = np.asarray(best[0]["x"]).ravel()
    wn_v, z_v, kd_v = float(np.exp(xs[0])), float(xs[1]), float(np.exp(xs[2]))
    gains = PidGains(KP=2 * z_v * wn_v * kd_v - ff, KI=wn_v**2 * kd_v, KD=kd_v)
    tau_m = motor_torque_response(tau_d, t, gains, p, mu, ie_scale)
    c = gains.KP + gains.KI / (1j * wh) + gains.KD * 1j * wh
    bw_v = wn_v * np.sqrt(1 - 2 * z_v**2 + np.sqrt(4 * z_v**4 - 4 * z_v**2 + 2))
    return PidDesign(pid=gains, natural_frequency_rad_s=wn_v, damping=z_v, bandwidth_rad_s=float(bw_v),
                     motor_torque_rms_Nm=float(np.sqrt(np.mean(tau_m**2))),
                     motor_torque_limit_Nm=float(lim), hf_gain=float(abs(c)),
                     hf_gain_limit=float(hf_gain_limit), hf_frequency_rad_s=float(wh),
                     solve_time_s=elapsed, solver_status=str(best[1]))
