"""The study config (``studies/*.yaml``), validated with pydantic before anything runs.

A study is a YAML mapping with the optional sections below; a study leaves out
the stages it does not need. Every section forbids unknown keys, every path is
checked to exist (relative to the study file), numbers carry their unit in the
key name and are range-checked. All problems become a
:class:`~rsea_design.errors.ConfigError` naming the file, the key path and what
was expected, e.g.::

    studies/x.yaml: synthesis.q_filter.margin_db: found -3, expected a number >= 0

Sections and the stage each one drives (in the order the runner runs them):

- ``actuator``: the parameter set (``params: kong2012_crsea`` or a YAML path).
- ``identify``: logs per estimator: ``friction``, ``inertia``, ``spring``, ``frf``.
- ``uncertainty``: the weight W(s) from the closed-loop FRFs.
- ``synthesis``: PID (+ Q filter) and its discretization.
- ``smc``: the sliding-mode design of [JMD11] (:class:`rsea_design.smc.config.SmcConfig`).
- ``analysis``: Monte Carlo on the bench.
- ``report``, ``export``: the HTML report and the firmware header.
- ``sweep``: a grid over config values, each point a job; ``executor``: who runs them.

>>> import pathlib, tempfile
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "s.yaml").write_text("name: demo\\nactuator: {params: kong2012_crsea}\\n")
>>> load_study(d / "s.yaml").actuator.params
'kong2012_crsea'
>>> _ = (d / "bad.yaml").write_text("name: demo\\nactuater: {params: kong2012_crsea}\\n")
>>> load_study(d / "bad.yaml")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
rsea_design.errors.ConfigError: ...bad.yaml: actuater: unknown key (did you mean 'actuator'?)...
"""

from __future__ import annotations

import typing
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import (AfterValidator, WithJsonSchema, BaseModel, ConfigDict, Field, PrivateAttr, ValidationError,
                      ValidationInfo, field_validator, model_validator)

from .. import limits as _limits
from ..errors import ConfigError, did_you_mean
from ..export.target import Target as _Target
from ..limits import MAX_SWEEP_POINTS, input_path, read_yaml
from ..params import available_params, load_params
from ..results import canonical_hash
from ..smc.config import SmcConfig
from .graph import REGISTRY
from .sweep import SWEEP_BENCH_KEYS, apply_point, expand

# ---------------------------------------------------------------------------------------------
# building blocks


#: a path that must exist, resolved relative to the study file
InputPath = Annotated[str, AfterValidator(input_path)]


def _output_name(value: str) -> str:
    if not value or "/" in value or "\\" in value or value in (".", ".."):
        raise ValueError(f"expected a plain file name (written inside the output folder), "
                         f"found {value!r}")
    return value


#: a file name written inside the output folder
OutputName = Annotated[str, AfterValidator(_output_name)]

PositiveFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, validate_default=True)


def _band(v: tuple[float, float]) -> tuple[float, float]:
    lo, hi = v
    if not 0 < lo < hi:
        raise ValueError(f"expected [low, high] with 0 < low < high, found [{lo}, {hi}]")
    return v


Band = Annotated[tuple[float, float], AfterValidator(_band)]


# ---------------------------------------------------------------------------------------------
# sections


class DriveSection(_Section):
    """The drive the firmware runs on, for this study only: each key overrides the parameter
    set's ``drive:`` value (``rsea_design.drive``; provenance ``stated: study key ...``)."""

    delay_samples: float | None = Field(
        None, ge=0, le=100, allow_inf_nan=False,
        description="transport delay from the measurement to the applied command [samples], "
        "fractional allowed")
    current_lag_s: float | None = Field(None, ge=0, le=0.05, allow_inf_nan=False,
                                        description="first-order current-loop time constant [s]")
    encoder_counts_per_rev: PositiveFloat | None = None
    output_encoder_counts_per_rev: PositiveFloat | None = None
    torque_limit_Nm: PositiveFloat | None = None
    derivative_filter_cutoff_rad_s: PositiveFloat | None = None
    accel_filter_cutoff_rad_s: PositiveFloat | None = None


