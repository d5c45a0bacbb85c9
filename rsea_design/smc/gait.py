"""Walking input of the SMC study: knee angle, gait phase and desired torque.

* The knee angle of a recorded walk is imposed on the human side (as on the paper's
  treadmill). GaitPrint files are read with ``rsea_design.io.importers.import_file``,
  project logs with :func:`rsea_design.io.read_log`.
* Phase detection ([JMD11]): stance while the summed ground contact force exceeds a fraction
  (5 %) of body weight; body weight, when not given, is the mean vertical force over whole
  strides (heel strike to heel strike, both feet together when both are given). When the log
  has no force but a contact flag, stance is the flag.
* Phase likelihood: ``l_ST`` goes smoothly (smoothstep) from 0 to 1 over ``transition_s``
  after heel strike and back after toe off; ``l_SW = 1 - l_ST`` ([TMECH12]).
* Desired torque: a per-stride profile in the shape of [JMD11] Fig. 8 (a flexion bump just
  after heel strike; a flexion then an extension bump in swing), or the fictitious-gain
  method of [TMECH12] eqs. 24-28.

Sign convention: knee angle and torque positive in flexion; [rad], [N m].
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
from scipy import ndimage, signal
from scipy.interpolate import CubicSpline

from ..bench.person import G, Segments, fictitious_gain_tf, knee_torque_estimate, winter_segments  # noqa: F401
from ..controller.smc_law import transition_shape
from ..errors import InputError
from ..io import Log, read_log
from ..io.importers import gaitprint, import_file
from ..limits import check_input_file



@dataclasses.dataclass(frozen=True)
class Walk:
    """A walk on the controller's time grid: time, knee and hip angle, phase, events."""

    t: np.ndarray            # [s]
    theta_h: np.ndarray      # knee angle [rad]
    theta_hip: np.ndarray    # hip angle [rad] (zeros when the log has none)
    stance: np.ndarray       # detected phase, 1 stance / 0 swing
    heel_strikes: np.ndarray # sample indices of heel strikes (swing -> stance)
    toe_offs: np.ndarray     # sample indices of toe offs (stance -> swing)
    source: str = ""

    @property
    def n_strides(self) -> int:
        return max(len(self.heel_strikes) - 1, 0)


def read_gait(path, side: str = "rt") -> Log:
    """Read a gait log: GaitPrint CSV (``*.csv`` with ``time``) or a project log.

    Returns a :class:`~rsea_design.io.Log` with ``t``, ``theta_h`` [rad] and, when present,
    ``theta_hip``, ``contact``, ``grf``.
    """
    path = Path(path)
    if not path.exists():
        raise InputError(f"{path}: gait file not found")
    check_input_file(path, "a gait file (GaitPrint CSV or a log)")  # no dir, FIFO or device
    with open(path, encoding="utf-8", errors="replace") as fh:  # the readers check decoding
        first = fh.readline(4096)
    if first.startswith("time,") and "knee_flexion" in first:
        return import_file("gaitprint", [path], side=side)
    return read_log(path)


def read_fukuchi_grf(path, side: str = "rt") -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], vertical force of ``side``'s belt [N], both belts summed [N]) of a Fukuchi file."""
    one = import_file("fukuchi", [path], side=side, belts="side")
    both = import_file("fukuchi", [path], side=side, belts="sum")
    return np.asarray(one["t"]), np.asarray(one["grf"]), np.asarray(both["grf"])


