"""Closed- and open-loop simulation on the virtual rig, one compiled sample step + ``mapaccum``.

The cRSEA torque loop of [TMECH12] eq. (11) as the bench's firmware runs it, at sample time T
(index k, all signals sampled at t_k = k T). One sample is three blocks:

Sensors (``q_M``, ``q_S``: encoder quantizers; n: seeded noise)::

    thM[k]   = q_M(theta_M(t_k) + n_a[k])            motor encoder
    thS[k]   = q_S(theta_S(t_k) + n_s[k])            spur-gear encoder (theta_S = N_S theta_H)
    delta[k] = (thM[k]/N_W - thS[k]) + n_t[k]/(N_S k_s)   spring deflection (n_t: the rig's
                                                     torque-reading noise, in N m)

The controller: the firmware's law, :func:`rsea_design.controller.torque_law.law_function`
(the Function the export code-generates), on (thM, delta, tau_D) with the parameters of
:func:`firmware_design`: the PID of ``pid`` discretized as the synthesis does it (backward-Euler
integrator, the rig's first-order derivative filter a_D = exp(-w_d T)), the rig's acceleration
biquad F(z) (Tustin of w_a^2/(s^2 + 2 z_a w_a s + w_a^2)), the inertia term ie_scale I_E, the
feed-forward 1/(N_S N_W), the rig's torque limit, and Q(z) as the firmware's second-order
sections (:func:`rsea_design.controller.sos.to_sos` of ``q``; no ``q``: the law's zero
section, r = tau_D). Its first sample starts its history from the first measurement
(e[-1] = e[0], thM[-1] = thM[-2] = thM[0]), as the firmware does.

Plant: the command reaches the motor ``delay_samples`` samples later, is held (ZOH) for T,
passes the current-loop lag and drives the stick-slip plant integrated at T / plant_substeps
(:func:`rsea_design.bench.rig.plant_sample`).

Initial conditions: plant at rest with the spring relaxed (theta_M = N_W theta_S[0]); the
controller as after ``rsea_controller_init``; delay line and current at 0.

The record is run in chunks of :data:`CHUNK` samples, each one ``mapaccum``
call of the compiled step; the step functions are cached by the full content of
their arguments, so a Monte Carlo pays the construction once per distinct
(params, rig, pid, q, mu, ie_scale).
"""

from __future__ import annotations

import json
import math

import casadi as ca
import numpy as np

from ..controller import torque_law
from ..controller.design import TorqueLoopDesign
from ..errors import ConfigError, SimulationError
from ..io import Log
from ..models import crsea as _crsea
from ..results import to_jsonable
from ..controller.sos import accel_biquad, to_sos
from .rig import RigSpec, default_rig, delay_line, noise, plant_params, plant_sample, quantizer


def _normalize_q(q):
    if q is None:
        return None
    try:
        num, den = (np.atleast_1d(np.asarray(c, dtype=float)) for c in q)
    except (TypeError, ValueError):
        raise ConfigError(f"q: found {q!r}, expected (num_z, den_z) coefficient lists") from None
    if den.size == 0 or den[0] == 0 or not np.all(np.isfinite(num)) or not np.all(np.isfinite(den)):
        raise ConfigError(f"q: denominator {den.tolist()} must be finite with a nonzero leading coefficient")
    if num.size > den.size:
        raise ConfigError(f"q: numerator order {num.size - 1} > denominator order {den.size - 1} (not causal)")
    if np.any(np.abs(np.roots(den)) >= 1) if den.size > 1 else False:
        raise ConfigError(f"q: denominator {den.tolist()} has poles on or outside the unit circle")
    num = np.concatenate([np.zeros(den.size - num.size), num]) / den[0]
    return num, den / den[0]


_CACHE: dict[str, ca.Function] = {}
_CACHE_MAX = 32


_KEEP: dict[int, ca.Function] = {}


def _cached(key: str, build):
    """A small cache of CasADi Functions keyed by the full JSON of their inputs.

    Record functions are keyed by the id of their step; ``_KEEP`` holds every step
    that ever keyed one so that the id is never reused by another object.
    """
    f = _CACHE.get(key)
    if f is None:
        if len(_CACHE) >= _CACHE_MAX:
            _CACHE.clear()
            _KEEP.clear()
        f = _CACHE[key] = build()
    return f


def _key(*parts) -> str:
    return json.dumps([to_jsonable(p) for p in parts], sort_keys=True)


