"""The virtual test bench: a nonlinear, sampled simulation of each actuator on a rig."""

from .rig import (RigSpec, default_rig, delay_line, lag_step, plant_params, plant_sample, plant_substep,
                  quantizer, saturation)

__all__ = ["RigSpec", "default_rig", "delay_line", "lag_step", "plant_params", "plant_sample",
           "plant_substep", "quantizer", "saturation"]
