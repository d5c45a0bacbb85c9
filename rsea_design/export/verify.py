"""``--verify``: compile the exported C with the machine's compiler and compare with Python.

:func:`verify_files` writes the rendered files and a small harness
(``templates/rsea_verify_main.c.j2``) to a temporary folder, compiles them with
``cc``/``gcc``/``clang`` (the first found; ``$CC`` wins) as strict C99
(``-std=c99 -Wall -Wextra -Werror -pedantic``, plus ``-Wdouble-promotion
-Wconversion`` for float; ``-ffp-contract=off`` so that no fused multiply-add
hides a difference), feeds each trajectory through the C step, and compares the
torque command with :func:`rsea_design.controller.run_reference` run on the same
inputs (rounded to the export precision, as the firmware receives them) and on
the design's numbers as the C code holds them (:func:`~.render.as_exported`). The
error is the maximum absolute difference over the run divided by the range
(max - min) of the Python command; the tolerance is 1e-5 in double and 1e-3 in
float.

Trajectories (:func:`builtin_trajectories`): a 10 s sine (the [TMECH12] test
tau_D = sin(2 pi t) N m with the knee fixed; for the SMC the [JMD11] bench test,
a 1 rad spring-deflection 1 Hz sine with a slow knee motion) and 10 s of the
shipped real walk ``data/real/gait/gaitprint/healthy_young.csv`` (knee angle and
contact flag, resampled to the sample time, with a desired torque of the
[JMD11] Fig. 8 shape). The measured angles come from the Python reference step
closing the loop on the actuator model (:func:`closed_loop_trajectory`,
quantized encoders), so the controller's states stay where a real loop keeps
them; the C step is then fed those measurements. For the cRSEA torque loop the
first 10 s of the bench's shipped walking log ``data/logs/walking.csv`` (recorded
on the bench, :func:`bench_walk_trajectory`) are run too. Or give a log with
:func:`trajectory_from_log` (a bench or study log with ``theta_m``, ``theta_h``,
``tau_d`` and ``contact`` or ``grf``).

The loop, not only the arithmetic (torque loop, :func:`loop_checks`): on the closed-loop runs
(the built-in sine and walk) the fraction of samples with the command at the torque limit
(refused above :data:`SATURATION_REFUSE_FRACTION`), the RMS tracking error against the one the
design's linear sampled loop predicts on the same tau_D (:func:`~.checks.nominal_closed_loop`,
python-control ``forced_response``; a warning above :data:`TRACKING_WARN_RATIO` x with the knee
fixed), and a settle run (:func:`settle_check`: a step, held, then tau_D = 0; refused when the
output does not come to rest: a limit cycle). They run on the design's actuator model and the
drive it records, so they cannot see a delay the design was not told about.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from .. import LazyModule
from ..analysis.smc_trial import SATURATION_WARN_FRACTION, saturation_fractions
from ..bench.experiments import TREADMILL_SLOW_DOWN
from ..controller.design import ControllerDesign, SlidingModeDesign, TorqueLoopDesign
from ..controller.step import Trajectory, controller_init, controller_step, run_reference
from ..errors import ExportError, InputError
from ..io import Log, read_log
from ..models import crsea, rsea
from ..params import CrseaParams
from ..resources import data_file
from ..results import Result
from ..smc.gait import Walk, _edges, estimate_body_weight, profile_torque
from . import lawgen
from .checks import nominal_closed_loop
from .ctext import c_name
from .render import _env, as_exported, render_files

control = LazyModule("control")   # python-control loads on first use

#: relative tolerance of the C step against Python, by precision (of the command's range)
TOLERANCE = {"double": 1e-5, "float": 1e-3}
#: the shipped real walk used by the built-in walking trajectory
WALK_FILE = data_file("gait", "healthy_young.csv")
#: loop checks of the closed-loop runs (torque loop; see :func:`loop_checks`): the command at
#: the torque limit for more than this fraction of a run is refused (the study's SMC evaluation
#: warns, and export refuses, above the same 5 %: the design's linear loop assumes an
#: unsaturated motor)
SATURATION_REFUSE_FRACTION = SATURATION_WARN_FRACTION
#: a measured RMS tracking error above this multiple of the linear sampled loop's predicted one
#: on the same run (and above :data:`TRACKING_FLOOR_NM`) is a warning
TRACKING_WARN_RATIO = 2.0
#: RMS errors below this are at the encoders' and the knee's level, not judged by the ratio [N m]
TRACKING_FLOOR_NM = 0.02
#: the settle run: a step of this size [N m] (at most half the output torque range), held
#: SETTLE_HOLD_S, then tau_D = 0 for SETTLE_QUIET_S; the loop oscillates when the peak-to-peak of
#: the measured output over the last half of the quiet part exceeds
#: max(SETTLE_PP_FLOOR_NM, SETTLE_PP_COUNTS torque quanta of the encoders) (refused)
SETTLE_STEP_NM = 0.5
SETTLE_HOLD_S = 0.5
SETTLE_QUIET_S = 1.0
SETTLE_PP_FLOOR_NM = 0.02
SETTLE_PP_COUNTS = 4.0
STRICT_FLAGS = ("-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic")
FLOAT_FLAGS = ("-Wdouble-promotion", "-Wconversion")


@dataclasses.dataclass(frozen=True)
class TrajectoryCheck(Result):
    """C against Python on one trajectory."""

    kind = "export_trajectory_check"
    name: str
    n_samples: int
    max_abs_error_Nm: float
    range_Nm: float
    relative_error: float
    tolerance: float
    passed: bool


@dataclasses.dataclass(frozen=True)
class LoopCheck(Result):
    """One closed-loop run of the design on the actuator model: the loop, not the arithmetic."""

    kind = "export_loop_check"
    name: str
    n_samples: int
    #: fraction of the samples with the command at the torque limit
    saturated_fraction: float
    #: RMS of tau_D - tau_O measured (the encoders' tau_O) over the run
    rms_error_Nm: float
    #: RMS of tau_D - tau_O of the linear sampled loop (the export's nominal check) on tau_D
    predicted_rms_error_Nm: float
    error_ratio: float
    #: whether the knee stood still (the prediction has the knee fixed: with a moving knee the
    #: error holds G_HO's part too, and the ratio is reported, not judged)
    knee_fixed: bool
    passed: bool
    warnings: tuple[str, ...] = ()


@dataclasses.dataclass(frozen=True)
class SettleCheck(Result):
    """The settle run: a step, held, then tau_D = 0: does the loop come to rest?"""

    kind = "export_settle_check"
    step_Nm: float
    hold_s: float
    quiet_s: float
    #: peak-to-peak of the measured tau_O over the last half of the quiet part
    tail_peak_to_peak_Nm: float
    threshold_Nm: float
    #: frequency of the largest spectral line of that tail (0: none)
    tail_peak_hz: float
    #: overshoot of the measured tau_O over the step while it is held, as a fraction of it
    overshoot: float
    settles: bool


@dataclasses.dataclass(frozen=True)
class VerifyReport(Result):
    """What ``--verify`` measured: the C against Python (``trajectories``) and, for the torque
    loop, the closed loop itself (``loop``, ``settle``); ``passed`` needs both."""

    kind = "export_verify_report"
    precision: str
    compiler: str
    flags: tuple[str, ...]
    trajectories: tuple[TrajectoryCheck, ...]
    passed: bool
    loop: tuple[LoopCheck, ...] = ()
    settle: SettleCheck | None = None
    #: False when a loop check refuses (saturation, oscillation); its reasons in loop_refusals
    loop_passed: bool = True
    loop_refusals: tuple[str, ...] = ()
    loop_warnings: tuple[str, ...] = ()

    def table(self) -> str:
        """A plain-text table of the checks."""
        w = max([12, *(len(t.name) for t in self.trajectories), *(len(c.name) for c in self.loop)])
        lines = [f"C step ({self.precision}, {self.compiler}) against the Python reference:",
                 f"{'trajectory':<{w}} {'samples':>8} {'max |err| [N m]':>16} {'range [N m]':>12} "
                 f"{'err/range':>10} {'tol':>8}  result"]
        for t in self.trajectories:
            lines.append(f"{t.name:<{w}} {t.n_samples:>8d} {t.max_abs_error_Nm:>16.3e} "
                         f"{t.range_Nm:>12.4g} {t.relative_error:>10.2e} {t.tolerance:>8.0e}  "
                         f"{'ok' if t.passed else 'FAIL'}")
        if self.loop:
            lines.append(f"closed loop on the actuator model (refused above "
                         f"{100 * SATURATION_REFUSE_FRACTION:g} % at the limit; warned above "
                         f"{TRACKING_WARN_RATIO:g} x the error the linear sampled loop predicts "
                         "with the knee fixed):")
            lines.append(f"{'run':<{w}} {'at limit':>9} {'rms err [N m]':>14} "
                         f"{'predicted':>10} {'ratio':>7}  result")
            for c in self.loop:
                lines.append(f"{c.name:<{w}} {100 * c.saturated_fraction:>8.1f}% "
                             f"{c.rms_error_Nm:>14.4g} {c.predicted_rms_error_Nm:>10.4g} "
                             f"{c.error_ratio:>7.2f}  {'ok' if c.passed else 'FAIL'}"
                             f"{'' if c.knee_fixed else ' (knee moves: ratio not judged)'}"
                             f"{' (warning)' if c.warnings else ''}")
        if self.settle is not None:
            st = self.settle
            lines.append(f"settle: {st.step_Nm:g} N m step for {st.hold_s:g} s (overshoot "
                         f"{100 * st.overshoot:.1f} %), then {st.quiet_s:g} s at 0: peak-to-peak "
                         f"{st.tail_peak_to_peak_Nm:.4g} N m (limit {st.threshold_Nm:.3g}) "
                         f"{'settles' if st.settles else f'OSCILLATES at {st.tail_peak_hz:.1f} Hz'}")
        lines += [f"warning: {m}" for m in self.loop_warnings]
        lines += [f"refused: {m}" for m in self.loop_refusals]
        return "\n".join(lines)

    def failure(self) -> str:
        """The one-line reason ``--verify`` refuses (empty when it passed)."""
        bad = [t for t in self.trajectories if not t.passed]
        if bad:
            worst = max(self.trajectories, key=lambda t: t.relative_error / t.tolerance)
            return (f"--verify: the C step differs from the Python reference on '{worst.name}': "
                    f"max error {worst.max_abs_error_Nm:.3g} N m = {worst.relative_error:.3g} of "
                    f"the command's range, above the {worst.tolerance:g} tolerance "
                    f"({self.precision}); nothing written")
        if not self.loop_passed:
            return f"--verify: {'; '.join(self.loop_refusals)}; nothing written"
        return ""


def find_compiler() -> str:
    """The C compiler: ``$CC`` if set, else the first of cc, gcc, clang on the PATH."""
    cands = [os.environ["CC"]] if os.environ.get("CC") else ["cc", "gcc", "clang"]
    for c in cands:
        p = shutil.which(c)
        if p:
            return p
    raise ExportError(f"--verify: no C compiler found (looked for {', '.join(cands)} on the PATH); "
                      "install gcc or set CC")


# ---------------------------------------------------------------------------------------------
# trajectories


def _quantize(x, counts_per_rev: float):
    q = 2.0 * np.pi / counts_per_rev
    return q * np.floor(x / q + 0.5)


def _plant(design: ControllerDesign, substeps: int):
    """(F, p): CasADi plant step over one sample (``substeps`` stick-slip steps) and params."""
    h = design.sample_time_s / substeps
    if isinstance(design, TorqueLoopDesign):
        # the parameter set the design records (its content, from the results): never found
        # again by its name, which need not be a shipped set's
        pset = design.params
        if isinstance(pset, CrseaParams):     # at the worm friction the design was checked on
            p = crsea.param_vector(pset, mu=float(design.plant_worm_mu))
        else:                          # a design that records no set: the ideal worm at I_E
            phi = np.deg2rad(84.0)
            p = np.array([design.n_worm, design.n_spur, design.extended_inertia_kg_m2, 0.0,
                          design.spring_k_Nm_per_rad, phi, design.n_worm / np.tan(phi), 0.0,
                          0.0, 0.0, 0.0])
        return crsea.step_function(h).mapaccum(substeps), p
    p = np.array([design.friction_a1_Nm, design.friction_a2_Nm, design.friction_a3_Nm_s_per_rad,
                  design.smc_model_inertia_kg_m2, design.spring_k_Nm_per_rad])
    return rsea.step_function(h).mapaccum(substeps), p


def closed_loop_trajectory(design: ControllerDesign, name: str, t: np.ndarray,
                           tau_d: np.ndarray, knee: np.ndarray, grf: np.ndarray,
                           contact: np.ndarray, substeps: int = 10,
                           counts_motor: float | None = None,
                           counts_knee: float | None = None) -> Trajectory:
    """Measurements of the Python reference step closing the loop on the actuator model.

    The plant is the stick-slip model of :mod:`rsea_design.models` (cRSEA for a torque
    loop, RSEA for the SMC) with the knee angle imposed, integrated ``substeps`` times per
    sample under a zero-order hold; the encoders quantize (``counts_*`` per revolution; by
    default the ``encoder_counts_per_rev`` of the parameter set the design records, on both
    encoders, else 2000 on the motor and 4096 on the knee or spur gear).
    The recorded measurements are what the C step is then fed: its internal states stay
    where the real loop keeps them (a replay of made-up signals would let the Q loop's
    integral action run away).
    """
    ts = design.sample_time_s
    recorded = getattr(design.params, "encoder_counts_per_rev", None)
    if counts_motor is None:
        counts_motor = float(recorded) if recorded else 2000.0
    if counts_knee is None:
        counts_knee = float(recorded) if recorded else 4096.0
    F, p = _plant(design, substeps)
    dtau, ddtau = _derivs(tau_d, ts)
    n = t.size
    if isinstance(design, TorqueLoopDesign):
        theta_ext = design.n_spur * knee       # theta_S = N_S theta_H
        x = np.array([design.n_worm * theta_ext[0], 0.0])
    else:
        theta_ext = knee
        x = np.array([knee[0] + tau_d[0] / design.spring_k_Nm_per_rad, 0.0])
    th_m = np.empty(n)
    defl = np.empty(n)
    th_h = _quantize(knee, counts_knee)
    # the spring deflection from the two encoders (as firmware computes it, in counts)
    th_ext_meas = _quantize(theta_ext, counts_knee)
    st = controller_init(design)
    for k in range(n):
        th_m[k] = _quantize(x[0], counts_motor)
        defl[k] = (th_m[k] / design.n_worm - th_ext_meas[k] if isinstance(design, TorqueLoopDesign)
                   else th_m[k] - th_h[k])
        u = controller_step(design, st, float(th_m[k]), float(th_h[k]), float(defl[k]),
                            float(tau_d[k]), float(dtau[k]), float(ddtau[k]), float(grf[k]),
                            int(contact[k]))
        xs = np.asarray(F(x, u, float(theta_ext[k]), p))
        x = xs[:, -1]
        if not np.all(np.isfinite(x)):
            raise ExportError(f"--verify: the closed loop on the actuator model diverged on "
                              f"'{name}' at t = {t[k]:.3f} s")
    return Trajectory(name, t, th_m, th_h, defl, tau_d, dtau, ddtau, np.asarray(grf, float),
                      np.asarray(contact, dtype=int))


def _derivs(x: np.ndarray, ts: float) -> tuple[np.ndarray, np.ndarray]:
    dx = np.gradient(x, ts)
    return dx, np.gradient(dx, ts)


def sine_trajectory(design: ControllerDesign, duration_s: float = 10.0) -> Trajectory:
    """The built-in sine: [TMECH12] tau_D = sin(2 pi t) N m (knee fixed), or for the SMC
    the [JMD11] bench test (1 rad of spring deflection at 1 Hz, knee 0.3 rad at 0.4 Hz)."""
    ts = design.sample_time_s
    t = np.arange(int(round(duration_s / ts))) * ts
    if isinstance(design, TorqueLoopDesign):
        tau_d = np.sin(2 * np.pi * t)
        knee = np.zeros_like(t)
    else:
        tau_d = design.spring_k_Nm_per_rad * 1.0 * np.sin(2 * np.pi * t)
        knee = 0.3 * np.sin(2 * np.pi * 0.4 * t)
    n = t.size
    return closed_loop_trajectory(design, "sine", t, tau_d, knee, np.zeros(n),
                                  np.full(n, -1, dtype=int))


def _fig8_torque(stance: np.ndarray, amp_Nm: float) -> np.ndarray:
    """Per-stride desired torque in the shape of [JMD11] Fig. 8 (sin^2 bumps; see smc.gait)."""
    hs, to = _edges(stance > 0.5)
    walk = Walk(t=np.arange(stance.size, dtype=float), theta_h=np.zeros(stance.size),
                theta_hip=np.zeros(stance.size), stance=stance, heel_strikes=hs, toe_offs=to)
    return amp_Nm * profile_torque(walk)


def walking_trajectory(design: ControllerDesign, duration_s: float = 10.0,
                       path: str | Path = WALK_FILE, amp_Nm: float | None = None,
                       slow_down: float | None = None) -> Trajectory:
    """10 s of the shipped real walk (knee angle, contact), resampled to the sample time.

    ``slow_down``: the walk is played that many times slower; by default the bench walking
    experiment's pace for a cRSEA (:data:`~rsea_design.bench.experiments.TREADMILL_SLOW_DOWN`)
    and the recorded pace for an RSEA. At the recorded pace the cRSEA's motor cannot follow the
    knee: the command sits at its limit (87 % of the 10 s on kong2012_crsea, measured) and the
    Q loop's output runs to thousands of N m, which no firmware meets in use.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(f"{path}: walking data not found (expected the shipped GaitPrint excerpt)")
    raw = np.genfromtxt(path, delimiter=",", names=True)
    for col in ("time", "knee_flexion_rt_deg", "contact_rt"):
        if col not in raw.dtype.names:
            raise InputError(f"{path}: no column '{col}' (columns: {', '.join(raw.dtype.names)})")
    if slow_down is None:
        slow_down = TREADMILL_SLOW_DOWN if isinstance(design, TorqueLoopDesign) else 1.0
    ts = design.sample_time_s
    t = np.arange(int(round(duration_s / ts))) * ts
    t_src = t / float(slow_down)
    if raw["time"][-1] < t_src[-1]:
        raise InputError(f"{path}: {raw['time'][-1]:.1f} s of data, expected at least "
                         f"{t_src[-1]:.1f} s")
    knee = np.deg2rad(np.interp(t_src, raw["time"], raw["knee_flexion_rt_deg"]))
    idx = np.clip(np.searchsorted(raw["time"], t_src, side="right") - 1, 0, raw.size - 1)
    stance = (raw["contact_rt"][idx] > 0.5).astype(float)
    if amp_Nm is None:
        amp_Nm = 1.0 if isinstance(design, TorqueLoopDesign) else 2.0
    tau_d = _fig8_torque(stance, amp_Nm)
    n = t.size
    bw = (design.body_weight_N if isinstance(design, SlidingModeDesign) else 0.0) or 650.0
    grf = stance * bw            # a force sensor's view of the flag: full weight in stance
    contact = np.full(n, -1, dtype=int)   # the step detects the phase from the force
    return closed_loop_trajectory(design, "walking", t, tau_d, knee, grf, contact)