class ActuatorSection(_Section):
    """The actuator's parameter set: a shipped name (``data/params``) or a YAML path."""

    type: Literal["rsea", "crsea"] | None = Field(
        None, description="the actuator model; checked against the parameter set's model")
    params: str = Field(description="parameter-set name (e.g. kong2012_crsea) or path to a YAML file")
    drive: DriveSection | None = Field(
        None, description="the drive for this study (delay_samples, current_lag_s, ...), over the "
        "parameter set's drive: section")

    @model_validator(mode="after")
    def _model_matches(self):
        if self.type is not None:
            kind = {"rsea_params": "rsea", "crsea_params": "crsea"}[type(load_params(self.params)).kind]
            if kind != self.type:
                raise ValueError(f"type: found {self.type!r}, but the parameter set '{self.params}' "
                                 f"is of model {kind!r}")
        return self

    @field_validator("params")
    @classmethod
    def _known(cls, v: str, info: ValidationInfo) -> str:
        names = available_params()
        if v in names:
            return v
        if v.endswith((".yaml", ".yml")):
            return input_path(v, info)
        raise ValueError(f"unknown parameter set {v!r}{did_you_mean(v, names)}; expected one of "
                         f"{', '.join(names)} or a path to a .yaml file")


class FrictionSection(_Section):
    """Friction (a1, a2, a3) and inertia from a friction-test log, or a steady-state map.

    ``log`` is a friction-test log, or a folder of constant-speed runs (Maxon EPOS
    Studio exports, one speed per file) fitted as a steady-state friction map with the
    optional Stribeck term (no inertia from a map).
    """

    log: InputPath | list[InputPath] = Field(description="a friction-test log; or a map: a folder "
                                             "or list of EPOS runs, or 'import epos' MAP.json")
    method: Literal["simulation", "regression"] = "simulation"
    stribeck: bool = Field(True, description="maps only: try the Stribeck law")
    use_in_design: bool = Field(
        True, description="the SMC stage uses the identified a1, a2, a3 and inertia")


class TwoMassSection(_Section):
    """Rigid level, anti-resonance and resonance of a compliant drive (open-loop log or FRF;
    default band: up to twice the first resonance)."""

    log: InputPath
    input_gain: PositiveFloat | None = Field(
        None, description="N m per unit of the logged input (e.g. a torque constant)")
    band_rad_s: Band | None = None
    coherence_min: float = Field(0.8, ge=0, le=1)
    input: str | None = Field(None, description="input column of a log (default tau_m)")
    output: str | None = Field(None, description="output column of a log (default theta_m)")


class InertiaSection(TwoMassSection):
    """Extended inertia I_E from an open-loop log (multisine / chirp) or an FRF file."""

    viscous: bool = Field(False, description="fit 1/(I_E s^2 + b s) instead of 1/(I_E s^2)")


class SpringSection(_Section):
    """Spring constant k from a spring-test log (ratios: these keys, else the actuator's)."""

    log: InputPath
    n_worm: PositiveFloat | None = Field(None, description="worm ratio N_W (cRSEA)")
    n_spur: PositiveFloat | None = Field(None, description="spur ratio N_S (cRSEA)")
    model: Literal["rsea", "crsea"] | None = Field(None, description="when nothing gives it")


class MeasuredWithSection(_Section):
    """The controller the closed-loop FRFs were measured with, when their logs do not record
    it (``pid_*``/``rig_*`` metadata; a statement here wins over the record, with a warning
    when they disagree). A value left out is the toolkit firmware's at the design's sample
    time (noted in the synthesis result)."""

    kp: float = Field(allow_inf_nan=False, description="K_P of the measurement's PID [1]")
    ki_per_s: float = Field(ge=0, allow_inf_nan=False, description="K_I [1/s]")
    kd_s: float = Field(ge=0, allow_inf_nan=False, description="K_D [s]")
    inertia_compensation: float | None = Field(
        None, ge=0, le=1, allow_inf_nan=False,
        description="c_I of the measurement's inertia cancellation; default 1 ([TMECH12] eq. 11)")
    extended_inertia_kg_m2: PositiveFloat | None = Field(
        None, description="I_E the measurement's cancellation used; default the parameter set's")
    sample_time_s: float | None = Field(
        None, ge=_limits.MIN_SAMPLE_TIME_S, le=0.1, allow_inf_nan=False,
        description="the measurement controller's sample time [s]; default the design's")
    derivative_filter_cutoff_rad_s: float | None = Field(
        None, ge=0, allow_inf_nan=False,
        description="its derivative low-pass [rad/s] (0: none); default the design's")
    accel_filter_cutoff_rad_s: float | None = Field(
        None, ge=0, allow_inf_nan=False,
        description="its acceleration low-pass [rad/s] (0: none); default the design's")
    accel_filter_damping: PositiveFloat | None = Field(
        None, description="its acceleration low-pass damping; default the design's (0.7)")


