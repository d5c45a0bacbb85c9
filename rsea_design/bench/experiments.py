"""The bench experiments of the papers, each returning a :class:`~rsea_design.io.Log`.

======================  =======================================================================
``friction``            RSEA [JMD11] Fig. 2: output free (spring disconnected), slow staircase
                        torque sweeps up and down through both directions of rotation;
                        columns t, tau_m, theta_m (logged at the 1 kHz controller rate).
``inertia``             cRSEA [TMECH12] Fig. 8: open loop, motor + worm gear + worm wheel only,
                        periodic random-phase multisine torque; columns t, tau_m, theta_m.
``spring``              cRSEA [TMECH12] Fig. 4: knee frame fixed, slow motor torque triangle;
                        load-cell torque tau_o against encoder angles theta_m, theta_h.
``closed_loop_frf``     cRSEA [TMECH12] Fig. 9: PID loop (K_P = 5, K_D = 0.251, K_I = 25.1),
                        knee frame fixed, sine dwell of tau_d over a log grid (2 to 400 rad/s)
                        at ``amplitude_Nm``; columns t, tau_d, tau_o (logged at 500 Hz); the
                        controller it ran in ``pid_*`` (gains, c_I, the I_E cancelled) and
                        ``rig_*`` (sample time, filters) metadata.
``spring`` is logged at 100 Hz; ``inertia`` and ``walking`` at the controller rate.
``walking``             cRSEA on a knee replaying a recorded gait (GaitPrint, right knee),
                        PID loop tracking a gait-phase desired torque.
======================  =======================================================================

Every log carries metadata ``experiment``, ``actuator``, ``seed``, the rig's
settings (``rig_*``) and the values identification should recover
(``truth_*``).
"""

from __future__ import annotations

import inspect
import math
from pathlib import Path

import numpy as np

from ..errors import ConfigError, did_you_mean
from ..io import Log
from ..io.importers import import_file
from ..models.worm import worm_amplification
from ..params import DEFAULT_CRSEA, DEFAULT_RSEA, CrseaParams, RseaParams, load_params
from ..resources import data_file
from . import EXPERIMENTS
from .rig import RigSpec, default_rig, meta_float, noise
from .sim import _initial_state, open_loop_step, run_steps, simulate_torque_loop

FRF_AMPLITUDES_NM = (0.2, 0.4, 0.6, 0.8, 1.0)
#: the recorded walk the ``walking`` experiment replays (package data; the same file as the
#: studies' ``data/real/gait/gaitprint/healthy_young.csv``)
GAIT_FILE = data_file("gait", "healthy_young.csv")

_ACTUATOR = {"friction": "rsea", "inertia": "crsea", "spring": "crsea", "closed_loop_frf": "crsea",
             "walking": "crsea"}
_DEFAULT_PARAMS = {"rsea": DEFAULT_RSEA, "crsea": DEFAULT_CRSEA}


_fmt = meta_float


def _effective_inertia(p: CrseaParams, mu: float) -> float:
    a = float(worm_amplification(p.worm_angle_rad, mu, p.worm_radius_ratio))
    return p.worm_wheel_inertia_kg_m2 / (p.n_worm * a) + p.motor_inertia_kg_m2


def _base_metadata(name, params, rig, seed) -> dict[str, str]:
    md = {"experiment": name, "actuator": params.name, "seed": str(seed)}
    md.update(rig.metadata())
    return md


def _open_loop(params, rig, tau_cmd, theta_ext, seed, free_output):
    step = open_loop_step(params, rig, free_output=free_output)
    n = tau_cmd.size
    nz = noise(rig, n, seed)
    W = np.vstack([tau_cmd, theta_ext, nz["angle"], nz["angle_out"], nz["torque"]])
    _, Y = run_steps(step, _initial_state(step), W)
    return Y


