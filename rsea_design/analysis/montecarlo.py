"""Monte Carlo of a torque controller on the nonlinear, sampled bench.

Each sample draws, from its own seed, the worm friction mu, the I_E estimate error
(``ie_scale``), the current-loop lag (the rig's sub-sample delay; on the bench rig a
lag of 0.1 ms or more destabilizes the paper's PID, see ``data/logs/README.md``; the
transport delay is the parameter set's drive's, rounded up to whole samples in the simulator
and exact in the linear check)
and the motor friction (Coulomb a2, viscous a3, scaled), then runs
:func:`rsea_design.bench.simulate_torque_loop` for

- a sine desired torque ``tau_d = sin(2 pi t)`` N m, knee frame fixed ([TMECH12]), and
- the walking desired torque and knee motion of the shipped ``data/logs/walking.csv``,

and records the RMS torque error of each. A sample is *stable* when the simulation
does not diverge (no :class:`~rsea_design.errors.SimulationError`, finite output, the
error over the last half of each run below ``divergence_Nm``) **and** the linear discrete
closed loop of the same sample (:func:`rsea_design.analysis.discrete.discrete_loop`) has
all poles inside the unit circle: the torque limit bounds a slowly growing oscillation,
so the nonlinear run alone would count a saturated limit cycle as stable. Jobs are plain dicts run by a top-level function, so
:func:`rsea_design.study.executor.run_jobs` can spread them over local processes or a
dask cluster with the same results.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time

import numpy as np

from .. import progress
from ..bench import default_rig, simulate_torque_loop
from ..errors import ConfigError, SimulationError, did_you_mean
from ..executor import run_jobs
from ..io import read_log
from ..params import DEFAULT_CRSEA, CrseaParams, load_params
from ..resources import data_file
from ..results import Result, timing_field
from .discrete import bench_rig, discrete_loop

WALKING_LOG = data_file("logs", "walking.csv")

#: default sampling ranges (uniform): name -> (low, high)
#: (the bench rig's true mu is 0, the ideal worm, and its current lag 50 us; with the paper's
#: PID on it the linear sampled loop at mu = 0 loses stability when I_E is overestimated by
#: more than about 10 % at a 50 us lag, and for any overestimate at 80 us: the inertia
#: cancellation then exceeds the plant's inertia; a little worm friction (mu >= 0.05) restores
#: it: :func:`rsea_design.analysis.discrete.discrete_check`)
DEFAULT_RANGES: dict[str, tuple[float, float]] = {
    "mu": (0.0, 0.1),
    "ie_scale": (0.8, 1.2),
    "current_lag_s": (3e-5, 7e-5),
    "friction_scale": (0.5, 2.0),
}


@dataclasses.dataclass(frozen=True)
class RobustnessReport(Result):
    """Monte Carlo of a controller on the bench: stability fraction, RMS errors, worst case."""

    kind = "robustness_report"
    #: Monte Carlo samples of the bench (mu, I_E error, current lag, friction drawn from ranges)
    n_samples: int
    #: samples whose nonlinear simulation and linearized sampled loop both stayed stable
    n_stable: int
    #: fraction of Monte Carlo samples whose closed loop stayed stable
    fraction_stable: float
    #: samples whose linearized sampled loop is stable (largest |z| < 1)
    n_linear_stable: int
    sine_rms_error_Nm: tuple[float, ...]
    walking_rms_error_Nm: tuple[float, ...]
    #: RMS of the desired sine torque [N m]
    sine_rms_desired_Nm: float
    #: RMS of the desired walking torque [N m]
    walking_rms_desired_Nm: float
    #: median over the samples of the RMS sine tracking error [N m]
    sine_rms_error_median_Nm: float
    #: median over the samples of the RMS walking tracking error [N m]
    walking_rms_error_median_Nm: float
    #: largest RMS sine tracking error of a stable sample [N m]
    worst_sine_rms_error_Nm: float
    #: largest RMS walking tracking error of a stable sample [N m]
    worst_walking_rms_error_Nm: float
    worst_sample: dict[str, float]
    samples: tuple[dict[str, float], ...]
    ranges: dict[str, tuple[float, float]]
    #: where the samples ran (local processes or a dask cluster)
    executor: str
    wall_time_s: float = timing_field()
    samples_per_s: float = timing_field()


def _sine(ts: float, duration_s: float) -> np.ndarray:
    t = np.arange(int(round(duration_s / ts))) * ts
    return np.sin(2 * math.pi * t)


@functools.lru_cache(maxsize=8)
def _walking(n: int, ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The first n samples at ts of the shipped walk's tau_d and theta_h (linear
    interpolation in time when the log was recorded at another rate).

    Read once per process and length (the shipped log is package data): a worker's samples
    share it, read-only."""
    log = read_log(WALKING_LOG)
    t_log = np.asarray(log["t"], float)
    t = np.arange(n) * ts
    if t[-1] > t_log[-1] + 1e-9:
        raise ConfigError(f"Monte Carlo walking_s: {n * ts:g} s, expected at most the "
                          f"{t_log[-1]:g} s of {WALKING_LOG}")
    out = (np.interp(t, t_log, np.asarray(log["tau_d"], float)),
           np.interp(t, t_log, np.asarray(log["theta_h"], float)))
    for a in out:
        a.flags.writeable = False
    return out