def firmware_design(params, rig: RigSpec, pid, q=None, ie_scale: float = 1.0) -> TorqueLoopDesign:
    """The bench firmware's torque controller as a typed
    :class:`~rsea_design.controller.TorqueLoopDesign` (module docstring).

    ``pid`` = (KP, KI, KD); ``q`` = (num_z, den_z) at the rig's sample time or None.

    >>> from rsea_design.bench.rig import default_rig
    >>> from rsea_design.params import load_params
    >>> d = firmware_design(load_params("kong2012_crsea"), default_rig("crsea"), (5.0, 50.0, 0.1))
    >>> d.q_sos, round(d.pid_d_a, 6)            # no Q loop; a_D = exp(-3000 rad/s * 0.25 ms)
    ((), 0.472367)
    """
    kp, ki, kd = (float(g) for g in pid)
    qn = _normalize_q(q)
    T = rig.sample_time_s
    ad = math.exp(-rig.derivative_filter_cutoff_rad_s * T)
    return TorqueLoopDesign(
        toolkit_version="", study_name="", config_hash="",
        actuator=params.name, sample_time_s=T, n_spur=params.n_spur, n_worm=params.n_worm,
        spring_k_Nm_per_rad=params.spring_k_Nm_per_rad,
        extended_inertia_kg_m2=params.extended_inertia_kg_m2, friction_a1_Nm=0.0,
        friction_a2_Nm=0.0, friction_a3_Nm_s_per_rad=0.0, torque_limit_Nm=rig.torque_limit_Nm,
        pid_kp=kp, pid_ki_per_s=ki, pid_kd_s=kd, pid_i_b0=ki * T,
        pid_i_b1=0.0, pid_d_a=ad, pid_d_b=kd * (1 - ad) / T,
        pid_method=f"backward Euler, derivative filter {rig.derivative_filter_cutoff_rad_s:g} rad/s",
        inertia_compensation=float(ie_scale),
        output_torque_range_Nm=float(params.output_torque_range_Nm),
        accel_sos=accel_biquad(rig.accel_filter_cutoff_rad_s, rig.accel_filter_damping, T),
        q_num=() if qn is None else tuple(qn[0].tolist()),
        q_den=() if qn is None else tuple(qn[1].tolist()),
        q_sos=() if qn is None else tuple(tuple(sec) for sec in to_sos(*qn)))


def torque_loop_step(params, rig: RigSpec, pid, q=None, mu=None, ie_scale: float = 1.0) -> ca.Function:
    """The compiled sample step of the cRSEA torque loop (module docstring equations).

    ``F(s, w) -> (s_next, y)`` with inputs ``w = (tauD, theta_S, n_a, n_s, n_t)`` and
    outputs ``y = (tau_o measured, tau_m command, theta_m measured, r)``; the state is the
    plant's (theta_M, omega_M), the motor current, the law's state
    (:func:`~rsea_design.controller.torque_law.state_names`) and the delay line. Cached by
    the full content of its arguments.
    """
    qn = _normalize_q(q)
    qk = None if qn is None else (qn[0].tolist(), qn[1].tolist())
    key = _key("torque_loop", params, rig, [float(g) for g in pid], qk, mu, float(ie_scale))
    return _cached(key, lambda: _torque_loop_step(params, rig, pid, q, mu, ie_scale))


def _torque_loop_step(params, rig: RigSpec, pid, q, mu, ie_scale) -> ca.Function:
    design = firmware_design(params, rig, pid, q, ie_scale)
    n_sec = torque_law.n_sections(design)
    law = torque_law.law_function(n_sec)
    p_law = ca.DM(torque_law.design_parameters(design))
    p = plant_params(params, rig) if mu is None else _crsea.param_vector(
        params, mu=mu, motor_friction=(rig.motor_friction_a1_Nm, rig.motor_friction_a2_Nm,
                                       rig.motor_friction_a3_Nm_s_per_rad))
    G = plant_sample(rig)
    qm, qs = quantizer(rig.encoder_counts_per_rev), quantizer(rig.output_encoder_counts_per_rev)
    nd = rig.whole_delay_samples()
    dl = delay_line(nd)
    ns, nw = params.n_spur, params.n_worm
    torque_to_defl = 1.0 / (ns * params.spring_k_Nm_per_rad)
    nc = len(torque_law.state_names(n_sec))
    s = ca.SX.sym("s", 3 + nc + max(nd, 1))
    w = ca.SX.sym("w", 5)
    tau_d, th_s, n_a, n_s, n_t = (w[j] for j in range(5))
    x, cur, xc, buf = s[0:2], s[2], s[3:3 + nc], s[3 + nc:]
    # sensors
    thm = qm(x[0] + n_a)
    ths = qs(th_s + n_s)
    defl = (thm / nw - ths) + n_t * torque_to_defl
    # the firmware's controller
    xc_next, u, tau_o, r = law(xc, ca.vertcat(thm, defl, tau_d), p_law)
    # delay line and plant
    u_app, buf_next = dl(buf, u)
    x_next, cur_next = G(x, cur, u_app, th_s, p)
    s_next = ca.vertcat(x_next, cur_next, xc_next, buf_next)
    y = ca.vertcat(tau_o, u, thm, r)
    return ca.Function("torque_loop_step", [s, w], [s_next, y], ["s", "w"], ["s_next", "y"])


