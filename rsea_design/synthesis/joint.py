"""Joint PID + Q design on measured data (beyond [TMECH12]).

From each measured closed loop G_i with the PID C0 the equivalent plant is
``P_i = G_i / (1/(N_S N_W) + C0 - G_i C0)``; with gains C the uncertainty would be
``Delta_i(C) = (P_i/(N_S N_W) - 1) / (1 + P_i C)``. :func:`joint_design` maximizes the -3 dB
bandwidth of Q over the gains and Q together (CasADi + IPOPT) subject to
|Delta_i(C) Q| <= 10^(-margin/20) at every measured point, |1 + P_i C| >= ``min_modulus``,
and gains within a trust region around C0 (K_D may not grow by default: on a sampled bench a
larger K_D destabilizes the loop near the Nyquist frequency, above any measured point).

Afterwards the inner loop is checked on the data (:func:`pole_count_change`): C0 ran stably,
and ``R_i = (1 + P_i C)/(1 + P_i C0) = 1 + G_i (C - C0)/(1/(N_S N_W) + C0)`` winds around 0 by
minus the number of unstable poles C adds. The absolute Nyquist count of L = P_i C cannot
decide this on the bench: the inertia cancellation makes P_i unstable (a pole pair at
|z| = 1.0084 on the nominal 4 kHz bench), and the data stop at 400 rad/s, far below the
crossover near 2150 rad/s. C is the firmware's PID when ``ts`` is given (backward-Euler
integral, filtered derivative, :mod:`rsea_design.bench.sim`), else continuous.
"""

from __future__ import annotations

import dataclasses
import math
import time

import casadi as ca
import numpy as np

from .. import units
from ..io import as_frfs
from ..errors import ConfigError, SynthesisError
from ..results import Result
from ..solver import call_solver
from .closed_loop import PidGains, equivalent_plant, frd_from_frf
from .qfilter import FIRMWARE_RIG
from .qparam import box_bounds, log_q2, q_from_x, sections, x_from_den
from .qproblem import PASSBAND_FRACTIONS, bandwidth_3db
from .qsolve import SolveStats, ipopt_opts, synthesize_q


def pid_basis(w_rad_s, ts: float | None = None, derivative_cutoff_rad_s: float | None = None):
    """(1, d(jw), i(jw)) with C(jw) = K_P + K_D d + K_I i (firmware PID when ``ts`` is given)."""
    w = np.asarray(w_rad_s, dtype=float)
    if ts is None:
        s = 1j * w
        return np.ones_like(s), s, 1 / s
    z = np.exp(1j * w * ts)
    ad = 0.0 if derivative_cutoff_rad_s is None else math.exp(-derivative_cutoff_rad_s * ts)
    d = (1 - ad) * (1 - 1 / z) / (ts * (1 - ad / z))
    i = ts / (1 - 1 / z)
    return np.ones_like(z), d, i


def pole_count_change(ratio: np.ndarray) -> int:
    """Unstable closed-loop poles gained from the measured loop to a candidate, by the argument principle.

    ``ratio`` is ``R(jw) = (1 + P C)/(1 + P C0)`` along increasing frequency (module
    docstring). When C and C0 share their poles (integrator, derivative filter), R is the ratio
    of the two closed-loop characteristic polynomials, and its phase grows by ``-pi`` per
    unstable pole C has more than C0 from w = 0 to the top of the contour; the plant's own
    unstable poles cancel. R is taken real and positive at both ends (so when ``|R - 1| < 1``
    there): the phase counts from 0 to the first point, along the points (each step wrapped
    into (-pi, pi], so they must resolve the curve) and back to 0 after the last.

    >>> w = np.logspace(-2, 2, 400)
    >>> s = 1j * w                      # P = 1/(s (s + 1)^2) with C0 = 1 (stable), C = 4
    >>> pole_count_change((1 + 4 / (s * (s + 1) ** 2)) / (1 + 1 / (s * (s + 1) ** 2)))
    2
    """
    r = np.asarray(ratio, dtype=complex)
    if r.size == 0:
        return 0
    ph = np.angle(r[0]) + np.sum(np.angle(r[1:] / r[:-1])) - np.angle(r[-1])
    return int(-round(ph / math.pi))