def _friction(params: RseaParams, rig: RigSpec, seed: int, level_s: float = 1.0,
              decimation: int = 1, duration_s: float | None = None) -> Log:
    # staircase sweeps: up through both directions of rotation, then down again
    a1, a2 = params.friction_a1_Nm, params.friction_a2_Nm
    lo, hi = a1 - a2 - 3.0, a1 + a2 + 3.0
    up = np.round(np.arange(lo, hi + 1e-9, 0.5), 6)
    levels = np.concatenate([up, up[::-1][1:]])
    if duration_s is not None:
        if not (np.isfinite(duration_s) and duration_s > 0):
            raise ConfigError(f"friction: duration_s: found {duration_s}, expected > 0 [s]")
        level_s = duration_s / levels.size     # the same staircase, shorter or longer levels
    n_level = int(round(level_s / rig.sample_time_s))
    if n_level < 10 * decimation:
        raise ConfigError(f"friction: level_s {level_s:.4g} s is too short: expected at least "
                          f"{10 * decimation * rig.sample_time_s:.3g} s per torque level")
    tau = np.repeat(levels, n_level)
    Y = _open_loop(params, rig, tau, np.zeros(tau.size), seed, free_output=True)
    t = np.arange(tau.size) * rig.sample_time_s
    sl = slice(0, None, decimation)
    md = _base_metadata("friction", params, rig, seed)
    md.update({"description": "RSEA, spring disconnected (output free), staircase torque sweeps "
                              "up and down, both directions of rotation [JMD11 Fig. 2]",
               "level_duration_s": _fmt(level_s), "log_decimation": str(decimation),
               "truth_friction_a1_Nm": _fmt(params.friction_a1_Nm),
               "truth_friction_a2_Nm": _fmt(params.friction_a2_Nm),
               "truth_friction_a3_Nm_s_per_rad": _fmt(params.friction_a3_Nm_s_per_rad),
               "truth_inertia_kg_m2": _fmt(params.inertia_kg_m2)})
    return Log({"t": t[sl], "tau_m": Y[0][sl], "theta_m": Y[1][sl]}, md, "bench:friction")


def multisine(n_period: int, T: float, w_lo: float, w_hi: float, rms: float, seed: int) -> np.ndarray:
    """Periodic random-phase multisine (flat amplitude on the DFT lines in [w_lo, w_hi])."""
    rng = np.random.default_rng(seed + 7919)
    w0 = 2 * math.pi / (n_period * T)
    lines = np.arange(max(1, int(math.ceil(w_lo / w0))), int(w_hi / w0) + 1)
    t = np.arange(n_period) * T
    ph = rng.uniform(0, 2 * math.pi, lines.size)
    x = np.sum(np.cos(np.outer(lines * w0, t) + ph[:, None]), axis=0)
    return x * rms / np.sqrt(np.mean(x**2))


def _inertia(params: CrseaParams, rig: RigSpec, seed: int, periods: int = 5, period_s: float = 2.0,
             rms_Nm: float = 0.15) -> Log:
    T = rig.sample_time_s
    n_per = int(round(period_s / T))
    one = multisine(n_per, T, 6.0, 300.0, rms_Nm, seed)
    tau = np.tile(one, periods)
    Y = _open_loop(params, rig, tau, np.zeros(tau.size), seed, free_output=True)
    t = np.arange(tau.size) * T
    ie = _effective_inertia(params, rig.worm_mu_true)
    md = _base_metadata("inertia", params, rig, seed)
    md.update({"description": "cRSEA open loop, motor + worm gear + worm wheel only (spring "
                              "disconnected), periodic multisine torque 6..300 rad/s [TMECH12 Fig. 8]",
               "period_samples": str(n_per), "periods": str(periods),
               "excited_band_rad_s": "6.0 300.0",
               "truth_extended_inertia_kg_m2": _fmt(ie),
               "truth_note": "effective inertia I_ww/(N_W A(phi, mu_true)) + I_M of the rig "
                             "(nominal I_E at mu = 0: " + _fmt(params.extended_inertia_kg_m2) + ")"})
    return Log({"t": t, "tau_m": Y[0], "theta_m": Y[1]}, md, "bench:inertia")


def _log_decimation(decimation, log_period_s: float, T: float, what: str) -> int:
    """The decimation of a log: as given, or the whole number of samples closest to log_period_s."""
    if decimation is None:
        return max(1, int(round(log_period_s / T)))
    if isinstance(decimation, bool) or int(decimation) != decimation or decimation < 1:
        raise ConfigError(f"{what}: decimation: found {decimation!r}, expected an integer >= 1")
    return int(decimation)


