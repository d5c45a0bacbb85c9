"""Python discrete reference of the firmware controller (what the exported C code mirrors).

- :class:`ControllerDesign`: every number of the controller, in SI units;
- :func:`controller_init`, :func:`controller_step`: the step, line by line as in C;
- :class:`Trajectory`, :func:`run_reference`: a run over sampled measurements.
"""

from .design import CONTROLLER_KINDS, ControllerDesign
from .step import (ControllerState, Trajectory, controller_init, controller_step, run_reference,
                   smc_step, torque_loop_step)

__all__ = ["CONTROLLER_KINDS", "ControllerDesign", "ControllerState", "Trajectory",
           "controller_init", "controller_step", "run_reference", "smc_step", "torque_loop_step"]