class FrfSection(_Section):
    """Closed-loop FRFs (sine dwell) of the PID loop, one log per excitation amplitude."""

    logs: list[InputPath] = Field(min_length=1)
    measured_with: MeasuredWithSection | None = Field(
        None, description="the controller the FRFs were measured with (default: as their logs "
        "record it); the synthesis carries the FRFs over to the designed controller")
    input: str | None = Field(None, description="input column (default: metadata, tau_m)")
    output: str | None = Field(None, description="output column (default: metadata, theta_m)")
    nperseg: int | None = Field(None, ge=1, description="Welch segment length [samples]")
    period_samples: int | None = Field(None, description="samples per period (multisine)")
    drop_last: bool = Field(False, description="drop the last period (multisine)")


class IdentifySection(_Section):
    """Logs per estimator; leave out what the study does not identify."""

    friction: FrictionSection | None = None
    inertia: InertiaSection | None = None
    two_mass: TwoMassSection | None = None
    spring: SpringSection | None = None
    frf: FrfSection | None = None


class UncertaintySection(_Section):
    """W(s) bounding |G_i/G_nom - 1| of the closed-loop FRFs."""

    frfs: list[InputPath] | None = Field(
        None, description="FRF files or logs; default: the FRFs estimated by identify.frf")
    periods: bool = Field(False, description="frfs are periodic logs: one FRF per period")
    # a number (YAML's bare 1 too), 'mean' or a file (the validator below); the JSON Schema says so
    nominal: Annotated[str | None, WithJsonSchema({"type": ["string", "number", "null"]})] = Field(
        None, description="1 (G_RO = 1, ideal worm; default), a number, mean (the FRFs'; default "
        "with periods), an FRF file or a .json/.yaml {num, den}")
    order: int | Literal["auto"] = 2
    margin_db: float = Field(0.0, ge=0, le=_limits.MAX_WEIGHT_MARGIN_DB, allow_inf_nan=False,
                             description="safety margin added on top of the envelope [dB]")
    weighting: Literal["small-gain", "uniform"] = Field("small-gain", description="fit weighting")

    @field_validator("nominal", mode="before")
    @classmethod
    def _nominal_str(cls, v, info: ValidationInfo):
        if v is None or not isinstance(v, (str, int, float)) or isinstance(v, bool):
            return v    # None, or refused as not a string
        try:
            return "1" if float(v) == 1 else str(float(v))
        except ValueError:
            return "mean" if v.strip().lower() == "mean" else input_path(v, info)

    @field_validator("order")
    @classmethod
    def _order(cls, v):
        if v != "auto" and not 1 <= v <= 6:
            raise ValueError(f"found {v}; expected an integer 1 to 6 or 'auto'")
        return v

    @model_validator(mode="after")
    def _periods_need_logs(self):
        if self.periods and not self.frfs:
            raise ValueError("periods: true needs frfs (the periodic logs to split), found none")
        return self


class PidSection(_Section):
    """PID gains: by pole placement from K_P or K_D (the paper), given, or optimized.

    ``optimize`` (``rsea-design synthesize --pid optimize``): the widest closed-loop
    bandwidth under damping, high-frequency gain and the motor's continuous torque for a
    1 Hz, 1 N m sine, verified on the sampled loop of the study's plant (the identified
    worm friction when the study identifies the inertia).
    """

    method: Literal["poles", "fixed", "optimize"] = "poles"
    inertia_compensation: Annotated[float, Field(ge=0.0, le=1.0, allow_inf_nan=False)] | Literal["optimize"] = Field(
        1.0, description="c_I, the firmware's inertia-cancellation gain in [0, 1] (1: [TMECH12] "
        "eq. 11, the whole I_E); 'optimize' (method optimize only): the one of "
        "0, 0.25, 0.5, 0.75, 1 whose PID is widest under the margin targets")
    poles_rad_s: tuple[PositiveFloat, PositiveFloat] = (10.0, 10.0)
    kp: float | None = Field(5.0, allow_inf_nan=False, description="K_P [1]")
    kd_s: PositiveFloat | None = Field(None, description="K_D [s]")
    ki_per_s: PositiveFloat | None = Field(None, description="K_I [1/s] (method 'fixed')")

    @model_validator(mode="after")
    def _consistent(self):
        if self.method == "fixed":
            if None in (self.kp, self.kd_s, self.ki_per_s):
                raise ValueError("method 'fixed' needs kp, kd_s and ki_per_s")
        elif self.method == "optimize":
            given = [k for k in ("kp", "kd_s", "ki_per_s", "poles_rad_s") if k in self.model_fields_set]
            if given:
                raise ValueError(f"method 'optimize' chooses the gains itself; drop {', '.join(given)}")
        elif self.kd_s is not None and "kp" in self.model_fields_set and self.kp is not None:
            raise ValueError("method 'poles' takes one of kp and kd_s, found both")
        if self.inertia_compensation == "optimize" and self.method != "optimize":
            raise ValueError("inertia_compensation: 'optimize' chooses c_I with the PID (method "
                             "'optimize'); give a number in [0, 1] for method "
                             f"'{self.method}'")
        return self


