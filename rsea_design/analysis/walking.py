"""[TMECH12]'s walking test on the bench with a person (:mod:`rsea_design.bench.person`).

The recorded walk (GaitPrint, right knee and hip, contact) slowed to the treadmill pace, the
desired torque by the fictitious-gain method computed online from the quantized angles, and
the torque loop run with the PID alone and with each Q(z), the same PID gains. Per controller:

- Fig. 14: RMS error tau_D - tau_O as % of RMS tau_D, and the same after an 8 rad/s
  low-pass (first order, zero phase) of both;
- Fig. 15: |E/tau_D| from the Fourier coefficients of tau_D and E = tau_D - tau_O over the
  strides (powers summed in bands of 1/8 decade, bands where tau_D has content), its -3 dB
  point and its value at 1 rad/s (at the treadmill pace: the stride frequency falls with the
  slow-down, so 1 rad/s is below the first harmonic and the value there carries the stride
  to stride variation only; None when that band is empty);
- Fig. 16: |E / theta_L| [N m/rad] from the knee angle to the torque error, the same way;
- Fig. 11: the output impedance |G*_HO| of [TMECH12] eq. 19 at the plant's worm friction,
  PID alone and with each Q (linear, :mod:`rsea_design.synthesis.closed_loop`).

Error here is against the true spring torque (the bench knows it); the measured tau_O is the
controller's, from quantized encoders.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import signal

from .. import LazyModule
from ..bench import default_rig
from ..bench.experiments import TREADMILL_SLOW_DOWN
from ..bench.person import Person, load_person, simulate_person_walk
from ..errors import ConfigError
from ..models.worm import lock_friction, worm_amplification
from ..resources import data_file
from ..results import Result
from ..smc.gait import phase_likelihood, read_gait, walk_from_log
from ..synthesis.closed_loop import PidGains, g_ho, g_ho_star, g_ro, paper_q, response
from ..synthesis.discretize import c2d
from ..units import db

control = LazyModule("control")   # python-control loads on first use

#: [TMECH12]'s walking figures (sec. V)
PAPER = {"rms_error_pct": 5.5, "rms_error_lowpass_pct": 3.5, "pid_bandwidth_rad_s": 2 * 2 * math.pi,
         "q_bandwidth_rad_s": 20 * 2 * math.pi, "at_1_rad_s_db": -50.0}
LOWPASS_RAD_S = 8.0
BANDS_PER_DECADE = 8
WARMUP_S = 3.0


@dataclasses.dataclass(frozen=True)
class WalkingRun(Result):
    """One controller on the walk (module docstring)."""

    kind = "walking_run"
    controller: str
    rms_desired_Nm: float
    rms_error_pct: float
    rms_error_lowpass_pct: float
    saturated_fraction: float
    max_knee_deviation_rad: float
    sensitivity_w_rad_s: tuple[float, ...]
    sensitivity_db: tuple[float, ...]
    sensitivity_bandwidth_rad_s: float | None
    #: the highest band where tau_D has content: a bandwidth of None lies above it
    sensitivity_top_rad_s: float
    #: where |E/tau_D| first reaches -20 dB (ours: a point inside the walk's band, None: above)
    sensitivity_minus_20db_rad_s: float | None
    sensitivity_at_1_rad_s_db: float | None
    angle_to_error_db: tuple[float, ...]      # 20 log10 |E/theta_L| [dB re 1 N m/rad]
    impedance_w_rad_s: tuple[float, ...]
    impedance_db: tuple[float, ...]           # |G*_HO| [dB]
    excerpt_t_s: tuple[float, ...]
    excerpt_tau_d_Nm: tuple[float, ...]
    excerpt_tau_o_Nm: tuple[float, ...]


@dataclasses.dataclass(frozen=True)
class WalkingTest(Result):
    """[TMECH12]'s walking test with a person on the bench, one run per controller."""

    kind = "walking_test"
    person: Person
    worm_friction_mu: float
    worm_lock_friction: float
    directional_worm: bool
    slow_down: float
    duration_s: float
    sample_time_s: float
    fictitious_gain_a: float
    fictitious_gain_w_b_rad_s: float
    runs: tuple[WalkingRun, ...]
    paper: dict[str, float]
    diagnostics: tuple[str, ...] = ()

    @property
    def by_controller(self) -> dict[str, WalkingRun]:
        """The runs by controller name (``"PID"``, ``"PID + paper's Q"``, ``"PID + our Q"``)."""
        return {r.controller: r for r in self.runs}

    def run(self, controller: str) -> WalkingRun:
        return self.by_controller[controller]


def _lowpass(x: np.ndarray, T: float) -> np.ndarray:
    b, a = signal.bilinear([LOWPASS_RAD_S], [1.0, LOWPASS_RAD_S], fs=1.0 / T)
    return signal.filtfilt(b, a, x)