def _firmware_job(firmware, sample_time_s: float | None) -> dict:
    """The firmware's numbers a job carries (None: the bench firmware of ``default_rig``)."""
    if firmware is None:
        return {"sample_time_s": None if sample_time_s is None else float(sample_time_s)}
    if sample_time_s is not None and float(sample_time_s) != float(firmware.ts_s):
        raise ConfigError(f"Monte Carlo: sample_time_s {sample_time_s:g} s differs from the "
                          f"firmware's {firmware.ts_s:g} s; give one of them")
    return {"sample_time_s": float(firmware.ts_s),
            "derivative_filter_cutoff_rad_s": float(firmware.pid.d_filter_cutoff_rad_s),
            "accel_filter_cutoff_rad_s": float(firmware.accel_filter_cutoff_rad_s),
            "accel_filter_damping": float(firmware.accel_filter_damping),
            "inertia_compensation": float(firmware.inertia_compensation)}


def lag_range(drive) -> tuple[float, float]:
    """The default current-lag range around a drive's lag: 0.4 to 2.4 times it (2e-5 to
    1.2e-4 s on kong2012_crsea's 50 us, the range the study's default was).

    >>> lag_range(load_params("kong2012_crsea").drive)
    (2e-05, 0.00012)
    """
    return (float(f"{0.4 * drive.current_lag_s:.12g}"), float(f"{2.4 * drive.current_lag_s:.12g}"))