class QFilterSection(_Section):
    """Q(s) of the outer (DOB-like) loop, optimized under |W Q| <= 10^(-margin/20)."""

    source: Literal["optimize", "paper"] = Field(
        "optimize", description="'paper': the paper's 2500/(s^2 + 70.5 s + 2500), verified only")
    order: int = Field(2, ge=2, le=4)
    margin_db: float = Field(15.0, ge=0, le=40, allow_inf_nan=False)
    band_rad_s: Band = (0.1, 30.0)
    starts: int = Field(6, ge=1, le=50)
    max_q_peak_db: float = Field(1.0, ge=0, le=20, allow_inf_nan=False)
    weight_dip_tolerance_db: float = Field(
        3.0, ge=0, le=60, allow_inf_nan=False,
        description="refuse a W(s) whose magnitude falls below the uncertainty envelope, "
        "interpolated between the measured lines (linear in log-magnitude against log-frequency), "
        "by more than this [dB]")
    constrain: Literal["both", "weight", "frf"] = Field(
        "both", description="what the margin is imposed and verified against: W(s), the measured "
        "FRFs pointwise, or both (``rsea-design synthesize --constrain``)")


class DiscretizationSection(_Section):
    """Discretization of Q and the PID at the controller's sample time, and the firmware's
    filters (``rsea-design synthesize --derivative-filter``, ``--accel-filter``)."""

    sample_time_s: float | None = Field(
        None, ge=_limits.MIN_SAMPLE_TIME_S, le=0.1, allow_inf_nan=False,
        description="controller sample time [s]; default the parameter set's sample_time_s")
    method: Literal["matched", "tustin", "zoh"] = "matched"
    derivative_filter_cutoff_rad_s: PositiveFloat | None = Field(
        None, description="first-order low-pass of the PID's derivative term in the firmware "
        "[rad/s]; default the bench firmware's (3000 rad/s)")
    accel_filter_cutoff_rad_s: PositiveFloat | None = Field(
        None, description="cut-off of the firmware's acceleration-estimate low-pass [rad/s], "
        "below pi/T; default the bench firmware's 3000 rad/s, at most a quarter of the Nyquist "
        "frequency pi/(4T) (785 rad/s at 1 kHz)")
    prewarp_rad_s: PositiveFloat | None = Field(
        None, description="Tustin prewarp frequency of Q [rad/s], below pi/T (method tustin; "
        "``rsea-design synthesize --prewarp``)")


class MarginsSection(_Section):
    """Targets for the margins of the sampled loop on the drive, broken at the motor command
    (``rsea_design.analysis.margins``): ``pid: optimize`` treats them as constraints, the
    discrete check warns and export refuses a design below them."""

    delay_margin_samples: float = Field(1.0, ge=0, le=100, allow_inf_nan=False,
                                        description="extra transport delay the loop survives [samples]")
    gain_margin_db: float = Field(6.0, ge=0, le=60, allow_inf_nan=False, description="[dB]")
    phase_margin_deg: float = Field(30.0, ge=0, le=90, allow_inf_nan=False, description="[deg]")
    peak_sensitivity_db: float = Field(6.0, gt=0, le=40, allow_inf_nan=False,
                                       description="largest |1/(1 + L)| [dB]")


class SynthesisSection(_Section):
    """Torque controller of the compact RSEA [TMECH12]: PID + Q, discretized."""

    uncertainty: InputPath | None = Field(
        None, description="W.json (rsea-design uncertainty --json); default: the uncertainty stage")
    pid: PidSection = PidSection()
    q_filter: QFilterSection = QFilterSection()
    discretization: DiscretizationSection = DiscretizationSection()
    margins: MarginsSection = MarginsSection()
    compare_paper_q: bool = Field(
        True, description="also verify the paper's Q on the same W and FRFs (stage synthesis.paper_q)")


#: the default firmware target (the [TMECH12] board's class)
_TARGET = _Target()


def _range(lo_min: float, hi_max: float):
    def check(v: tuple[float, float]) -> tuple[float, float]:
        lo, hi = v
        if not lo_min <= lo <= hi <= hi_max:
            raise ValueError(f"expected [low, high] with {lo_min:g} <= low <= high <= {hi_max:g}, "
                             f"found [{lo:g}, {hi:g}]")
        return v
    return AfterValidator(check)


