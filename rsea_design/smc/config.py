"""The ``smc`` section of a study file (``StudyConfig.smc``), as pydantic v2 models.

The study's loader (:func:`rsea_design.study.schema.validate_study`) validates it and names
errors; the parameter set is the study's ``actuator.params``. Paths (``gait.file``,
``gait.held_out_file``) are relative to the file that names them, resolved once here against
the validation context's ``base_dir`` (the study file's folder; the working directory when
none is given). Units are in the key names.

>>> from rsea_design.resources import data_file
>>> cfg = SmcConfig.model_validate({"gait": {"file": "healthy_young.csv"}},
...                                context={"base_dir": data_file("gait")})
>>> cfg.controller.lambda_per_s, cfg.cost.form, cfg.gait.file == str(data_file("gait/healthy_young.csv"))
(50.0, 'weighted', True)
"""

from __future__ import annotations

import dataclasses
import math
from typing import Annotated, Literal

from pydantic import AfterValidator, BaseModel, ConfigDict, Field, field_validator, model_validator

from .. import limits as _limits
from ..bench.rig import RigSpec, default_rig
from ..limits import input_path
from ..models.rsea import backlash_step_problem

#: a file named by the study, resolved against its folder (:func:`rsea_design.limits.input_path`)
_StudyFile = Annotated[str, AfterValidator(input_path)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class GaitSection(_Strict):
    """``smc.gait``: the walk imposed on the human side."""

    file: _StudyFile
    side: Literal["rt", "lt"] = "rt"
    held_out_file: _StudyFile | None = None
    duration_s: float | None = Field(default=None, gt=0)
    skip_s: float = Field(default=1.0, ge=0, description="settling time left out of the metrics")
    body_mass_kg: float = Field(default=66.3, gt=0)
    height_m: float = Field(default=1.70, gt=0)
    body_weight_N: float | None = Field(default=None, gt=0,
                                        description="None: estimated from the force data")
    grf_fraction: float = Field(default=0.05, gt=0, lt=1)
    likelihood_transition_s: float = Field(default=0.05, gt=0)

    @model_validator(mode="after")
    def _skip_within_duration(self):
        if self.duration_s is not None and self.skip_s >= self.duration_s:
            raise ValueError(f"skip_s: found {self.skip_s:g} s, expected less than duration_s "
                             f"({self.duration_s:g} s): the metrics leave out the first skip_s")
        return self


#: ``smc.rig.plant_scale``: the truth of the plant relative to the controller's model, per
#: parameter; friction may vanish (>= 0), the inertia and the spring may not (> 0)
PLANT_SCALE_LOWER = {"a1": ("ge", 0.0), "a2": ("ge", 0.0), "a3": ("ge", 0.0),
                     "inertia": ("gt", 0.0), "k": ("gt", 0.0)}
#: the largest plant_scale factor (a plant 100 times the model is no design question)
MAX_PLANT_SCALE = 100.0


class ProfileSection(_Strict):
    """Amplitudes [N m] of the per-stride profile ([JMD11] Fig. 8 shape).

    Defaults as the shipped study: a few N m, as [JMD11] assists (its bench test commands a
    1 rad spring deflection); 0.5-1 N m leaves the soft spring nearly undeflected.
    """

    stance_flexion_Nm: float = 2.0
    swing_flexion_Nm: float = 3.0
    swing_extension_Nm: float = 3.0


class FictitiousGainSection(_Strict):
    """[TMECH12] fictitious gain K(s) = (s + a w_B)/(s + w_B)."""

    a: float = Field(default=1.5, gt=1)
    w_b_rad_s: float = Field(default=20.0, gt=0)


class DesiredSection(_Strict):
    """``smc.desired``: the desired output torque."""

    method: Literal["profile", "fictitious_gain"] = "profile"
    profile: ProfileSection = ProfileSection()
    fictitious_gain: FictitiousGainSection = FictitiousGainSection()


class SmcUncertaintySection(_Strict):
    """Relative +- ranges of the controller's model used in the gain bound.

    ``source: configured`` (default) takes the fractions as written. ``source:
    identification`` (a study with ``identify.friction`` only) replaces a1, a2, a3 and the
    inertia by ``coverage`` standard errors of the identified values (relative), never below
    ``min_fraction``; ``k`` keeps its configured fraction (the friction test does not see the
    spring). Standard errors are statistical: they do not cover a model mismatch such as
    the bench's true inertia 15 % above the identified one, which ``min_fraction`` can.
    """

    source: Literal["configured", "identification"] = "configured"
    coverage: float = Field(default=3.0, gt=0, description="identification: standard errors per +- range")
    min_fraction: float = Field(default=0.0, ge=0, lt=1, description="identification: floor of each range")
    a1: float = Field(default=0.2, ge=0, lt=1)
    a2: float = Field(default=0.2, ge=0, lt=1)
    a3: float = Field(default=0.2, ge=0, lt=1)
    inertia: float = Field(default=0.2, ge=0, lt=1)
    k: float = Field(default=0.1, ge=0, lt=1)


class ControllerSection(_Strict):
    """``smc.controller``: sliding surface, reaching margin and gain."""

    lambda_per_s: float = Field(default=50.0, gt=0)
    eta_rad_s2: float = Field(default=20.0, gt=0)
    gain: Literal["bound"] | float = "bound"
    uncertainty: SmcUncertaintySection = SmcUncertaintySection()
    speed_filter_hz: float = Field(default=50.0, gt=0)
    knee_accel_filter_hz: float = Field(
        default=10.0, gt=0, description="at 30 Hz the estimate is the 4096-count encoder's "
        "quantization noise (studies/bae2011_rsea_smc.yaml)")
    sign_width_rad_s: float = Field(default=0.3, ge=0)

    @model_validator(mode="after")
    def _gain_positive(self):
        if not isinstance(self.gain, str) and self.gain <= 0:
            raise ValueError(f"gain: found {self.gain}, expected 'bound' or a number > 0 [rad/s^2]")
        return self


class LayersSection(_Strict):
    """``smc.layers``: bounds of the optimized layers [rad/s] and of the transition [s]."""

    phi_min_rad_s: float = 0.1
    phi_max_rad_s: float = 10.0
    transition_min_s: float = 0.02
    transition_max_s: float = 0.2
    #: the transitions the firmware's law implements (rsea_design.controller.smc_law.SHAPES)
    shape: Literal["smoothstep", "linear"] = "smoothstep"
    swing_thinner: bool = True

    @model_validator(mode="after")
    def _check(self):
        if self.phi_min_rad_s <= 0:
            raise ValueError(f"phi_min_rad_s: found {self.phi_min_rad_s}, expected Phi > 0 rad/s")
        if self.phi_max_rad_s <= self.phi_min_rad_s:
            raise ValueError(f"phi_max_rad_s: found {self.phi_max_rad_s}, expected > "
                             f"phi_min_rad_s = {self.phi_min_rad_s}")
        if not 0 < self.transition_min_s < self.transition_max_s:
            raise ValueError("transition_min_s, transition_max_s: expected 0 < min < max, found "
                             f"{self.transition_min_s}, {self.transition_max_s}")
        return self


class FixedLayers(_Strict):
    """``smc.evaluate``: layers to evaluate as given (no optimization)."""

    phi_swing_rad_s: float
    phi_stance_rad_s: float
    transition_s: float = Field(default=0.1, gt=0)


class RigSection(_Strict):
    """``smc.rig``: overrides of the bench's :class:`~rsea_design.bench.rig.RigSpec`.

    Keys named as the RigSpec fields (None keeps ``default_rig("rsea")``), plus the truth
    of the plant relative to the controller's model, a static friction level, and gearhead
    backlash (``backlash_rad`` > 0: the play between the motor side and an output shaft of
    ``output_inertia_kg_m2`` on a mesh of ``gear_stiffness_Nm_per_rad`` and
    ``gear_damping_ratio``; :func:`rsea_design.models.rsea.backlash_step`).
    """

    sample_time_s: float | None = Field(default=None, ge=_limits.MIN_SAMPLE_TIME_S, le=0.1,
                                        allow_inf_nan=False)
    plant_substeps: int | None = Field(default=None, ge=1, le=_limits.MAX_PLANT_SUBSTEPS)
    encoder_counts_per_rev: float | None = Field(default=None, gt=0,
                                                 description="motor encoder, output side")
    output_encoder_counts_per_rev: float | None = Field(default=None, gt=0,
                                                        description="knee-side encoder")
    angle_noise_std_rad: float | None = Field(default=None, ge=0)
    current_lag_s: float | None = Field(default=None, ge=0)
    delay_samples: int | None = Field(default=None, ge=0, le=5)
    torque_limit_Nm: float | None = Field(default=None, gt=0)
    seed: int | None = Field(default=None, ge=0, le=2**63 - 1)
    static_friction_ratio: float = Field(default=1.0, ge=1.0)
    backlash_rad: float = Field(default=0.0, ge=0.0, description="gearhead play, total, output side")
    output_inertia_kg_m2: float = Field(default=5e-4, gt=0, description="output shaft behind the play")
    gear_stiffness_Nm_per_rad: float = Field(default=2000.0, gt=0, description="gear mesh in contact")
    gear_damping_ratio: float = Field(default=0.1, ge=0, description="of the mesh on the output shaft")
    plant_scale: dict[Literal["a1", "a2", "a3", "inertia", "k"], float] = Field(
        default_factory=lambda: {"inertia": 1.15})

    @field_validator("plant_scale")
    @classmethod
    def _scale_factors(cls, v):
        for name, f in v.items():
            op, lo = PLANT_SCALE_LOWER[name]
            if not (math.isfinite(f) and (f > lo if op == "gt" else f >= lo) and f <= MAX_PLANT_SCALE):
                raise ValueError(f"plant_scale.{name}: found {f!r}, expected a factor "
                                 f"{'>' if op == 'gt' else '>='} {lo:g} and at most "
                                 f"{MAX_PLANT_SCALE:g}")
        return v

    def spec(self) -> RigSpec:
        """The bench: ``default_rig("rsea")`` with this section's RigSpec keys (the one mapping
        of ``smc.rig`` to a :class:`~rsea_design.bench.rig.RigSpec`)."""
        over = {f.name: getattr(self, f.name) for f in dataclasses.fields(RigSpec)
                if f.name in type(self).model_fields and getattr(self, f.name) is not None}
        return dataclasses.replace(default_rig("rsea"), **over)

    def loop_keys(self) -> dict:
        """The rig's keywords of :class:`~rsea_design.smc.simulate.LoopSetup`: those of
        :meth:`spec` and the gear's and static friction's (its defaults are these, of ``RigSection()``)."""
        r = self.spec()
        return dict(sample_time_s=r.sample_time_s, substeps=r.plant_substeps,
                    encoder_counts_per_rev=r.output_encoder_counts_per_rev,
                    motor_encoder_counts_per_rev=r.encoder_counts_per_rev,
                    torque_limit_Nm=r.torque_limit_Nm, current_lag_s=r.current_lag_s,
                    delay_samples=r.whole_delay_samples(),
                    **{k: getattr(self, k) for k in ("static_friction_ratio", "backlash_rad",
                                                     "output_inertia_kg_m2", "gear_stiffness_Nm_per_rad",
                                                     "gear_damping_ratio")})

    @model_validator(mode="after")
    def _check_backlash(self):
        if self.backlash_rad == 0:
            return self
        h = self.spec().substep_s
        problem = backlash_step_problem(self.backlash_rad, self.output_inertia_kg_m2,
                                        self.gear_stiffness_Nm_per_rad, self.gear_damping_ratio, h,
                                        self.static_friction_ratio)
        if problem:
            raise ValueError(problem)
        return self


class CostSection(_Strict):
    """``smc.cost``: weights [1/N m] of RMS errors and chattering per phase, or the limit form."""

    form: Literal["weighted", "constrained"] = "weighted"
    error_swing: float = Field(default=1.0, ge=0)
    error_stance: float = Field(default=1.0, ge=0)
    chatter_swing: float = Field(default=2.0, ge=0)
    chatter_stance: float = Field(default=2.0, ge=0)
    chatter_limit_Nm: float = Field(default=0.005, gt=0)
    penalty: float = Field(default=100.0, gt=0)
    chatter_signal: Literal["output", "input"] = "output"
    cutoff_hz: float = Field(default=20.0, gt=0)


class OptimizerSection(_Strict):
    """``smc.optimizer``: coarse grid, refinement and the dense verification grid."""

    grid_phi: int = Field(default=8, ge=2, le=_limits.MAX_GRID_PHI)
    grid_transition: int = Field(default=3, ge=1, le=_limits.MAX_GRID_TRANSITION)
    refine: Literal["zoom", "nelder-mead", "zoom+nelder-mead", "none"] = "zoom"
    max_evaluations: int = Field(default=60, ge=1, le=_limits.MAX_EVALUATIONS)
    verify_grid_phi: int = Field(default=16, ge=2, le=_limits.MAX_GRID_PHI)
    verify_grid_transition: int = Field(default=3, ge=1, le=_limits.MAX_GRID_TRANSITION)
    pareto_points: int = Field(default=12, ge=2, le=_limits.MAX_PARETO_POINTS)
    threads: int = Field(default=2, ge=1, le=_limits.MAX_THREADS)
    jit: bool = True
    jit_fast_math: bool = False

    @model_validator(mode="after")
    def _grid_size(self):
        for a, b in (("grid_phi", "grid_transition"), ("verify_grid_phi", "verify_grid_transition")):
            n = getattr(self, a) ** 2 * getattr(self, b)
            if n > _limits.MAX_GRID_CANDIDATES:
                raise ValueError(f"{a}^2 x {b} = {n} candidate layers, more than the limit of "
                                 f"{_limits.MAX_GRID_CANDIDATES} walks (rsea_design.limits."
                                 "MAX_GRID_CANDIDATES)")
        return self


class ProtocolSection(_Strict):
    """``smc.protocol``: [JMD11]'s own experiments on the bench (:mod:`rsea_design.smc.protocol`).

    Table 2 as the paper ran it (sec. 4.2): a fixed layer ``phi_fixed_rad_s``, then the same
    width in stance and ``swing_ratio`` times it in swing ([JMD11] prints neither width: both
    are the study's stated choices); the walk slowed to ``speed_km_h``; the Fig. 6 bench test,
    a desired spring deflection of ``sine_amplitude_rad`` at ``sine_frequency_hz`` with the
    walk's knee on the human side, plain sgn against the layers.
    """

    phi_fixed_rad_s: float = Field(gt=0)
    swing_ratio: float = Field(default=0.7, gt=0, lt=1)
    transition_s: float = Field(default=0.1, gt=0)
    speed_km_h: float = Field(default=1.5, gt=0, le=20, description="[JMD11]: treadmill at about 1.5 km/h")
    walk_speed_km_h: float | None = Field(
        default=None, gt=0, le=20, description="the recorded walk's speed; None: estimated from a "
        "GaitPrint file's thigh and shank pitch (rsea_design.smc.gait.walk_speed_m_s)")
    sine_amplitude_rad: float = Field(default=1.0, gt=0, le=10)
    sine_frequency_hz: float = Field(default=1.0, gt=0, le=20)
    gap_k_factors: tuple[float, ...] = Field(
        default=(2.0, 4.0), max_length=4, description="the spring this many times the assumed "
        "k, to measure the errors' gap to Table 2")

    @field_validator("gap_k_factors")
    @classmethod
    def _factors(cls, v):
        if any(not (math.isfinite(f) and 0 < f <= MAX_PLANT_SCALE) for f in v):
            raise ValueError(f"found {list(v)}, expected factors > 0 and at most {MAX_PLANT_SCALE:g}")
        return v


class SmcConfig(_Strict):
    """``smc``: everything of the sliding-mode study."""

    gait: GaitSection
    desired: DesiredSection = DesiredSection()
    controller: ControllerSection = ControllerSection()
    layers: LayersSection = LayersSection()
    evaluate: FixedLayers | None = None
    rig: RigSection = RigSection()
    cost: CostSection = CostSection()
    optimizer: OptimizerSection = OptimizerSection()
    protocol: ProtocolSection | None = None

    @model_validator(mode="after")
    def _check_cutoff(self):
        ts = self.rig.spec().sample_time_s
        nyquist = 0.5 / ts
        if not self.cost.cutoff_hz < nyquist:
            raise ValueError(f"cost.cutoff_hz: found {self.cost.cutoff_hz:g} Hz, expected below "
                             f"the Nyquist frequency {nyquist:g} Hz of rig.sample_time_s = {ts:g} s")
        return self

    @model_validator(mode="after")
    def _check_evaluate(self):
        ev = self.evaluate
        if ev is not None:
            for name in ("phi_swing_rad_s", "phi_stance_rad_s"):
                if getattr(ev, name) <= 0:
                    raise ValueError(f"evaluate.{name}: found {getattr(ev, name)}, expected Phi > 0 rad/s")
            if self.layers.swing_thinner and ev.phi_swing_rad_s > ev.phi_stance_rad_s:
                raise ValueError(
                    f"evaluate: phi_swing_rad_s = {ev.phi_swing_rad_s} > phi_stance_rad_s = "
                    f"{ev.phi_stance_rad_s}, but layers.swing_thinner is true (Phi_SW <= Phi_ST)")
        return self