#: log periods of the decimated experiments [s] (the same rows whatever the controller rate)
SPRING_LOG_PERIOD_S = 0.01
FRF_LOG_PERIOD_S = 0.002


def _spring(params: CrseaParams, rig: RigSpec, seed: int, cycles: int = 2, period_s: float = 10.0,
            decimation: int | None = None) -> Log:
    T = rig.sample_time_s
    decimation = _log_decimation(decimation, SPRING_LOG_PERIOD_S, T, "spring")
    n = int(round(cycles * period_s / T))
    t = np.arange(n) * T
    # triangle of output torque +-0.9 x the design range, commanded as motor torque tau_O/(N_S A)
    a = float(worm_amplification(params.worm_angle_rad, rig.worm_mu_true, params.worm_radius_ratio))
    tri = 2 / math.pi * np.arcsin(np.sin(2 * math.pi * t / period_s))
    tau_o_target = 0.9 * params.output_torque_range_Nm * tri
    tau = tau_o_target / (params.n_spur * a)
    Y = _open_loop(params, rig, tau, np.zeros(n), seed, free_output=False)
    sl = slice(0, None, decimation)
    md = _base_metadata("spring", params, rig, seed)
    md.update({"description": "cRSEA, knee frame fixed (theta_h = 0), slow motor torque triangle; "
                              "load-cell output torque tau_o against the encoder deflection "
                              "theta_m/N_W - N_S theta_h [TMECH12 Fig. 4]",
               "tau_o_model": "tau_o = N_S k (theta_m/N_W - N_S theta_h)",
               "log_decimation": str(decimation),
               "truth_spring_k_Nm_per_rad": _fmt(params.spring_k_Nm_per_rad),
               "truth_n_worm": _fmt(params.n_worm), "truth_n_spur": _fmt(params.n_spur)})
    th_h = Y[2] / params.n_spur
    return Log({"t": t[sl], "tau_m": Y[0][sl], "theta_m": Y[1][sl], "theta_h": th_h[sl],
                "tau_o": Y[3][sl]}, md, "bench:spring")


def dwell_grid(w_lo: float = 2.0, w_hi: float = 400.0, n: int = 24):
    """The sine-dwell frequency grid [rad/s], log spaced."""
    return np.logspace(math.log10(w_lo), math.log10(w_hi), n)


def sine_dwell_signal(w, amplitude: float, T: float, settle_s: float = 0.25, measure_s: float = 0.4):
    """Concatenated sine dwells; returns (signal, start_s, end_s) of each settled segment.

    Each dwell: a whole number of periods (>= 1) covering ``settle_s``, then a whole
    number of periods (>= 1) covering ``measure_s``; every dwell starts at phase 0.
    """
    sig, starts, ends = [], [], []
    k0 = 0
    for wi in w:
        per = 2 * math.pi / wi
        ns, nm = max(1, math.ceil(settle_s / per)), max(1, math.ceil(measure_s / per))
        n_tot = int(round((ns + nm) * per / T))
        n_set = int(round(ns * per / T))
        tt = np.arange(n_tot) * T
        sig.append(amplitude * np.sin(wi * tt))
        starts.append((k0 + n_set) * T)
        ends.append((k0 + n_set) * T + nm * per)
        k0 += n_tot
    return np.concatenate(sig), np.array(starts), np.array(ends)