def _tail_factors(w_lo: float, w_hi: float, pid: PidGains, pid0: PidGains, ts, derivative_cutoff_rad_s,
                  ff: float) -> tuple[float, float]:
    """max |C - C0| / |ff + C0| below ``w_lo`` and above ``w_hi`` (to pi/T, or far up if continuous)."""
    top = math.pi / ts if ts is not None else 1e6 * w_hi
    out = []
    for w in (np.logspace(math.log10(w_lo) - 4, math.log10(w_lo), 200),
              np.logspace(math.log10(w_hi), math.log10(top), 400)):
        o, d, i = pid_basis(w, ts, derivative_cutoff_rad_s)
        c0 = pid0.KP * o + pid0.KD * d + pid0.KI * i
        dc = (pid.KP - pid0.KP) * o + (pid.KD - pid0.KD) * d + (pid.KI - pid0.KI) * i
        out.append(float(np.max(np.abs(dc / (ff + c0)))))
    return out[0], out[1]


@dataclasses.dataclass(frozen=True)
class JointDesign(Result):
    """Joint PID + Q design on the data, against the two-stage design (same data, C0 kept).

    ``pole_count_change``: per FRF, the unstable inner-loop poles the design's PID adds to
    the measured loop's (:func:`pole_count_change`). ``tail_gain_limit_low`` and
    ``tail_gain_limit_high``: the count assumes |G_i| stays below these below the first and
    above the last measured point (1 / max |C - C0|/|ff + C0| there, from the controllers
    alone; then |R_i - 1| < 1 there and R_i cannot wind). Below the data the integral action
    holds G_i near 1; above it the data cannot say: on the nominal bench the paper's PID loop
    peaks at |G| = 26 (28 dB) near 2140 rad/s, far above the last point (400 rad/s), so a
    design is certified by the data only if its ``tail_gain_limit_high`` exceeds the loop's
    peak there (a K_D below C0's lowers it to about 1/(1 - K_D/K_D0)).
    ``inner_stable_on_data``: every count 0, the phase of R_i resolved by the points (steps
    below 90 deg) and |G_i| at the first and last point below the tail limits.
    """

    kind = "joint_design"
    pid: PidGains
    q_num: tuple[float, ...]
    q_den: tuple[float, ...]
    order: int
    margin_db: float
    q_bandwidth_rad_s: float
    min_modulus: float
    pole_count_change: tuple[int, ...]
    tail_gain_limit_low: float
    tail_gain_limit_high: float
    inner_stable_on_data: bool
    two_stage_pid: PidGains
    two_stage_q_num: tuple[float, ...]
    two_stage_q_den: tuple[float, ...]
    two_stage_q_bandwidth_rad_s: float
    stats: SolveStats


