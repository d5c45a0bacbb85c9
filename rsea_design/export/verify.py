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
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from ..bench.experiments import TREADMILL_SLOW_DOWN
from ..controller.design import ControllerDesign
from ..controller.step import Trajectory, controller_init, controller_step, run_reference
from ..errors import ExportError, InputError
from ..io import Log, read_log
from ..models import crsea, rsea
from ..params import CrseaParams
from ..resources import data_file
from ..results import Result
from ..smc.gait import Walk, _edges, estimate_body_weight, profile_torque
from . import lawgen
from .ctext import c_name
from .render import _env, as_exported, render_files

#: relative tolerance of the C step against Python, by precision (of the command's range)
TOLERANCE = {"double": 1e-5, "float": 1e-3}
#: the shipped real walk used by the built-in walking trajectory
WALK_FILE = data_file("gait", "healthy_young.csv")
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
class VerifyReport(Result):
    """What ``--verify`` measured."""

    kind = "export_verify_report"
    precision: str
    compiler: str
    flags: tuple[str, ...]
    trajectories: tuple[TrajectoryCheck, ...]
    passed: bool

    def table(self) -> str:
        """A plain-text table of the checks."""
        w = max([12, *(len(t.name) for t in self.trajectories)])
        lines = [f"C step ({self.precision}, {self.compiler}) against the Python reference:",
                 f"{'trajectory':<{w}} {'samples':>8} {'max |err| [N m]':>16} {'range [N m]':>12} "
                 f"{'err/range':>10} {'tol':>8}  result"]
        for t in self.trajectories:
            lines.append(f"{t.name:<{w}} {t.n_samples:>8d} {t.max_abs_error_Nm:>16.3e} "
                         f"{t.range_Nm:>12.4g} {t.relative_error:>10.2e} {t.tolerance:>8.0e}  "
                         f"{'ok' if t.passed else 'FAIL'}")
        return "\n".join(lines)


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
    if design.controller == "torque_loop":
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
    if design.controller == "torque_loop":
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
        defl[k] = (th_m[k] / design.n_worm - th_ext_meas[k] if design.controller == "torque_loop"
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
    if design.controller == "torque_loop":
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
        slow_down = TREADMILL_SLOW_DOWN if design.controller == "torque_loop" else 1.0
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
        amp_Nm = 1.0 if design.controller == "torque_loop" else 2.0
    tau_d = _fig8_torque(stance, amp_Nm)
    n = t.size
    bw = design.body_weight_N if design.body_weight_N > 0 else 650.0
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
    defl = (th_m / design.n_worm - design.n_spur * th_h if design.controller == "torque_loop"
            else th_m - th_h)
    return Trajectory(name, t, th_m, th_h, defl, tau_d, dtau, ddtau, grf, contact)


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
    if design.body_weight_N > 0:
        bw = float(design.body_weight_N)
    elif grf_log is not None:
        bw = float(estimate_body_weight(grf_log))
    else:
        bw = 650.0          # the built-in walk's force for the flag: only the step's phase detection reads it
    if "contact" in log:
        stance = (np.asarray(log["contact"], dtype=float)[idx] > 0.5).astype(float)
    else:
        stance = (grf_log[idx] > design.stance_grf_fraction * bw).astype(float)
    if not (stance.any() and not stance.all()):
        raise InputError(f"{name}: no stance/swing change in the first {span:.3g} s "
                         f"({'contact' if 'contact' in log else 'grf'}); expected a walk")
    grf = grf_log[idx] if grf_log is not None else stance * bw
    amp_Nm = 1.0 if design.controller == "torque_loop" else 2.0
    return closed_loop_trajectory(design, name, t, _fig8_torque(stance, amp_Nm), knee, grf,
                                  np.full(n, -1, dtype=int))


#: the bench's shipped walking log of the cRSEA (``rsea-design bench``), when present
BENCH_WALK_LOG = data_file("logs", "walking.csv")


def bench_walk_trajectory(design: ControllerDesign, duration_s: float = 10.0,
                          path: str | Path = BENCH_WALK_LOG) -> Trajectory | None:
    """The first ``duration_s`` of the bench's walking log, for a torque loop on the cRSEA
    it was recorded on (None when the log is missing or from another actuator)."""
    path = Path(path)
    if design.controller != "torque_loop" or not path.is_file():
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
            precision: str) -> TrajectoryCheck:
    """The check of one trajectory: C output against Python on the same (rounded) inputs."""
    ref = run_reference(as_exported(design, precision), traj.rounded(precision))
    err = float(np.max(np.abs(c_out - ref)))
    rng = float(np.ptp(ref))
    scale = rng if rng > 0 else design.torque_limit_Nm
    rel = err / scale
    tol = TOLERANCE[precision]
    return TrajectoryCheck(name=traj.name, n_samples=traj.n_samples, max_abs_error_Nm=err,
                           range_Nm=rng, relative_error=rel, tolerance=tol,
                           passed=bool(np.isfinite(rel) and rel <= tol))


def verify_files(design: ControllerDesign, files: dict[str, str], precision: str,
                 trajectories: list[Trajectory] | None = None,
                 compiler: str | None = None) -> VerifyReport:
    """Compile ``files`` (as :func:`~rsea_design.export.render.render_files` gives them),
    run them over ``trajectories`` (default :func:`builtin_trajectories`) and compare."""
    trajs = builtin_trajectories(design) if trajectories is None else list(trajectories)
    if not trajs:
        raise ExportError("--verify: no trajectory to run")
    with tempfile.TemporaryDirectory(prefix="rsea_verify_") as tmp:
        exe, cc, flags = compile_step(files, Path(tmp), precision, compiler)
        checks = tuple(compare(design, tr, run_c(exe, tr), precision) for tr in trajs)
    return VerifyReport(precision=precision, compiler=cc, flags=flags, trajectories=checks,
                        passed=all(c.passed for c in checks))


def verify_design(design: ControllerDesign, precision: str = "float",
                  trajectories: list[Trajectory] | None = None) -> VerifyReport:
    """Render the design's files and verify them (see :func:`verify_files`)."""
    return verify_files(design, render_files(design, precision), precision, trajectories)
