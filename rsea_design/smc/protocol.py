"""[JMD11]'s own experiments on the bench, beside the optimizer's (``smc.protocol``).

* **Table 2 as the paper ran it** (sec. 4.2: "the thickness of the boundary layer is reduced
  only in the swing phases and remains the same in the stance phase"): a fixed layer Phi_F,
  then the varying layer Phi_ST = Phi_F, Phi_SW = ``swing_ratio`` Phi_F, on the design walk
  and on the walk slowed to the paper's 1.5 km/h. The optimizer's Table 2 (two optima under
  one chattering limit, :func:`rsea_design.smc.design_smc`) is another protocol.
* **Fig. 6's bench test**: a desired spring deflection of 1 rad at 1 Hz (tau_d = k_hat
  sin(2 pi f t)) with the walk's knee on the human side, plain sgn ([JMD11] eq. 21) against
  the fixed layer and the optimized layers; RMS error and chattering on the output torque
  and on the motor command (:mod:`.metrics`, over the whole trial after the settling time).
* **The walk at 1.5 km/h**: the recorded walk stretched in time by (its speed / 1.5 km/h),
  stride length kept (:func:`.gait.walk_speed_m_s` estimates a GaitPrint walk's speed), over
  as many strides as the design walk (``gait.duration_s`` stretched too), the gain bound
  recomputed on it as for any walk. A person walking at 1.5 km/h also shortens the stride:
  the stretch slows the knee more than that would.

The knee stays a position source (the recorded angle imposed on the spring's human end) and
k = 5 N m/rad is the parameter set's assumption: the two reasons the bench's errors are below
Table 2's. The first is measured: the fixed layer on the slowed walk with the spring
``gap_k_factors`` times stiffer (plant and controller's model); the second needs a person on
the bench and is stated, not measured.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..errors import ConfigError
from ..results import Result
from . import gait as gaitmod
from .design import evaluate_layers, prepare
from .metrics import highpass
from .simulate import initial_state

#: the largest time stretch of the slowed walk (a walk 20 times slower is no gait)
MAX_TIME_STRETCH = 20.0


@dataclasses.dataclass(frozen=True)
class LayerTrial(Result):
    """Layers on one walk: RMS error and chattering (output torque, motor command) per phase."""

    kind = "smc_layer_trial"
    phi_swing: float
    phi_stance: float
    transition_s: float
    rms_error_Nm: dict[str, float]
    chatter_Nm: dict[str, float]
    input_chatter_Nm: dict[str, float]


@dataclasses.dataclass(frozen=True)
class SineTrial(Result):
    """One law on the Fig. 6 sine test (whole trial after the settling time)."""

    kind = "smc_sine_trial"
    law: str                 # "sgn", "fixed layer" or "optimized layers"
    rms_error_Nm: float
    chatter_Nm: float
    input_chatter_Nm: float


@dataclasses.dataclass(frozen=True)
class Jmd11Protocol(Result):
    """[JMD11]'s protocol on the bench (module docstring)."""

    kind = "smc_jmd11_protocol"
    swing_ratio: float
    fixed: LayerTrial
    varying: LayerTrial
    walk_speed_km_h: float
    speed_km_h: float
    time_stretch: float
    slowed_fixed: LayerTrial
    slowed_varying: LayerTrial
    slowed_optimum: LayerTrial
    sine_amplitude_rad: float
    sine_frequency_hz: float
    sine: tuple[SineTrial, ...]
    #: the gap to Table 2, measured: the fixed layer on the slowed walk with the spring (plant
    #: and model) ``gap_k_Nm_per_rad`` stiffer than the assumed k (the first: the assumed one)
    gap_k_Nm_per_rad: tuple[float, ...] = ()
    gap_trials: tuple[LayerTrial, ...] = ()


def layer_trial(prep, layers) -> LayerTrial:
    """:class:`LayerTrial` of ``layers`` = (Phi_SW, Phi_ST, transition) on a prepared walk."""
    m = evaluate_layers(prep, *layers)
    return LayerTrial(*map(float, layers), rms_error_Nm=m["rms_error_Nm"], chatter_Nm=m["chatter_Nm"],
                      input_chatter_Nm=m["input_chatter_Nm"])