def joint_design(frfs, pid0: PidGains, *, order: int = 2, margin_db: float = 15.0,
                 ts: float | None = FIRMWARE_RIG.sample_time_s,
                 derivative_cutoff_rad_s: float | None = FIRMWARE_RIG.derivative_filter_cutoff_rad_s,
                 n_spur: float = 6.0, n_worm: float = 10.0, min_modulus: float = 0.5,
                 gain_ratio: float = 2.0, allow_kd_increase: bool = False,
                 max_q_peak_db: float = 1.0, passband_ripple_db: float = 1.0,
                 solver_options: dict | None = None) -> JointDesign:
    """Optimize PID gains and Q(s) together on the measured loops (see module docstring).

    Parameters
    ----------
    frfs : list of Frf or control.FRD
        Measured closed loops G_i (tau_d -> tau_o) with the PID ``pid0``.
    pid0 : PidGains
        The PID in the loop when the FRFs were measured.
    order, margin_db, max_q_peak_db, passband_ripple_db
        As :func:`rsea_design.synthesis.qsolve.synthesize_q`.
    ts, derivative_cutoff_rad_s : float or None
        Firmware PID (sample time, derivative filter; default the bench firmware's,
        :data:`~rsea_design.synthesis.qfilter.FIRMWARE_RIG`); ``ts=None``: continuous PID.
    min_modulus : float
        Lower bound on |1 + P_i C| at every measured point.
    gain_ratio : float
        Trust region: each gain within [g0/ratio, g0*ratio].
    allow_kd_increase : bool
        Let K_D exceed its value in ``pid0`` (default False).
    """
    frfs = as_frfs(frfs)        # Frf or control.FRD
    if not frfs:
        raise ConfigError("joint_design: needs the measured FRFs")
    if not (gain_ratio >= 1):
        raise ConfigError(f"gain_ratio: found {gain_ratio}, expected >= 1")
    ff = 1.0 / (n_spur * n_worm)
    ws, Ps = [], []
    for f in frfs:
        d = frd_from_frf(f)
        one, db, ib = pid_basis(d.omega, ts, derivative_cutoff_rad_s)
        ws.append(d.omega)
        Ps.append(equivalent_plant(d.frdata[0, 0, :], pid0.KP * one + pid0.KD * db + pid0.KI * ib,
                                   n_spur, n_worm))
    two = synthesize_q(None, frfs, order=order, margin_db=margin_db, max_q_peak_db=max_q_peak_db,
                       passband_ripple_db=passband_ripple_db, solver_options=solver_options)
    bw2 = bandwidth_3db(two.num, two.den)
    w_ref = bw2
    solver, ng = _joint_solver(np.concatenate(ws), np.concatenate(Ps), pid0, order, margin_db, ts,
                               derivative_cutoff_rad_s, ff, w_ref, min_modulus, max_q_peak_db,
                               passband_ripple_db, solver_options)
    # start: the two-stage Q (all-pole, in this parametrization) and C0
    x0q = x_from_den(np.asarray(two.den), order, w_ref)
    lr = math.log(gain_ratio)
    lbx, ubx = box_bounds(order, zeros=False)
    lbx += [-lr, -lr, -lr, math.log(1e-3)]
    ubx += [lr, lr if allow_kd_increase else 0.0, lr, math.log(1e3)]
    t0 = time.perf_counter()
    sol = call_solver(solver, x0=x0q + [0.0, 0.0, 0.0, math.log(0.9)], lbx=lbx, ubx=ubx, lbg=-np.inf, ubg=0.0)
    st = solver.stats()
    elapsed = time.perf_counter() - t0
    xs = np.asarray(sol["x"]).ravel()
    gv = np.asarray(sol["g"]).ravel()
    if not (st["success"] or st["return_status"] == "Solved_To_Acceptable_Level") or np.max(gv) > 1e-6:
        raise SynthesisError(f"joint design (order {order}, margin {margin_db:g} dB): IPOPT did not "
                             f"find a feasible point ({st['return_status']})")
    nq = sum(sections(order)) + order - 1
    num, den = q_from_x(xs[:nq], order, w_ref)
    lgv = xs[nq:nq + 3]
    pid = PidGains(KP=float(pid0.KP * math.exp(lgv[0])), KI=float(pid0.KI * math.exp(lgv[2])),
                   KD=float(pid0.KD * math.exp(lgv[1])))
    checks = _check_on_data(ws, Ps, frfs, pid, pid0, num, den, ts, derivative_cutoff_rad_s, ff)
    margins, mods, changes, resolved, lo, hi, t_lo, t_hi = checks
    stats = SolveStats(solver="ipopt", solve_time_s=elapsed, n_starts=1,
                       n_success=1, status=st["return_status"], objective=float(math.exp(xs[-1]) * w_ref),
                       grid_points=ng)
    return JointDesign(pid=pid, q_num=tuple(num), q_den=tuple(den), order=order,
                       margin_db=float(min(margins)), q_bandwidth_rad_s=bandwidth_3db(num, den),
                       min_modulus=float(min(mods)), pole_count_change=tuple(changes),
                       tail_gain_limit_low=1 / max(t_lo) if max(t_lo) > 0 else math.inf,
                       tail_gain_limit_high=1 / max(t_hi) if max(t_hi) > 0 else math.inf,
                       inner_stable_on_data=(all(c == 0 for c in changes) and all(resolved)
                                             and max(lo) < 1 and max(hi) < 1),
                       two_stage_pid=pid0,
                       two_stage_q_num=tuple(two.num), two_stage_q_den=tuple(two.den),
                       two_stage_q_bandwidth_rad_s=bw2, stats=stats)