class MonteCarloSection(_Section):
    """Monte Carlo of the torque loop on the nonlinear sampled bench (uniform draws)."""

    samples: int = Field(200, ge=1, le=_limits.MAX_MONTE_CARLO_SAMPLES)
    seed: int = Field(0, ge=0)
    worm_friction_mu: Annotated[tuple[float, float], _range(0.0, 1.0)] | None = Field(
        None, description="range of the worm friction mu; default from the verification plant's "
        "mu (identified from the effective inertia when the study identifies it) up by 0.1")
    ie_scale: Annotated[tuple[float, float], _range(0.1, 10.0)] = Field(
        (0.8, 1.2), description="error of the controller's I_E: true / modelled")
    current_lag_s: Annotated[tuple[float, float], _range(0.0, 0.05)] | None = Field(
        None, description="range of the current-loop lag [s]; default 0.4 to 2.4 times the "
        "drive's (2e-5 to 1.2e-4 s on kong2012_crsea's 50 us)")
    friction_scale: Annotated[tuple[float, float], _range(0.0, 100.0)] = (0.5, 2.0)
    sine_s: float = Field(2.0, gt=0, le=120, description="length of the sine trial [s]")
    walking_s: float = Field(4.0, gt=0, le=120, description="length of the walking trial [s]")


class WalkingTestSection(_Section):
    """[TMECH12]'s walking test with a person on the bench (``rsea_design.analysis.walking``):
    the PID alone, with the paper's Q and with the synthesized Q, the same PID gains."""

    person: str = Field("winter_70kg", pattern=r"^[A-Za-z0-9_]+$",
                        description="a shipped person (rsea_design/data/person/<name>.yaml)")
    duration_s: float = Field(60.0, ge=10.0, le=600.0, description="length of the walk on the bench [s]")
    worm_friction_mu: float | None = Field(
        None, ge=0.0, le=1.0, description="the plant's worm friction; default 1.4 x the "
        "self-locking threshold tan(lead angle) (a worm that self-locks, as [TMECH12] says)")
    directional_worm: bool = Field(True, description="the worm's two directions (self-locking)")
    seed: int = Field(0, ge=0)


class AnalysisSection(_Section):
    """Robustness analysis of the synthesized design."""

    monte_carlo: MonteCarloSection = MonteCarloSection()
    walking_test: WalkingTestSection | None = None


class ReportSection(_Section):
    """The self-contained HTML report."""

    title: str | None = None
    figures: bool = True
    formats: list[Literal["png", "svg"]] = ["png", "svg"]


class ExportSection(_Section):
    """The firmware header (and optionally the C controller step)."""

    header: OutputName = "rsea_gains.h"
    source: OutputName | None = Field(
        None, description="also write the C controller step (e.g. rsea_controller.c and its .h)")
    precision: Literal["float", "double"] = "float"
    controller: Literal["torque_loop", "smc"] | None = Field(
        None, description="which design to export; default: the torque loop when the study "
                          "has a synthesis section, else the SMC")
    verify: bool = Field(False, description="compile the C step and compare it with Python")

    @model_validator(mode="after")
    def _names(self):
        if not self.header.endswith(".h"):
            raise ValueError(f"header: found {self.header!r}, expected a file name ending in .h")
        if self.source is not None and not self.source.endswith(".c"):
            raise ValueError(f"source: found {self.source!r}, expected a file name ending in .c")
        return self


class TargetSection(_Section):
    """The firmware's processor, for ``rsea-design export --verify --target`` (which reads it
    from results.json's config): the exported step runs on it emulated, and its worst step
    must fit ``max_share`` of the sample period at the stated clock and CPI range."""

    core: Literal["cortex-m3"] = Field(_TARGET.core, description="the processor core")
    clock_hz: float = Field(_TARGET.clock_hz, gt=0, le=2e9, description="core clock [Hz]")
    fpu: bool = Field(_TARGET.fpu, description="a floating-point unit (a Cortex-M3 has none: "
                                                "false; the build is soft-float)")
    flash_bytes: int = Field(_TARGET.flash_bytes, gt=0, le=1 << 30, description="flash [B]")
    ram_bytes: int = Field(_TARGET.ram_bytes, gt=0, le=1 << 30, description="RAM [B]")
    cpi: Annotated[tuple[float, float], _range(0.1, 20.0)] = Field(
        _TARGET.cpi, description="cycles per instruction [low, high] for the time estimate")
    max_share: float = Field(_TARGET.max_share, gt=0, le=1, description="largest share of the "
                             "sample period the worst step may take (refused above it at the "
                             "lowest CPI, a warning at the highest)")

    @model_validator(mode="after")
    def _no_fpu(self):
        if self.fpu:
            raise ValueError(f"fpu: found true, expected false (a {self.core} has no FPU)")
        return self


