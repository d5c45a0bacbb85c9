"""The stages a study runs, in order, each an adapter onto its package's API.

A :class:`Stage` names its config section (hashed for the cache), the upstream
stages whose results it reads, the input files it reads, and ``run(ctx)``: a
thin adapter that calls the stage's own API and returns its ``Result``. The
adapters compute nothing themselves.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any, Callable

import numpy as np
import yaml

from ..analysis import DEFAULT_RANGES, monte_carlo, sampled_loop_check, worm_plant
from ..analysis.montecarlo import lag_range
from ..analysis.discrete import bench_rig
from ..analysis.drive_fit import fit_drive
from ..analysis.margins import MarginTargets
from ..analysis.plant import with_drive_estimate
from ..analysis.smc_trial import evaluate_smc
from ..analysis.walking import study_walking_test
from ..bench import default_rig
from ..controller.design import SlidingModeDesign
from ..document import make_record, rebuild
from ..drive import FIELDS as DRIVE_FIELDS
from ..drive import FROM_VALUES as DRIVE_FROM_VALUES
from ..diagnostics import collect, warn
from ..errors import ConfigError, DesignWarning, DriveWarning, ExportError, RseaError, SynthesisError
from ..executor import run_jobs
from ..export import design_from_results, export_design, provenance_of
from ..identify.frf import frf_controller, frf_from_file_or_log
from ..identify.friction import identify_friction
from ..identify.friction_map import fit_friction_map_files
from ..identify.inertia import identify_inertia
from ..identify.spring import identify_spring
from ..io import Frf, atomic_write, read_log
from ..limits import MAX_RESULTS_BYTES, load_json_file, read_yaml
from ..params import PARAMS_DIR, ParamSource, available_params, load_params
from ..results import Result
from ..smc import SmcConfig, design_smc
from ..synthesis.closed_loop import PidGains
from ..synthesis.pid import optimize_pid, pid_from_poles
from ..synthesis.qfilter import design_torque_controller
from ..synthesis.reloop import (REFIT_ABOVE_DB, design_controller, raised_weight, reloop_frfs,
                                stated_controller, weight_shortfall)
from ..uncertainty import fit_weight, load_weight
from .schema import (DiscretizationSection, MarginsSection, PidSection, StudyConfig, section_data,
                     smc_gait_path, validate_study)
from .sweep import (POINT_STAGES, SweepPoint, SweepResult, apply_point, expand, point_metrics,
                    point_records, point_stages)

# ---------------------------------------------------------------------------------------------
# the registry


@dataclasses.dataclass(frozen=True)
class StageContext:
    """What an adapter gets: the whole validated config, the study file, upstream results."""

    cfg: StudyConfig
    study_path: Path
    upstream: dict[str, Result]
    progress: Any = None
    overrides: dict[str, Any] = dataclasses.field(default_factory=dict)

    def need(self, name: str) -> Result:
        """The upstream result ``name`` (ConfigError when the study did not produce it)."""
        if name not in self.upstream:
            raise ConfigError(f"{self.study_path}: this stage needs the result of '{name}', "
                              f"which the study leaves out")
        return self.upstream[name]

    def jobs_progress(self, label: str):
        """A ``progress(done, total)`` callback for run_jobs (None when quiet)."""
        return self.progress.jobs(label) if self.progress is not None else None

    def executor(self) -> dict[str, Any]:
        """``run_jobs`` keyword arguments for jobs inside a stage (Monte Carlo samples).

        Inside a sweep point (already one job of the sweep's executor) they run in-process.
        """
        if self.overrides.get("inner_executor"):
            return {"executor": "local", "max_workers": 1}
        ex = self.cfg.executor
        return {"executor": ex.kind, "address": ex.address, "max_workers": ex.max_workers,
                "processes": ex.processes}


@dataclasses.dataclass(frozen=True)
class Stage:
    """One stage of a study (see the module docstring)."""

    name: str
    present: Callable[[StudyConfig], bool]
    section: Callable[[StudyConfig], Any]
    needs: tuple[str, ...] | Callable[[StudyConfig], tuple[str, ...]]
    inputs: Callable[[StudyConfig], list[str]]
    run: Callable[[StageContext], Result]

    def upstream(self, cfg: StudyConfig) -> tuple[str, ...]:
        """The upstream stages whose results this stage reads (for this config)."""
        return tuple(self.needs(cfg)) if callable(self.needs) else tuple(self.needs)


# ---------------------------------------------------------------------------------------------
# FRFs as a Result (identify.frf produces several io.Frf objects)


@dataclasses.dataclass(frozen=True)
class FrfData(Result):
    """One measured FRF in JSON-able form (see :class:`rsea_design.io.Frf`)."""

    kind = "frf"
    w_rad_s: tuple[float, ...]
    response: tuple[complex, ...]
    coherence: tuple[float, ...] | None
    metadata: dict[str, str]
    source: str

    @classmethod
    def from_frf(cls, frf) -> "FrfData":
        coh = None if frf.coherence is None else tuple(float(c) for c in frf.coherence)
        return cls(tuple(float(w) for w in frf.w_rad_s), tuple(complex(r) for r in frf.response),
                   coh, {str(k): str(v) for k, v in dict(frf.metadata).items()}, str(frf.source))

    def to_frf(self):
        """The :class:`rsea_design.io.Frf`."""
        coh = None if self.coherence is None else np.asarray(self.coherence)
        return Frf(np.asarray(self.w_rad_s), np.asarray(self.response, dtype=complex), coh,
                   dict(self.metadata), self.source)


@dataclasses.dataclass(frozen=True)
class FrfSet(Result):
    """The closed-loop FRFs of a study (one per log / excitation amplitude)."""

    kind = "frf_set"
    frfs: tuple[FrfData, ...]

    def to_frfs(self) -> list:
        return [f.to_frf() for f in self.frfs]


# ---------------------------------------------------------------------------------------------
# adapters


def _sec(name: str):
    return lambda cfg: section_data(cfg, name)


def _sub(name: str, sub: str):
    def f(cfg):
        s = getattr(cfg, name)
        v = getattr(s, sub) if s is not None else None
        return None if v is None else v.model_dump(mode="json")
    return f


def params_path(cfg: StudyConfig) -> str:
    """The file of the study's parameter set (a shipped set's file in ``data/params``)."""
    p = cfg.actuator.params
    return str((PARAMS_DIR / f"{p}.yaml").resolve()) if p in available_params() else p


def _params_file(cfg: StudyConfig) -> list[str]:
    return [params_path(cfg)]


def study_params(cfg: StudyConfig):
    """The study's parameter set on the study's drive: ``actuator.drive`` keys over the set's
    ``drive:`` section (provenance ``stated: study key actuator.drive.<key>``)."""
    params = load_params(cfg.actuator.params)
    over = cfg.actuator.drive.model_dump(exclude_none=True) if cfg.actuator.drive is not None else {}
    for key, value in over.items():
        params = params.with_drive(f"study key actuator.drive.{key}", **{key: value})
    return params


def drive_note(params) -> str | None:
    """The diagnostic of a drive with assumed values (None when every value is stated)."""
    d = params.drive
    assumed = d.assumed_fields()
    if not assumed:
        return None
    items = ", ".join(f"{k} = {getattr(d, k):g}" for k in assumed)
    return (f"drive of '{params.name}': assumed, not stated: {items} (the reasons: the parameter "
            "set's provenance); the loop is designed and checked on them: state each in the "
            "parameter set's drive: section (measured: / datasheet:) or for one run in "
            "actuator.drive")


def run_actuator(ctx: StageContext) -> Result:
    """The parameter set (``rsea_design.params.load_params``) on the study's drive; the drive's
    assumed values are reported (a :class:`~rsea_design.errors.DriveWarning`)."""
    params = study_params(ctx.cfg)
    note = drive_note(params)
    if note:
        warn(note, DriveWarning)
    return params


def run_identify_frf(ctx: StageContext) -> Result:
    """Closed-loop FRFs, one per log (``identify.frf.frf_from_file_or_log``)."""
    return FrfSet(tuple(FrfData.from_frf(frf_from_file_or_log(p)) for p in ctx.cfg.identify.frf.logs))


def run_identify_friction(ctx: StageContext) -> Result:
    """Friction a1, a2, a3 and inertia (``identify.friction.identify_friction``)."""
    sec = ctx.cfg.identify.friction
    if Path(sec.log).is_dir():   # a folder of steady-state runs: a friction map
        return fit_friction_map_files(sec.log)
    return identify_friction(read_log(sec.log), method=sec.method)


def run_identify_inertia(ctx: StageContext) -> Result:
    """Extended inertia I_E from an open-loop log or FRF (``identify.inertia.identify_inertia``)."""
    sec = ctx.cfg.identify.inertia
    return identify_inertia(
        sec.log, input_gain=sec.input_gain, band=tuple(sec.band_rad_s) if sec.band_rad_s else None,
        coherence_min=sec.coherence_min, viscous=sec.viscous)


def run_identify_spring(ctx: StageContext) -> Result:
    """Spring constant from a spring-test log (``identify.spring.identify_spring``)."""
    return identify_spring(read_log(ctx.cfg.identify.spring.log),
                           params=ctx.upstream.get("actuator"))


def run_plant(ctx: StageContext) -> Result:
    """The verification plant's worm friction (``analysis.worm_plant``).

    From the identify.inertia result when the study has one (identify -> model ->
    verify), else the parameter set's ``worm_friction_mu``; the range is the study's
    ``analysis.monte_carlo.worm_friction_mu`` when set, else from the plant's mu up.
    """
    mc = ctx.cfg.analysis.monte_carlo if ctx.cfg.analysis is not None else None
    rng = tuple(mc.worm_friction_mu) if mc is not None and mc.worm_friction_mu is not None else None
    inertia = ctx.cfg.identify.inertia if ctx.cfg.identify is not None else None
    plant = worm_plant(
        ctx.need("actuator"), ctx.upstream.get("identify.inertia"), rng,
        params_file=params_path(ctx.cfg), inertia_log=inertia.log if inertia is not None else None)
    if "identify.frf" not in ctx.upstream:
        return plant
    fit, notes = _drive_estimate(ctx, ctx.upstream["identify.frf"].to_frfs(), plant.worm_friction_mu)
    plant = with_drive_estimate(plant, fit, ctx.need("actuator").drive, notes)
    for w in plant.drive_warnings:
        warn(w, DesignWarning)
    return plant


def _drive_estimate(ctx: StageContext, frfs, mu: float):
    """(DriveFit or None, notes): the delay and lag fitted to the closed-loop FRFs measured with
    one known controller (``analysis.drive_fit``; the study's ``identify.frf.measured_with``,
    else the first FRF's record, and the FRFs that record the same)."""
    p = ctx.need("actuator")
    mw = ctx.cfg.identify.frf.measured_with
    if mw is not None:
        ts = float(mw.sample_time_s or p.sample_time_s)
        wd, wa = firmware_filters(DiscretizationSection(), ts, p.drive)
        base = design_controller(PidGains(KP=mw.kp, KI=mw.ki_per_s, KD=mw.kd_s), ts, wd, wa, 1.0,
                                 p.extended_inertia_kg_m2)
        c, _ = stated_controller(mw.model_dump(), base)
        use = frfs
    else:
        c = frf_controller(frfs[0])
        if c is None:
            return None, ("drive not estimated: the closed-loop FRFs do not record the controller "
                          "they were measured with and the study states none "
                          "(identify.frf.measured_with)",)
        use = [f for f in frfs if (x := frf_controller(f)) is not None and not x.differences(c)]
    return fit_drive(use, c, p, mu=mu, torque_limit_Nm=p.drive.torque_limit_Nm), ()


def _mu_range(ctx: StageContext) -> tuple[float, float]:
    """The worm-friction range: the study's, else the plant stage's, else the Monte Carlo default."""
    mc = ctx.cfg.analysis.monte_carlo if ctx.cfg.analysis is not None else None
    if mc is not None and mc.worm_friction_mu is not None:
        return tuple(mc.worm_friction_mu)
    plant = ctx.upstream.get("plant")
    if plant is not None:
        return tuple(plant.mu_range)
    return tuple(DEFAULT_RANGES["mu"])


#: worm-friction points of the sampled-loop check over the plant's range (the study's and the
#: ``synthesize`` command's one grid)
SAMPLED_LOOP_MU_POINTS = 11


def run_discrete_check(ctx: StageContext) -> Result:
    """The discrete closed loop of the synthesized design on the actuator's drive
    (``analysis.sampled_loop_check``), with its margins against ``synthesis.margins``.

    Nominal plant: the plant stage's worm friction (the identified one when the
    study identifies the inertia); grid over the study's worm-friction range.
    """
    ctl = ctx.need("synthesis")
    plant = ctx.need("plant")
    chk = sampled_loop_check(
        ctx.need("actuator"), ctl, plant, _mu_range(ctx), n_mu=SAMPLED_LOOP_MU_POINTS,
        targets=margin_targets(ctx.cfg.synthesis.margins))
    drive = ctx.need("actuator").drive
    for line in chk.margin_shortfalls:
        warn(f"the sampled torque loop on the drive ({drive.summary()}): {line}; export "
                      "refuses it", DesignWarning)
    if not chk.nominal_stable:
        remedy = ("synthesis.pid.method: optimize designs a PID for this plant"
                  if ctx.cfg.synthesis.pid.method != "optimize" else
                  "sample faster, lower synthesis.discretization.accel_filter_cutoff_rad_s "
                  f"(now {ctl.discrete.accel_filter_cutoff_rad_s:.4g} rad/s) or lower the "
                  "synthesis.q_filter bandwidth")
        warn(
            f"the sampled torque loop is UNSTABLE on the study's plant: max |z| = "
            f"{chk.nominal_max_pole_abs:.4f} at worm friction mu = {chk.nominal_mu:g} "
            f"({plant.source.split(':')[0]}), T = {chk.ts_s:g} s, K_P {ctl.pid.KP:.4g}, K_I "
            f"{ctl.pid.KI:.4g}, K_D {ctl.pid.KD:.4g}; export refuses it: {remedy}", DesignWarning)
    elif not chk.all_stable:
        warn(
            f"the sampled torque loop is unstable for part of the worm-friction range "
            f"[{chk.mu_grid[0]:g}, {chk.mu_grid[-1]:g}] (stable for mu in [{chk.stable_mu_min:.3g}, "
            f"{chk.stable_mu_max:.3g}]; max |z| {max(chk.max_pole_abs):.4f})", DesignWarning)
    return chk


def run_analysis(ctx: StageContext) -> Result:
    """Monte Carlo of the synthesized torque loop on the bench (``analysis.monte_carlo``).

    The worm-friction range: ``analysis.monte_carlo.worm_friction_mu`` when the study
    sets it, else the plant stage's (from the identified mu up).
    """
    mc = ctx.cfg.analysis.monte_carlo
    ctl = ctx.need("synthesis")
    ranges = {"mu": _mu_range(ctx), "ie_scale": tuple(mc.ie_scale),
              "current_lag_s": tuple(mc.current_lag_s) if mc.current_lag_s is not None
              else lag_range(ctx.need("actuator").drive), "friction_scale": tuple(mc.friction_scale)}
    ex = ctx.executor()
    rep = monte_carlo(
        ctl.pid, (list(ctl.discrete.q_num), list(ctl.discrete.q_den)), n_samples=mc.samples,
        seed=mc.seed, ranges=ranges, executor=ex["executor"], max_workers=ex["max_workers"],
        address=ex.get("address"), sine_s=mc.sine_s, walking_s=mc.walking_s,
        params=ctx.need("actuator"), firmware=ctl.discrete)
    if rep.n_stable < rep.n_samples:
        warn(f"Monte Carlo: {rep.n_stable}/{rep.n_samples} samples stable "
                      f"({100 * rep.fraction_stable:.1f} %, below 100 %) over mu in "
                      f"[{ranges['mu'][0]:g}, {ranges['mu'][1]:g}], I_E error "
                      f"{ranges['ie_scale'][0]:g}..{ranges['ie_scale'][1]:g}", DesignWarning)
    return rep


def run_walking_test(ctx: StageContext) -> Result:
    """[TMECH12]'s walking test with a person on the bench (``analysis.walking.study_walking_test``)."""
    rep = study_walking_test(ctx.need("actuator"), ctx.need("synthesis"), ctx.cfg.analysis.walking_test)
    for note in rep.diagnostics:
        warn(f"walking test: {note}", DesignWarning)
    return rep


def _walking_present(cfg: StudyConfig) -> bool:
    return cfg.analysis is not None and cfg.analysis.walking_test is not None and _synth_present(False)(cfg)


def _frfs_for(ctx: StageContext, files) -> list:
    """The closed-loop FRFs: from the given files, else from the identify.frf stage."""
    if files:
        return [frf_from_file_or_log(p) for p in files]
    return ctx.need("identify.frf").to_frfs()


def run_uncertainty(ctx: StageContext) -> Result:
    """W(s) over the closed-loop FRFs (``uncertainty.fit_weight``)."""
    sec = ctx.cfg.uncertainty
    frfs = _frfs_for(ctx, sec.frfs)
    nominal = 1 if sec.nominal == "1" else sec.nominal
    return fit_weight(frfs, nominal=nominal, order=sec.order,
                                                      margin_db=sec.margin_db)


def _weight(ctx: StageContext):
    sec = ctx.cfg.synthesis
    if sec.uncertainty is not None:
        return load_weight(sec.uncertainty)
    return ctx.need("uncertainty")


#: the test signal of ``pid: optimize`` (study and ``synthesize --pid optimize``): 1 Hz, 1 N m
#: sine for 1 s at the controller's sample time, the motor's continuous-torque limit is checked
#: against it
PID_TEST_SINE_S = 1.0


#: the firmware's inertia-cancellation gain c_I ([TMECH12] eq. 11: the whole I_E)
INERTIA_COMPENSATION = 1.0
#: the acceleration estimate's low-pass sits at most at this fraction of the Nyquist frequency
#: pi/T by default: the bench firmware's 3000 rad/s is 0.24 pi/T at 4 kHz but 0.95 pi/T at
#: 1 kHz, where the Tustin low-pass of the double difference no longer filters (measured on a
#: 1 kHz cRSEA at mu = 0, I_E = 4.16e-4 kg m^2: no PID on a 2000-point grid of K_D 0.003 to
#: 0.3 s and w_n 1 to 300 rad/s gives a stable sampled loop with it; at 785 rad/s
#: ``pid: optimize`` finds one, tests/test_new_actuators.py)
ACCEL_FILTER_MAX_NYQUIST_FRACTION = 0.25


def firmware_filters(sec: DiscretizationSection, ts_s: float, drive=None) -> tuple[float, float]:
    """(derivative, acceleration) filter cut-offs [rad/s] of the firmware at ``ts_s``.

    The section's ``derivative_filter_cutoff_rad_s`` and ``accel_filter_cutoff_rad_s``, each by
    default the drive's (``drive``: a parameter set's :class:`~rsea_design.drive.Drive`; None:
    the shipped bench's, ``default_rig("crsea")``: 3000 rad/s); an acceleration filter the
    drive only assumes is at most ``ACCEL_FILTER_MAX_NYQUIST_FRACTION`` pi/T (the study's and
    the ``synthesize`` command's one rule; at 4 kHz both stay 3000 rad/s), a stated one is used
    as stated.
    """
    src = drive if drive is not None else default_rig("crsea")
    wd = sec.derivative_filter_cutoff_rad_s
    wa = sec.accel_filter_cutoff_rad_s
    if wd is None:
        wd = src.derivative_filter_cutoff_rad_s
    if wa is None:
        wa = src.accel_filter_cutoff_rad_s
        if drive is None or drive.is_assumed("accel_filter_cutoff_rad_s"):
            wa = min(wa, ACCEL_FILTER_MAX_NYQUIST_FRACTION * math.pi / float(ts_s))
    return float(wd), float(wa)


#: the c_I values ``inertia_compensation: optimize`` tries (the paper's whole I_E first)
INERTIA_COMPENSATION_GRID = (1.0, 0.75, 0.5, 0.25, 0.0)


def margin_targets(sec: MarginsSection | None) -> MarginTargets:
    """The :class:`~rsea_design.analysis.margins.MarginTargets` of a ``synthesis.margins``
    section (None: the defaults)."""
    return MarginTargets(**(sec or MarginsSection()).model_dump())


def inertia_compensation_of(sec: PidSection) -> float:
    """c_I of a ``synthesis.pid`` section given as a number (``optimize``: chosen by
    :func:`design_pid_and_ci`)."""
    return INERTIA_COMPENSATION if sec.inertia_compensation == "optimize" else float(sec.inertia_compensation)


def design_pid(sec: PidSection, params, ts_s: float | None = None, verify_mu: float | None = None,
               discretization: DiscretizationSection | None = None,
               mu_range: tuple[float, float] | None = None, margins: MarginsSection | None = None):
    """The PID gains of a ``synthesis.pid`` section (:func:`design_pid_and_ci` without c_I)."""
    return design_pid_and_ci(sec, params, ts_s, verify_mu, discretization, mu_range, margins)[0]


def design_pid_and_ci(sec: PidSection, params, ts_s: float | None = None,
                      verify_mu: float | None = None,
                      discretization: DiscretizationSection | None = None,
                      mu_range: tuple[float, float] | None = None,
                      margins: MarginsSection | None = None) -> tuple[PidGains, float]:
    """The PID gains and c_I of a ``synthesis.pid`` section (the study's and the CLI's one
    function).

    ``poles``: pole placement from K_P or K_D; ``fixed``: as given; ``optimize``: the
    widest bandwidth under limits, verified on the sampled loop of the firmware at
    ``ts_s`` (default the parameter set's ``sample_time_s``) with the filters of
    ``discretization`` (:func:`firmware_filters`) on the shipped bench running the parameter
    set's drive (``params.drive``: delay, current lag), with worm friction ``verify_mu`` (the
    study's plant; default the rig's) and, with the gains as designed, at the ends of
    ``mu_range`` (the plant's range, which the discrete check and the export check too),
    under the margin targets of ``margins`` (``synthesis.margins``) as constraints. c_I is
    the section's ``inertia_compensation``; ``optimize``: the c_I of
    :data:`INERTIA_COMPENSATION_GRID` whose PID has the widest bandwidth.
    """
    c_i = inertia_compensation_of(sec)
    if sec.method == "fixed":
        return PidGains(KP=float(sec.kp), KI=float(sec.ki_per_s), KD=float(sec.kd_s)), c_i
    if sec.method == "optimize":
        ts_s = float(params.sample_time_s if ts_s is None else ts_s)
        wd, wa = firmware_filters(discretization or DiscretizationSection(), ts_s, params.drive)
        rig = bench_rig(ts_s, wd, wa, drive=params.drive)
        t = np.arange(int(round(PID_TEST_SINE_S / ts_s))) * ts_s
        grid = INERTIA_COMPENSATION_GRID if sec.inertia_compensation == "optimize" else (c_i,)
        best, last_err = None, None
        for ci in grid:
            try:
                d = optimize_pid(
                    np.sin(2 * np.pi * t), t, params, rig=rig, verify_mu=verify_mu,
                    also_mu=tuple(mu_range) if mu_range is not None else (),
                    inertia_compensation=ci, margin_targets=margin_targets(margins))
            except SynthesisError as err:
                last_err = err
                continue
            if best is None or d.bandwidth_rad_s > best[0].bandwidth_rad_s * (1 + 1e-9):
                best = (d, ci)
        if best is None:
            raise last_err
        d, c_i = best
        cap = d.natural_frequency_cap_rad_s
        if math.isfinite(cap) and d.natural_frequency_rad_s >= 0.999 * cap:
            warn(f"synthesis.pid: the optimizer stopped at its bound: natural frequency "
                          f"{d.natural_frequency_rad_s:.4g} rad/s = the cap {cap:.4g} rad/s (the "
                          f"sampled loop at mu = {d.discrete_check_mu:g} limits it)", DesignWarning)
        return d.pid, c_i
    kw = {"kd": sec.kd_s} if sec.kd_s is not None else {"kp": sec.kp}
    return pid_from_poles(
        sec.poles_rad_s[0], sec.poles_rad_s[1], n_spur=params.n_spur, n_worm=params.n_worm, **kw), c_i


def sample_time(ctx: StageContext) -> float:
    """The controller's sample time: ``synthesis.discretization.sample_time_s``, else the
    parameter set's ``sample_time_s``."""
    ts = ctx.cfg.synthesis.discretization.sample_time_s
    return float(ctx.need("actuator").sample_time_s if ts is None else ts)


def _pid(ctx: StageContext) -> tuple[PidGains, float]:
    plant = ctx.upstream.get("plant")
    return design_pid_and_ci(ctx.cfg.synthesis.pid, ctx.need("actuator"), sample_time(ctx),
                             plant.worm_friction_mu if plant is not None else None,
                             ctx.cfg.synthesis.discretization,
                             _mu_range(ctx) if plant is not None else None,
                             ctx.cfg.synthesis.margins)


def _designed_loop(ctx: StageContext, frfs, pid, wd: float, wa: float, c_i: float):
    """(FRFs, W, notes) of the loop the design flashes (``synthesis.reloop``): FRFs measured
    with another controller (their logs' record, or ``identify.frf.measured_with``) are carried
    over to the designed one, and W is fitted again on them with the ``uncertainty`` section's
    settings, or (a W file, ``synthesis.uncertainty``) checked against them."""
    weight = _weight(ctx)
    if not frfs:
        return frfs, weight, ()
    p = ctx.need("actuator")
    designed = design_controller(pid, sample_time(ctx), wd, wa, c_i, p.extended_inertia_kg_m2)
    sec = ctx.cfg.identify.frf if ctx.cfg.identify is not None else None
    stated, notes = None, []
    if sec is not None and sec.measured_with is not None:
        stated, notes = stated_controller(sec.measured_with.model_dump(), designed)
    out, rep = reloop_frfs(frfs, designed, p, stated=stated)
    for w in rep.warnings:
        warn(w, DesignWarning)
    notes = tuple(notes) + rep.notes + rep.warnings
    if not rep.relooped:
        return out, weight, notes
    if rep.max_change_db <= REFIT_ABOVE_DB:
        num, den, up = raised_weight(weight, out)
        return out, (num, den), notes + (
            f"W(s) kept: the re-loop moves |G - 1| by at most {rep.max_change_db:.3g} dB (below "
            f"{REFIT_ABOVE_DB:g} dB, what its fit resolves); raised by {up:.3g} dB to cover the "
            "re-looped FRFs",)
    if ctx.cfg.synthesis.uncertainty is None:
        u = ctx.cfg.uncertainty
        weight = fit_weight(out, nominal=1 if u.nominal == "1" else u.nominal, order=u.order,
                            margin_db=u.margin_db)
        return out, weight, notes + (
            f"W(s) fitted again on the re-looped FRFs (order {weight.order}, the uncertainty "
            "section's settings): the margin is that of the designed loop",)
    gap, at = weight_shortfall(weight, out)
    if gap > 0:
        msg = (f"W does not cover the re-looped FRFs: |W| is {gap:.2f} dB below max |G_i - 1| at "
               f"{at:.4g} rad/s (synthesis.uncertainty was fitted to the measured loop); the "
               "pointwise check on the re-looped FRFs holds the margin at the lines only: leave "
               "synthesis.uncertainty out to fit W on the designed loop")
        warn(msg, DesignWarning)
        notes += (msg,)
    return out, weight, notes


#: a verified margin may fall short of its target by this much before the study warns [dB]
MARGIN_SHORTFALL_DB = 0.01


def _synthesis(ctx: StageContext, paper: bool) -> Result:
    sec = ctx.cfg.synthesis
    if "identify.frf" in ctx.upstream:
        frfs = ctx.upstream["identify.frf"].to_frfs()
    elif ctx.cfg.uncertainty is not None and ctx.cfg.uncertainty.frfs:   # the README's key
        frfs = _frfs_for(ctx, ctx.cfg.uncertainty.frfs)
    else:
        frfs = None
    q = sec.q_filter
    params = ctx.need("actuator")
    wd, wa = firmware_filters(sec.discretization, sample_time(ctx), params.drive)
    pid, c_i = _pid(ctx)
    frfs, weight, loop_notes = _designed_loop(ctx, frfs, pid, wd, wa, c_i)
    try:
        ctl = design_torque_controller(
            weight, frfs, pid, params=params, order=q.order,
            margin_db=q.margin_db,
            use_paper_q=paper or q.source == "paper", ts=sample_time(ctx),
            method=sec.discretization.method, prewarp_rad_s=sec.discretization.prewarp_rad_s,
            constrain=q.constrain, band_rad_s=tuple(q.band_rad_s),
            max_q_peak_db=q.max_q_peak_db, n_starts=q.starts, derivative_cutoff_rad_s=wd,
            weight_dip_tolerance_db=q.weight_dip_tolerance_db,
            accel_filter_cutoff_rad_s=wa, inertia_compensation=c_i, warn_loop=False)
    except SynthesisError as err:
        if not any("relooped_from" in f.metadata for f in frfs or ()):
            raise
        # the W that failed belongs to the designed loop, carried over from FRFs measured with
        # another controller: say so, with the ways out
        raise SynthesisError(
            f"{err}; the FRFs were measured with another controller and re-looped to the designed "
            f"one (K_P {pid.KP:.4g}, K_I {pid.KI:.4g}, K_D {pid.KD:.4g}, c_I {c_i:g}), which "
            "carries the measurement's noise over, amplified where the measured loop is near 1: "
            "measure the FRFs with the designed PID, or design with the measurement's "
            "(synthesis.pid.method: fixed with its gains)") from None
    what = "synthesis.paper_q" if paper else "synthesis"
    if loop_notes:
        ctl = dataclasses.replace(ctl, diagnostics=tuple(ctl.diagnostics) + loop_notes)
    if not frfs:
        warn(f"{what}: no measured FRFs: the margin is checked against W(s) only, with no "
                      "pointwise check (give identify.frf or uncertainty.frfs)", DesignWarning)
    if ctl.margin_db < ctl.margin_target_db - MARGIN_SHORTFALL_DB:
        warn(f"{what}: verified margin {ctl.margin_db:.2f} dB at {ctl.margin_at_rad_s:.4g} "
                      f"rad/s is short of the target {ctl.margin_target_db:.2f} dB by "
                      f"{ctl.margin_target_db - ctl.margin_db:.2f} dB", DesignWarning)
    if "lower bound" in ctl.verification.closed_loop_bandwidth_source:
        warn(f"{what}: closed-loop bandwidth {ctl.closed_loop_bandwidth_rad_s:.4g} rad/s "
                      "is a lower bound (no -3 dB crossing: "
                      f"{ctl.verification.closed_loop_bandwidth_source})", DesignWarning)
    return ctl


def run_synthesis(ctx: StageContext) -> Result:
    """PID + Q(s), verified and discretized (``synthesis.qfilter.design_torque_controller``)."""
    return _synthesis(ctx, paper=False)


def run_synthesis_paper_q(ctx: StageContext) -> Result:
    """The paper's Q(s) = 2500/(s^2 + 70.5 s + 2500) verified on the same W and FRFs."""
    return _synthesis(ctx, paper=True)


def _smc_gait_files(cfg: StudyConfig) -> list[str]:
    base = Path(cfg.smc_base_dir)
    gait = (cfg.smc or {}).get("gait") or {}
    out = []
    for key in ("file", "held_out_file"):
        if gait.get(key):
            p = smc_gait_path(gait[key], base)
            if p is not None:
                out.append(str(p))
    return out


def identified_ranges(fit, unc) -> dict:
    """``smc.controller.uncertainty`` from a friction fit: ``coverage`` standard errors of a1,
    a2, a3 and the inertia relative to their values, at least ``min_fraction`` (and below 1);
    ``source`` becomes ``configured`` (the ranges are now given). A fit without an inertia (a
    steady-state friction map) keeps the configured inertia fraction.

    >>> from types import SimpleNamespace as N
    >>> fit = N(a1_Nm=1.5, a2_Nm=1.0, a3_Nm_s_per_rad=0.1, IE_kg_m2=0.02,
    ...         stderr={"a1_Nm": 0.015, "a2_Nm": 1e-4, "a3_Nm_s_per_rad": 1e-4, "IE_kg_m2": 2e-4})
    >>> r = identified_ranges(fit, N(coverage=3.0, min_fraction=0.001, inertia=0.2))
    >>> {k: round(v, 6) for k, v in r.items() if k != "source"}
    {'a1': 0.03, 'a2': 0.001, 'a3': 0.003, 'inertia': 0.03}
    """
    out = {"source": "configured"}
    for key, field in (("a1", "a1_Nm"), ("a2", "a2_Nm"), ("a3", "a3_Nm_s_per_rad"),
                       ("inertia", "IE_kg_m2")):
        if not hasattr(fit, field) or field not in fit.stderr:
            continue                          # not identified: the configured fraction stays
        value, se = abs(float(getattr(fit, field))), float(fit.stderr[field])
        if not (math.isfinite(value) and math.isfinite(se) and value > 0):
            raise ConfigError(f"smc.controller.uncertainty.source: 'identification': the friction "
                              f"fit's {field} = {value:g} with standard error {se:g} gives no "
                              "range; expected finite values (give the fractions with source: "
                              "configured)")
        out[key] = float(min(max(unc.coverage * se / value, unc.min_fraction), 0.999))
    return out


def identified_params(base, fit, study: str):
    """A copy of the RSEA parameter set ``base`` with the friction and inertia of ``fit``
    (the set's own inertia when the fit has none: a steady-state friction map).

    The sources say where the values come from, so the report and the SMC result
    name them as identified, not as the paper's.
    """
    src = dict(base.sources)
    where = f"identified by study '{study}' from {Path(fit.source).name or 'the friction log'} ({fit.method})"
    changes = {"friction_a1_Nm": fit.a1_Nm, "friction_a2_Nm": fit.a2_Nm,
               "friction_a3_Nm_s_per_rad": fit.a3_Nm_s_per_rad}
    if getattr(fit, "IE_kg_m2", None) is not None:   # a steady-state map has no inertia
        changes["inertia_kg_m2"] = fit.IE_kg_m2
    for k in changes:
        src[k] = ParamSource(unit=src[k].unit, source=where)
    return base.replace(name=f"{base.name}+identified", sources=src,
                        origin=f"{base.origin or base.name}, friction {where}", **changes)


def _params_yaml(p) -> str:
    """A parameter-set YAML (the ``data/params`` format) of a params object."""
    values = {}
    for f in dataclasses.fields(p):
        if f.name in ("name", "citation", "sources", "origin", "drive"):
            continue
        s = p.sources[f.name]
        entry = {"value": float(getattr(p, f.name)), "unit": s.unit}
        entry["source" if s.source else "assumed"] = s.source or s.assumed
        values[f.name] = entry
    model = {"rsea_params": "rsea", "crsea_params": "crsea"}[type(p).kind]
    drive = {}
    for name, (unit, _) in DRIVE_FIELDS.items():
        if name in DRIVE_FROM_VALUES:
            continue
        kind, _, where = p.drive.provenance[name].partition(": ")
        if kind == "stated":        # given for the run: written as what it is, a statement
            kind, where = "datasheet", f"stated for the run by {where}"
        drive[name] = {"value": float(getattr(p.drive, name)), "unit": unit, kind: where}
    return yaml.safe_dump({"name": p.name, "model": model, "citation": p.citation, "values": values,
                           "drive": drive}, sort_keys=False)


def _smc_inputs(ctx: StageContext):
    """``(SmcConfig, parameter set, gait files)`` of the study's smc section: the identified
    friction and inertia in the model when the study identifies them (``identify.friction``
    with ``use_in_design``). The parameter set is an object, never a file."""
    cfg = ctx.cfg
    smc_cfg = SmcConfig.model_validate(cfg.smc)
    gait = _smc_gait_files(cfg)
    act = ctx.upstream.get("actuator")
    params = load_params(smc_cfg.params) if smc_cfg.params else (
        act if act is not None else load_params("bae2011_rsea"))
    fit = ctx.upstream.get("identify.friction")
    unc = smc_cfg.controller.uncertainty
    if unc.source == "identification":   # the study's schema ensured identify.friction
        smc_cfg = smc_cfg.model_copy(update={"controller": smc_cfg.controller.model_copy(
            update={"uncertainty": unc.model_copy(update=identified_ranges(fit, unc))})})
    if fit is not None and _uses_identified_friction(cfg):
        if type(params).kind != "rsea_params":
            raise ConfigError(f"{ctx.study_path}: smc: the parameter set '{params.name}' is not an "
                              "RSEA set (model: rsea); the sliding-mode stage is about the RSEA of "
                              "[JMD11]")
        params = identified_params(params, fit, cfg.name)
    return smc_cfg.model_copy(update={"params": None}), params, gait


def run_smc(ctx: StageContext) -> Result:
    """Gait-phase boundary layers of the RSEA SMC (``smc.design_smc``) on the study's walk.

    When the study identifies friction (``identify.friction`` with ``use_in_design``),
    the SMC's model uses the identified a1, a2, a3 and inertia instead of the
    parameter set's: the identified set is an object passed to ``design_smc`` (and
    recorded in its result), never a file.
    """
    smc_cfg, params, gait = _smc_inputs(ctx)
    return design_smc(smc_cfg, params=params, config_path=ctx.study_path, gait_file=gait[0])


def run_smc_evaluation(ctx: StageContext) -> Result:
    """The SMC design on the design walk and ``smc.gait.held_out_file`` (when given): errors
    and motor saturation per phase (``analysis.smc_trial.evaluate_smc``); warns when the
    motor is at its limit for more than 5 % of a trial."""
    design = ctx.need("smc")
    cfg = ctx.cfg
    gait = (cfg.smc or {}).get("gait") or {}
    smc_cfg, params, files = _smc_inputs(ctx)
    walks = [("design", files[0])]
    if gait.get("held_out_file"):
        walks.append(("held_out", str(gait["held_out_file"])))
    ev = evaluate_smc(design, smc_cfg, params,
                                                              ctx.study_path, walks)
    for t in ev.saturated():
        warn(
            f"smc: the motor is at its {t.torque_limit_Nm:g} N m limit for "
            f"{100 * t.saturated_fraction:.1f} % of the {t.role.replace('_', '-')} walk "
            f"{Path(t.gait_file).name} ({100 * t.saturated_fraction_by_phase['swing']:.0f} % of "
            f"swing, {100 * t.saturated_fraction_by_phase['stance']:.0f} % of stance), more than "
            f"{100 * ev.saturation_warn_fraction:g} %: the sliding-mode law assumes an "
            f"unsaturated motor; export refuses it: lower smc.controller.lambda_per_s or the "
            f"gain, or use a motor with more torque", DesignWarning)
    return ev


def _identify_present(sub: str):
    return lambda cfg: cfg.identify is not None and getattr(cfg.identify, sub) is not None


def _log_or_folder(path: str) -> list[str]:
    """A log file, or the files of a folder of runs (sorted), as the inputs to hash."""
    p = Path(path)
    return sorted(str(f) for f in p.iterdir() if f.is_file()) if p.is_dir() else [str(p)]


def _files(*getters):
    def f(cfg):
        out = []
        for g in getters:
            v = g(cfg)
            if v:
                out.extend([v] if isinstance(v, str) else list(v))
        return out
    return f


def _synth_present(paper: bool):
    def f(cfg):
        s = cfg.synthesis
        if s is None:
            return False
        return (s.compare_paper_q and s.q_filter.source != "paper") if paper else True
    return f


def _plant_present(cfg: StudyConfig) -> bool:
    """A compact-RSEA study with a torque-loop design or a Monte Carlo has a verification plant."""
    if cfg.actuator is None or (cfg.synthesis is None and cfg.analysis is None):
        return False
    if cfg.actuator.type is not None:
        return cfg.actuator.type == "crsea"
    try:
        return type(load_params(cfg.actuator.params)).kind == "crsea_params"
    except (RseaError, OSError):
        return False


def _measured_with(cfg: StudyConfig) -> dict:
    """``identify.frf.measured_with`` for the sections of the stages that read it (plant,
    synthesis): the FRF set's result does not change with it, so its hash does not carry it."""
    frf = cfg.identify.frf if cfg.identify is not None else None
    if frf is None or frf.measured_with is None:
        return {}
    return {"frf_measured_with": frf.measured_with.model_dump(mode="json")}


def _synthesis_section(cfg: StudyConfig):
    return {**section_data(cfg, "synthesis"), **_measured_with(cfg)} if _measured_with(cfg) \
        else section_data(cfg, "synthesis")


def _plant_section(cfg: StudyConfig):
    mc = cfg.analysis.monte_carlo if cfg.analysis is not None else None
    return {"worm_friction_mu": None if mc is None or mc.worm_friction_mu is None
            else list(mc.worm_friction_mu), **_measured_with(cfg)}


def _discrete_check_section(cfg: StudyConfig):
    return {"synthesis": section_data(cfg, "synthesis"), **_plant_section(cfg)}


def _SYNTH_NEEDS(cfg: StudyConfig) -> tuple[str, ...]:
    plant = ("plant",) if cfg.synthesis.pid.method == "optimize" and _plant_present(cfg) else ()
    return (("actuator", "identify.frf") + (() if cfg.synthesis.uncertainty else ("uncertainty",))
            + plant)

def run_stages(cfg: StudyConfig, study_path: Path, names=None, upstream=None, overrides=None,
               produced: dict | None = None) -> dict[str, Result]:
    """Run the stages ``names`` (default: every stage ``cfg`` has, in the registry's order) in
    memory, each on the results before it and ``upstream``; no cache, nothing written (a sweep
    point's and ``rsea-design synthesize``'s one loop). ``produced`` is filled as they run (a
    caller that catches a stage's error keeps what ran before it)."""
    by_name = {s.name: s for s in STAGES}
    names = [s.name for s in STAGES if s.present(cfg)] if names is None else names
    produced = {} if produced is None else produced
    for name in names:
        ctx = StageContext(cfg=cfg, study_path=Path(study_path),
                           upstream={**(upstream or {}), **produced}, overrides=dict(overrides or {}))
        produced[name] = by_name[name].run(ctx)
    return produced


def run_point(job: dict) -> dict:
    """Run one sweep point (a top-level, picklable job; see :mod:`rsea_design.study.sweep`).

    ``job``: ``{"study_path", "raw", "point", "upstream": {stage: record}, "stages": [...]}``.
    Returns the :class:`SweepPoint` as a dict.
    """
    path = Path(job["study_path"])
    raw, bench = apply_point(job["raw"], job["point"])
    upstream = {n: rebuild(r) for n, r in job["upstream"].items()}
    produced: dict[str, Result] = {}
    error = ""
    with collect() as notes:        # in this worker (process or thread) only
        try:
            cfg = validate_study(raw, path)
            run_stages(cfg, path, job["stages"], upstream,
                       {"bench": bench, "inner_executor": True}, produced)
        except RseaError as err:
            error = f"{type(err).__name__}: {err}"
    return SweepPoint(values=dict(job["point"]), ok=not error, error=error,
                      metrics=point_metrics(produced),
                      warnings=tuple(dict.fromkeys(str(d) for d in notes)),
                      **point_records(produced)).to_dict()


def run_sweep(ctx: StageContext) -> Result:
    """The ``sweep`` stage: expand the grid and run every point through ``run_jobs``."""
    cfg = ctx.cfg
    raw = read_yaml(ctx.study_path)
    present = {s for s in POINT_STAGES if getattr(cfg, s, None) is not None}
    points = expand(cfg.sweep.parameters)
    upstream = {n: make_record(n, "", r) for n, r in ctx.upstream.items()}
    jobs = []
    stages_run: set[str] = set()
    for p in points:
        st = point_stages(p, present)
        stages_run.update(st)
        jobs.append({"study_path": str(ctx.study_path), "raw": raw, "point": p,
                     "upstream": {n: r for n, r in upstream.items() if n not in st}, "stages": st})
    ex = cfg.executor
    out = run_jobs(run_point, jobs, executor=ex.kind, address=ex.address,
                   max_workers=ex.max_workers, processes=ex.processes,
                   progress=ctx.jobs_progress("sweep"))
    grid = {k: tuple(v) for k, v in cfg.sweep.parameters.items()}
    for d in out:                   # the points' warnings, as the sweep stage's own
        for w in d.get("warnings", ()):
            warn(f"sweep point {d['values']}: {w}", DesignWarning)
    return SweepResult(parameters=tuple(cfg.sweep.parameters), grid=grid,
                       points=tuple(SweepPoint.from_dict(d) for d in out), executor=ex.kind,
                       stages=tuple(s for s in POINT_STAGES if s in stages_run))


def _sweep_smc_files(cfg: StudyConfig) -> list[str]:
    """The smc section's walks and every walk a sweep puts in ``smc.gait.*`` (cache inputs)."""
    if cfg.smc is None:
        return []
    out = _smc_gait_files(cfg)
    base = Path(cfg.smc_base_dir)
    for key, values in cfg.sweep.parameters.items():
        if key.startswith("smc.gait."):
            for v in values:
                p = smc_gait_path(v, base) if isinstance(v, str) else None
                if p is not None and str(p) not in out:
                    out.append(str(p))
    return out


def _uses_identified_friction(cfg: StudyConfig) -> bool:
    fr = cfg.identify.friction if cfg.identify is not None else None
    return fr is not None and bool(fr.use_in_design)


def _smc_section(cfg: StudyConfig):
    # use_in_design decides which friction the SMC's model takes: part of the key
    return {"smc": section_data(cfg, "smc"), "use_identified_friction": _uses_identified_friction(cfg)}


def _sweep_section(cfg: StudyConfig):
    """The sweep, and the sections of the stages its points re-run (only those)."""
    present = {s for s in POINT_STAGES if getattr(cfg, s, None) is not None}
    run: set[str] = set()
    for point in expand(cfg.sweep.parameters):
        run.update(point_stages(point, present))
    out = {"sweep": section_data(cfg, "sweep"),
           **{s: section_data(cfg, s) for s in POINT_STAGES if s in run}}
    if "smc" in run:
        out["use_identified_friction"] = _uses_identified_friction(cfg)
    return out


STAGES: list[Stage] = [
    Stage("actuator", lambda c: c.actuator is not None, _sec("actuator"), (), _params_file,
          run_actuator),
    Stage("identify.friction", _identify_present("friction"), _sub("identify", "friction"), (),
          _files(lambda c: _log_or_folder(c.identify.friction.log)), run_identify_friction),
    Stage("identify.inertia", _identify_present("inertia"), _sub("identify", "inertia"), (),
          _files(lambda c: c.identify.inertia.log), run_identify_inertia),
    Stage("identify.spring", _identify_present("spring"), _sub("identify", "spring"), ("actuator",),
          _files(lambda c: c.identify.spring.log), run_identify_spring),
    Stage("identify.frf", _identify_present("frf"), _sub("identify", "frf"), (),
          lambda c: list(c.identify.frf.logs), run_identify_frf),
    Stage("uncertainty", lambda c: c.uncertainty is not None, _sec("uncertainty"),
          lambda c: () if c.uncertainty.frfs else ("identify.frf",),
          _files(lambda c: c.uncertainty.frfs), run_uncertainty),
    Stage("plant", _plant_present, _plant_section,
          lambda c: ("actuator",) + (("identify.inertia",) if _identify_present("inertia")(c) else ())
          + (("identify.frf",) if _identify_present("frf")(c) else ()),
          _files(), run_plant),
    Stage("synthesis", _synth_present(False), _synthesis_section, _SYNTH_NEEDS,
          _files(lambda c: c.synthesis.uncertainty,
                 lambda c: c.uncertainty.frfs if c.uncertainty is not None else None), run_synthesis),
    Stage("synthesis.paper_q", _synth_present(True), _synthesis_section, _SYNTH_NEEDS,
          _files(lambda c: c.synthesis.uncertainty,
                 lambda c: c.uncertainty.frfs if c.uncertainty is not None else None),
          run_synthesis_paper_q),
    Stage("discrete_check", lambda c: _synth_present(False)(c) and _plant_present(c),
          _discrete_check_section, ("actuator", "plant", "synthesis"), _files(), run_discrete_check),
    Stage("smc", lambda c: c.smc is not None, _smc_section,
          lambda c: ("actuator", "identify.friction"), _smc_gait_files, run_smc),
    Stage("smc.evaluation", lambda c: c.smc is not None, _smc_section,
          lambda c: ("actuator", "identify.friction", "smc"), _smc_gait_files, run_smc_evaluation),
    Stage("analysis", lambda c: c.analysis is not None, _sec("analysis"),
          ("actuator", "synthesis", "plant"), _files(), run_analysis),
    Stage("analysis.walking_test", _walking_present, _sub("analysis", "walking_test"),
          ("actuator", "synthesis"), _files(), run_walking_test),
    Stage("sweep", lambda c: c.sweep is not None, _sweep_section,
          lambda c: ("actuator", "identify.friction", "identify.frf", "uncertainty", "plant"),
          _files(lambda c: c.uncertainty.frfs if c.uncertainty else None,
                 lambda c: c.synthesis.uncertainty if c.synthesis else None, _sweep_smc_files),
          run_sweep),
]


def effective_params(cfg: StudyConfig, results: dict[str, Result]):
    """The parameter set the designs used: the identified one when the SMC used it, else None."""
    fit = results.get("identify.friction")
    act = results.get("actuator")
    if (fit is None or act is None or not cfg.identify.friction.use_in_design
            or type(act).kind != "rsea_params" or "smc" not in results):
        return None
    return identified_params(act, fit, cfg.name)


def run_export(cfg: StudyConfig, results_path: Path, out_dir: Path, results: dict[str, Result]):
    """Write the firmware header (and the C step) of the study's typed ``results``.

    The design is built from the results in memory (``export.design_from_results``); of
    ``results.json`` only the provenance is read, for the header. Identified parameters the
    design used are also written to ``out_dir/params_identified.yaml`` (for the user only).
    Returns ``(export report, extra files written)``; raises the export's ``ExportError`` when
    it refuses the design (no header written).
    """
    sec = cfg.export
    controller = sec.controller or ("torque_loop" if cfg.synthesis is not None else "smc")
    extra: list[Path] = []
    eff = effective_params(cfg, results)
    if eff is not None:
        extra.append(atomic_write(out_dir / "params_identified.yaml", _params_yaml(eff),
                                  root=out_dir))
    fric = cfg.identify.friction if cfg.identify is not None else None
    prov = provenance_of(load_json_file(results_path, "results", MAX_RESULTS_BYTES))
    design = design_from_results(results, name=str(results_path), controller=controller,
                                 friction_used=fric is None or fric.use_in_design, provenance=prov)
    ev = results.get("smc.evaluation")
    if isinstance(design, SlidingModeDesign) and ev is not None and ev.saturated():
        t = ev.saturated()[0]
        raise ExportError(
            f"the SMC design saturates the motor: at its {t.torque_limit_Nm:g} N m limit for "
            f"{100 * t.saturated_fraction:.1f} % of the {t.role.replace('_', '-')} walk "
            f"{Path(t.gait_file).name} (more than {100 * ev.saturation_warn_fraction:g} %); lower "
            "smc.controller.lambda_per_s or the gain, or use a motor with more torque")
    # the study's output folder is its own (as results.json and report.html): force
    rep = export_design(design, out_dir / sec.header,
                        None if sec.source is None else out_dir / sec.source, sec.precision,
                        sec.verify, write_source=False, inputs=[results_path], force=True)
    return rep, extra