def trajectory_from_log(log: Log, design: ControllerDesign, name: str = "log",
                        duration_s: float = 10.0) -> Trajectory:
    """A verification trajectory from a log, of one of two kinds:

    - a closed-loop log with ``theta_m``, ``theta_h``, ``tau_d`` and optional ``contact`` /
      ``grf`` (e.g. a bench walking log), replayed as it is; the spring deflection is
      ``theta_m/N_W - N_S theta_h`` (cRSEA) or ``theta_m - theta_h`` (RSEA);
    - a walk (``theta_h`` with ``contact`` or ``grf``, e.g. from ``rsea-design import
      gaitprint``): its first ``duration_s`` resampled to the design's sample time, the desired
      torque of [JMD11] Fig. 8 on each stride, and the loop closed on the design's own plant
      by the Python reference step (as the built-in walk); stance is ``contact``, else the
      force above the design's ``stance_grf_fraction`` of the body weight (the design's, else
      estimated from the force).
    """
    if "theta_m" in log and "tau_d" in log:
        return _replayed_log(log, design, name)
    if "theta_h" in log and ("contact" in log or "grf" in log):
        return _walk_from_log(log, design, name, duration_s)
    missing = [c for c in ("theta_m", "tau_d") if c not in log]
    raise InputError(f"{name}: columns {', '.join(log.columns)}; expected a closed-loop log "
                     f"(theta_m, theta_h, tau_d; missing {', '.join(missing)}) or a walk "
                     "(theta_h with contact or grf, e.g. from rsea-design import gaitprint)")