def _edges(stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    d = np.diff(stance.astype(int))
    return np.flatnonzero(d == 1) + 1, np.flatnonzero(d == -1) + 1


def estimate_body_weight(force, stride_force=None, threshold_N: float = 50.0) -> float:
    """Body weight [N] as the mean vertical force over whole strides.

    ``force`` is the vertical force carrying the body (both feet summed; with one foot's
    force alone, half the stride's weight is on the other foot, so pass the sum);
    ``stride_force`` (default ``force``) is one foot's force whose rising edges through
    ``threshold_N`` mark heel strikes. Over whole strides the mean vertical force equals
    body weight (no net vertical acceleration of the centre of mass).

    >>> t = np.arange(0, 3, 0.01)
    >>> f = 700 * (1 + 0.3 * np.sin(2 * np.pi * t))   # sums to 700 N per whole period
    >>> one = np.where(np.sin(2 * np.pi * t) > 0, 500.0, 0.0)
    >>> round(estimate_body_weight(f, one), 1)
    700.0
    """
    force = np.asarray(force, dtype=float)
    ref = np.asarray(force if stride_force is None else stride_force, dtype=float)
    hs, _ = _edges(ref > threshold_N)
    if len(hs) < 2:
        raise InputError("cannot estimate body weight: fewer than two heel strikes "
                         f"(rising edges through {threshold_N:g} N) in the force")
    return float(np.mean(force[hs[0]:hs[-1]]))


def stance_from_force(force, body_weight_N: float, fraction: float = 0.05,
                      source: str = "gait log", min_phase_samples: int = 1) -> np.ndarray:
    """Stance flag (1/0): ``force > fraction * body_weight`` ([JMD11], 5 % of body weight).

    ``min_phase_samples > 1`` removes stance or swing runs shorter than that (binary closing
    then opening), against the flicker of a raw force signal around the threshold.
    """
    force = np.asarray(force, dtype=float)
    thr = fraction * body_weight_N
    if not np.any(force > thr):
        raise InputError(
            f"{source}: column 'grf': no sample exceeds the stance threshold {thr:.1f} N "
            f"({fraction:g} x body weight {body_weight_N:g} N; max force {force.max():.1f} N); "
            "expected the body weight of the subject in N (check the units, kg vs N)")
    if np.all(force > thr):
        raise InputError(f"{source}: column 'grf': every sample is above the stance threshold "
                         f"{thr:.1f} N; no swing phase found")
    st = force > thr
    if min_phase_samples > 1:
        structure = np.ones(int(min_phase_samples), dtype=bool)
        st = ndimage.binary_opening(ndimage.binary_closing(st, structure), structure)
    return st.astype(float)


def phase_likelihood(t, stance, transition_s: float = 0.05) -> np.ndarray:
    """Smooth stance likelihood l_ST in [0, 1] (causal: starts at each detected change)."""
    t = np.asarray(t, dtype=float)
    st = np.asarray(stance) > 0.5
    since = time_since_change(t, st)
    s = transition_shape(since / transition_s)
    return np.where(st, s, 1.0 - s)


def time_since_change(t, stance) -> np.ndarray:
    """Time [s] since the last phase change (time since start before the first)."""
    t = np.asarray(t, dtype=float)
    st = np.asarray(stance) > 0.5
    change = np.zeros(len(t), dtype=bool)
    change[1:] = st[1:] != st[:-1]
    idx = np.where(change, np.arange(len(t)), 0)
    last = np.maximum.accumulate(idx)
    since = t - t[last]
    since[last == 0] = t[last == 0] - t[0] + 1e3   # before the first change: settled
    return since


def walk_from_log(log: Log, sample_time_s: float, duration_s: float | None = None,
                  body_weight_N: float | None = None, grf_fraction: float = 0.05,
                  min_strides: int = 2) -> Walk:
    """Resample a gait log onto the controller grid and detect the phase.

    Uses ``grf`` (with the body-weight threshold) when present, else ``contact``.
    """
    src = log.source or "gait log"
    if "grf" not in log and "contact" not in log:
        raise InputError(f"{src}: needs a column 'grf' (ground contact force) or 'contact' "
                         f"for phase detection; found {', '.join(log.columns)}")
    t_raw = np.asarray(log["t"], dtype=float)
    th_raw = np.asarray(log["theta_h"], dtype=float)
    t_end = t_raw[-1] if duration_s is None else min(t_raw[-1], t_raw[0] + duration_s)
    t = np.arange(t_raw[0], t_end + 1e-12, sample_time_s)
    knee = CubicSpline(t_raw, th_raw)(t)
    hip = (CubicSpline(t_raw, np.asarray(log["theta_hip"], dtype=float))(t)
           if "theta_hip" in log else np.zeros_like(t))
    idx = np.clip(np.searchsorted(t_raw, t, side="right") - 1, 0, len(t_raw) - 1)
    if "grf" in log:
        grf = np.asarray(log["grf"], dtype=float)
        bw = body_weight_N if body_weight_N is not None else estimate_body_weight(grf)
        dt_raw = float(np.median(np.diff(t_raw)))
        stance = stance_from_force(grf, bw, grf_fraction, src,
                                   max(1, int(round(0.05 / dt_raw))))[idx]
    else:
        stance = (np.asarray(log["contact"], dtype=float) > 0.5).astype(float)[idx]
    hs, to = _edges(stance > 0.5)
    if len(hs) - 1 < min_strides:
        raise InputError(f"{src}: {max(len(hs) - 1, 0)} whole stride(s) found in "
                         f"{t[-1] - t[0]:.2f} s; expected at least {min_strides} "
                         "(heel strike to heel strike)")
    return Walk(t=t, theta_h=knee, theta_hip=hip, stance=stance, heel_strikes=hs, toe_offs=to,
                source=src)


def repeat_strides(log: Log, duration_s: float) -> Log:
    """A longer walk made of the log's whole strides repeated (heel strike to heel strike).

    Needs ``contact`` (the GaitPrint flag); the copies are joined at heel strikes, where the
    knee angle of consecutive strides nearly agrees. Used for walks longer than a recording.
    """
    log.require("t", "theta_h", "contact", purpose="repeat_strides")
    t = np.asarray(log["t"], dtype=float)
    hs, _ = _edges(np.asarray(log["contact"]) > 0.5)
    if len(hs) < 2:
        raise InputError(f"{log.source or 'gait log'}: fewer than two heel strikes to repeat")
    seg = slice(hs[0], hs[-1])
    dt = float(np.median(np.diff(t)))
    n_seg = hs[-1] - hs[0]
    reps = int(np.ceil(duration_s / (n_seg * dt)))
    cols = {k: np.tile(np.asarray(v)[seg], reps) for k, v in log.columns.items() if k != "t"}
    n = int(round(duration_s / dt)) + 1
    cols = {k: v[:n] for k, v in cols.items()}
    cols["t"] = np.arange(len(next(iter(cols.values())))) * dt
    return Log(columns=cols, metadata=dict(log.metadata), source=f"{log.source} (strides repeated)")


def _bump(r):
    """sin^2 bump on r in [0, 1], zero outside."""
    r = np.asarray(r, dtype=float)
    return np.where((r > 0) & (r < 1), np.sin(np.pi * np.clip(r, 0, 1)) ** 2, 0.0)


def profile_torque(walk: Walk, stance_flexion_Nm: float = 1.0, swing_flexion_Nm: float = 1.0,
                   swing_extension_Nm: float = 1.0, stance_window=(0.0, 0.35),
                   swing_flexion_window=(0.0, 0.5), swing_extension_window=(0.45, 1.0)) -> np.ndarray:
    """Per-stride desired torque [N m] in the shape of [JMD11] Fig. 8.

    Within each stance (heel strike to toe off, fraction r) a flexion bump
    ``+stance_flexion * sin^2`` on ``stance_window``; within each swing (toe off to heel
    strike) a flexion bump on ``swing_flexion_window`` and an extension bump (negative) on
    ``swing_extension_window``. Zero before the first heel strike.
    """
    n = len(walk.t)
    tau = np.zeros(n)
    events = sorted([(i, "hs") for i in walk.heel_strikes] + [(i, "to") for i in walk.toe_offs])
    for (i0, kind), (i1, _) in zip(events[:-1], events[1:]):
        r = (np.arange(i0, i1) - i0) / max(i1 - i0, 1)
        if kind == "hs":
            a, b = stance_window
            tau[i0:i1] += stance_flexion_Nm * _bump((r - a) / (b - a))
        else:
            a, b = swing_flexion_window
            tau[i0:i1] += swing_flexion_Nm * _bump((r - a) / (b - a))
            a, b = swing_extension_window
            tau[i0:i1] -= swing_extension_Nm * _bump((r - a) / (b - a))
    return tau


def stretch_time(log: Log, factor: float) -> Log:
    """The same walk ``factor`` times slower (every time stamp scaled; angles unchanged)."""
    cols = dict(log.columns)
    cols["t"] = np.asarray(cols["t"], dtype=float) * float(factor)
    return Log(columns=cols, metadata=dict(log.metadata),
               source=f"{log.source} (time x {float(factor):.3g})")


def walk_speed_m_s(path, side: str, segments: Segments) -> float:
    """Walking speed [m/s] of a GaitPrint file, from its segments' pitch at heel strikes.

    At each heel strike of ``side`` the step length is the distance between the two ankles,
    ``sum over thigh and shank of l (sin pitch_lead - sin pitch_trail)`` (pitch from the
    vertical, + forward; lengths of :func:`winter_segments`), and the stride is the two steps
    around it; speed = mean stride length / mean stride time. The feet and the pelvis's
    rotation are left out, so this is a low estimate.
    """
    path = Path(path)
    other = {"rt": "lt", "lt": "rt"}[side]
    want = [f"{seg}_pitch_{s}_deg" for s in (side, other) for seg in ("thigh", "shank")]
    try:                            # the importer's reader: the same checks as every input
        col = gaitprint.read_columns(path, ["time", *want, f"contact_{side}", f"contact_{other}"])
    except InputError as err:
        raise InputError(f"{err}; the walk's speed needs them: give smc.protocol.walk_speed_km_h "
                         "instead") from None
    x = {s: segments.thigh_length_m * np.sin(np.radians(col[f"thigh_pitch_{s}_deg"]))
         + segments.shank_length_m * np.sin(np.radians(col[f"shank_pitch_{s}_deg"]))
         for s in (side, other)}
    hs = {s: _edges(col[f"contact_{s}"] >= gaitprint.CONTACT_ON / 2)[0] for s in (side, other)}
    if len(hs[side]) < 2 or len(hs[other]) < 1:
        raise InputError(f"{path}: fewer than two heel strikes to estimate the walk's speed")
    step_a = x[side][hs[side]] - x[other][hs[side]]
    step_b = x[other][hs[other]] - x[side][hs[other]]
    stride = float(np.mean(step_a) + np.mean(step_b))
    t = col["time"]
    return stride / float(np.mean(np.diff(t[hs[side]])))


def fictitious_gain_torque(walk: Walk, segments: Segments, a: float = 1.5, w_b_rad_s: float = 20.0,
                           likelihood_transition_s: float = 0.05) -> np.ndarray:
    """Desired torque [N m] by the fictitious-gain method of [TMECH12] (eqs. 24-28).

    ``tau_D = ((K(s) - 1)/K(s)) tau_knee`` with ``K(s) = (s + a w_B)/(s + w_B)``, i.e.
    ``(K-1)/K = (a-1) w_B / (s + a w_B)`` (a first-order low pass), and
    ``tau_knee = l_SW tau_SW + l_ST tau_ST``, ``tau_SW = I_C ddtheta + m_C g l_C sin(theta)``,
    ``tau_ST = -m_U g l_U sin(theta_hip)``. Discretized by the bilinear transform (causal).
    """
    T = float(walk.t[1] - walk.t[0])
    l_st = phase_likelihood(walk.t, walk.stance, likelihood_transition_s)
    dd = np.gradient(np.gradient(walk.theta_h, T), T)
    tau_knee = knee_torque_estimate(walk.theta_h, dd, walk.theta_hip, l_st, segments)
    b, den = signal.bilinear(*fictitious_gain_tf(a, w_b_rad_s), fs=1.0 / T)
    return signal.lfilter(b, den, tau_knee)