def open_loop_step(params, rig: RigSpec, free_output: bool = False) -> ca.Function:
    """Compiled sample step of the open-loop rig (command given): ``F(s, w) -> (s_next, y)``.

    ``w = (tau_cmd, theta_ext, n_a, n_s, n_t)``; ``y = (tau_m command (clipped),
    theta_m measured, theta_ext measured, output torque: RSEA k (theta_M - theta_H),
    cRSEA N_S k (theta_W - theta_S), plus load-cell noise)``.
    """
    p = plant_params(params, rig, free_output=free_output)
    if rig.actuator == "crsea" and free_output:
        p = p.copy()
        p[4] = 0.0   # spring disconnected: motor + worm gear + worm wheel only
    G = plant_sample(rig)
    qm, qs = quantizer(rig.encoder_counts_per_rev), quantizer(rig.output_encoder_counts_per_rev)
    nd = rig.whole_delay_samples()
    dl = delay_line(nd)
    lim = rig.torque_limit_Nm
    s = ca.SX.sym("s", 3 + max(nd, 1))
    w = ca.SX.sym("w", 5)
    x, cur, buf = s[0:2], s[2], s[3:]
    u_cl = ca.fmin(ca.fmax(w[0], -lim), lim)
    u_app, buf_next = dl(buf, u_cl)
    x_next, cur_next = G(x, cur, u_app, w[1], p)
    thm, the = qm(x[0] + w[2]), qs(w[1] + w[3])
    if rig.actuator == "rsea":
        tau_out = p[4] * (x[0] - w[1])
    else:
        tau_out = p[1] * p[4] * (x[0] / p[0] - w[1])
    y = ca.vertcat(u_cl, thm, the, tau_out + w[4])
    return ca.Function("open_loop_step", [s, w], [ca.vertcat(x_next, cur_next, buf_next), y],
                       ["s", "w"], ["s_next", "y"])


def _record_function(step: ca.Function, n: int) -> ca.Function:
    """``R(s0, W[:, n]) -> (s_final, Y[:, n])``: ``step`` run n times by ``mapaccum``."""
    F = step.mapaccum("sim", n)
    s0 = ca.MX.sym("s0", step.size1_in(0))
    W = ca.MX.sym("W", step.size1_in(1), n)
    S, Y = F(s0, W)
    return ca.Function("record", [s0, W], [S[:, n - 1], Y], ["s0", "W"], ["s_final", "Y"])


#: samples per ``mapaccum`` call: long records run as a few calls of one cached chunk
CHUNK = 2000