def sample_jobs(pid, q_z, n_samples: int = 200, seed: int = 0,
                ranges: dict[str, tuple[float, float]] | None = None, sine_s: float = 2.0,
                walking_s: float = 4.0, params: CrseaParams | str = DEFAULT_CRSEA,
                sample_time_s: float | None = None, firmware=None) -> list[dict]:
    """The Monte Carlo jobs: one picklable dict per sample, parameters drawn from ``seed``.

    ``params``: the cRSEA parameter set (a :class:`~rsea_design.params.CrseaParams`, or a
    shipped name or a YAML path, loaded here once); each job carries its content, so a worker
    never reads the file again.

    ``firmware`` (a :class:`~rsea_design.synthesis.qfilter.DiscreteController`): the design's
    sample time, filters and inertia-cancellation gain, run on the bench instead of the bench
    firmware's (:func:`rsea_design.analysis.discrete.firmware_rig`).
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, int) or n_samples < 1:
        raise ConfigError(f"n_samples: found {n_samples!r}, expected an integer >= 1")
    rg = dict(DEFAULT_RANGES)
    if ranges:
        unknown = set(ranges) - set(DEFAULT_RANGES)
        if unknown:
            k = sorted(unknown)[0]
            raise ConfigError(f"Monte Carlo range '{k}' unknown{did_you_mean(k, DEFAULT_RANGES)}; "
                              f"known: {', '.join(DEFAULT_RANGES)}")
        rg.update(ranges)
    for k, (lo, hi) in rg.items():
        if not (np.isfinite(lo) and np.isfinite(hi) and lo <= hi):
            raise ConfigError(f"Monte Carlo range {k}: found ({lo}, {hi}), expected low <= high")
    kp, ki, kd = (pid.KP, pid.KI, pid.KD) if hasattr(pid, "KP") else (float(g) for g in pid)
    qj = None if q_z is None else ([float(c) for c in q_z[0]], [float(c) for c in q_z[1]])
    fw = _firmware_job(firmware, sample_time_s)
    pset = load_params(params) if isinstance(params, (str, os.PathLike)) else params
    if not isinstance(pset, CrseaParams):
        raise ConfigError(f"Monte Carlo: the parameter set {getattr(pset, 'name', pset)!r} is "
                          f"not a compact RSEA's (model: crsea); the torque loop of [TMECH12] "
                          "runs on a cRSEA")
    p_data = pset.to_dict()
    rng = np.random.default_rng(seed)
    jobs = []
    for i in range(n_samples):
        draw = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in rg.items()}
        jobs.append({"index": i, "seed": int(seed) * 100003 + i, "pid": [kp, ki, kd], "q_z": qj,
                     "params": p_data, "sine_s": float(sine_s), "walking_s": float(walking_s),
                     **fw, **draw})
    return jobs


def run_sample(job: dict, divergence_Nm: float = 5.0) -> dict:
    """Run one Monte Carlo sample (a top-level function: picklable for the executors)."""
    p = CrseaParams.from_dict(job["params"])
    base = default_rig("crsea")
    ts = job.get("sample_time_s")
    # the design's firmware (filters, c_I) on the bench running the set's drive (its delay), else
    # the bench firmware's
    fw_rig = bench_rig(base.sample_time_s if ts is None else float(ts),
                       job.get("derivative_filter_cutoff_rad_s"),
                       job.get("accel_filter_cutoff_rad_s"), job.get("accel_filter_damping"),
                       drive=p.drive)
    rig = dataclasses.replace(fw_rig, current_lag_s=job["current_lag_s"],
                              motor_friction_a2_Nm=base.motor_friction_a2_Nm * job["friction_scale"],
                              motor_friction_a3_Nm_s_per_rad=base.motor_friction_a3_Nm_s_per_rad
                              * job["friction_scale"])
    # the controller's I_E: the firmware's c_I times the drawn estimate error
    ie = job["ie_scale"] * float(job.get("inertia_compensation", 1.0))
    q = None if job["q_z"] is None else tuple(job["q_z"])
    out = {k: job[k] for k in ("index", "seed", "mu", "ie_scale", "current_lag_s", "friction_scale")}
    sys = discrete_loop(p, rig, job["pid"], q, mu=job["mu"], ie_scale=ie)
    out["linear_max_pole_abs"] = float(np.max(np.abs(np.linalg.eigvals(sys.A))))
    stable = True
    T = rig.sample_time_s
    runs = {"sine": (_sine(T, job["sine_s"]), None)}
    n_w = int(round(job["walking_s"] / T))
    tau_w, th_w = _walking(n_w, T)
    runs["walking"] = (tau_w, p.n_spur * th_w)
    # the simulator delays by whole samples: a fractional delay of the drive is rounded up
    sim_rig = dataclasses.replace(rig, delay_samples=math.ceil(float(rig.delay_samples)))
    for name, (tau_d, th_s) in runs.items():
        try:
            log = simulate_torque_loop(p, sim_rig, tau_d, theta_s=th_s, pid=tuple(job["pid"]), q=q,
                                       mu=job["mu"], ie_scale=ie, seed=job["seed"])
            e = np.asarray(log["tau_o"]) - tau_d
            ok = bool(np.all(np.isfinite(e)) and np.max(np.abs(e[len(e) // 2:])) < divergence_Nm)
            out[f"{name}_rms_error_Nm"] = float(np.sqrt(np.mean(e**2))) if ok else math.inf
        except SimulationError:
            ok = False
            out[f"{name}_rms_error_Nm"] = math.inf
        stable = stable and ok
    out["nonlinear_ok"] = 1.0 if stable else 0.0
    out["stable"] = 1.0 if (stable and out["linear_max_pole_abs"] < 1.0) else 0.0
    return out


def monte_carlo(pid, q_z, n_samples: int = 200, seed: int = 0,
                ranges: dict[str, tuple[float, float]] | None = None, executor: str = "local",
                max_workers: int = 1, address: str | None = None, sine_s: float = 2.0,
                walking_s: float = 4.0, params: CrseaParams | str = DEFAULT_CRSEA,
                sample_time_s: float | None = None, firmware=None) -> RobustnessReport:
    """Monte Carlo of PID + discrete Q on the bench (see the module docstring).

    Parameters
    ----------
    pid : PidGains or (KP, KI, KD)
    q_z : (num_z, den_z) or None
        Discrete Q at the rig's sample time (``TorqueController.discrete``), or None.
    n_samples, seed : int
        Number of samples and the seed all draws and noise come from.
    ranges : dict, optional
        Overrides of :data:`DEFAULT_RANGES` (``mu``, ``ie_scale``, ``current_lag_s``,
        ``friction_scale``).
    executor, max_workers, address
        Passed to :func:`rsea_design.study.executor.run_jobs` (``"local"`` or ``"dask"``).
    params : CrseaParams or str
        The cRSEA parameter set of the bench's actuator (the object, or a shipped name or a
        YAML path, loaded once); the workers get its content, not its file.
    sample_time_s : float, optional
        The controller's sample time (the one Q was discretized at); default the bench
        rig's (``default_rig("crsea")``).
    firmware : DiscreteController, optional
        The design's firmware (``TorqueController.discrete``): its sample time, derivative
        and acceleration filters and inertia-cancellation gain c_I run on the bench (the
        drawn ``ie_scale`` multiplies c_I); default the bench firmware's.
    """
    jobs = sample_jobs(pid, q_z, n_samples, seed, ranges, sine_s, walking_s, params,
                       sample_time_s, firmware)
    t0 = time.perf_counter()
    with progress.task("Monte Carlo", total=len(jobs), unit="sample") as bar:
        res = run_jobs(run_sample, jobs, executor=executor, max_workers=max_workers, address=address,
                       progress=bar.jobs_callback())
    wall = time.perf_counter() - t0
    sine = np.array([r["sine_rms_error_Nm"] for r in res])
    walk = np.array([r["walking_rms_error_Nm"] for r in res])
    stable = np.array([r["stable"] > 0.5 for r in res])
    score = np.where(np.isfinite(sine), sine, np.inf) + np.where(np.isfinite(walk), walk, np.inf)
    worst = res[int(np.argmax(score))]
    ts = jobs[0]["sample_time_s"]
    if ts is None:
        ts = default_rig("crsea").sample_time_s
    tw, _ = _walking(int(round(walking_s / ts)), ts)
    rg = dict(DEFAULT_RANGES)
    rg.update(ranges or {})
    fin = lambda a: float(np.median(a[np.isfinite(a)])) if np.any(np.isfinite(a)) else math.inf  # noqa: E731
    return RobustnessReport(
        n_samples=len(res), n_stable=int(stable.sum()), fraction_stable=float(stable.mean()),
        n_linear_stable=int(sum(r["linear_max_pole_abs"] < 1 for r in res)),
        sine_rms_error_Nm=tuple(float(v) for v in sine), walking_rms_error_Nm=tuple(float(v) for v in walk),
        sine_rms_desired_Nm=float(1 / math.sqrt(2)), walking_rms_desired_Nm=float(np.sqrt(np.mean(tw**2))),
        sine_rms_error_median_Nm=fin(sine), walking_rms_error_median_Nm=fin(walk),
        worst_sine_rms_error_Nm=float(np.max(sine)), worst_walking_rms_error_Nm=float(np.max(walk)),
        worst_sample={k: float(v) for k, v in worst.items()},
        samples=tuple({k: float(v) for k, v in r.items()} for r in res),
        ranges={k: (float(a), float(b)) for k, (a, b) in rg.items()}, executor=executor,
        wall_time_s=wall, samples_per_s=len(res) / wall if wall > 0 else math.inf)