def sine_prepared(prep, amplitude_rad: float, frequency_hz: float):
    """The prepared walk with its desired torque replaced by the Fig. 6 sine deflection
    (the same length, knee, phase and noise: the walk's compiled trial is reused)."""
    k_hat = prep.setup.model[4]
    w = 2 * np.pi * frequency_hz
    t = prep.walk.t - prep.walk.t[0]
    tau = k_hat * amplitude_rad * np.sin(w * t)
    inputs = prep.inputs.copy()
    inputs[2:5] = tau, k_hat * amplitude_rad * w * np.cos(w * t), -w * w * tau
    x0 = initial_state(prep.walk.theta_h[0], tau[0], k_hat, prep.setup.delay_samples)
    return dataclasses.replace(prep, tau_d=tau, inputs=inputs, x0=x0, _runners={})


def sine_test(prep, laws: dict[str, tuple[str, tuple[float, float, float]]]) -> tuple[SineTrial, ...]:
    """Each ``name: (law, layers)`` on a sine-prepared walk: whole-trial RMS error and
    chattering of the output torque and of the motor command."""
    T, cut = prep.setup.sample_time_s, prep.cfg.cost.cutoff_hz
    out = []
    for name, (law, layers) in laws.items():
        y = prep.simulate(np.array([layers], dtype=float), law)[0]
        err = y[0] - prep.tau_d
        rms = lambda x: float(np.sqrt(np.mean(x[prep.valid] ** 2)))  # noqa: E731
        out.append(SineTrial(name, rms(err), rms(highpass(err, cut, T)), rms(highpass(y[1], cut, T))))
    return tuple(out)


def time_stretch(cfg, gait_file) -> tuple[float, float]:
    """(the recorded walk's speed [km/h], the stretch that slows it to ``protocol.speed_km_h``)."""
    pr = cfg.protocol
    v = pr.walk_speed_km_h
    if v is None:
        seg = gaitmod.winter_segments(cfg.gait.body_mass_kg, cfg.gait.height_m)
        v = 3.6 * gaitmod.walk_speed_m_s(gait_file, cfg.gait.side, seg)
    stretch = v / pr.speed_km_h
    if not 1.0 / MAX_TIME_STRETCH <= stretch <= MAX_TIME_STRETCH:
        raise ConfigError(f"smc.protocol.speed_km_h: found {pr.speed_km_h:g} km/h against the "
                          f"walk's {v:.3g} km/h, a time stretch of {stretch:.3g}; expected "
                          f"within 1/{MAX_TIME_STRETCH:g} to {MAX_TIME_STRETCH:g}")
    return float(v), float(stretch)


def run_protocol(prep, optimum, params) -> Jmd11Protocol:
    """[JMD11]'s protocol on a prepared design walk; ``optimum``: the optimized
    (Phi_SW, Phi_ST, transition); ``params``: the parameter set the walk was prepared with."""
    cfg = prep.cfg
    pr = cfg.protocol
    fixed = (pr.phi_fixed_rad_s, pr.phi_fixed_rad_s, pr.transition_s)
    varying = (pr.swing_ratio * pr.phi_fixed_rad_s, pr.phi_fixed_rad_s, pr.transition_s)
    v, stretch = time_stretch(cfg, prep.gait_file)
    g = cfg.gait           # the slowed walk keeps the design walk's strides
    slow_cfg = cfg.model_copy(update={"gait": g.model_copy(update={
        "duration_s": None if g.duration_s is None else g.duration_s * stretch})})
    slow = prepare(slow_cfg, params, prep.gait_file, time_stretch=stretch)
    sine = sine_prepared(prep, pr.sine_amplitude_rad, pr.sine_frequency_hz)
    k0 = float(params.spring_k_Nm_per_rad)
    gap_k = (k0, *(k0 * f for f in pr.gap_k_factors))
    gap = [layer_trial(slow, fixed)]
    for k in gap_k[1:]:
        stiff = dataclasses.replace(params, spring_k_Nm_per_rad=k)
        gap.append(layer_trial(prepare(slow_cfg, stiff, prep.gait_file, time_stretch=stretch), fixed))
    laws = {"sgn": ("sgn", fixed), "fixed layer": ("sat", fixed),
            "optimized layers": ("sat", tuple(map(float, optimum)))}
    return Jmd11Protocol(
        swing_ratio=pr.swing_ratio, fixed=layer_trial(prep, fixed), varying=layer_trial(prep, varying),
        walk_speed_km_h=v, speed_km_h=pr.speed_km_h, time_stretch=stretch,
        slowed_fixed=gap[0], slowed_varying=layer_trial(slow, varying),
        slowed_optimum=layer_trial(slow, tuple(map(float, optimum))),
        sine_amplitude_rad=pr.sine_amplitude_rad, sine_frequency_hz=pr.sine_frequency_hz,
        sine=sine_test(sine, laws), gap_k_Nm_per_rad=gap_k, gap_trials=tuple(gap))