def band_ratio(x: np.ndarray, y: np.ndarray, T: float, floor_db: float = -60.0):
    """(band centres [rad/s], |Y/X| per band) from the DFT of a window: sum |Y_k|^2 / sum |X_k|^2
    over 1/8-decade bands; bands whose X power is below ``floor_db`` of the largest band's are
    left out (NaN)."""
    n = x.size
    win = np.hanning(n)
    X, Y = np.fft.rfft(x * win), np.fft.rfft(y * win)
    w = 2 * math.pi * np.fft.rfftfreq(n, T)
    edges = 10 ** np.arange(-0.5, math.log10(w[-1]), 1.0 / BANDS_PER_DECADE)
    centres, px, py = [], [], []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (w >= lo) & (w < hi)
        if m.any():
            centres.append(math.sqrt(lo * hi))
            px.append(float(np.sum(np.abs(X[m]) ** 2)))
            py.append(float(np.sum(np.abs(Y[m]) ** 2)))
    px, py = np.array(px), np.array(py)
    ok = px > px.max() * 10 ** (floor_db / 10)
    ratio = np.where(ok, np.sqrt(py / np.where(px > 0, px, 1.0)), np.nan)
    return np.array(centres), ratio


def _crossing(w, db, level=-3.0):
    """The last upward crossing of ``level`` by ``db`` (bands in rising frequency; log
    interpolation between the two bands around it), or None when no band pair crosses it.

    >>> round(_crossing(np.array([1.0, 10.0, 100.0]), np.array([-40.0, -20.0, 0.0]), -10.0), 10)
    31.6227766017
    """
    for i in reversed(range(1, len(w))):
        if np.isfinite(db[i - 1]) and np.isfinite(db[i]) and db[i - 1] < level <= db[i]:
            f = (level - db[i - 1]) / (db[i] - db[i - 1])
            return float(10 ** (math.log10(w[i - 1]) + f * math.log10(w[i] / w[i - 1])))
    return None


def _at(w, db, w0):
    i = int(np.argmin(np.abs(np.log10(w / w0))))
    return float(db[i]) if abs(math.log10(w[i] / w0)) < 0.5 / BANDS_PER_DECADE + 1e-9 and np.isfinite(db[i]) else None


def _impedance(params, pid, q_s, mu: float, w):
    a = float(worm_amplification(params.worm_angle_rad, mu, params.worm_radius_ratio))
    gains = PidGains(KP=pid[0], KI=pid[1], KD=pid[2])
    gr, gh = g_ro(gains, params.n_spur, params.n_worm, a), g_ho(gains, params.n_spur, params.n_worm, a)
    q = control.tf([0.0], [1.0]) if q_s is None else control.tf(list(q_s[0]), list(q_s[1]))
    return db(response(g_ho_star(gr, gh, q, a, params.n_spur), w))


def _one_run(name, params, rig, person, walk, pid, qz, qs, mu, directional, a, w_b, seed):
    T = rig.sample_time_s
    L = simulate_person_walk(params, walk["t"], walk["theta"], walk["hip"], walk["l_st"], person, rig, pid,
                             qz, mu, directional, a, w_b, seed=seed)
    k = walk["t"] >= WARMUP_S
    d, o = np.asarray(L["tau_d"])[k], np.asarray(L["tau_o_true"])[k]
    e = d - o
    rms = lambda v: float(np.sqrt(np.mean(v ** 2)))
    wb, s = band_ratio(d, e, T)
    _, ang = band_ratio(np.asarray(L["theta_l"])[k], e, T)
    sdb = db(s)
    wi = np.logspace(-1, 3, 81)
    n_ex = int(round(2 * 3.4 / T))          # about two strides at the treadmill pace
    dec = max(1, int(round(0.005 / T)))
    i0 = int(np.argmax(k))
    sl = slice(i0, i0 + n_ex, dec)
    return WalkingRun(
        controller=name, rms_desired_Nm=rms(d), rms_error_pct=100 * rms(e) / rms(d),
        rms_error_lowpass_pct=100 * rms(_lowpass(d, T) - _lowpass(o, T)) / rms(_lowpass(d, T)),
        saturated_fraction=float(np.mean(np.abs(np.asarray(L["tau_m"])[k]) >= rig.torque_limit_Nm * (1 - 1e-9))),
        max_knee_deviation_rad=float(np.max(np.abs(np.asarray(L["theta_l"]) - walk["theta"])[k])),
        sensitivity_w_rad_s=tuple(wb.tolist()), sensitivity_db=tuple(sdb.tolist()),
        sensitivity_bandwidth_rad_s=_crossing(wb, sdb),
        sensitivity_top_rad_s=float(wb[np.isfinite(sdb)][-1]),
        sensitivity_minus_20db_rad_s=_crossing(wb, sdb, -20.0), sensitivity_at_1_rad_s_db=_at(wb, sdb, 1.0),
        angle_to_error_db=tuple(db(ang).tolist()),
        impedance_w_rad_s=tuple(wi.tolist()), impedance_db=tuple(_impedance(params, pid, qs, mu, wi).tolist()),
        excerpt_t_s=tuple((walk["t"][sl] - walk["t"][i0]).tolist()),
        excerpt_tau_d_Nm=tuple(np.asarray(L["tau_d"])[sl].tolist()),
        excerpt_tau_o_Nm=tuple(np.asarray(L["tau_o_true"])[sl].tolist()))