def _replayed_log(log: Log, design: ControllerDesign, name: str) -> Trajectory:
    log.require("t", "theta_m", "theta_h", "tau_d", purpose="export --verify")
    t = np.asarray(log["t"], dtype=float)
    ts = float(np.median(np.diff(t)))
    tau_d = np.asarray(log["tau_d"], dtype=float)
    dtau, ddtau = _derivs(tau_d, ts)
    n = t.size
    grf = np.asarray(log["grf"], dtype=float) if "grf" in log else np.zeros(n)
    contact = (np.asarray(np.asarray(log["contact"]) > 0.5, dtype=int) if "contact" in log
               else np.full(n, -1, dtype=int))
    th_m = np.asarray(log["theta_m"], float)
    th_h = np.asarray(log["theta_h"], float)
    defl = (th_m / design.n_worm - design.n_spur * th_h if isinstance(design, TorqueLoopDesign)
            else th_m - th_h)
    return Trajectory(name, t, th_m, th_h, defl, tau_d, dtau, ddtau, grf, contact)


#: the stance threshold (fraction of body weight) of a walk replayed to a torque-loop design,
#: which states none: [JMD11]'s 5 %
WALK_STANCE_GRF_FRACTION = 0.05


def _walk_from_log(log: Log, design: ControllerDesign, name: str, duration_s: float) -> Trajectory:
    t_log = np.asarray(log["t"], dtype=float) - float(log["t"][0])
    ts = design.sample_time_s
    span = min(float(duration_s), float(t_log[-1]))
    n = int(np.floor(span / ts)) + 1
    if n < 100:
        raise InputError(f"{name}: {t_log[-1]:.3g} s of walk; expected at least {100 * ts:g} s "
                         f"(100 samples at the design's {ts:g} s) for export --verify")
    t = np.arange(n) * ts
    knee = np.interp(t, t_log, np.asarray(log["theta_h"], dtype=float))
    idx = np.clip(np.searchsorted(t_log, t, side="right") - 1, 0, t_log.size - 1)
    grf_log = np.asarray(log["grf"], dtype=float) if "grf" in log else None
    smc = isinstance(design, SlidingModeDesign)      # a torque loop states no body weight
    # else the built-in walk's force for the flag (only the step's phase detection reads it)
    bw = (design.body_weight_N if smc else 0.0) or (
        float(estimate_body_weight(grf_log)) if grf_log is not None else 650.0)
    if "contact" in log:
        stance = (np.asarray(log["contact"], dtype=float)[idx] > 0.5).astype(float)
    else:
        frac = design.stance_grf_fraction if smc else WALK_STANCE_GRF_FRACTION
        stance = (grf_log[idx] > frac * bw).astype(float)
    if not (stance.any() and not stance.all()):
        raise InputError(f"{name}: no stance/swing change in the first {span:.3g} s "
                         f"({'contact' if 'contact' in log else 'grf'}); expected a walk")
    grf = grf_log[idx] if grf_log is not None else stance * bw
    amp_Nm = 1.0 if isinstance(design, TorqueLoopDesign) else 2.0
    return closed_loop_trajectory(design, name, t, _fig8_torque(stance, amp_Nm), knee, grf,
                                  np.full(n, -1, dtype=int))


