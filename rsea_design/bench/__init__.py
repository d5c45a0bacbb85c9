"""The virtual test bench: a nonlinear, sampled simulation of each actuator on a rig.

:mod:`.rig` holds the settings and CasADi building blocks, :mod:`.sim` the
compiled closed-loop simulation (:func:`simulate_torque_loop`), :mod:`.experiments`
the papers' experiments (:func:`run_experiment`), :mod:`.logs` the shipped logs and
:mod:`.person` a person strapped to the cRSEA (:func:`rsea_design.bench.person.simulate_person_walk`).
"""

from .experiments import EXPERIMENTS, FRF_AMPLITUDES_NM, run_experiment
from .rig import (RIG_NAMES, RigSpec, default_rig, delay_line, lag_step, plant_params, plant_sample, plant_substep,
                  quantizer, saturation)
from .sim import simulate_torque_loop

__all__ = ["EXPERIMENTS", "FRF_AMPLITUDES_NM", "RIG_NAMES", "RigSpec", "default_rig", "delay_line", "lag_step",
           "plant_params", "plant_sample", "plant_substep", "quantizer", "run_experiment", "saturation",
           "simulate_torque_loop"]