def _joint_solver(w, P, pid0: PidGains, order, margin_db, ts, derivative_cutoff_rad_s, ff, w_ref,
                  min_modulus, max_q_peak_db, passband_ripple_db, solver_options):
    """The NLP over (Q's sections, log gains / pid0, log bandwidth / w_ref) on the data:
    (solver, number of constraints)."""
    one, db, ib = pid_basis(w, ts, derivative_cutoff_rad_s)
    level = 10 ** (-margin_db / 20)
    xq = ca.SX.sym("xq", sum(sections(order)) + order - 1)
    lg = ca.SX.sym("lg", 3)      # log gains relative to pid0
    lb = ca.SX.sym("lb")         # log bandwidth / w_ref
    kp, kd, ki = pid0.KP * ca.exp(lg[0]), pid0.KD * ca.exp(lg[1]), pid0.KI * ca.exp(lg[2])
    c_re = kp * one.real + kd * db.real + ki * ib.real
    c_im = kp * one.imag + kd * db.imag + ki * ib.imag
    pr, pi_ = P.real, P.imag
    l_re = 1 + pr * c_re - pi_ * c_im          # 1 + P C
    l_im = pr * c_im + pi_ * c_re
    mod2 = l_re**2 + l_im**2
    num2 = np.abs(P * ff - 1) ** 2              # |P/60 - 1|^2 (data)
    g_margin = ca.log(ca.DM(num2)) - ca.log(mod2) + log_q2(xq, order, ca.DM(w / w_ref)) - 2 * math.log(level)
    wpk = np.logspace(-2, 4, 200) / w_ref
    g_peak = log_q2(xq, order, ca.DM(wpk)) - 2 * math.log(10 ** (max_q_peak_db / 20))
    rip = 10 ** (-passband_ripple_db / 20)
    floor = np.where(PASSBAND_FRACTIONS <= 0.5, 2 * math.log(rip), math.log(0.5))
    g_pass = ca.DM(floor) - log_q2(xq, order, ca.exp(lb) * ca.DM(PASSBAND_FRACTIONS))
    g_mod = 2 * math.log(min_modulus) - ca.log(mod2)
    g = ca.vertcat(g_margin, g_peak, g_pass, g_mod)
    solver = ca.nlpsol("joint", "ipopt", {"x": ca.vertcat(xq, lg, lb), "f": -lb, "g": g},
                       ipopt_opts(solver_options))
    return solver, int(g.shape[0])


def _check_on_data(ws, Ps, frfs, pid, pid0, num, den, ts, derivative_cutoff_rad_s, ff):
    """Per FRF: the margin, the modulus, the unstable poles gained against C0, whether the
    phase of R_i is resolved, |G_i| at the ends against the tail limits."""
    margins, mods, changes, resolved, lo, hi, t_lo, t_hi = ([] for _ in range(8))
    for wi, Pi, f in zip(ws, Ps, frfs):
        o, d_, i_ = pid_basis(wi, ts, derivative_cutoff_rad_s)
        c = pid.KP * o + pid.KD * d_ + pid.KI * i_
        c0 = pid0.KP * o + pid0.KD * d_ + pid0.KI * i_
        L = Pi * c
        delta = (Pi * ff - 1) / (1 + L)
        q = np.polyval(num, 1j * wi) / np.polyval(den, 1j * wi)
        margins.append(np.min(-units.db(delta * q)))
        mods.append(np.min(np.abs(1 + L)))
        gi = frd_from_frf(f).frdata[0, 0, :]
        ratio = 1 + gi * (c - c0) / (ff + c0)
        changes.append(pole_count_change(ratio))
        resolved.append(bool(np.all(np.abs(np.angle(ratio[1:] / ratio[:-1])) < math.pi / 2)))
        a, b = _tail_factors(float(wi[0]), float(wi[-1]), pid, pid0, ts, derivative_cutoff_rad_s, ff)
        t_lo.append(a)
        t_hi.append(b)
        lo.append(abs(gi[0]) * a)
        hi.append(abs(gi[-1]) * b)
    return margins, mods, changes, resolved, lo, hi, t_lo, t_hi