#: the bench's shipped walking log of the cRSEA (``rsea-design bench``), when present
BENCH_WALK_LOG = data_file("logs", "walking.csv")


def bench_walk_trajectory(design: ControllerDesign, duration_s: float = 10.0,
                          path: str | Path = BENCH_WALK_LOG) -> Trajectory | None:
    """The first ``duration_s`` of the bench's walking log, for a torque loop on the cRSEA
    it was recorded on (None when the log is missing or from another actuator)."""
    path = Path(path)
    if not isinstance(design, TorqueLoopDesign) or not path.is_file():
        return None
    log = read_log(path)
    if log.metadata.get("actuator", "") != design.actuator:
        return None
    tr = trajectory_from_log(log, design, "bench-walk")
    n = min(tr.n_samples, int(round(duration_s / design.sample_time_s)))
    return dataclasses.replace(tr, **{c: getattr(tr, c)[:n] for c in ("t_s", *Trajectory.COLUMNS)})


def builtin_trajectories(design: ControllerDesign, duration_s: float = 10.0) -> list[Trajectory]:
    """The sine, the real walk and, for the cRSEA torque loop, the bench's walking log."""
    out = [sine_trajectory(design, duration_s), walking_trajectory(design, duration_s)]
    bench = bench_walk_trajectory(design, duration_s)
    if bench is not None:
        out.append(bench)
    return out