class ExecutorSection(_Section):
    """Who runs independent jobs (sweep points, Monte Carlo samples)."""

    kind: Literal["local", "dask"] = "local"
    address: str | None = Field(None, description="dask scheduler address; none: a LocalCluster")
    max_workers: int = Field(2, ge=1, le=256)
    processes: bool = Field(True, description="dask LocalCluster only: workers as processes "
                                              "(default) or threads of this process")


class SweepSection(_Section):
    """A grid over config values; each point runs the stages after identification.

    ``parameters`` maps dotted key paths of this study (``synthesis.q_filter.margin_db``,
    ``smc.rig.backlash_rad``) or of the bench (``bench.worm_friction_mu``) to lists of
    values; the grid is their Cartesian product.
    """

    parameters: dict[str, list[Any]] = Field(min_length=1)

    @field_validator("parameters")
    @classmethod
    def _nonempty(cls, v):
        for k, vals in v.items():
            if not vals:
                raise ValueError(f"{k}: expected a non-empty list of values")
        return v


#: section name -> model, in the order the stages run
SECTIONS: dict[str, type[BaseModel]] = {
    "actuator": ActuatorSection,
    "identify": IdentifySection,
    "uncertainty": UncertaintySection,
    "synthesis": SynthesisSection,
    "smc": SmcConfig,
    "analysis": AnalysisSection,
    "report": ReportSection,
    "export": ExportSection,
    "sweep": SweepSection,
    "executor": ExecutorSection,
}


class StudyConfig(_Section):
    """A whole study; every stage section is optional."""

    name: str | None = Field(None, min_length=1, description="default: the study file's name")
    description: str = ""
    actuator: ActuatorSection | None = None
    identify: IdentifySection | None = None
    uncertainty: UncertaintySection | None = None
    synthesis: SynthesisSection | None = None
    smc: SmcConfig | None = None
    analysis: AnalysisSection | None = None
    report: ReportSection | None = None
    export: ExportSection | None = None
    target: TargetSection | None = None
    sweep: SweepSection | None = None
    executor: ExecutorSection = ExecutorSection()

    _base_dir: str = PrivateAttr(default=".")

    @property
    def smc_base_dir(self) -> str:
        """The study file's folder (relative paths of the smc section resolve against it)."""
        return self._base_dir


# ---------------------------------------------------------------------------------------------
# loading and error messages


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the (sub)model reached by following ``loc`` from ``model``."""
    cur: Any = model
    for part in loc:
        if not (isinstance(cur, type) and issubclass(cur, BaseModel)):
            return []
        f = cur.model_fields.get(str(part))
        if f is None:
            return []
        cur = _model_in(f.annotation)
    if isinstance(cur, type) and issubclass(cur, BaseModel):
        return list(cur.model_fields)
    return []


def _model_in(tp: Any):
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return tp
    for a in typing.get_args(tp):
        m = _model_in(a)
        if m is not None:
            return m
    return None


def _keypath(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        elif str(part).startswith(("function-", "union[", "literal[", "json-or-python")) or \
                part in ("int", "float", "str", "bool", "tuple", "list", "dict", "none",
                         "function-after[input_path(), str]"):
            continue
        else:
            out += ("." if out else "") + str(part)
    return out


def _clean_loc(loc: tuple) -> tuple:
    """Drop pydantic's union-member tags (``int``, ``literal['auto']``, ...) from a location."""
    keep = []
    for part in loc:
        s = str(part)
        if isinstance(part, str) and ("[" in s or s in ("int", "float", "str", "bool", "tuple",
                                                         "list", "dict", "none")):
            continue
        keep.append(part)
    return tuple(keep)


def _describe(err: dict, model: type[BaseModel]) -> tuple[str, str]:
    """(key path, message) for one pydantic error."""
    loc = _clean_loc(tuple(err.get("loc", ())))
    key = _keypath(loc) or "(top level)"
    typ = err.get("type", "")
    found = err.get("input")
    if typ == "extra_forbidden":
        fields = _fields_at(model, loc[:-1])
        word = str(loc[-1]) if loc else ""
        return key, (f"unknown key{did_you_mean(word, fields)}; expected one of "
                     f"{', '.join(fields)}" if fields else f"unknown key{did_you_mean(word, fields)}")
    if typ == "missing":
        return key, "missing (required)"
    msg = err.get("msg", "")
    for prefix in ("Value error, ", "Assertion failed, "):
        if msg.startswith(prefix):
            msg = msg[len(prefix):]
    if msg.startswith("Input should be "):
        msg = "expected " + msg[len("Input should be "):]
    elif msg.startswith("Input "):
        msg = "expected the input " + msg[len("Input "):]
    if typ.startswith("value_error") or "not found" in msg or msg.startswith("expected ["):
        return key, msg
    shown = found if not isinstance(found, (dict, list)) or len(repr(found)) < 60 else type(found).__name__
    return key, f"found {shown!r}, {msg}"