def run_steps(step: ca.Function, s0: np.ndarray, inputs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Run ``step`` over the columns of ``inputs`` with ``mapaccum``; returns (final state, outputs).

    ``outputs[:, k]`` are the outputs of step k (one column per sample). The record
    runs in chunks of :data:`CHUNK` samples, each one ``mapaccum`` call of compiled
    CasADi (no per-sample Python), so building the record costs the same for any length.
    """
    n = inputs.shape[1]
    if n == 0:
        raise SimulationError("simulation: empty input record")
    _KEEP[id(step)] = step   # the cache keys records by id(step): keep the id unique
    s = np.asarray(s0, dtype=float)
    out = []
    k = 0
    while k < n:
        m = min(CHUNK, n - k)
        R = _cached(f"record:{id(step)}:{m}", lambda m=m: _record_function(step, m))
        _KEEP[id(step)] = step
        sf, Y = R(s, inputs[:, k:k + m])
        s = sf.full().ravel()
        out.append(Y.full())
        k += m
    Y = np.hstack(out)
    if not (np.all(np.isfinite(s)) and np.all(np.isfinite(Y))):
        bad = ~np.all(np.isfinite(Y), axis=0)
        k = int(np.argmax(bad)) if bad.any() else n - 1
        raise SimulationError(f"simulation diverged (non-finite values from sample {k})")
    return s, Y


def _initial_state(step: ca.Function) -> np.ndarray:
    return np.zeros(step.size1_in(0))


def simulate_torque_loop(params, rig: RigSpec | None = None, tau_d=None, theta_s=None, pid=None,
                         q=None, mu=None, ie_scale: float = 1.0, seed: int = 0) -> Log:
    """The cRSEA torque loop (PID + optional Q loop) on the sampled nonlinear bench.

    Parameters
    ----------
    params : CrseaParams
        The actuator (true spring, inertias, worm geometry). The controller
        uses its ``extended_inertia_kg_m2`` (times ``ie_scale``) and 1/(N_S N_W).
    rig : RigSpec, optional
        The bench (default :func:`default_rig` ``("crsea")``).
    tau_d : array
        Desired output torque [N m], one value per sample (time t = k T).
    theta_s : array, optional
        Small spur gear angle theta_S = N_S theta_H [rad] per sample (default 0:
        knee frame fixed).
    pid : (KP, KI, KD), optional
        Gains (default: those of ``params``, [TMECH12]).
    q : (num_z, den_z), optional
        Discrete Q(z) at the rig's sample time, descending powers of z; the loop
        r = tau_D - Q(z) z^-1 (tau_O - r) (one-sample delay). Must be stable.
    mu : float, optional
        Worm friction coefficient of the plant (default: the rig's ``worm_mu_true``).
    ie_scale : float
        Scale of I_E in the controller's inertia cancellation (Monte Carlo of I_E error).
    seed : int
        Seed of the measurement noise.

    Returns
    -------
    Log
        Columns ``t``, ``tau_d``, ``tau_o`` (measured), ``tau_m`` (command),
        ``theta_m`` (measured), ``theta_h`` (= theta_S / N_S) and ``r``.

    Examples
    --------
    >>> from rsea_design.params import load_params
    >>> p = load_params("kong2012_crsea")
    >>> log = simulate_torque_loop(p, tau_d=np.full(500, 0.5))
    >>> abs(float(log["tau_o"][-100:].mean()) - 0.5) < 0.02
    True
    """
    rig = default_rig("crsea") if rig is None else rig
    if rig.actuator != "crsea":
        raise ConfigError(f"simulate_torque_loop: rig.actuator is {rig.actuator!r}, expected 'crsea'")
    if tau_d is None:
        raise ConfigError("simulate_torque_loop: tau_d (desired torque per sample) is required")
    tau_d = np.asarray(tau_d, dtype=float).ravel()
    n = tau_d.size
    if n < 2 or not np.all(np.isfinite(tau_d)):
        raise ConfigError(f"simulate_torque_loop: tau_d: found {n} samples (finite required), expected >= 2")
    th_s = np.zeros(n) if theta_s is None else np.asarray(theta_s, dtype=float).ravel()
    if th_s.size != n:
        raise ConfigError(f"simulate_torque_loop: theta_s has {th_s.size} samples, expected {n} (as tau_d)")
    if not (np.isfinite(ie_scale) and ie_scale >= 0):
        raise ConfigError(f"simulate_torque_loop: ie_scale: found {ie_scale}, expected >= 0")
    if pid is None:
        pid = (params.pid_kp, params.pid_ki, params.pid_kd)
    if len(pid) != 3:
        raise ConfigError(f"simulate_torque_loop: pid: found {pid!r}, expected (KP, KI, KD)")
    step = torque_loop_step(params, rig, pid, q=q, mu=mu, ie_scale=ie_scale)
    nz = noise(rig, n, seed)
    W = np.vstack([tau_d, th_s, nz["angle"], nz["angle_out"], nz["torque"]])
    s0 = _initial_state(step)      # the law's initial state is all zero (rsea_controller_init)
    # start at rest at the torque-free position of the spring for theta_s[0]
    s0[0] = th_s[0] * params.n_worm
    _, Y = run_steps(step, s0, W)
    t = np.arange(n) * rig.sample_time_s
    cols = {"t": t, "tau_d": tau_d, "tau_o": Y[0], "tau_m": Y[1], "theta_m": Y[2],
            "theta_h": th_s / params.n_spur, "r": Y[3]}
    if np.max(np.abs(Y[0])) > 50 * max(1.0, float(np.max(np.abs(tau_d)))):
        raise SimulationError("simulate_torque_loop: the loop went unstable "
                              f"(|tau_o| reached {np.max(np.abs(Y[0])):.3g} N m)")
    return Log(columns=cols, metadata={"actuator": params.name, "seed": str(seed)}, source="bench")