def recorded_walk(sample_time_s: float, duration_s: float, slow_down: float = TREADMILL_SLOW_DOWN,
                  gait_file=None, transition_s: float = 0.05) -> dict[str, np.ndarray]:
    """The GaitPrint walk (right side) on the rig's grid, ``slow_down`` times slower: t, theta
    (knee), hip, l_st (stance likelihood from contact, its transitions slowed too)."""
    log = read_gait(data_file("gait", "healthy_young.csv") if gait_file is None else gait_file)
    walk = walk_from_log(log, sample_time_s / slow_down, duration_s=duration_s / slow_down)
    t = np.arange(walk.t.size) * sample_time_s
    return {"t": t, "theta": walk.theta_h, "hip": walk.theta_hip,
            "l_st": phase_likelihood(t, walk.stance, transition_s * slow_down)}


def walking_test(params, controllers: dict[str, tuple | None], person: Person | None = None, rig=None,
                 pid=None, mu: float | None = None, directional: bool = True, duration_s: float = 60.0,
                 slow_down: float = TREADMILL_SLOW_DOWN, a: float = 1.5, w_b_rad_s: float = 20.0,
                 seed: int = 0, gait_file=None) -> WalkingTest:
    """[TMECH12]'s walking test (module docstring).

    ``controllers``: name -> None (PID alone) or ``((num_z, den_z), (num_s, den_s))``, the
    discrete Q the loop runs and the continuous Q of the impedance. ``mu``: the plant's worm
    friction (default: 1.4 x the self-locking threshold of the worm, a worm that self-locks as
    [TMECH12] says it does); ``directional``: the worm's two directions.
    """
    rig = default_rig("crsea") if rig is None else rig
    person = load_person() if person is None else person
    pid = (params.pid_kp, params.pid_ki, params.pid_kd) if pid is None else tuple(pid)
    lock = lock_friction(params.worm_angle_rad)
    mu = 1.4 * lock if mu is None else float(mu)
    if not controllers:
        raise ConfigError("walking_test: controllers: expected at least one (name -> Q or None)")
    walk = recorded_walk(rig.sample_time_s, duration_s, slow_down, gait_file)
    if walk["t"][-1] < 2 * WARMUP_S:
        raise ConfigError(f"walking_test: duration_s {duration_s:g}: expected more than {2 * WARMUP_S:g} s")
    runs = []
    for name, q in controllers.items():
        qz, qs = (None, None) if q is None else q
        runs.append(_one_run(name, params, rig, person, walk, pid, qz, qs, mu, directional, a, w_b_rad_s, seed))
    notes = []
    for r in runs:
        if r.saturated_fraction > 0.05:
            notes.append(f"{r.controller}: the motor command is at its {rig.torque_limit_Nm:g} N m limit "
                         f"{100 * r.saturated_fraction:.1f} % of the walk")
    return WalkingTest(person=person, worm_friction_mu=mu, worm_lock_friction=lock, directional_worm=bool(directional),
                       slow_down=float(slow_down), duration_s=float(walk["t"][-1]), sample_time_s=rig.sample_time_s,
                       fictitious_gain_a=a, fictitious_gain_w_b_rad_s=w_b_rad_s, runs=tuple(runs), paper=dict(PAPER),
                       diagnostics=tuple(notes))


def study_walking_test(params, ctl, section) -> WalkingTest:
    """The walking test of a study: the PID of the synthesized controller ``ctl`` alone, with the
    paper's Q (2500/(s^2 + 70.5 s + 2500), pole-zero matched at the controller's sample time)
    and with ``ctl``'s Q; ``section`` the study's ``analysis.walking_test``."""
    pq = paper_q()
    pn, pd = [float(c) for c in pq.num[0][0]], [float(c) for c in pq.den[0][0]]
    ts = ctl.discrete.ts_s
    qz = c2d(np.asarray(pn), np.asarray(pd), ts, "matched")
    controllers = {"PID": None, "PID + paper's Q": (qz, (pn, pd)),
                   "PID + our Q": ((list(ctl.discrete.q_num), list(ctl.discrete.q_den)),
                                   (list(ctl.q_num), list(ctl.q_den)))}
    rig = default_rig("crsea")
    if abs(rig.sample_time_s - ts) > 1e-12:
        raise ConfigError(f"analysis.walking_test: the controller's sample time {ts:g} s is not the "
                          f"bench's {rig.sample_time_s:g} s; expected the bench's")
    return walking_test(params, controllers, person=load_person(section.person), rig=rig,
                        pid=(ctl.pid.KP, ctl.pid.KI, ctl.pid.KD), mu=section.worm_friction_mu,
                        directional=section.directional_worm, duration_s=section.duration_s,
                        seed=section.seed)