def _merge(msgs: list[str]) -> str:
    """One message from the alternatives of a union ("found 'x', expected A" + "..., expected B")."""
    if len(msgs) == 1:
        return msgs[0]
    found = {m.split(", expected ")[0] for m in msgs if m.startswith("found ") and ", expected " in m}
    if len(found) == 1 and all(", expected " in m for m in msgs):
        alts = [m.split(", expected ", 1)[1] for m in msgs]
        return f"{found.pop()}, expected " + " or ".join(alts)
    return "; ".join(msgs)


def config_error(path: str | Path, err: ValidationError, model: type[BaseModel] = StudyConfig,
                 prefix: str = "") -> ConfigError:
    """Turn a pydantic ``ValidationError`` into one ConfigError naming file, key path, expectation."""
    by_key: dict[str, list[str]] = {}
    for e in err.errors():
        key, msg = _describe(e, model)
        key = f"{prefix}{key}" if prefix else key
        if msg not in by_key.setdefault(key, []):
            by_key[key].append(msg)
    lines = [f"{key}: {_merge(msgs)}" for key, msgs in by_key.items()]
    first, rest = lines[0], lines[1:]
    text = f"{path}: {first}"
    if rest:
        text += f" (and {len(rest)} more: " + "; ".join(rest[:4]) + ("; ..." if len(rest) > 4 else "") + ")"
    return ConfigError(text)


def _validate_smc(path: Path, raw: Any, base_dir: Path) -> SmcConfig:
    """A (sweep point's) ``smc`` section, validated as the study's (paths against ``base_dir``)."""
    try:
        return SmcConfig.model_validate(raw if raw is not None else {},
                                        context={"base_dir": str(base_dir)})
    except ValidationError as err:
        raise config_error(path, err, SmcConfig, prefix="smc.") from None


def _check_dependencies(path: Path, cfg: StudyConfig) -> None:
    def need(cond: bool, msg: str):
        if not cond:
            raise ConfigError(f"{path}: {msg}")

    # what each stage reads, from its signature (the stage graph: rsea_design.study.graph)
    problems = REGISTRY.problems(cfg)
    need(not problems, problems[0] if problems else "")
    if cfg.export is not None:
        need(cfg.synthesis is not None or cfg.smc is not None,
             "export: needs a design to export: a 'synthesis' or an 'smc' section, which the "
             "study leaves out")
        if cfg.export.controller == "torque_loop":
            need(cfg.synthesis is not None, "export.controller: 'torque_loop' needs the "
                                            "'synthesis' section, which the study leaves out")
        if cfg.export.controller == "smc":
            need(cfg.smc is not None, "export.controller: 'smc' needs the 'smc' section, which "
                                      "the study leaves out")
    if cfg.sweep is not None:
        need(cfg.synthesis is not None or cfg.smc is not None,
             "sweep: needs a 'synthesis' or an 'smc' section to vary, which the study leaves out")
        _check_sweep_size(path, cfg.sweep.parameters)
        for key in cfg.sweep.parameters:
            _check_sweep_key(path, cfg, key)
        if cfg.smc is not None:
            _check_smc_sweep_points(path, cfg, Path(cfg.smc_base_dir))


def _check_sweep_key(path: Path, cfg: StudyConfig, key: str) -> None:
    parts = key.split(".")
    if parts[0] == "bench":
        keys = tuple(SWEEP_BENCH_KEYS)
        if len(parts) != 2 or parts[1] not in keys:
            word = parts[1] if len(parts) > 1 else ""
            raise ConfigError(f"{path}: sweep.parameters.{key}: unknown bench setting"
                              f"{did_you_mean(word, keys)}; expected one of "
                              + ", ".join(f"bench.{k}" for k in keys))
        if cfg.analysis is None:
            raise ConfigError(f"{path}: sweep.parameters.{key}: a bench setting only changes the "
                              f"Monte Carlo, which needs an 'analysis' section the study leaves out")
        return
    roots = ("uncertainty", "synthesis", "analysis", "smc", "bench")
    if parts[0] not in roots[:-1]:
        raise ConfigError(f"{path}: sweep.parameters.{key}: expected a key path under "
                          f"{', '.join(roots[:-1])} or bench{did_you_mean(parts[0], roots)}")
    if getattr(cfg, parts[0]) is None:
        raise ConfigError(f"{path}: sweep.parameters.{key}: varies the '{parts[0]}' section, which "
                          "the study leaves out")
    smc = parts[0] == "smc"
    for i, part in enumerate(parts):
        fields = _fields_at(StudyConfig, tuple(parts[:i]))
        if not fields and i > 1 and smc:
            break                             # inside a mapping (rig.plant_scale): checked per point
        if part not in fields:
            raise ConfigError(f"{path}: sweep.parameters.{key}: unknown key '{part}'"
                              f"{did_you_mean(part, fields)}; expected one of {', '.join(fields)}")