def _closed_loop_frf(params: CrseaParams, rig: RigSpec, seed: int, amplitude_Nm: float = 0.4,
                     decimation: int | None = None) -> Log:
    if not (np.isfinite(amplitude_Nm) and 0 < amplitude_Nm <= params.output_torque_range_Nm):
        raise ConfigError(f"closed_loop_frf: amplitude_Nm: found {amplitude_Nm}, expected 0 < a <= "
                          f"{params.output_torque_range_Nm}")
    w = dwell_grid()
    T = rig.sample_time_s
    decimation = _log_decimation(decimation, FRF_LOG_PERIOD_S, T, "closed_loop_frf")
    tau_d, st, en = sine_dwell_signal(w, amplitude_Nm, T)
    log = simulate_torque_loop(params, rig, tau_d, seed=seed)
    sl = slice(0, None, decimation)
    md = _base_metadata("closed_loop_frf", params, rig, seed)
    md.update({"description": "cRSEA PID torque loop [TMECH12 eq. 11] (K_P, K_I, K_D of the parameter "
                              "set, I_E ddtheta_M cancellation, 1/(N_S N_W) feedforward), knee frame "
                              "fixed, sine dwell of tau_d [TMECH12 Fig. 9]",
               "input": "tau_d", "output": "tau_o", "amplitude_Nm": _fmt(amplitude_Nm),
               "dwell_w_rad_s": " ".join(_fmt(x) for x in w),
               "dwell_start_s": " ".join(_fmt(x) for x in st),
               "dwell_end_s": " ".join(_fmt(x) for x in en),
               "log_decimation": str(decimation),
               "pid_kp": _fmt(params.pid_kp), "pid_ki": _fmt(params.pid_ki), "pid_kd": _fmt(params.pid_kd),
               # the rest of the controller the loop ran (the filters and sample time are the
               # rig_* keys): c_I and the I_E of the inertia cancellation
               "pid_inertia_compensation": _fmt(1.0),
               "pid_extended_inertia_kg_m2": _fmt(params.extended_inertia_kg_m2),
               "truth_worm_mu": _fmt(rig.worm_mu_true)})
    return Log({"t": log["t"][sl], "tau_d": log["tau_d"][sl], "tau_o": log["tau_o"][sl]}, md,
               "bench:closed_loop_frf")


