"""The stages a study runs, each a typed function of its config and upstream results.

Each stage is declared to the :data:`REGISTRY` (:mod:`rsea_design.study.graph`): its
parameters are its inputs (config values at the key paths it names, the results of the
stages it reads, by name), its return annotation the result it gives. The registry derives
from them the dependency graph, the cache keys, the schema's dependency checks and what a
sweep point re-runs. The functions are thin adapters onto their packages' APIs: they compute
nothing themselves; their warnings go to :mod:`rsea_design.diagnostics` and into the stage's
record.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from ..analysis import DEFAULT_RANGES, monte_carlo, sampled_loop_check, worm_plant
from ..analysis.discrete import DiscreteCheck, bench_rig
from ..analysis.drive_fit import fit_drive
from ..analysis.margins import MarginTargets
from ..analysis.montecarlo import RobustnessReport, lag_range
from ..analysis.plant import WormPlant, with_drive_estimate
from ..analysis.smc_trial import SmcEvaluation, evaluate_smc
from ..analysis.walking import WalkingTest, study_walking_test
from ..bench import default_rig
from ..controller.design import SlidingModeDesign
from ..document import make_record, rebuild
from ..drive import FIELDS as DRIVE_FIELDS
from ..drive import FROM_VALUES as DRIVE_FROM_VALUES
from ..diagnostics import collect, warn
from ..errors import ConfigError, DesignWarning, DriveWarning, ExportError, RseaError, SynthesisError
from ..executor import run_jobs
from ..export import design_from_results, export_design, provenance_of
from ..identify.friction import FrictionFit
from ..identify.friction_map import FrictionMapFit, identify_friction_source
from ..identify.frf import frf_controller, frf_from_file_or_log, period_frfs
from ..identify.inertia import InertiaFit, TwoMassFit, identify_inertia, identify_two_mass
from ..identify.spring import SpringFit, identify_spring
from ..io import Frf, atomic_write, read_log
from ..limits import MAX_RESULTS_BYTES, input_path, load_json_file, read_yaml
from ..params import (PARAMS_DIR, CrseaParams, ParamSource, RseaParams,
                      available_params, load_params)
from ..results import Result
from ..smc import SmcConfig, SmcDesign, design_smc
from ..synthesis.closed_loop import PidGains
from ..synthesis.pid import optimize_pid, pid_from_poles
from ..synthesis.qfilter import TorqueController, design_torque_controller
from ..synthesis.reloop import (REFIT_ABOVE_DB, design_controller, raised_weight, reloop_frfs,
                                stated_controller, weight_shortfall)
from ..uncertainty import UncertaintyWeight, fit_weight, load_weight
from ..uncertainty.envelope import read_nominal
from .graph import REGISTRY, StageEnv, config_value
from .schema import (ActuatorSection, AnalysisSection, DiscretizationSection, FrictionSection,
                     InertiaSection, MarginsSection, MeasuredWithSection, MonteCarloSection,
                     PidSection, SpringSection, StudyConfig, SweepSection, SynthesisSection,
                     TwoMassSection, UncertaintySection, WalkingTestSection, validate_study)
from .sweep import SWEEP_BENCH_KEYS, SweepPoint, SweepResult, apply_point, expand, point_metrics, point_records

stage = REGISTRY.stage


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


# ---------------------------------------------------------------------------------------------
# the actuator


def params_path(params: str) -> str:
    """The file of a study's parameter set (``actuator.params``: a shipped set's file in
    ``data/params``, else the path the schema resolved)."""
    return str((PARAMS_DIR / f"{params}.yaml").resolve()) if params in available_params() else params


def _params_file(cfg: StudyConfig) -> list[str]:
    return [params_path(cfg.actuator.params)]


def study_params(sec: ActuatorSection):
    """The study's parameter set on the study's drive: ``actuator.drive`` keys over the set's
    ``drive:`` section (provenance ``stated: study key actuator.drive.<key>``)."""
    params = load_params(sec.params)
    over = sec.drive.model_dump(exclude_none=True) if sec.drive is not None else {}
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


@stage("actuator", section="actuator", config={"sec": "actuator"}, files=_params_file)
def run_actuator(sec: ActuatorSection) -> RseaParams | CrseaParams:
    """The parameter set (``rsea_design.params.load_params``) on the study's drive; the drive's
    assumed values are reported (a :class:`~rsea_design.errors.DriveWarning`)."""
    params = study_params(sec)
    note = drive_note(params)
    if note:
        warn(note, DriveWarning)
    return params


# ---------------------------------------------------------------------------------------------
# identification


@stage("identify.friction", section="identify.friction", config={"sec": "identify.friction"})
def run_identify_friction(sec: FrictionSection) -> FrictionFit | FrictionMapFit:
    """Friction a1, a2, a3 and inertia from a log, or a friction map
    (``identify.friction_map.identify_friction_source``)."""
    return identify_friction_source(sec.log, method=sec.method, stribeck=sec.stribeck)


def _open_loop(sec: TwoMassSection) -> dict:
    """The keywords of ``identify_inertia``/``identify_two_mass`` of their section."""
    kw = sec.model_dump()
    band, source = kw.pop("band_rad_s"), kw.pop("log")
    return {**kw, "source": source, "band": tuple(band) if band else None}


@stage("identify.inertia", section="identify.inertia", config={"sec": "identify.inertia"})
def run_identify_inertia(sec: InertiaSection) -> InertiaFit:
    """Extended inertia I_E from an open-loop log or FRF (``identify.inertia.identify_inertia``)."""
    return identify_inertia(**_open_loop(sec))


@stage("identify.two_mass", section="identify.two_mass", config={"sec": "identify.two_mass"})
def run_identify_two_mass(sec: TwoMassSection) -> TwoMassFit:
    """Rigid level and mode pair of a compliant drive (``identify.inertia.identify_two_mass``)."""
    return identify_two_mass(**_open_loop(sec))


@stage("identify.spring", section="identify.spring", config={"sec": "identify.spring"})
def run_identify_spring(sec: SpringSection,
                        actuator: RseaParams | CrseaParams | None = None) -> SpringFit:
    """Spring constant from a spring-test log (``identify.spring.identify_spring``)."""
    return identify_spring(read_log(sec.log), **sec.model_dump(exclude={"log"}), params=actuator)


# the FRF set's result does not change with identify.frf.measured_with: its key holds the rest
@stage("identify.frf", section="identify.frf", config={
    k: f"identify.frf.{k}" for k in ("logs", "input", "output", "nperseg", "period_samples",
                                     "drop_last")})
def run_identify_frf(logs: list[str], input: str | None, output: str | None, nperseg: int | None,
                     period_samples: int | None, drop_last: bool) -> FrfSet:
    """FRFs, one per log (``identify.frf.frf_from_file_or_log``)."""
    return FrfSet(tuple(FrfData.from_frf(frf_from_file_or_log(
        p, input=input, output=output, nperseg=nperseg, period_samples=period_samples,
        drop_last=drop_last)) for p in logs))


def _frfs_of(files, identify_frf: FrfSet | None) -> list | None:
    """The closed-loop FRFs: from the given files, else from the identify.frf stage (None)."""
    if files:
        return [frf_from_file_or_log(p) for p in files]
    return identify_frf.to_frfs() if identify_frf is not None else None


def weight_options(sec: UncertaintySection) -> dict:
    """``fit_weight`` keywords of an ``uncertainty`` section (nominal read by ``read_nominal``)."""
    nominal = sec.nominal if sec.nominal is not None else ("mean" if sec.periods else "1")
    return {"nominal": read_nominal(nominal), "order": sec.order, "margin_db": sec.margin_db,
            "weighting": sec.weighting}


def _uncertainty_has_frfs(cfg: StudyConfig) -> str | None:
    u = cfg.uncertainty
    if u is not None and u.frfs is None and config_value(cfg, "identify.frf") is None:
        return ("uncertainty: needs closed-loop FRFs: give uncertainty.frfs (FRF files) or an "
                "identify.frf section (sine-dwell logs), which the study leaves out")
    return None


@stage("uncertainty", section="uncertainty", config={"sec": "uncertainty"},
       checks=(_uncertainty_has_frfs,))
def run_uncertainty(sec: UncertaintySection, identify_frf: FrfSet | None = None) -> UncertaintyWeight:
    """W(s) over the FRFs (``uncertainty.fit_weight``): one per file or log, or with ``periods``
    one per period of each periodic log (``identify.frf.period_frfs``)."""
    frfs = ([f for p in sec.frfs for f in period_frfs(p)] if sec.periods
            else _frfs_of(sec.frfs, identify_frf))
    return fit_weight(frfs, **weight_options(sec))


# ---------------------------------------------------------------------------------------------
# the verification plant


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


@stage("plant", when=_plant_present,
       config={"mu_range": "analysis.monte_carlo.worm_friction_mu", "params": "actuator.params",
               "inertia_log": "identify.inertia.log", "measured_with": "identify.frf.measured_with"})
def run_plant(mu_range, params: str, inertia_log: str | None,
              measured_with: MeasuredWithSection | None, actuator: CrseaParams,
              identify_inertia: InertiaFit | None = None,
              identify_frf: FrfSet | None = None) -> WormPlant:
    """The verification plant's worm friction (``analysis.worm_plant``).

    From the identify.inertia result when the study has one (identify -> model ->
    verify), else the parameter set's ``worm_friction_mu``; the range is the study's
    ``analysis.monte_carlo.worm_friction_mu`` when set, else from the plant's mu up; with
    closed-loop FRFs, the drive's delay and lag fitted to them.
    """
    plant = worm_plant(actuator, identify_inertia, tuple(mu_range) if mu_range is not None else None,
                       params_file=params_path(params), inertia_log=inertia_log)
    if identify_frf is None:
        return plant
    fit, notes = _drive_estimate(actuator, measured_with, identify_frf.to_frfs(), plant.worm_friction_mu)
    plant = with_drive_estimate(plant, fit, actuator.drive, notes)
    for w in plant.drive_warnings:
        warn(w, DesignWarning)
    return plant


def _drive_estimate(p, measured_with: MeasuredWithSection | None, frfs, mu: float):
    """(DriveFit or None, notes): the delay and lag fitted to the closed-loop FRFs measured with
    one known controller (``analysis.drive_fit``; the study's ``identify.frf.measured_with``,
    else the first FRF's record, and the FRFs that record the same)."""
    mw = measured_with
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


# ---------------------------------------------------------------------------------------------
# the torque-loop design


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


def sample_time(sec: SynthesisSection, actuator) -> float:
    """The controller's sample time: ``synthesis.discretization.sample_time_s``, else the
    parameter set's ``sample_time_s``."""
    ts = sec.discretization.sample_time_s
    return float(actuator.sample_time_s if ts is None else ts)


def _designed_loop(sec: SynthesisSection, unc: UncertaintySection | None,
                   measured_with: MeasuredWithSection | None, p, weight, frfs, pid, wd: float,
                   wa: float, c_i: float):
    """(FRFs, W, notes) of the loop the design flashes (``synthesis.reloop``): FRFs measured
    with another controller (their logs' record, or ``identify.frf.measured_with``) are carried
    over to the designed one, and W is fitted again on them with the ``uncertainty`` section's
    settings, or (a W file, ``synthesis.uncertainty``) checked against them."""
    if not frfs:
        return frfs, weight, ()
    designed = design_controller(pid, sample_time(sec, p), wd, wa, c_i, p.extended_inertia_kg_m2)
    stated, notes = None, []
    if measured_with is not None:
        stated, notes = stated_controller(measured_with.model_dump(), designed)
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
    if sec.uncertainty is None:
        weight = fit_weight(out, **weight_options(unc))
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


def _synthesis(sec: SynthesisSection, unc: UncertaintySection | None,
               measured_with: MeasuredWithSection | None, params, identify_frf: FrfSet | None,
               uncertainty: UncertaintyWeight | None, plant: WormPlant | None,
               paper: bool) -> TorqueController:
    frfs = identify_frf.to_frfs() if identify_frf is not None else (
        _frfs_of(unc.frfs, None) if unc is not None else None)   # uncertainty.frfs: the README's key
    q = sec.q_filter
    ts = sample_time(sec, params)
    wd, wa = firmware_filters(sec.discretization, ts, params.drive)
    pid, c_i = design_pid_and_ci(sec.pid, params, ts,
                                 plant.worm_friction_mu if plant is not None else None,
                                 sec.discretization, plant.mu_range if plant is not None else None,
                                 sec.margins)
    weight = load_weight(sec.uncertainty) if sec.uncertainty is not None else uncertainty
    frfs, weight, loop_notes = _designed_loop(sec, unc, measured_with, params, weight, frfs, pid,
                                              wd, wa, c_i)
    try:
        ctl = design_torque_controller(
            weight, frfs, pid, params=params, order=q.order, margin_db=q.margin_db,
            use_paper_q=paper or q.source == "paper", ts=ts,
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


def _synthesis_has_weight(cfg: StudyConfig) -> str | None:
    if cfg.synthesis is not None and cfg.synthesis.uncertainty is None and cfg.uncertainty is None:
        return ("synthesis: needs the uncertainty weight W(s): add an 'uncertainty' section or give "
                "synthesis.uncertainty (a W.json file); the study leaves out both")
    return None


def _compares_paper_q(cfg: StudyConfig) -> bool:
    return cfg.synthesis.compare_paper_q and cfg.synthesis.q_filter.source != "paper"


#: what the two syntheses read of the study (the uncertainty section: W's refit on re-looped FRFs)
_SYNTHESIS_CONFIG = {"sec": "synthesis", "unc": "uncertainty",
                     "measured_with": "identify.frf.measured_with"}


@stage("synthesis", section="synthesis", config=_SYNTHESIS_CONFIG, checks=(_synthesis_has_weight,))
def run_synthesis(sec: SynthesisSection, unc: UncertaintySection | None,
                  measured_with: MeasuredWithSection | None, actuator: RseaParams | CrseaParams,
                  identify_frf: FrfSet | None = None, uncertainty: UncertaintyWeight | None = None,
                  plant: WormPlant | None = None) -> TorqueController:
    """PID + Q(s), verified and discretized (``synthesis.qfilter.design_torque_controller``)."""
    return _synthesis(sec, unc, measured_with, actuator, identify_frf, uncertainty, plant, paper=False)


@stage("synthesis.paper_q", section="synthesis", when=_compares_paper_q, config=_SYNTHESIS_CONFIG)
def run_synthesis_paper_q(sec: SynthesisSection, unc: UncertaintySection | None,
                          measured_with: MeasuredWithSection | None,
                          actuator: RseaParams | CrseaParams, identify_frf: FrfSet | None = None,
                          uncertainty: UncertaintyWeight | None = None,
                          plant: WormPlant | None = None) -> TorqueController:
    """The paper's Q(s) = 2500/(s^2 + 70.5 s + 2500) verified on the same W and FRFs."""
    return _synthesis(sec, unc, measured_with, actuator, identify_frf, uncertainty, plant, paper=True)


#: worm-friction points of the sampled-loop check over the plant's range (the study's and the
#: ``synthesize`` command's one grid)
SAMPLED_LOOP_MU_POINTS = 11


@stage("discrete_check", config={"margins": "synthesis.margins", "pid_method": "synthesis.pid.method"})
def run_discrete_check(margins: MarginsSection, pid_method: str, actuator: CrseaParams,
                       plant: WormPlant, synthesis: TorqueController) -> DiscreteCheck:
    """The discrete closed loop of the synthesized design on the actuator's drive
    (``analysis.sampled_loop_check``), with its margins against ``synthesis.margins``.

    Nominal plant: the plant stage's worm friction (the identified one when the
    study identifies the inertia); grid over the plant's worm-friction range.
    """
    ctl = synthesis
    chk = sampled_loop_check(actuator, ctl, plant, tuple(plant.mu_range),
                             n_mu=SAMPLED_LOOP_MU_POINTS, targets=margin_targets(margins))
    for line in chk.margin_shortfalls:
        warn(f"the sampled torque loop on the drive ({actuator.drive.summary()}): {line}; export "
             "refuses it", DesignWarning)
    if not chk.nominal_stable:
        remedy = ("synthesis.pid.method: optimize designs a PID for this plant"
                  if pid_method != "optimize" else
                  "sample faster, lower synthesis.discretization.accel_filter_cutoff_rad_s "
                  f"(now {ctl.discrete.accel_filter_cutoff_rad_s:.4g} rad/s) or lower the "
                  "synthesis.q_filter bandwidth")
        warn(f"the sampled torque loop is UNSTABLE on the study's plant: max |z| = "
             f"{chk.nominal_max_pole_abs:.4f} at worm friction mu = {chk.nominal_mu:g} "
             f"({plant.source.split(':')[0]}), T = {chk.ts_s:g} s, K_P {ctl.pid.KP:.4g}, K_I "
             f"{ctl.pid.KI:.4g}, K_D {ctl.pid.KD:.4g}; export refuses it: {remedy}", DesignWarning)
    elif not chk.all_stable:
        warn(f"the sampled torque loop is unstable for part of the worm-friction range "
             f"[{chk.mu_grid[0]:g}, {chk.mu_grid[-1]:g}] (stable for mu in [{chk.stable_mu_min:.3g}, "
             f"{chk.stable_mu_max:.3g}]; max |z| {max(chk.max_pole_abs):.4f})", DesignWarning)
    return chk


# ---------------------------------------------------------------------------------------------
# the sliding-mode design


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


def _smc_inputs(sec: SmcConfig, use_identified: bool | None, study: str, actuator,
                identify_friction, study_path: Path) -> tuple[SmcConfig, RseaParams]:
    """``(SmcConfig, parameter set)`` of the study's smc section: the study's ``actuator`` set,
    with the identified friction and inertia in the model when the study identifies them
    (``identify.friction`` with ``use_in_design``). The parameter set is an object, never a file."""
    params, fit = actuator, identify_friction
    unc = sec.controller.uncertainty
    if unc.source == "identification":   # the study's schema ensured identify.friction
        sec = sec.model_copy(update={"controller": sec.controller.model_copy(
            update={"uncertainty": unc.model_copy(update=identified_ranges(fit, unc))})})
    if fit is not None and use_identified:
        if type(params).kind != "rsea_params":
            raise ConfigError(f"{study_path}: smc: the parameter set '{params.name}' is not an "
                              "RSEA set (model: rsea); the sliding-mode stage is about the RSEA of "
                              "[JMD11]")
        params = identified_params(params, fit, study)
    return sec, params


#: what the two SMC stages read of the study (use_in_design: which friction the model takes)
_SMC_CONFIG = {"sec": "smc", "use_identified": "identify.friction.use_in_design", "study": "name"}


@stage("smc", section="smc", config=_SMC_CONFIG)
def run_smc(sec: SmcConfig, use_identified: bool | None, study: str,
            actuator: RseaParams | CrseaParams,
            identify_friction: FrictionFit | FrictionMapFit | None = None, *,
            env: StageEnv) -> SmcDesign:
    """Gait-phase boundary layers of the RSEA SMC (``smc.design_smc``) on the study's walk.

    When the study identifies friction (``identify.friction`` with ``use_in_design``),
    the SMC's model uses the identified a1, a2, a3 and inertia instead of the
    parameter set's: the identified set is an object passed to ``design_smc`` (and
    recorded in its result), never a file.
    """
    return design_smc(*_smc_inputs(sec, use_identified, study, actuator, identify_friction,
                                   env.study_path))


@stage("smc.evaluation", section="smc", config=_SMC_CONFIG)
def run_smc_evaluation(sec: SmcConfig, use_identified: bool | None, study: str, smc: SmcDesign,
                       actuator: RseaParams | CrseaParams,
                       identify_friction: FrictionFit | FrictionMapFit | None = None, *,
                       env: StageEnv) -> SmcEvaluation:
    """The SMC design on the design walk and ``smc.gait.held_out_file`` (when given): errors
    and motor saturation per phase (``analysis.smc_trial.evaluate_smc``); warns when the
    motor is at its limit for more than 5 % of a trial."""
    smc_cfg, params = _smc_inputs(sec, use_identified, study, actuator, identify_friction,
                                  env.study_path)
    walks = [("design", smc_cfg.gait.file)]
    if smc_cfg.gait.held_out_file:
        walks.append(("held_out", smc_cfg.gait.held_out_file))
    ev = evaluate_smc(smc, smc_cfg, params, walks)
    for t in ev.saturated():
        warn(f"smc: the motor is at its {t.torque_limit_Nm:g} N m limit for "
             f"{100 * t.saturated_fraction:.1f} % of the {t.role.replace('_', '-')} walk "
             f"{Path(t.gait_file).name} ({100 * t.saturated_fraction_by_phase['swing']:.0f} % of "
             f"swing, {100 * t.saturated_fraction_by_phase['stance']:.0f} % of stance), more than "
             f"{100 * ev.saturation_warn_fraction:g} %: the sliding-mode law assumes an "
             f"unsaturated motor; export refuses it: lower smc.controller.lambda_per_s or the "
             f"gain, or use a motor with more torque", DesignWarning)
    return ev


# ---------------------------------------------------------------------------------------------
# evaluation


@stage("analysis", section="analysis", config={"mc": "analysis.monte_carlo"})
def run_analysis(mc: MonteCarloSection, actuator: RseaParams | CrseaParams,
                 synthesis: TorqueController, plant: WormPlant | None = None, *,
                 env: StageEnv) -> RobustnessReport:
    """Monte Carlo of the synthesized torque loop on the bench (``analysis.monte_carlo``).

    The worm-friction range: ``analysis.monte_carlo.worm_friction_mu`` when the study
    sets it, else the plant stage's (from the identified mu up).
    """
    ctl = synthesis
    mu = (tuple(mc.worm_friction_mu) if mc.worm_friction_mu is not None else
          tuple(plant.mu_range) if plant is not None else tuple(DEFAULT_RANGES["mu"]))
    ranges = {"mu": mu, "ie_scale": tuple(mc.ie_scale),
              "current_lag_s": tuple(mc.current_lag_s) if mc.current_lag_s is not None
              else lag_range(actuator.drive), "friction_scale": tuple(mc.friction_scale)}
    ex = env.run_jobs_kwargs()
    rep = monte_carlo(
        ctl.pid, (list(ctl.discrete.q_num), list(ctl.discrete.q_den)), n_samples=mc.samples,
        seed=mc.seed, ranges=ranges, executor=ex["executor"], max_workers=ex["max_workers"],
        address=ex.get("address"), sine_s=mc.sine_s, walking_s=mc.walking_s,
        params=actuator, firmware=ctl.discrete)
    if rep.n_stable < rep.n_samples:
        warn(f"Monte Carlo: {rep.n_stable}/{rep.n_samples} samples stable "
             f"({100 * rep.fraction_stable:.1f} %, below 100 %) over mu in "
             f"[{ranges['mu'][0]:g}, {ranges['mu'][1]:g}], I_E error "
             f"{ranges['ie_scale'][0]:g}..{ranges['ie_scale'][1]:g}", DesignWarning)
    return rep


@stage("analysis.walking_test", section="analysis.walking_test",
       config={"sec": "analysis.walking_test"})
def run_walking_test(sec: WalkingTestSection, actuator: RseaParams | CrseaParams,
                     synthesis: TorqueController) -> WalkingTest:
    """[TMECH12]'s walking test with a person on the bench (``analysis.walking.study_walking_test``)."""
    rep = study_walking_test(actuator, synthesis, sec)
    for note in rep.diagnostics:
        warn(f"walking test: {note}", DesignWarning)
    return rep


# ---------------------------------------------------------------------------------------------
# running stages in memory, and the sweep


def run_stages(cfg: StudyConfig, study_path: Path, names=None, upstream=None,
               env: StageEnv | None = None, produced: dict | None = None) -> dict[str, Result]:
    """Run the stages ``names`` (default: every stage ``cfg`` has, in order) in memory, each on
    the results before it and ``upstream``; no cache, nothing written (a sweep point's and the
    one-section commands' one loop). ``produced`` is filled as they run (a caller that catches
    a stage's error keeps what ran before it)."""
    names = [s.name for s in REGISTRY.active(cfg)] if names is None else names
    produced = {} if produced is None else produced
    env = env or StageEnv(Path(study_path), executor=executor_of(cfg))
    for name in names:
        produced[name] = REGISTRY[name].call(cfg, {**(upstream or {}), **produced}, env)
    return produced


def run_command_study(raw: dict, command: str) -> dict[str, Result]:
    """A CLI command's one-section study ``raw`` validated (paths relative to the cwd, kept as
    typed: its results name the files as given) and run (:func:`run_stages`)."""
    where = Path.cwd() / f"{command} (the command's flags)"   # names the study in messages
    return run_stages(validate_study(raw, where, Path.cwd(), paths_as_given=True), where)


def executor_of(cfg: StudyConfig) -> dict[str, Any]:
    """``run_jobs`` keyword arguments of the study's executor section."""
    ex = cfg.executor
    return {"executor": ex.kind, "address": ex.address, "max_workers": ex.max_workers,
            "processes": ex.processes}


@dataclasses.dataclass(frozen=True)
class PointJob:
    """One sweep point as a job (plain data: the local pool and a dask cluster run it alike)."""

    study_path: str
    raw: dict
    point: dict
    #: stage -> record of the results the point reuses
    upstream: dict
    stages: tuple[str, ...]


def point_keys(point: dict) -> list[str]:
    """The config key paths a point sets (a ``bench.*`` key: the Monte Carlo range it pins)."""
    return [f"analysis.monte_carlo.{SWEEP_BENCH_KEYS[k.split('.', 1)[1]]}"
            if k.startswith("bench.") else k for k in point]


def point_stages(point: dict, cfg: StudyConfig) -> list[str]:
    """The stages a sweep point re-runs: those whose config it changes, and every stage
    downstream of them (:meth:`~rsea_design.study.graph.Registry.reruns`)."""
    before = [s for s in REGISTRY.active(cfg) if s.name != "sweep"]
    return REGISTRY.reruns(point_keys(point), before)


def run_point(job: PointJob) -> dict:
    """Run one sweep point (a top-level, picklable job); returns the :class:`SweepPoint` as a dict."""
    path = Path(job.study_path)
    raw, bench = apply_point(job.raw, job.point)
    upstream = {n: rebuild(r) for n, r in job.upstream.items()}
    produced: dict[str, Result] = {}
    error = ""
    with collect() as notes:        # in this worker (process or thread) only
        try:
            cfg = validate_study(raw, path)
            env = StageEnv(path, executor=executor_of(cfg),
                           overrides={"bench": bench, "inner_executor": True})
            run_stages(cfg, path, job.stages, upstream, env, produced)
        except RseaError as err:
            error = f"{type(err).__name__}: {err}"
    return SweepPoint(values=dict(job.point), ok=not error, error=error,
                      metrics=point_metrics(produced),
                      warnings=tuple(dict.fromkeys(str(d) for d in notes)),
                      **point_records(produced)).to_dict()


def _sweep_files(cfg: StudyConfig) -> list[str]:
    """Every walk a sweep puts in ``smc.gait.*`` (cache inputs; each checked to exist when the
    study was validated)."""
    out = []
    for key, values in cfg.sweep.parameters.items():
        if key.startswith("smc.gait."):
            out += [input_path(v, None, base_dir=cfg.smc_base_dir) for v in values if isinstance(v, str)]
    return list(dict.fromkeys(out))


def sweep_reruns(cfg: StudyConfig) -> list[str]:
    """The stages any point of the study's sweep re-runs, in order."""
    hit: set[str] = set()
    for point in expand(cfg.sweep.parameters):
        hit.update(point_stages(point, cfg))
    return [s.name for s in REGISTRY.active(cfg) if s.name in hit]


def sweep_key_config(cfg: StudyConfig) -> dict[str, Any]:
    """The config the sweep's points read: the config of every stage they re-run."""
    return {n: REGISTRY[n].config_data(cfg) for n in sweep_reruns(cfg)}


def sweep_jobs(cfg: StudyConfig, study_path: Path, results: dict[str, Result]) -> list[PointJob]:
    """The sweep's points as jobs, each with the records of the results it reuses."""
    raw = read_yaml(study_path)
    upstream = {n: make_record(n, "", r) for n, r in results.items()}
    jobs = []
    for p in expand(cfg.sweep.parameters):
        st = tuple(point_stages(p, cfg))
        jobs.append(PointJob(str(study_path), raw, p,
                             {n: r for n, r in upstream.items() if n not in st}, st))
    return jobs


@stage("sweep", section="sweep", config={"sec": "sweep"}, files=_sweep_files, reads_all=True,
       key_extra=sweep_key_config)
def run_sweep(sec: SweepSection, *, env: StageEnv) -> SweepResult:
    """The ``sweep`` stage: expand the grid and run every point through ``run_jobs``; each point
    re-runs :func:`point_stages` on the results of the stages before it (``env.results``)."""
    cfg = env.cfg
    jobs = sweep_jobs(cfg, env.study_path, env.results)
    ex = env.executor
    out = run_jobs(run_point, jobs, executor=ex["executor"], address=ex["address"],
                   max_workers=ex["max_workers"], processes=ex["processes"],
                   progress=env.jobs_progress("sweep"))
    for d in out:                   # the points' warnings, as the sweep stage's own
        for w in d.get("warnings", ()):
            warn(f"sweep point {d['values']}: {w}", DesignWarning)
    return SweepResult(parameters=tuple(sec.parameters),
                       grid={k: tuple(v) for k, v in sec.parameters.items()},
                       points=tuple(SweepPoint.from_dict(d) for d in out), executor=ex["executor"],
                       stages=tuple(sweep_reruns(cfg)))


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