# ---------------------------------------------------------------------------------------------
# compile and compare


def _input_text(traj: Trajectory) -> str:
    cols = [np.asarray(getattr(traj, c), dtype=float) for c in Trajectory.COLUMNS[:-1]]
    con = np.asarray(traj.contact, dtype=int)
    rows = [" ".join(repr(float(c[k])) for c in cols) + f" {int(con[k])}"
            for k in range(traj.n_samples)]
    return "\n".join(rows) + "\n"


def compile_step(files: dict[str, str], workdir: Path, precision: str,
                 compiler: str | None = None) -> tuple[Path, str, tuple[str, ...]]:
    """Write ``files`` and the harness into ``workdir`` and build the harness executable.

    Each ``.c`` is compiled on its own with the strict flags (the generated law units,
    :data:`~.lawgen.GENERATED_SOURCES`, with :data:`~.lawgen.GENERATED_FLAGS` added), then linked.
    """
    cc = compiler or find_compiler()
    # only the exporter's own files, under checked plain names, in a fresh folder: the compile
    # sees nothing else (no other file of the target folder, no -I)
    names = [c_name(n, "--verify: file") for n in files]
    sources = [n for n in names if n.endswith(".c")]
    steps = [n for n in sources if n not in lawgen.GENERATED_SOURCES]
    if len(steps) != 1 or "rsea_verify_main.c" in names:
        raise ExportError(f"--verify: expected the exporter's files with one .c step, found "
                          f"{', '.join(names)}")
    for name, text in files.items():
        (workdir / name).write_text(text, encoding="utf-8")
    source = steps[0]
    controller_header = c_name(source[:-2] + ".h", "--verify: source")
    main = _env(precision).get_template("rsea_verify_main.c.j2").render(
        controller_header=controller_header)
    (workdir / "rsea_verify_main.c").write_text(main, encoding="utf-8")
    flags = STRICT_FLAGS + (FLOAT_FLAGS if precision == "float" else ()) + ("-O2", "-ffp-contract=off")
    objects = []
    for src in [*sources, "rsea_verify_main.c"]:
        extra = lawgen.GENERATED_FLAGS if src in lawgen.GENERATED_SOURCES else ()
        obj = src[:-2] + ".o"
        cmd = [cc, *flags, *extra, "-c", src, "-o", obj]
        proc = subprocess.run(cmd, cwd=workdir, capture_output=True, text=True)
        if proc.returncode != 0:
            raise ExportError(f"--verify: the exported C does not compile with "
                              f"{' '.join(cmd[:1] + list(flags) + list(extra))}:\n"
                              f"{(proc.stderr or proc.stdout).strip()[:4000]}")
        objects.append(obj)
    exe = workdir / "rsea_verify"
    proc = subprocess.run([cc, *objects, "-o", str(exe)], cwd=workdir, capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise ExportError(f"--verify: the exported C does not link:\n"
                          f"{(proc.stderr or proc.stdout).strip()[:4000]}")
    return exe, cc, flags


def run_c(exe: Path, traj: Trajectory) -> np.ndarray:
    """Run the compiled harness over a trajectory; returns its torque commands."""
    proc = subprocess.run([str(exe)], input=_input_text(traj), capture_output=True, text=True)
    if proc.returncode != 0:
        raise ExportError(f"--verify: the C harness failed on '{traj.name}' (exit {proc.returncode}): "
                          f"{proc.stderr.strip()[:500]}")
    out = np.array([float(v) for v in proc.stdout.split()])
    if out.size != traj.n_samples:
        raise ExportError(f"--verify: the C harness printed {out.size} values for '{traj.name}', "
                          f"expected {traj.n_samples}")
    return out


def compare(design: ControllerDesign, traj: Trajectory, c_out: np.ndarray,
            precision: str, ref: np.ndarray | None = None) -> TrajectoryCheck:
    """The check of one trajectory: C output against Python on the same (rounded) inputs
    (``ref``: that Python command, when already computed by :func:`reference_command`)."""
    if ref is None:
        ref = reference_command(design, traj, precision)
    err = float(np.max(np.abs(c_out - ref)))
    rng = float(np.ptp(ref))
    scale = rng if rng > 0 else design.torque_limit_Nm
    rel = err / scale
    tol = TOLERANCE[precision]
    return TrajectoryCheck(name=traj.name, n_samples=traj.n_samples, max_abs_error_Nm=err,
                           range_Nm=rng, relative_error=rel, tolerance=tol,
                           passed=bool(np.isfinite(rel) and rel <= tol))


def reference_command(design: ControllerDesign, traj: Trajectory, precision: str) -> np.ndarray:
    """The Python reference's command on the trajectory, as the C code computes it."""
    return run_reference(as_exported(design, precision), traj.rounded(precision))


# ---------------------------------------------------------------------------------------------
# the loop: saturation, tracking against the design's prediction, settling


def _measured_output(design: ControllerDesign, traj: Trajectory) -> np.ndarray:
    """tau_O as the firmware measures it: N_S k (theta_M/N_W - theta_S) [TMECH12]."""
    return design.n_spur * design.spring_k_Nm_per_rad * np.asarray(traj.spring_deflection_rad)


def loop_check(design: ControllerDesign, traj: Trajectory, command: np.ndarray,
               predicted=None) -> LoopCheck:
    """Saturation and tracking of one closed-loop run (``command``: the reference's u on it).

    The prediction is the linear sampled loop of the export's nominal check
    (:func:`~.checks.nominal_closed_loop`: the design's plant mu and recorded non-idealities)
    driven by the run's tau_D (python-control ``forced_response``, knee fixed): the error the
    design expects; it is judged (:data:`TRACKING_WARN_RATIO`) on runs with the knee fixed.
    ``predicted``: that loop, when already built.
    """
    tau_d = np.asarray(traj.desired_torque_Nm, dtype=float)
    frac, _ = saturation_fractions(command, design.torque_limit_Nm, np.zeros(tau_d.size),
                                   np.ones(tau_d.size, bool))
    err = tau_d - _measured_output(design, traj)
    rms = float(np.sqrt(np.mean(err * err)))
    sys = nominal_closed_loop(design) if predicted is None else predicted
    y = control.forced_response(sys, T=np.arange(tau_d.size) * design.sample_time_s, U=tau_d).y[0]
    pred = float(np.sqrt(np.mean((tau_d - y) ** 2)))
    ratio = rms / pred if pred > 0 else math.inf
    knee_fixed = bool(np.ptp(np.asarray(traj.knee_angle_rad, dtype=float)) == 0.0)
    warn = ()
    if knee_fixed and rms > TRACKING_FLOOR_NM and ratio > TRACKING_WARN_RATIO:
        warn = (f"'{traj.name}': RMS tracking error {rms:.4g} N m is {ratio:.3g} x the "
                f"{pred:.4g} N m the design's linear sampled loop predicts (above "
                f"{TRACKING_WARN_RATIO:g} x): the loop that runs is not the one designed "
                "(saturation, friction, the knee's motion, or a plant the design did not assume)",)
    return LoopCheck(name=traj.name, n_samples=int(tau_d.size), saturated_fraction=frac,
                     rms_error_Nm=rms, predicted_rms_error_Nm=pred, error_ratio=float(ratio),
                     knee_fixed=knee_fixed, passed=bool(frac <= SATURATION_REFUSE_FRACTION), warnings=warn)


def settle_check(design: ControllerDesign) -> SettleCheck:
    """The settle run (:data:`SETTLE_STEP_NM` held :data:`SETTLE_HOLD_S`, then 0 for
    :data:`SETTLE_QUIET_S`), closed on the actuator model, knee fixed."""
    ts = design.sample_time_s
    step = min(SETTLE_STEP_NM, 0.5 * design.output_torque_range_Nm)
    t0 = 0.05
    t = np.arange(int(round((t0 + SETTLE_HOLD_S + SETTLE_QUIET_S) / ts))) * ts
    held = (t >= t0) & (t < t0 + SETTLE_HOLD_S)
    tau_d = np.where(held, step, 0.0)
    n = t.size
    tr = closed_loop_trajectory(design, "settle", t, tau_d, np.zeros(n), np.zeros(n),
                                np.full(n, -1, dtype=int))
    tau_o = _measured_output(design, tr)
    tail = tau_o[t >= t0 + SETTLE_HOLD_S + 0.5 * SETTLE_QUIET_S]
    pp = float(np.ptp(tail))
    spec = np.abs(np.fft.rfft(tail - tail.mean()))
    peak = float(np.fft.rfftfreq(tail.size, ts)[int(np.argmax(spec))]) if pp > 0 else 0.0
    counts = float(getattr(design.params, "encoder_counts_per_rev", 0.0) or 4096.0)
    quantum = design.n_spur * design.spring_k_Nm_per_rad * 2.0 * np.pi / counts
    limit = max(SETTLE_PP_FLOOR_NM, SETTLE_PP_COUNTS * quantum)
    over = float((tau_o[held].max() - step) / step)
    return SettleCheck(step_Nm=float(step), hold_s=SETTLE_HOLD_S, quiet_s=SETTLE_QUIET_S,
                       tail_peak_to_peak_Nm=pp, threshold_Nm=float(limit), tail_peak_hz=peak,
                       overshoot=over, settles=bool(pp <= limit))


def loop_checks(design: TorqueLoopDesign, runs: list[tuple[Trajectory, np.ndarray]]) -> dict:
    """The loop part of the report: a :func:`loop_check` of each closed-loop run ``(trajectory,
    command)``, the :func:`settle_check`, and the verdict (fields of :class:`VerifyReport`).

    Refused: a run with the command at the torque limit more than
    :data:`SATURATION_REFUSE_FRACTION` of the time, or a loop that does not settle. Warned: a
    tracking error above :data:`TRACKING_WARN_RATIO` x the predicted one.
    """
    sys = nominal_closed_loop(design)
    loop = tuple(loop_check(design, tr, u, sys) for tr, u in runs)
    st = settle_check(design)
    refusals = tuple(f"the command sits at the torque limit +-{design.torque_limit_Nm:g} N m "
                     f"{100 * c.saturated_fraction:.1f} % of '{c.name}' (above "
                     f"{100 * SATURATION_REFUSE_FRACTION:g} %): the design's loop assumes an "
                     "unsaturated motor; lower the bandwidth (Q, PID) or the desired torque"
                     for c in loop if not c.passed)
    if not st.settles:
        refusals += (f"the loop does not settle: after a {st.step_Nm:g} N m step and "
                     f"{st.quiet_s:g} s at tau_D = 0 the output still moves "
                     f"{st.tail_peak_to_peak_Nm:.3g} N m peak-to-peak (above {st.threshold_Nm:.3g}) "
                     f"at {st.tail_peak_hz:.1f} Hz: a limit cycle",)
    return dict(loop=loop, settle=st, loop_passed=not refusals, loop_refusals=refusals,
                loop_warnings=tuple(w for c in loop for w in c.warnings))


def verify_files(design: ControllerDesign, files: dict[str, str], precision: str,
                 trajectories: list[Trajectory] | None = None,
                 compiler: str | None = None,
                 loop_runs: list[Trajectory] | None = None) -> VerifyReport:
    """Compile ``files`` (as :func:`~rsea_design.export.render.render_files` gives them),
    run them over ``trajectories`` (default :func:`builtin_trajectories`) and compare; for the
    torque loop, check the closed loop (:func:`loop_checks`) on ``loop_runs``: closed-loop runs
    on the actuator model (default the built-in sine and walk; a replayed log's measurements
    are another controller's loop, so a log given with ``--log`` does not replace them)."""
    trajs = builtin_trajectories(design) if trajectories is None else list(trajectories)
    if not trajs:
        raise ExportError("--verify: no trajectory to run")
    refs = [reference_command(design, tr, precision) for tr in trajs]
    with tempfile.TemporaryDirectory(prefix="rsea_verify_") as tmp:
        exe, cc, flags = compile_step(files, Path(tmp), precision, compiler)
        checks = tuple(compare(design, tr, run_c(exe, tr), precision, ref)
                       for tr, ref in zip(trajs, refs))
    loop = {}
    if isinstance(design, TorqueLoopDesign):
        if loop_runs is not None:          # a run also compared above keeps its command
            done = {id(tr): ref for tr, ref in zip(trajs, refs)}
            runs = [(tr, done[id(tr)] if id(tr) in done else
                     reference_command(design, tr, precision)) for tr in loop_runs]
        elif trajectories is None:             # the built-in sine and walk, run above
            runs = list(zip(trajs[:2], refs[:2]))
        else:
            runs = [(tr, reference_command(design, tr, precision))
                    for tr in (sine_trajectory(design), walking_trajectory(design))]
        loop = loop_checks(design, runs)
    ok = all(c.passed for c in checks) and loop.get("loop_passed", True)
    return VerifyReport(precision=precision, compiler=cc, flags=flags, trajectories=checks,
                        passed=bool(ok), **loop)


def verify_design(design: ControllerDesign, precision: str = "float",
                  trajectories: list[Trajectory] | None = None,
                  loop_runs: list[Trajectory] | None = None) -> VerifyReport:
    """Render the design's files and verify them (see :func:`verify_files`)."""
    return verify_files(design, render_files(design, precision), precision, trajectories,
                        loop_runs=loop_runs)