def read_gait(path: Path | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], right knee flexion [rad], right contact 0/1) of a GaitPrint CSV."""
    path = GAIT_FILE if path is None else Path(path)
    log = import_file("gaitprint", [path], side="rt")
    return log["t"], log["theta_h"], log["contact"]


def gait_desired_torque(t: np.ndarray, contact: np.ndarray, peak_Nm: float = 3.0) -> np.ndarray:
    """A [JMD11 Fig. 8]-like desired knee torque from the contact flag (+ = flexion).

    Flexion torque just after heel strike (first 15 % of the stride), then a
    flexion bump in early swing and an extension bump in late swing; smooth
    (raised-cosine) pulses, zero elsewhere.
    """
    hs = np.flatnonzero(np.diff(contact) > 0.5) + 1          # heel strikes
    to = np.flatnonzero(np.diff(contact) < -0.5) + 1         # toe offs
    tau = np.zeros_like(t)

    def bump(t0, t1, amp):
        m = (t >= t0) & (t < t1)
        tau[m] += amp * 0.5 * (1 - np.cos(2 * math.pi * (t[m] - t0) / (t1 - t0)))

    for i in range(len(hs) - 1):
        ths, the = t[hs[i]], t[hs[i + 1]]
        stride = the - ths
        bump(ths, ths + 0.15 * stride, 0.6 * peak_Nm)
        offs = [t[j] for j in to if ths < t[j] < the]
        if offs:
            t_to = offs[0]
            sw = the - t_to
            bump(t_to, t_to + 0.5 * sw, 0.8 * peak_Nm)
            bump(t_to + 0.5 * sw, the, -peak_Nm)
    return tau


#: the walking experiment's pace: the recorded walk played ``TREADMILL_SLOW_DOWN`` times slower
#: (the papers' treadmill pace): at full speed the knee would need motor speeds beyond the
#: cRSEA's saturation (about 200 rad/s at 1 N m)
TREADMILL_SLOW_DOWN = 3.0


def _walking(params: CrseaParams, rig: RigSpec, seed: int, duration_s: float = 10.0,
             slow_down: float = TREADMILL_SLOW_DOWN, peak_Nm: float = 3.0, gait_file=None, start_s: float = 5.0) -> Log:
    tg, knee, contact = read_gait(gait_file)
    T = rig.sample_time_s
    n = int(round(duration_s / T))
    t = np.arange(n) * T
    tsrc = start_s + t / slow_down
    if tsrc[-1] > tg[-1]:
        raise ConfigError(f"walking: duration_s {duration_s} x slow_down exceeds the gait record "
                          f"({tg[-1] - start_s:.1f} s after start_s)")
    th_h = np.interp(tsrc, tg, knee)
    c = np.interp(tsrc, tg, contact) > 0.5
    c = c.astype(float)
    tau_d = gait_desired_torque(t, c, peak_Nm)
    log = simulate_torque_loop(params, rig, tau_d, theta_s=params.n_spur * th_h, seed=seed)
    # ground contact force synthesized from the contact flag (no force in the IMU data)
    bw = 650.0
    grf = c * bw + np.random.default_rng(seed + 104729).standard_normal(n) * 5.0 * c
    md = _base_metadata("walking", params, rig, seed)
    md.update({"description": "cRSEA PID torque loop on a knee replaying the right knee of a "
                              "recorded gait (GaitPrint healthy_young), desired torque from the "
                              "gait phase [JMD11 Fig. 8 kind]",
               "gait_source": "data/real/gait/gaitprint/healthy_young.csv (Wiles et al. 2023, "
                              "Scientific Data 10, 867)",
               "gait_start_s": _fmt(start_s), "gait_slow_down": _fmt(slow_down),
               "grf_note": "synthesized: contact flag x 650 N body weight + 5 N noise (no force "
                           "in the IMU data)",
               "peak_torque_Nm": _fmt(peak_Nm)})
    return Log({"t": t, "theta_h": th_h, "contact": c, "grf": grf, "tau_d": tau_d,
                "tau_o": log["tau_o"], "tau_m": log["tau_m"], "theta_m": log["theta_m"]}, md,
               "bench:walking")


_RUNNERS = {"friction": _friction, "inertia": _inertia, "spring": _spring,
            "closed_loop_frf": _closed_loop_frf, "walking": _walking}


def run_experiment(name: str, params=None, rig: RigSpec | None = None, seed: int = 0, **options) -> Log:
    """Run one bench experiment and return its log.

    Parameters
    ----------
    name : str
        One of :data:`EXPERIMENTS`.
    params : RseaParams | CrseaParams | str, optional
        The actuator (default ``bae2011_rsea`` for ``friction``, ``kong2012_crsea``
        otherwise); a name or path is loaded with :func:`rsea_design.params.load_params`.
    rig : RigSpec, optional
        The bench (default :func:`default_rig` of the actuator).
    seed : int
        Seed of every random sequence (noise, multisine phases).
    **options
        Experiment options, e.g. ``amplitude_Nm`` for ``closed_loop_frf``.

    Examples
    --------
    >>> log = run_experiment("spring", cycles=1, period_s=2.0)
    >>> log.metadata["truth_spring_k_Nm_per_rad"]
    '12.0'
    """
    if name not in _RUNNERS:
        raise ConfigError(f"unknown experiment '{name}'{did_you_mean(name, EXPERIMENTS)}; "
                          f"expected one of {', '.join(EXPERIMENTS)}")
    actuator = _ACTUATOR[name]
    if params is None:
        params = load_params(_DEFAULT_PARAMS[actuator])
    elif isinstance(params, (str, Path)):
        params = load_params(params)
    want = RseaParams if actuator == "rsea" else CrseaParams
    if not isinstance(params, want):
        raise ConfigError(f"experiment '{name}' runs the {actuator} actuator; params '{params.name}' "
                          f"is not a {actuator} parameter set")
    rig = default_rig(actuator) if rig is None else rig
    if rig.actuator != actuator:
        raise ConfigError(f"experiment '{name}' needs a {actuator} rig, found rig.actuator={rig.actuator!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed: found {seed!r}, expected an integer >= 0")
    allowed = [p for p in inspect.signature(_RUNNERS[name]).parameters if p not in ("params", "rig", "seed")]
    for k in options:
        if k not in allowed:
            raise ConfigError(f"experiment '{name}': unknown option '{k}'{did_you_mean(k, allowed)}; "
                              f"options: {', '.join(allowed)}")
    return _RUNNERS[name](params, rig, int(seed), **options)


__all__ = ["EXPERIMENTS", "FRF_AMPLITUDES_NM", "run_experiment", "dwell_grid", "sine_dwell_signal",
           "multisine", "gait_desired_torque", "read_gait"]