def sweep_size(parameters: dict[str, list]) -> int:
    """Points of a sweep grid: the product of the value counts (without building the grid).

    >>> sweep_size({"a": [1, 2, 3], "b": [1, 2]})
    6
    """
    n = 1
    for vals in parameters.values():
        n *= max(len(vals), 1)
    return n


def _check_sweep_size(path: Path, parameters: dict[str, list]) -> None:
    n = sweep_size(parameters)
    if n > MAX_SWEEP_POINTS:
        counts = " x ".join(str(len(v)) for v in parameters.values())
        raise ConfigError(f"{path}: sweep.parameters: {counts} = {n} points, more than the limit "
                          f"of {MAX_SWEEP_POINTS} (rsea_design.limits.MAX_SWEEP_POINTS); split the "
                          "sweep into several studies")


def _check_smc_sweep_points(path: Path, cfg: StudyConfig, base: Path) -> None:
    """Validate the smc section of every sweep point that sets ``smc.*`` keys, at load time.

    Linear in the points, which :data:`rsea_design.limits.MAX_SWEEP_POINTS` bounds (checked
    from the value counts before the grid is built).
    """
    params = {k: v for k, v in cfg.sweep.parameters.items() if k.startswith("smc.")}
    _check_sweep_size(path, params)
    for point in expand(params) if params else ():
        raw, _ = apply_point({"smc": cfg.smc.model_dump(mode="json")}, point)
        try:
            _validate_smc(path, raw["smc"], base)
        except ConfigError as err:
            where = ", ".join(f"{k} = {v}" for k, v in point.items())
            msg = str(err).removeprefix(f"{path}: ")
            raise ConfigError(f"{path}: sweep point ({where}): {msg}") from None


def validate_study(raw: dict, path: str | Path, base_dir: str | Path | None = None,
                   paths_as_given: bool = False) -> StudyConfig:
    """Validate a study mapping; ``path`` names it in errors, paths resolve against ``base_dir``
    (``paths_as_given``: checked there, kept as written: a command's study, base_dir the cwd)."""
    path = Path(path)
    base = Path(base_dir) if base_dir is not None else path.parent
    try:
        cfg = StudyConfig.model_validate(raw, context={"base_dir": str(base),
                                                       "paths_as_given": paths_as_given})
    except ValidationError as err:
        raise config_error(path, err) from None
    if cfg.sweep is not None:      # before any point is looked at
        _check_sweep_size(path, cfg.sweep.parameters)
    cfg._base_dir = str(base.resolve())
    if cfg.name is None:
        cfg = cfg.model_copy(update={"name": path.stem})
        cfg._base_dir = str(base.resolve())
    if cfg.smc is not None and cfg.smc.controller.uncertainty.source == "identification":
        fr = cfg.identify.friction if cfg.identify is not None else None
        if fr is None or not fr.use_in_design:
            raise ConfigError(
                f"{path}: smc.controller.uncertainty.source: 'identification' needs the "
                "study's identify.friction with use_in_design: true (the ranges are around "
                "the identified values), found "
                + ("no identify.friction" if fr is None else "use_in_design: false"))
    _check_dependencies(path, cfg)
    if cfg.sweep is not None:
        _check_sweep_values(path, raw, base)
    return cfg


def _check_sweep_values(path: Path, raw: dict, base: Path) -> None:
    """Each value of each sweep key outside ``smc`` (checked per point above), set into the
    study, validates as the study does: a bad value, NaN or a path is refused before the first
    point runs. Linear in the values (one validation each)."""
    for key, values in raw["sweep"]["parameters"].items():
        if key.startswith("smc."):
            continue
        for value in values:
            point, _ = apply_point(raw, {key: value})
            try:
                StudyConfig.model_validate(point, context={"base_dir": str(base)})
            except ValidationError as err:
                msg = str(config_error(path, err)).removeprefix(f"{path}: ")
                raise ConfigError(f"{path}: sweep.parameters.{key}: value {value!r}: {msg}") from None


def load_study(path: str | Path) -> StudyConfig:
    """Read and validate a study file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The study YAML; relative paths inside it are relative to its folder.

    Returns
    -------
    StudyConfig
        The validated config (paths resolved to absolute ones).

    Raises
    ------
    ConfigError
        Naming the file, the key path and what was expected.
    """
    return validate_study(read_yaml(path), path)
